"""The walking controller against values computed here: the measured DCM velocity of eq. 10 where
omega_dot != 0 (stepping up a block), which foot a double support unloads and loads, when the step
adjustment triggers (the predicted offset at touch-down, not today's error), and footstep updates
at a heading other than 0."""

import dataclasses
import math

import numpy as np
import pytest

from tests.walking_fixtures import walk_setup
from tvdcm_ocp.control.reference import Measurement
from tvdcm_ocp.control.walking import WalkingController
from tvdcm_ocp.control.walking.footstep_update import adjusted_plan
from tvdcm_ocp.control.walking.step_adjustment import StepAdjustmentParams
from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.references.footsteps import FootPose, Footstep, FootstepPlan, Side, SoleGeometry

UP = walk_setup(n_steps=1, block_height=0.075)  # right foot onto the block, then the left beside it
FS = UP.footsteps
DS, SS = FS.steps[0].ds_duration, FS.steps[0].ss_duration


def _min_jerk(u):
    u = min(max(u, 0.0), 1.0)
    return 10 * u**3 - 15 * u**4 + 6 * u**5


def _m(com, com_vel, right_sole, right_force, vrp, left_force=600.0):
    feet = np.array([FS.initial_left.position, right_sole])
    forces = np.array([[0.0, 0.0, left_force], [0.0, 0.0, right_force]])
    return Measurement(np.asarray(com, float), np.asarray(com_vel, float), feet, np.zeros(2), forces,
                       np.asarray(vrp, float))


def _standing():
    com = 0.5 * (FS.initial_left.position + FS.initial_right.position) + [0.0, 0.0, 0.81]
    return _m(com, np.zeros(3), FS.initial_right.position, 400.0, np.full(3, np.nan))


def _started(params=UP.walking, footsteps=FS):
    walker = WalkingController(footsteps, params, control_period=0.002)
    walker(0.0, _standing())
    walker(DS + 0.002, _m(_standing().com, np.zeros(3), FS.initial_right.position + [0, 0, 0.02], 0.0,
                          np.full(3, np.nan)))  # lift-off
    return walker


def test_the_dcm_a_touchdown_replans_from_is_eq_6_and_its_velocity_eq_10_with_omega_dot():
    walker = _started()
    old = walker.plan
    t = 1.55  # late in the swing onto the block: the CoM rises, omega_dot > 0
    omega = float(np.interp(t, old.t, old.omega))  # the plan is linear between its samples
    omega_dot = float(np.interp(t, old.t, old.omega_dot))
    assert omega_dot > 0.2 and omega > 3.0  # a dropped omega_dot / omega term moves xi_dot by 3 %
    com, com_vel = np.array([0.15, 0.01, 0.86]), np.array([0.3, -0.05, 0.12])
    vrp = np.array([0.2, -0.03, 0.08])
    walker(t, _m(com, com_vel, FS.steps[0].pose.position, 500.0, vrp))  # touch-down: the preview re-plans
    assert len(walker.replans) == 2
    xi = com + com_vel / omega  # eq. 6
    xi_dot = (omega - omega_dot / omega) * (xi - vrp)  # eq. 10
    np.testing.assert_allclose(walker.plan.dcm[0], xi, atol=1e-12)
    np.testing.assert_allclose(walker.plan.dcm_dot[0], xi_dot, atol=1e-12)
    # the same from eq. 9's dynamics: xi_dot = x_dot + x_ddot / omega - x_dot omega_dot / omega^2 with
    # x_ddot = (omega^2 - omega_dot)(x - r)
    x_ddot = (omega**2 - omega_dot) * (com - vrp)
    np.testing.assert_allclose(walker.plan.dcm_dot[0], com_vel + x_ddot / omega - com_vel * omega_dot / omega**2,
                               atol=1e-12)


def test_before_any_vrp_was_commanded_the_measured_dcm_velocity_is_zero():
    walker = WalkingController(FS, UP.walking, control_period=0.002)
    m = _standing()
    com_vel = np.array([0.05, -0.02, 0.0])
    walker(0.0, _m(m.com, com_vel, FS.initial_right.position, 400.0, np.full(3, np.nan)))
    omega = math.sqrt(GRAVITY / UP.walking.planner.com_height)  # nominal, before the first plan
    np.testing.assert_allclose(walker.plan.dcm[0], m.com + com_vel / omega, atol=1e-12)
    np.testing.assert_allclose(walker.plan.dcm_dot[0], 0.0, atol=1e-12)


def test_a_double_support_unloads_the_foot_that_leaves_next_and_loads_the_one_that_just_landed():
    walking = dataclasses.replace(UP.walking, load_fraction=0.3, full_load=1.5)
    full = 1.5 * walking.planner.mass * GRAVITY
    walker = WalkingController(FS, walking, control_period=0.002)
    first = walker(0.0, _standing()).normal_force_limit
    assert first[0] == math.inf and first[1] == pytest.approx(full, rel=1e-12)  # the right foot leaves first
    half = walker(0.5 * DS, _standing()).normal_force_limit
    assert half[0] == math.inf and half[1] == pytest.approx(0.5 * full, rel=1e-12)
    walker(DS + 0.002, _m(_standing().com, np.zeros(3), FS.initial_right.position + [0, 0, 0.02], 0.0,
                          np.full(3, np.nan)))
    t_td = 1.5
    walker(t_td, _m(_standing().com, np.zeros(3), FS.steps[0].pose.position, 500.0, np.full(3, np.nan)))
    # the second double support (the left foot leaves next), 0.05 s in: the landed right foot is
    # loading over 0.3 DS = 0.096 s
    t = t_td + 0.05
    lim = walker(t, _m(_standing().com, np.zeros(3), FS.steps[0].pose.position, 500.0,
                       np.full(3, np.nan))).normal_force_limit
    assert lim[0] == pytest.approx(full * (1.0 - _min_jerk(0.05 / DS)), rel=1e-9)
    assert lim[1] == pytest.approx(full * _min_jerk(0.05 / (0.3 * DS)), rel=1e-9)
    # after the ramp the landed foot is free; the leaving one keeps unloading
    t = t_td + 0.2
    lim = walker(t, _m(_standing().com, np.zeros(3), FS.steps[0].pose.position, 500.0,
                       np.full(3, np.nan))).normal_force_limit
    assert lim[1] == math.inf and lim[0] == pytest.approx(full * (1.0 - _min_jerk(0.2 / DS)), rel=1e-9)


# -- step adjustment trigger ---------------------------------------------------------------------

FLAT = walk_setup(n_steps=2)


def _pushed(cop_share, error):
    """A flat walk with step adjustment, 0.3 s into the first swing, the measured DCM displaced by
    ``error`` from the plan: (walker, |error| logged, |predicted offset| logged)."""
    fs = FLAT.footsteps
    params = dataclasses.replace(FLAT.walking, step_adjustment=StepAdjustmentParams(
        enabled=True, cop_share=cop_share, trigger=0.02))
    walker = WalkingController(fs, params, control_period=0.002)
    left, right = fs.initial_left.position, fs.initial_right.position
    com = 0.5 * (left + right) + [0.0, 0.0, 0.81]
    walker(0.0, Measurement(com, np.zeros(3), np.array([left, right]), np.zeros(2),
                            np.array([[0.0, 0.0, 600.0], [0.0, 0.0, 400.0]]), np.full(3, np.nan)))
    plan, ds = walker.plan, fs.steps[0].ds_duration

    def on_plan(t, e):  # the swing started at ds exactly: plan time = walk time in the first swing
        omega = float(np.interp(t, plan.t, plan.omega))
        rk2 = np.array([np.interp(t, plan.t, plan.extra["dcm_rk2"][:, i]) for i in range(3)])
        # the error is the measured DCM (eq. 6) minus the reverse-time plan's: a CoM moving at 0.1 m/s
        com_vel = np.array([0.1, 0.0, 0.0])
        return Measurement(rk2 + np.asarray(e) - com_vel / omega, com_vel, np.array([left, right + [0.0, 0.0, 0.05]]),
                           np.zeros(2), np.array([[0.0, 0.0, 900.0], [0.0, 0.0, 0.0]]), rk2)

    walker(ds + 0.002, on_plan(ds + 0.002, np.zeros(3)))  # lift-off, on the plan
    assert walker.capture_log[-1][1] < 1e-9 and walker.adjustments == []
    walker(ds + 0.3, on_plan(ds + 0.3, error))
    _, err, offset, _ = walker.capture_log[-1]
    return walker, err, offset


def test_an_error_under_the_trigger_whose_predicted_offset_exceeds_it_adjusts_the_step():
    # no CoP authority: the offset at touch-down is the error times Phi > 1
    walker, err, offset = _pushed(0.0, [0.018, 0.0, 0.0])
    assert err == pytest.approx(0.018, abs=1e-9) and offset > 0.02
    assert len(walker.adjustments) == 1 and walker.adjustments[0].status == "adjusted"
    assert walker.footsteps.steps[0].pose.x > walker.nominal.steps[0].pose.x + 0.01  # a longer step


def test_an_error_over_the_trigger_that_the_cop_absorbs_leaves_the_step_alone():
    walker, err, offset = _pushed(1.0, [0.03, 0.0, 0.0])
    assert err == pytest.approx(0.03, abs=1e-9) and offset <= 0.02
    assert walker.adjustments == [] and walker.footsteps is walker.nominal


# -- footstep updates at a heading ---------------------------------------------------------------

def _turned_plan(yaw):
    c, s = math.cos(yaw), math.sin(yaw)

    def at(forward, lateral):
        return FootPose(forward * c - lateral * s, forward * s + lateral * c, 0.0, yaw)

    steps = tuple(Footstep(Side.RIGHT if j % 2 == 0 else Side.LEFT, at(0.25 * (j + 1), -0.09 if j % 2 == 0 else 0.09),
                           0.3, 1.0) for j in range(5))
    return FootstepPlan(at(0.0, 0.09), at(0.0, -0.09), steps, SoleGeometry(0.1, 0.1, 0.12), 0.3, 0.5)


@pytest.mark.parametrize("yaw", [math.radians(30), math.pi / 2, -2.5])
def test_later_footsteps_follow_an_adjustment_along_and_across_their_own_heading(yaw):
    plan = _turned_plan(yaw)
    R = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    d_right = R @ [0.06, -0.03]  # the adjusted right foot: 6 cm further along, 3 cm outwards
    d_left = R @ [-0.02, 0.01]
    p1, p2 = plan.steps[1].pose, plan.steps[2].pose
    poses = (FootPose(p1.x + d_left[0], p1.y + d_left[1], 0.0, yaw), FootPose(p2.x + d_right[0], p2.y + d_right[1], 0.0, yaw))
    out = adjusted_plan(plan, 1, poses, 0.8, {Side.LEFT: d_left, Side.RIGHT: d_right}, None)
    assert out.steps[1].ss_duration == 0.8 and out.steps[2].ss_duration == 1.0
    lateral = 0.5 * (-0.03 + 0.01)  # the mean sideways shift, in the heading frame
    for j in (3, 4):
        own = {Side.RIGHT: 0.06, Side.LEFT: -0.02}[plan.steps[j].side]
        expected = np.array([plan.steps[j].pose.x, plan.steps[j].pose.y]) + R @ [own, lateral]
        assert [out.steps[j].pose.x, out.steps[j].pose.y] == pytest.approx(expected.tolist(), abs=1e-15)
        assert out.steps[j].pose.yaw == yaw


def _update(plan, step, poses, ss_duration, shift, terrain, landed, n_preview, duration):
    """The controller's footstep update: the walk's footsteps adjusted, then the preview of them."""
    from tvdcm_ocp.control.walking.footstep_update import preview

    walk = adjusted_plan(plan, step, poses, ss_duration, shift, terrain)
    return walk, preview(walk, step, landed, n_preview, duration)


@pytest.mark.parametrize("yaw", [math.radians(30), -2.5])
def test_the_footstep_update_with_its_preview_moves_later_footsteps_along_and_across_their_heading(yaw):
    plan = _turned_plan(yaw)
    R = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    d_left, d_right = R @ [-0.02, 0.01], R @ [0.06, -0.03]
    p1, p2 = plan.steps[1].pose, plan.steps[2].pose
    poses = (FootPose(p1.x + d_left[0], p1.y + d_left[1], 0.0, yaw), FootPose(p2.x + d_right[0], p2.y + d_right[1], 0.0, yaw))
    landed = (plan.initial_left, plan.steps[0].pose)
    walk, preview = _update(plan, 1, poses, 0.8, {Side.LEFT: d_left, Side.RIGHT: d_right}, None, landed, 3, 6.0)
    assert walk.steps[1].pose.x == pytest.approx(poses[0].x, abs=1e-15) and walk.steps[1].ss_duration == 0.8
    for j in (3, 4):
        own = {Side.RIGHT: 0.06, Side.LEFT: -0.02}[plan.steps[j].side]
        expected = np.array([plan.steps[j].pose.x, plan.steps[j].pose.y]) + R @ [own, 0.5 * (-0.03 + 0.01)]
        assert [walk.steps[j].pose.x, walk.steps[j].pose.y] == pytest.approx(expected.tolist(), abs=1e-15)
    # the preview: the landed feet, the next three footsteps, a hold that makes it last 6 s
    assert len(preview.steps) == 3 and preview.initial_left == landed[0] and preview.initial_right == landed[1]
    assert preview.duration == pytest.approx(6.0, abs=1e-12)


def test_the_footstep_update_with_its_preview_refuses_overlapping_soles_and_a_negative_hold():
    plan = _turned_plan(0.7)
    stance = plan.steps[0].pose  # the right foot stands here while the left swings
    onto = (FootPose(stance.x, stance.y, 0.0, stance.yaw),)
    landed = (plan.initial_left, stance)
    with pytest.raises(ConfigError, match=r"footsteps\.steps"):
        _update(plan, 1, onto, 0.8, {}, None, landed, 3, 6.0)
    fine = (plan.steps[1].pose,)
    with pytest.raises(ConfigError, match=r"footsteps\.final_hold"):  # three steps of 1.3 s cannot fit in 3 s
        _update(plan, 1, fine, 1.0, {}, None, landed, 3, 3.0)
