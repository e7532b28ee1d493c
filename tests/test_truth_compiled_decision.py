"""The step adjustment's C decision path against truths of its own, not only against its Python
twin: the foot sensitivity against finite differences of the planner (the plan is linear in the
footholds), and the touch-down prediction on a constant-omega plan against the capture-point
closed form exp(omega (T - tau)) e."""

import dataclasses
import math

import numpy as np
import pytest

from tvdcm_ocp.codegen import CodegenOptions
from tvdcm_ocp.control.walking.step_adjustment import StepAdjuster, StepAdjustmentParams
from tvdcm_ocp.planning import PlannerParams, plan_walk
from tvdcm_ocp.planning.capture import RateIntegral
from tvdcm_ocp.references.footsteps import FootPose, Footstep, FootstepPlan
from tvdcm_ocp.references.generators import walk_footsteps
from tvdcm_ocp.references.zmp import ZmpParams

PARAMS = PlannerParams(dt=0.005, com_height=0.81, mass=90.0, zmp=ZmpParams(0.0, 0.04))


@pytest.fixture(scope="module")
def compiled():
    adjuster = StepAdjuster(StepAdjustmentParams(enabled=True), walk_footsteps(2, 0.25).sole, CodegenOptions())
    assert adjuster.compiled is not None, "no C compiler: the compiled decision path is not built"
    return adjuster.compiled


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
def test_the_compiled_foot_sensitivity_is_the_planners_response_to_moving_a_foot(compiled, j):
    fs = _turned_down_steps()
    plan = plan_walk(fs, PARAMS)
    k = int(round((fs.steps[0].ds_duration + fs.steps[0].ss_duration) / plan.dt))  # the first touch-down
    b = compiled.sensitivity(fs, plan, k, PARAMS.zmp)
    d = np.array([0.05, -0.03])
    other = plan_walk(_moved(fs, j, d), PARAMS)
    np.testing.assert_allclose(other.dcm[k, :2] - plan.dcm[k, :2], b[2 + j] * d, atol=1e-12)
    assert 0.0 < b[2 + j] < 1.0


def test_the_compiled_prediction_on_a_constant_omega_plan_is_the_capture_point_closed_form(compiled):
    fs = walk_footsteps(2, 0.25, 0.17, ds_duration=0.3, ss_duration=0.9, close_feet=True, final_hold=0.5)
    plan = plan_walk(fs, PlannerParams(dt=0.005, com_height=0.81, mass=90.0, omega_mode="constant"))
    omega = math.sqrt(9.81 / 0.81)
    np.testing.assert_allclose(plan.omega, omega, rtol=1e-12)
    n = plan.n
    rate = RateIntegral(plan.t[:n], plan.omega[:n], plan.omega_dot[:n])
    ds, ss, tau = 0.3, 0.9, 0.3 + 0.25
    # the reverse-time plan (no MPC blend) is the DCM the prediction measures the error from
    plan = dataclasses.replace(plan, extra={"dcm_rk2": plan.dcm, "vrp_rk2": plan.vrp})
    rk2 = plan.dcm
    k = int(round(tau / plan.dt))  # tau on a sample: no interpolation
    e = np.array([0.012, -0.007])
    com = rk2[k, :2] + e  # a CoM at rest: the measured DCM is the CoM (eq. 6)
    stance = fs.initial_left
    values = (tau, ds, ss, tau - ds, ss, omega, com[0], com[1], 0.0, 0.0, stance.x, stance.y, stance.yaw,
              fs.sole.heel, fs.sole.toe, fs.sole.width, 0.0, 0.5, 0.2, 1, 1.0, plan.dt)  # no CoP authority
    head, _ = compiled.predict(plan, rate, values)
    np.testing.assert_allclose(head[0:2], e, atol=1e-12)
    phi = math.exp(omega * (ds + ss - tau))
    np.testing.assert_allclose(head[2:4], phi * e, rtol=1e-12)
    np.testing.assert_allclose(head[4:6], phi * e, rtol=1e-12)  # the constant-omega prediction is the same here
