"""The step adjustment's decision inputs against truths of their own: the foot sensitivity on
turned steps down against finite differences of the planner (the plan is linear in the footholds),
and the touch-down prediction on a constant-omega plan against the capture-point closed form
exp(omega (T - tau)) e."""

import dataclasses
import math

import numpy as np
import pytest

from tvdcm_ocp.control.walking.params import StepAdjustmentParams
from tvdcm_ocp.control.walking.touchdown import TouchdownQuery, predict_touchdown
from tvdcm_ocp.planning import PlannerParams, plan_walk
from tvdcm_ocp.planning.capture import RateIntegral, foot_sensitivity
from tvdcm_ocp.references.footsteps import FootPose, Footstep, FootstepPlan
from tvdcm_ocp.references.generators import walk_footsteps
from tvdcm_ocp.references.zmp import ZmpParams

PARAMS = PlannerParams(dt=0.005, com_height=0.81, mass=90.0, zmp=ZmpParams(0.0, 0.04))


def _turned_down_steps(yaw=0.6):
    """Three steps down 0.08 m each along a heading of ``yaw``: omega varies, the feet are turned."""
    plan = walk_footsteps(3, 0.25, 0.17, ds_duration=0.32, ss_duration=0.9, close_feet=True, final_hold=0.5)
    c, s = math.cos(yaw), math.sin(yaw)
    turn = lambda p, z: FootPose(c * p.x - s * p.y, s * p.x + c * p.y, z, p.yaw + yaw)  # noqa: E731
    steps = [Footstep(st.side, turn(st.pose, -0.08 * min(j + 1, 3)), st.ds_duration, st.ss_duration)
             for j, st in enumerate(plan.steps)]
    return FootstepPlan(turn(plan.initial_left, 0.0), turn(plan.initial_right, 0.0), steps, plan.sole,
                        plan.final_ds_duration, 0.5)


def _moved(plan, j, d):
    steps = [Footstep(s.side, FootPose(s.pose.x + d[0], s.pose.y + d[1], s.pose.z, s.pose.yaw) if i == j else s.pose,
                      s.ds_duration, s.ss_duration) for i, s in enumerate(plan.steps)]
    return FootstepPlan(plan.initial_left, plan.initial_right, steps, plan.sole, plan.final_ds_duration,
                        plan.final_hold)


@pytest.mark.parametrize("j", [0, 1, 2])
def test_the_foot_sensitivity_of_turned_steps_down_is_the_planners_response_to_moving_a_foot(j):
    fs = _turned_down_steps()
    plan = plan_walk(fs, PARAMS)
    k = int(round((fs.steps[0].ds_duration + fs.steps[0].ss_duration) / plan.dt))  # the first touch-down
    b = foot_sensitivity(fs, plan.t, plan.omega, plan.omega_dot, plan.dt, k, PARAMS.zmp)
    d = np.array([0.05, -0.03])
    other = plan_walk(_moved(fs, j, d), PARAMS)
    np.testing.assert_allclose(other.dcm[k, :2] - plan.dcm[k, :2], b[2 + j] * d, atol=1e-12)
    assert 0.0 < b[2 + j] < 1.0


def test_the_prediction_on_a_constant_omega_plan_is_the_capture_point_closed_form():
    fs = walk_footsteps(2, 0.25, 0.17, ds_duration=0.3, ss_duration=0.9, close_feet=True, final_hold=0.5)
    plan = plan_walk(fs, PlannerParams(dt=0.005, com_height=0.81, mass=90.0, omega_mode="constant"))
    omega = math.sqrt(9.81 / 0.81)
    np.testing.assert_allclose(plan.omega, omega, rtol=1e-12)
    rate = RateIntegral(plan.t, plan.omega, plan.omega_dot)
    ds, ss, tau = 0.3, 0.9, 0.3 + 0.25
    k = int(round(tau / plan.dt))  # tau on a sample: no interpolation
    e = np.array([0.012, -0.007])
    com = plan.dcm[k, :2] + e  # a CoM at rest: the measured DCM is the CoM (eq. 6)
    query = TouchdownQuery(tau, ds, ss, tau - ds, ss, omega, (float(com[0]), float(com[1])), (0.0, 0.0),
                           fs.initial_left)
    params = StepAdjustmentParams(enabled=True, cop_share=0.0, timings=3)  # no CoP authority
    out = predict_touchdown(plan.dcm, plan.vrp, plan.dt, rate, query, fs.sole, params)
    np.testing.assert_allclose(out.error, e, atol=1e-12)
    phi = math.exp(omega * (ds + ss - tau))
    np.testing.assert_allclose(out.now, phi * e, rtol=1e-12)
    np.testing.assert_allclose(out.constant_omega, phi * e, rtol=1e-12)  # the same as constant omega here
    # each candidate step time d: the plan's DCM at ds + d plus the error grown until then
    for c in out.candidates:
        grown = math.exp(omega * (ds + c.duration - tau)) * e
        kd = (ds + c.duration) / plan.dt
        i = int(kd)
        planned = (1 - (kd - i)) * plan.dcm[i, :2] + (kd - i) * plan.dcm[i + 1, :2]
        np.testing.assert_allclose(c.dcm, planned + grown, rtol=1e-11, atol=1e-12)
        assert c.time_cost == pytest.approx((ss - c.duration) ** 2, abs=1e-15)
    assert [c.duration for c in out.candidates] == pytest.approx([0.5, 0.7, 0.9], abs=1e-15)  # from max(min_swing 0.5, 0.25 + 0.2)
