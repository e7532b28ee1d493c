"""A failing QP or a non-finite input never sends NaN to the simulator: fallback, reported."""

import numpy as np
import pytest

from tvdcm_ocp.control.wbc.controller import WbcCommand, WbcConfig, WholeBodyController
from tvdcm_ocp.errors import SimulationError
from tvdcm_ocp.references.terrain import Terrain
from tvdcm_ocp.robot.mjcf import SimConfig, build_mujoco_model
from tvdcm_ocp.robot.talos import load_talos
from tvdcm_ocp.sim.mujoco_sim import Simulator


@pytest.fixture(scope="module")
def robot():
    return load_talos()


def _ok(robot, out):
    assert np.all(np.isfinite(out.tau))
    assert np.all(np.abs(out.tau) <= robot.effort_limit)


def test_non_finite_state_gives_finite_torques_and_reports_fallback(robot):
    wbc = WholeBodyController(robot)
    good = wbc.step(robot.q_standing, np.zeros(38), WbcCommand(np.zeros(3)))
    assert good.success and not good.fallback
    v = np.zeros(38)
    v[10] = np.nan
    out = wbc.step(robot.q_standing, v, WbcCommand(np.zeros(3)))
    assert out.fallback and not out.success and "non-finite" in out.status
    _ok(robot, out)
    np.testing.assert_array_equal(out.tau, good.tau)  # holds the last good torques
    assert wbc.n_fallbacks == 1


def test_non_finite_command_gives_fallback(robot):
    wbc = WholeBodyController(robot)
    out = wbc.step(robot.q_standing, np.zeros(38), WbcCommand(np.array([np.inf, 0.0, 0.0])))
    assert out.fallback and "non-finite" in out.status
    _ok(robot, out)


def test_infeasible_qp_is_detected_and_falls_back_to_finite_torques(robot):
    wbc = WholeBodyController(robot, WbcConfig(min_normal_force=10.0))
    wbc.friction.max_normal_force = 5.0  # 10 N <= f_n <= 5 N: no solution exists
    out = wbc.step(robot.q_standing, np.zeros(38), WbcCommand(np.zeros(3)))
    assert not out.success and out.fallback and out.status.startswith("qp failed")
    _ok(robot, out)


@pytest.mark.parametrize("backend", ["daqp", "qpoases", "osqp", "proxqp"])
def test_every_backend_reports_infeasibility_instead_of_returning_garbage(robot, backend):
    wbc = WholeBodyController(robot, WbcConfig(backend=backend, min_normal_force=10.0))
    wbc.friction.max_normal_force = 5.0
    out = wbc.step(robot.q_standing, np.zeros(38), WbcCommand(np.zeros(3)))
    assert out.fallback and not out.success
    _ok(robot, out)


def test_fallback_without_history_holds_the_posture_within_limits(robot):
    wbc = WholeBodyController(robot, WbcConfig(fallback_hold_ticks=0, min_normal_force=10.0))
    wbc.friction.max_normal_force = 5.0
    q = robot.q_standing.copy()
    q[7:] += 0.5
    v = np.zeros(38)
    out = wbc.step(q, v, WbcCommand(np.zeros(3)))
    assert out.fallback
    _ok(robot, out)
    assert np.all(out.tau <= 0)  # pulls every joint back towards the reference


def test_simulator_refuses_non_finite_torques(robot):
    sim = Simulator(robot, build_mujoco_model(robot, Terrain(), SimConfig(visual_meshes=False)))
    sim.reset(robot.q_standing)
    tau = np.zeros(robot.nu)
    tau[3] = np.nan
    with pytest.raises(SimulationError):
        sim.step(tau)
