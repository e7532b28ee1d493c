"""Closed loop in MuJoCo: the QP's torques hold Talos at rest and reject a push (short horizons)."""

import numpy as np
import pytest

from tvdcm_ocp.experiments.balance import SETTLE_TIME, metrics_of, parse, simulate
from tvdcm_ocp.experiments.schema import Section


def _spec(**over):
    data = {"name": "t", "kind": "balance", "duration": 2.0, "frames": False,
            "sim": {"visual_meshes": False}}
    data.update(over)
    return parse(Section(data, ""))


@pytest.fixture(scope="module")
def standing():
    spec = _spec()
    result, extras = simulate(spec)
    return spec, result, extras


def test_robot_at_rest_drifts_less_than_5_mm_in_2_s(standing):
    spec, result, _ = standing
    com = result.log["com"]
    assert not result.fell
    assert result.sim_time == pytest.approx(2.0, abs=1e-9)
    assert np.linalg.norm(com[-1] - com[0]) < 5e-3
    assert np.max(np.linalg.norm(com - com[0], axis=1)) < 5e-3


def test_mujoco_contact_forces_carry_the_weight_the_qp_commanded(standing):
    spec, result, extras = standing
    L = result.log
    robot = extras["robot"]
    late = L["t"] > 1.0
    total = L["force_meas"][late].sum(axis=1)  # (n, 3) measured by MuJoCo
    np.testing.assert_allclose(total[:, 2], robot.mass * 9.81, rtol=2e-3)
    np.testing.assert_allclose(L["force_meas"][late], L["force_cmd"][late], atol=2.0)
    assert result.n_fallbacks == 0 and np.all(L["qp_success"] == 1)
    assert np.all(np.isfinite(L["tau"]))


def test_forward_push_of_0_2_m_s_is_rejected_and_the_dcm_returns():
    spec = _spec(duration=2.5, pushes=[{"time": 0.5, "delta_velocity": [0.2, 0.0, 0.0]}])
    result, _ = simulate(spec)
    m = metrics_of(spec, result)
    L = result.log
    assert m["survived"]
    assert m["dcm_error_max_m"] > 0.04  # the push did move the DCM (0.2 / omega = 0.06 m)
    assert np.linalg.norm(L["dcm"][-1] - L["dcm_ref"][-1]) < 0.01


def test_a_fall_is_detected_and_reported():
    # a 1.5 m/s sideways shove is far beyond what double support can absorb
    spec = _spec(duration=2.0, pushes=[{"time": 0.2, "delta_velocity": [0.0, 1.5, 0.0]}])
    result, _ = simulate(spec)
    assert result.fell and result.fall_time < 2.0 and result.fall_reason
    assert np.all(np.isfinite(result.log["tau"]))


def test_robot_stands_on_a_cinder_block_from_the_terrain_config():
    spec = _spec(duration=1.0, terrain={"friction": 0.8, "boxes": [
        {"name": "block", "center": [0.0, 0.0], "size": [0.6, 0.6], "height": 0.15}]})
    result, _ = simulate(spec)
    L = result.log
    assert not result.fell
    np.testing.assert_allclose(L["foot_pos"][-1][:, 2], 0.15, atol=2e-3)  # soles on the block top
    assert np.linalg.norm(L["com"][-1] - L["com"][0]) < 5e-3


def test_qp_failures_mid_run_fall_back_without_nan_and_are_reported(monkeypatch):
    """Ten consecutive QP failures in the middle of standing: the robot keeps standing on the
    held torques, MuJoCo never sees a NaN, and the run reports every fallback with its status."""
    from tvdcm_ocp.control.wbc import qp as qp_module

    real_solve = qp_module.DenseQp.solve
    calls = {"n": 0}

    def flaky(self, *args, **kwargs):
        calls["n"] += 1
        sol = real_solve(self, *args, **kwargs)
        if SETTLE_TICKS + 200 <= calls["n"] < SETTLE_TICKS + 210:  # after the settling before t = 0
            return qp_module.QpSolution(np.full_like(sol.x, np.nan), sol.lam_a, False, "injected failure", 0.0)
        return sol

    monkeypatch.setattr(qp_module.DenseQp, "solve", flaky)
    spec = _spec(duration=1.0)
    SETTLE_TICKS = round(SETTLE_TIME / (spec.sim.timestep * spec.control_decimation))
    result, _ = simulate(spec)
    L = result.log
    assert not result.fell
    assert result.n_fallbacks == 10 and result.fallback_statuses == {"qp failed: injected failure": 10}
    assert np.sum(L["fallback"]) == 10 and np.all(np.isfinite(L["tau"]))
    assert np.linalg.norm(L["com"][-1] - L["com"][0]) < 5e-3


def test_push_changes_the_base_velocity_by_exactly_the_given_amount():
    from tvdcm_ocp.references.terrain import Terrain
    from tvdcm_ocp.robot.mjcf import SimConfig, build_mujoco_model
    from tvdcm_ocp.robot.talos import load_talos
    from tvdcm_ocp.sim.mujoco_sim import Simulator

    robot = load_talos()
    sim = Simulator(robot, build_mujoco_model(robot, Terrain(), SimConfig(visual_meshes=False)))
    import mujoco

    sim.reset(robot.q_standing)
    mujoco.mj_subtreeVel(sim.model, sim.data)
    com_vel_before = sim.data.subtree_linvel[1].copy()
    sim.push([0.2, -0.1, 0.0])
    mujoco.mj_subtreeVel(sim.model, sim.data)
    np.testing.assert_allclose(sim.data.qvel[:3], [0.2, -0.1, 0.0], atol=1e-15)
    np.testing.assert_allclose(sim.data.subtree_linvel[1] - com_vel_before, [0.2, -0.1, 0.0], atol=1e-12)
    assert np.all(sim.data.xfrc_applied == 0) and np.all(sim.data.qfrc_applied == 0)


@pytest.mark.parametrize("backend", ["daqp", "qpoases", "proxqp", "osqp"])
def test_every_backend_holds_the_robot_in_the_closed_loop(backend):
    spec = _spec(duration=0.5, wbc={"backend": backend})
    result, _ = simulate(spec)
    L = result.log
    assert not result.fell and result.n_fallbacks == 0
    assert np.linalg.norm(L["com"][-1] - L["com"][0]) < 1e-3
