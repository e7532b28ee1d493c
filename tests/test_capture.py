"""Capture with the time-varying DCM: the linear maps of planning/capture.py against the planner
itself (finite differences of a linear map are exact), and the forward prediction against a
fine-step integration of eq. 10."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tvdcm_ocp.planning import PlannerParams, plan_walk
from tvdcm_ocp.planning.capture import (CopAuthority, RateIntegral, capture_offset, capture_offset_xy,
                                        constant_omega_transition,
                                        dcm_rate_coefficient, dcm_weights, foot_sensitivity, transition,
                                        zmp_foot_weights)
from tvdcm_ocp.references.footsteps import FootPose, Footstep, FootstepPlan, Side
from tvdcm_ocp.references.generators import walk_footsteps
from tvdcm_ocp.references.zmp import ZmpParams, zmp_trajectory

PARAMS = PlannerParams(dt=0.005, com_height=0.81, mass=90.0, zmp=ZmpParams(0.0, 0.04))


def moved(plan: FootstepPlan, foot: int, d: np.ndarray) -> FootstepPlan:
    """The plan with foot ``foot`` (0 initial left, 1 initial right, 2 + j footstep j) translated by d."""
    shift = lambda p: FootPose(p.x + d[0], p.y + d[1], p.z, p.yaw)  # noqa: E731
    left, right = plan.initial_left, plan.initial_right
    if foot == 0:
        left = shift(left)
    if foot == 1:
        right = shift(right)
    steps = [Footstep(s.side, shift(s.pose) if foot == 2 + j else s.pose, s.ds_duration, s.ss_duration)
             for j, s in enumerate(plan.steps)]
    return FootstepPlan(left, right, steps, plan.sole, plan.final_ds_duration, plan.final_hold)


def stepping_down() -> FootstepPlan:
    """Three steps down 0.1 m each, then the feet close: omega varies along the plan."""
    plan = walk_footsteps(3, 0.25, 0.17, ds_duration=0.32, ss_duration=0.9, close_feet=True, final_hold=0.5)
    steps = [Footstep(s.side, FootPose(s.pose.x, s.pose.y, -0.1 * min(j + 1, 3), s.pose.yaw), s.ds_duration,
                      s.ss_duration) for j, s in enumerate(plan.steps)]
    return FootstepPlan(plan.initial_left, plan.initial_right, steps, plan.sole, plan.final_ds_duration, 0.5)


def test_the_dcm_weights_reproduce_the_reverse_time_recursion_for_any_vrp():
    plan = plan_walk(stepping_down(), PARAMS)
    rng = np.random.default_rng(3)
    vrp, xi_f = rng.normal(size=plan.n), rng.normal()
    s = dcm_rate_coefficient(plan.omega, plan.omega_dot)
    xi = np.empty(plan.n)
    xi[-1] = xi_f
    dt = plan.dt
    for k in range(plan.n - 2, -1, -1):  # the Heun step of eq. 17, written out
        d1 = s[k + 1] * (xi[k + 1] - vrp[k + 1])
        d0 = s[k] * (xi[k + 1] - dt * d1 - vrp[k])
        xi[k] = xi[k + 1] - 0.5 * dt * (d1 + d0)
    for k in (0, 137, plan.n - 2, plan.n - 1):
        w, w_f = dcm_weights(plan.omega, plan.omega_dot, dt, k)
        assert np.all(w[:k] == 0.0)
        assert w @ vrp + w_f * xi_f == pytest.approx(xi[k], abs=1e-12)


@pytest.mark.parametrize("foot", [0, 1, 2, 3, 4, 5])
def test_the_zmp_shares_are_the_zmp_trajectorys_response_to_moving_a_foot(foot):
    plan = stepping_down()
    t = np.linspace(0.0, plan.duration, 777)
    share = zmp_foot_weights(plan, t, PARAMS.zmp)
    side = (Side.LEFT, Side.RIGHT)[foot] if foot < 2 else plan.steps[foot - 2].side
    d = np.array([0.1, 0.05 if side is Side.LEFT else -0.05])  # outward: the soles never overlap
    delta = zmp_trajectory(moved(plan, foot, d), PARAMS.zmp)(t) - zmp_trajectory(plan, PARAMS.zmp)(t)
    np.testing.assert_allclose(delta[:, :2], share[:, [foot]] * d, atol=1e-12)
    np.testing.assert_allclose(share.sum(axis=1), 1.0, atol=1e-12)  # the ZMP is a blend of feet


@pytest.mark.parametrize("foot", [2, 3, 4])
def test_moving_a_foot_moves_the_planned_dcm_by_its_sensitivity(foot):
    """The planner is linear in the footholds' horizontal positions (heights and yaws held)."""
    plan_fs = stepping_down()
    plan = plan_walk(plan_fs, PARAMS)
    k = int(round((plan_fs.steps[0].ds_duration + plan_fs.steps[0].ss_duration) / plan.dt))  # first touch-down
    b = foot_sensitivity(plan_fs, plan.t, plan.omega, plan.omega_dot, plan.dt, k, PARAMS.zmp)
    d = np.array([0.07, 0.03])
    other = plan_walk(moved(plan_fs, foot, d), PARAMS)
    np.testing.assert_allclose(other.dcm[k, :2] - plan.dcm[k, :2], b[foot] * d, atol=1e-12)
    assert 0.0 < b[foot] < 1.0


def _fine_dcm(t, s, vrp, tau, end, xi0, substeps=40):
    """Eq. 10, xi_dot = s (xi - vrp), by RK4 at dt / substeps, s and vrp linear between samples."""
    grid = np.linspace(tau, end, int(round((end - tau) / (t[1] - t[0]))) * substeps + 1)
    f = lambda time, xi: np.interp(time, t, s) * (xi - np.array([np.interp(time, t, v) for v in vrp.T]))  # noqa: E731
    xi = np.array(xi0, dtype=float)
    for a, b in zip(grid[:-1], grid[1:]):
        h = b - a
        k1 = f(a, xi)
        k2 = f(a + h / 2, xi + h / 2 * k1)
        k3 = f(a + h / 2, xi + h / 2 * k2)
        k4 = f(b, xi + h * k3)
        xi = xi + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return xi


def test_the_predicted_touchdown_dcm_matches_a_fine_step_simulation_of_eq_10():
    """A DCM 5 cm off the plan mid-swing, down a 0.1 m step (omega varies): the error at touch-down
    is Phi e to 1e-9 of a fine RK4 integration, and the constant-omega capture point misses it."""
    plan_fs = stepping_down()
    plan = plan_walk(plan_fs, PARAMS)
    s = dcm_rate_coefficient(plan.omega, plan.omega_dot)
    tau = plan_fs.steps[0].ds_duration + 0.3
    end = plan_fs.steps[0].ds_duration + plan_fs.steps[0].ss_duration
    e0 = np.array([0.05, -0.02, 0.0])
    xi_plan = np.array([np.interp(tau, plan.t, v) for v in plan.dcm.T])
    pushed = _fine_dcm(plan.t, s, plan.vrp, tau, end, xi_plan + e0)
    nominal = _fine_dcm(plan.t, s, plan.vrp, tau, end, xi_plan)
    phi = transition(plan.t, plan.omega, plan.omega_dot, tau, end)
    np.testing.assert_allclose(pushed - nominal, phi * e0, rtol=1e-9, atol=1e-12)
    # the reverse-time RK2 plan is the exact solution to O(dt^2): 1.2e-5 m here
    assert np.abs(nominal[:2] - np.array([np.interp(end, plan.t, v) for v in plan.dcm[:, :2].T])).max() < 2e-5
    k = int(round(tau / plan.dt))
    const = constant_omega_transition(float(plan.omega[k]), tau, end)
    assert abs(const - phi) / phi > 0.01  # the omega of now misjudges the growth down a step: 1.26 % here


def test_on_level_ground_the_transition_is_the_constant_omega_exponential():
    plan_fs = walk_footsteps(2, 0.25, 0.17, ds_duration=0.32, ss_duration=1.28, close_feet=True, final_hold=0.5)
    plan = plan_walk(plan_fs, PlannerParams(dt=0.005, com_height=0.81, mass=90.0, omega_mode="constant"))
    omega = math.sqrt(9.81 / 0.81)
    assert transition(plan.t, plan.omega, plan.omega_dot, 0.5, 1.3) == pytest.approx(
        constant_omega_transition(omega, 0.5, 1.3), rel=1e-12)


def test_the_cop_absorbs_what_it_can_and_leaves_the_rest_to_the_step():
    cop = CopAuthority.on_sole(np.zeros(2), np.zeros(2), 0.0, heel=0.1, toe=0.1, width=0.12, share=0.5)
    np.testing.assert_allclose(cop.low, [-0.05, -0.03])
    np.testing.assert_allclose(cop.high, [0.05, 0.03])
    phi = 4.0
    small = np.array([0.02, 0.0])  # needs dr = 4/3 x 2 cm < 5 cm: the stance foot copes
    np.testing.assert_allclose(capture_offset(small, phi, cop), 0.0, atol=1e-15)
    big = np.array([0.1, -0.02])  # needs 13.3 cm forward, gets 5; lateral 2.67 cm of 3: fine
    np.testing.assert_allclose(capture_offset(big, phi, cop), [0.4 - 3 * 0.05, 0.0], atol=1e-15)
    np.testing.assert_allclose(capture_offset(big, phi), phi * big)
    turned = CopAuthority(math.pi / 2, cop.low, cop.high)  # foot facing +y: forward is world y
    np.testing.assert_allclose(capture_offset(np.array([0.0, 0.1]), phi, turned), [0.0, 0.25], atol=1e-15)


def test_the_precomputed_rate_integral_gives_the_same_transition():
    plan = plan_walk(stepping_down(), PARAMS)
    rate = RateIntegral(plan.t, plan.omega, plan.omega_dot)
    rng = np.random.default_rng(5)
    for tau, end in np.sort(rng.uniform(0.0, plan.t[-1], size=(50, 2)), axis=1):
        assert rate.transition(tau, end) == pytest.approx(transition(plan.t, plan.omega, plan.omega_dot, tau, end),
                                                          rel=1e-12)
    assert rate.transition(1.0, 1.0) == 1.0


def _offset_by_matrices(error, phi, cop):
    """e(T) = Phi e - (Phi - 1) R clip(R^T e Phi / (Phi - 1), low, high): the definition, with matrices."""
    if cop is None or phi <= 1.0:
        return phi * error
    c, s = math.cos(cop.yaw), math.sin(cop.yaw)
    rot = np.array([[c, -s], [s, c]])
    return phi * error - (phi - 1.0) * rot @ np.clip(rot.T @ error * (phi / (phi - 1.0)), cop.low, cop.high)


def test_the_capture_offsets_of_every_candidate_equal_the_matrix_form():
    """Every candidate touch-down of an adjusting tick at once, in float arithmetic: the same Phi
    as one at a time, and the offsets of the matrix form (1e-15 relative: the rotation's rounding)."""
    plan = plan_walk(stepping_down(), PARAMS)
    rate = RateIntegral(plan.t, plan.omega, plan.omega_dot)
    rng = np.random.default_rng(11)
    ends = np.concatenate([rng.uniform(0.4, plan.t[-1] + 0.5, 12), [0.4]])  # past the end, and Phi = 1
    phis = rate.transitions(0.4, ends)
    np.testing.assert_allclose(phis, [rate.transition(0.4, e) for e in ends], rtol=1e-15, atol=0)
    for yaw in (0.0, 0.7, -2.5):
        cop = CopAuthority.on_sole(np.array([0.01, -0.02]), np.zeros(2), yaw, heel=0.1, toe=0.12, width=0.12, share=0.5)
        for error in (np.array([0.05, -0.01]), np.array([-0.2, 0.3]), np.zeros(2)):
            for authority in (cop, None):
                for phi in phis:
                    ref = _offset_by_matrices(error, phi, authority)
                    np.testing.assert_allclose(capture_offset_xy(*error, phi, authority), ref, rtol=1e-15, atol=1e-15)
                    np.testing.assert_allclose(capture_offset(error, phi, authority), ref, rtol=1e-15, atol=1e-15)
