"""Replanning: the preview starts from the measured DCM, the commanded VRP stays continuous at the
switch, and the every-tick MPC is the same Riccati solve as the planner's own window."""

import numpy as np
import pytest

from tests.walking_fixtures import walk_setup
from tvdcm_ocp.control.reference import Measurement
from tvdcm_ocp.control.walking import WalkingController, WalkingParams

SETUP = walk_setup(n_steps=2)
FS = SETUP.footsteps
DS, SS = FS.steps[0].ds_duration, FS.steps[0].ss_duration


def _measurement(com, com_vel, right_sole, right_force, vrp):
    feet = np.array([FS.initial_left.position, right_sole])
    forces = np.array([[0.0, 0.0, 600.0], [0.0, 0.0, right_force]])
    return Measurement(np.asarray(com, float), np.asarray(com_vel, float), feet, np.zeros(2), forces,
                       np.asarray(vrp, float))


def _standing():
    com = 0.5 * (FS.initial_left.position + FS.initial_right.position) + [0.0, 0.0, 0.81]
    return _measurement(com, np.zeros(3), FS.initial_right.position, 400.0, np.full(3, np.nan))


def test_replanning_from_a_perturbed_dcm_starts_there_and_keeps_the_commanded_vrp_continuous():
    walker = WalkingController(FS, SETUP.walking, control_period=0.002)
    walker(0.0, _standing())
    walker(DS + 0.01, _standing())  # lift-off
    t = DS + 0.9 * SS
    tau = walker.plan_time(t)
    ref = walker.replanner.sampler.reference(tau)
    # the robot is pushed: 3 cm ahead of the plan and moving 0.1 m/s faster sideways
    com = ref.dcm + np.array([0.03, 0.0, 0.0])
    com_vel = np.array([0.0, 0.1, 0.0])
    vrp_cmd = walker.plan.vrp[int(round(tau / walker.plan.dt))] + np.array([0.01, -0.005, 0.0])
    m = _measurement(com, com_vel, FS.steps[0].pose.position, 300.0, vrp_cmd)
    xi, xi_dot = walker.measured_dcm(m, tau)
    omega, omega_dot = walker.replanner.omega_now(tau)
    rate_old = omega - omega_dot / omega
    target = walker(t, m)  # touchdown -> replan
    assert len(walker.replans) == 2 and walker.plan_start == pytest.approx(t)
    new = walker.plan
    np.testing.assert_allclose(new.dcm[0], xi, atol=1e-12)  # the MPC starts at the measured DCM
    np.testing.assert_allclose(new.dcm_dot[0], xi_dot, atol=1e-12)
    # eq. 10 at the switch: the new reference's VRP is the commanded one, up to the change of
    # omega between the two plans: vrp_0 - vrp_cmd = xi_dot (1 / rate_old - 1 / rate_new) exactly
    rate_new = new.omega[0] - new.omega_dot[0] / new.omega[0]
    np.testing.assert_allclose(new.vrp[0] - vrp_cmd, xi_dot * (1 / rate_old - 1 / rate_new), atol=1e-12)
    np.testing.assert_allclose(new.vrp[0], vrp_cmd, atol=2e-3)
    # and the reference tracked right after the switch is that state
    np.testing.assert_allclose(target.dcm.dcm, xi, atol=1e-12)
    # continuous over the window: no sample-to-sample jump beyond the DCM velocity times dt
    n = int(new.extra["mpc_samples"])
    steps = np.linalg.norm(np.diff(new.dcm[: n + 1], axis=0), axis=1)
    speed = np.linalg.norm(new.dcm_dot[: n + 1], axis=1)
    assert np.all(steps <= 1.05 * np.maximum(speed[:-1], speed[1:]) * new.dt + 1e-6)
    # the window ends on the reverse-time plan of the new preview
    assert np.linalg.norm(new.dcm[n] - new.extra["dcm_rk2"][n]) < 1e-4
    # the log keeps copies: a view would hold the plan's result buffer, which the planner reuses
    assert not any(np.shares_memory(r.dcm_planned, new.extra["dcm_rk2"]) for r in walker.replans)
    np.testing.assert_array_equal(walker.replans[-1].dcm_planned, new.extra["dcm_rk2"][0])


def test_every_tick_mpc_is_the_riccati_solve_of_the_planner_window():
    params = WalkingParams(SETUP.walking.planner, SETUP.walking.mpc, replan="every_tick",
                           codegen=SETUP.walking.codegen)
    dt = params.planner.dt
    walker = WalkingController(FS, params, control_period=dt)  # one control tick = one plan sample
    m = _standing()
    m = Measurement(m.com + [0.02, -0.01, 0.0], np.array([0.05, 0.0, 0.0]), m.sole_positions, m.sole_yaws,
                    m.sole_forces, np.array([0.0, 0.0, 0.0]))
    target = walker(0.0, m)
    plan = walker.plan  # blended by the compiled planner's MPC from the same measured state
    np.testing.assert_allclose(target.dcm.dcm, plan.dcm[1], atol=1e-9)
    np.testing.assert_allclose(target.dcm.dcm_rate, plan.dcm_dot[1], atol=1e-9)
