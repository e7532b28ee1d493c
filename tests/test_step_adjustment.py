"""The step-adjustment QP (control/walking/step_adjustment.py) and the retargeted swing, checked
against closed forms and independent geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tvdcm_ocp.codegen import CodegenOptions
from tvdcm_ocp.control.walking.footstep_update import adjusted_plan
from tvdcm_ocp.control.walking.step_adjustment import StepAdjuster, StepAdjustmentParams
from tvdcm_ocp.control.walking.touchdown import Candidate, time_budget
from tvdcm_ocp.control.walking.step_search import EachCandidate, MappedDaqp
from tvdcm_ocp.control.walking.surfaces import flat_on
from tvdcm_ocp.control.walking.swing import RetargetedSwing, SwingTrajectory
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.references.footsteps import FootPose, Side, SoleGeometry
from tvdcm_ocp.references.generators import walk_footsteps
from tvdcm_ocp.references.terrain import Box, Terrain

SOLE = SoleGeometry(0.105, 0.105, 0.13)
VM = CodegenOptions(mode="vm")
STANCE = FootPose(0.0, 0.085, 0.0, 0.0)  # left foot stands, the right one swings
FOOT1 = FootPose(0.25, -0.085, 0.0, 0.0)
FOOT2 = FootPose(0.5, 0.085, 0.0, 0.0)
B = (0.6, 0.25)


def adjuster(**kw) -> StepAdjuster:
    return StepAdjuster(StepAdjustmentParams(enabled=True, **kw), SOLE, VM)


def solve(adj, e, terrain=None, feet=(FOOT1, FOOT2), prior=np.zeros(4), dcm=(STANCE.x, STANCE.y)):
    """The QP for one step time; the predicted DCM defaults to a point on the stance sole."""
    best, n, reason = adj.solve(STANCE, Side.RIGHT, feet, prior, B,
                                [Candidate(1.0, tuple(map(float, e)), 0.0, tuple(map(float, dcm)))], terrain)
    return best, reason


def local(stance: FootPose, p) -> np.ndarray:
    c, s = math.cos(stance.yaw), math.sin(stance.yaw)
    d = np.asarray(p)[:2] - [stance.x, stance.y]
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])


def test_without_an_offset_the_nominal_footholds_stand():
    best, _ = solve(adjuster(), [0.0, 0.0])
    np.testing.assert_allclose(best[1], 0.0, atol=1e-12)
    assert best[2] == pytest.approx(0.0, abs=1e-12)


def test_an_unconstrained_adjustment_is_the_weighted_least_squares_split():
    """min w_d |b1 d1 + b2 d2 - e|^2 + w1 |d1|^2 + w2 |d2|^2 has d_i = (b_i / w_i) e / (1/w_d + sum b_j^2 / w_j)."""
    adj = adjuster(step_weight=1.0, next_step_weight=2.0, dcm_weight=500.0)
    e = np.array([0.04, -0.01])
    best, _ = solve(adj, e)
    denom = 1 / 500.0 + B[0] ** 2 / 1.0 + B[1] ** 2 / 2.0
    np.testing.assert_allclose(best[1][:2], B[0] / 1.0 * e / denom, atol=1e-10)
    np.testing.assert_allclose(best[1][2:], B[1] / 2.0 * e / denom, atol=1e-10)


@pytest.mark.parametrize("seed", range(6))
def test_every_adjusted_foothold_is_reachable_and_never_crosses(seed):
    p = StepAdjustmentParams(enabled=True)
    adj = StepAdjuster(p, SOLE, VM)
    rng = np.random.default_rng(seed)
    for _ in range(20):
        e = rng.uniform(-0.5, 0.5, 2)
        best, _ = solve(adj, e)
        x = best[1]
        p1 = np.array([FOOT1.x, FOOT1.y]) + x[:2]
        p2 = np.array([FOOT2.x, FOOT2.y]) + x[2:]
        u1 = local(STANCE, p1)  # right foot: outward is -y of the left stance foot
        u2 = local(FootPose(*p1, 0.0, FOOT1.yaw), p2)
        tol = 1e-7
        assert -p.max_backward - tol <= u1[0] <= p.max_forward + tol
        assert p.min_width - tol <= -u1[1] <= p.max_width + tol
        assert -p.max_backward - tol <= u2[0] <= p.max_forward + tol
        assert p.min_width - tol <= u2[1] <= p.max_width + tol


def test_a_foothold_moved_onto_a_block_lies_inside_its_top_and_not_on_an_edge():
    block = Box((0.45, -0.1), (0.30, 0.30), 0.1, yaw=math.radians(15), name="block")
    terrain = Terrain((block,), 1.0)
    adj = adjuster(surface_margin=0.02)
    best, _ = solve(adj, [0.12, 0.0], terrain)  # the ideal foothold is ~0.2 m ahead: on the block
    x, surface = best[1], best[4]
    assert surface.name.startswith("block") and surface.height == 0.1
    pose = FootPose(FOOT1.x + x[0], FOOT1.y + x[1], 0.1, FOOT1.yaw)
    assert flat_on(terrain, pose, SOLE, 0.1, 0.0)
    for corner in pose.sole_corners(SOLE):  # 2 cm inside the block's top
        c, s = math.cos(block.yaw), math.sin(block.yaw)
        d = corner[:2] - block.center
        assert abs(c * d[0] + s * d[1]) <= 0.15 - 0.02 + 1e-7 and abs(-s * d[0] + c * d[1]) <= 0.15 - 0.02 + 1e-7


def test_a_foothold_that_would_straddle_every_surface_is_refused_with_the_reason():
    # a narrow block across the path: the ground around it is cut, its top is too small for the sole
    terrain = Terrain((Box((0.35, -0.085), (0.12, 2.0), 0.1, name="beam"),), 1.0)
    adj = adjuster(surface_margin=0.02, timings=1)
    best, reason = solve(adj, [0.06, 0.0], terrain)
    assert best is None
    assert "straddle" in reason or "QP" in reason


def test_the_step_times_run_from_the_shortest_admissible_swing_to_the_nominal_one():
    p = StepAdjustmentParams(enabled=True, min_swing=0.5, min_remaining=0.2, timings=4)
    np.testing.assert_allclose(time_budget(p, 0.1, 1.28, 1.28), np.linspace(0.5, 1.28, 4))
    np.testing.assert_allclose(time_budget(p, 0.7, 1.28, 1.28), np.linspace(0.9, 1.28, 4))
    # once a touch-down at 0.8 s is chosen it stays a candidate 0.7 s in, though only 0.1 s away
    np.testing.assert_allclose(time_budget(p, 0.7, 0.8, 1.28), np.linspace(0.8, 1.28, 4))
    np.testing.assert_allclose(time_budget(p, 1.2, 1.28, 1.28), [1.28])


def test_later_footsteps_follow_an_adjustment_where_they_still_land_flat():
    plan = walk_footsteps(4, 0.25, 0.17, ds_duration=0.32, ss_duration=1.28, close_feet=True, final_hold=0.5)
    poses = (FootPose(plan.steps[1].pose.x - 0.2, plan.steps[1].pose.y + 0.05, 0.0, 0.0),)
    out = adjusted_plan(plan, 1, poses, 0.9, {plan.steps[1].side: np.array([-0.2, 0.05])}, None)
    assert out.steps[1].pose == poses[0] and out.steps[1].ss_duration == 0.9
    assert out.steps[0] == plan.steps[0]
    for j in range(2, len(plan.steps)):
        same = plan.steps[j].side is plan.steps[1].side
        # along the heading (x) by the own side's shift; sideways both feet alike: the nominal width
        assert out.steps[j].pose.x == pytest.approx(plan.steps[j].pose.x - (0.2 if same else 0.0), abs=1e-15)
        assert out.steps[j].pose.y == pytest.approx(plan.steps[j].pose.y + 0.05, abs=1e-15)
    with pytest.raises(ConfigError):  # onto the stance sole
        adjusted_plan(plan, 1, (FootPose(plan.steps[0].pose.x, plan.steps[0].pose.y, 0.0, 0.0),), 0.9, {}, None)


def test_bad_step_adjustment_settings_name_the_field():
    with pytest.raises(ConfigError, match="walking.step_adjustment.steps"):
        StepAdjustmentParams(steps=3)
    with pytest.raises(ConfigError, match="walking.step_adjustment.min_width"):
        StepAdjustmentParams(min_width=0.5, max_width=0.4)
    with pytest.raises(ConfigError, match="walking.step_adjustment.cop_share"):
        StepAdjustmentParams(cop_share=1.5)


def test_a_retargeted_swing_is_continuous_to_the_acceleration_and_lands_at_rest_on_time():
    swing = SwingTrajectory(FootPose(0.0, -0.085, 0.0, 0.0), FootPose(0.25, -0.085, 0.0, 0.0), 1.28)
    t0, target = 0.55, FootPose(0.05, -0.2, 0.05, 0.1)
    new = RetargetedSwing(swing(t0), t0, target, 0.85, swing.params)
    a, b = swing(t0), new(t0)
    np.testing.assert_allclose(b.position, a.position, atol=1e-12)
    np.testing.assert_allclose(b.velocity, a.velocity, atol=1e-12)
    np.testing.assert_allclose(b.acceleration, a.acceleration, atol=1e-9)
    end = new(0.85)
    np.testing.assert_allclose(end.position, target.position, atol=1e-12)
    assert end.yaw == pytest.approx(0.1, abs=1e-12)
    np.testing.assert_allclose(end.velocity, 0.0, atol=1e-12)
    # the apex clears the target by the clearance; x and y arrive before the foot comes down
    z = [new(t).position[2] for t in np.linspace(t0, 0.85, 200)]
    assert max(z) == pytest.approx(0.05 + swing.params.clearance, abs=1e-6)
    late = new(0.85 + 0.1)
    assert late.position[2] < target.z and np.allclose(late.position[:2], target.position[:2])
    # finite differences of the position give the commanded velocity everywhere
    h = 1e-6
    for t in np.linspace(t0 + 0.01, 0.84, 17):
        fd = (new(t + h).position - new(t - h).position) / (2 * h)
        np.testing.assert_allclose(fd, new(t).velocity[:3], atol=1e-6)


def test_the_retargeting_quintic_is_the_hermite_quintic_of_its_boundary_values():
    from tvdcm_ocp.control.walking.swing import _Quintic
    from tvdcm_ocp.references.polynomials import hermite_coefficients

    rng = np.random.default_rng(7)
    start, end = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
    q = _Quintic(0.4, 0.95, start, end)
    np.testing.assert_allclose(q.c, hermite_coefficients(0.55, start, end), rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(q(0.4), start, atol=1e-12)
    np.testing.assert_allclose(q(0.95 - 1e-12), end, atol=1e-9)


def test_a_dcm_headed_beyond_the_stance_foot_is_not_chased_by_the_swing_foot():
    """Pushed toward the stance side, the swing foot cannot get under the DCM without crossing:
    the adjustment declines (landing sooner would only take the support away from the DCM)."""
    adj = adjuster(capture_margin=0.05)
    beyond = (STANCE.x, STANCE.y + 0.065 + 0.08)  # 8 cm outside the stance sole's outer edge
    best, reason = solve(adj, [0.0, 0.15], dcm=beyond)
    assert best is None and "outside the next support polygon" in reason
    near = (STANCE.x, STANCE.y + 0.065 + 0.03)  # within capture_margin: a step still helps
    best, _ = solve(adj, [0.0, 0.15], dcm=near)
    assert best is not None
    best, _ = solve(adjuster(), [0.0, 0.15], dcm=near)  # the default margin, 0: not even that
    assert best is None


def test_an_offset_across_the_stance_foot_is_recognised_in_the_stance_frame():
    from tvdcm_ocp.control.walking.step_adjustment import points_across

    left_stance = FootPose(0.0, 0.085, 0.0, 0.0)  # the right foot swings: across = +y
    assert points_across(np.array([0.0, 0.1]), left_stance, Side.RIGHT, 0.5)
    assert not points_across(np.array([0.0, -0.1]), left_stance, Side.RIGHT, 0.5)  # toward the swing side
    assert not points_across(np.array([0.1, 0.04]), left_stance, Side.RIGHT, 0.5)  # mostly forward
    turned = FootPose(0.0, 0.0, 0.0, math.pi / 2)  # heading +y: its left (+y local) is world -x
    assert points_across(np.array([-0.1, 0.0]), turned, Side.RIGHT, 0.5)
    right_stance = FootPose(0.0, -0.085, 0.0, 0.0)
    assert points_across(np.array([0.0, -0.1]), right_stance, Side.LEFT, 0.5)
    assert not points_across(np.zeros(2), right_stance, Side.LEFT, 0.5)


def test_the_hull_distance_of_the_capture_check_equals_the_support_polygons():
    from tvdcm_ocp.control.walking.step_adjustment import distance_outside_hull
    from tvdcm_ocp.planning.support_polygon import sole_rectangle, support_polygon

    rng = np.random.default_rng(11)
    a, b = FootPose(0.0, 0.085, 0.0, 0.1), FootPose(0.3, -0.1, 0.0, -0.2)
    poly = support_polygon([sole_rectangle(a, SOLE), sole_rectangle(b, SOLE)])
    corners = np.vstack([a.sole_corners(SOLE)[:, :2], b.sole_corners(SOLE)[:, :2]])
    points = rng.uniform([-0.4, -0.5], [0.7, 0.5], size=(300, 2))
    ours = np.array([distance_outside_hull(p, corners) for p in points])
    np.testing.assert_allclose(ours, poly.distance_outside(points), atol=1e-12)
    assert (ours == 0).sum() > 20 and (ours > 0).sum() > 20  # both sides sampled


def test_a_point_on_either_sole_is_on_it_and_inside_the_hull_the_capture_check_skips():
    from tvdcm_ocp.control.walking.step_adjustment import _on_sole, distance_outside_hull
    from tvdcm_ocp.planning.support_polygon import sole_rectangle, support_polygon

    rng = np.random.default_rng(12)
    sole = SoleGeometry(0.07, 0.14, 0.12)  # heel and toe apart: a swap of them would show
    a, b = FootPose(0.0, 0.085, 0.0, 0.1), FootPose(0.3, -0.1, 0.0, -0.2)
    corners = np.vstack([a.sole_corners(sole)[:, :2], b.sole_corners(sole)[:, :2]])
    points = rng.uniform([-0.3, -0.3], [0.5, 0.3], size=(2000, 2))
    for pose in (a, b):
        on = np.array([_on_sole(p, pose, sole) for p in points])
        inside = support_polygon([sole_rectangle(pose, sole)]).distance_outside(points) == 0.0
        assert (on == inside).all() and on.sum() > 50  # the rectangle test is the sole's polygon's
        assert all(distance_outside_hull(p, corners) == 0.0 for p in points[on])


@pytest.mark.parametrize("steps", [1, 2])
def test_the_compiled_search_finds_every_step_times_qp_optimum(steps):
    """DAQP mapped over the step times inside one compiled Function (the adjusting tick's path)
    against the Python path: the unconstrained closed form where it keeps every row, else one
    QP of the dense backend per candidate; on flat ground and with a yawed block in reach."""
    block = Box((0.45, -0.1), (0.30, 0.30), 0.1, yaw=math.radians(15), name="block")
    rng = np.random.default_rng(steps)
    compiled = StepAdjuster(StepAdjustmentParams(enabled=True, steps=steps, timings=5), SOLE, CodegenOptions())
    assert isinstance(compiled.search, MappedDaqp) and compiled.search.kernel.info.mode == "compiled"
    python = StepAdjuster(StepAdjustmentParams(enabled=True, steps=steps, timings=5), SOLE, VM)
    python.search = EachCandidate(python.params, VM)
    compared = 0
    for terrain in (None, Terrain((block,), 1.0)):
        for _ in range(8):
            E = rng.uniform(-0.3, 0.3, (5, 2))
            candidates = [Candidate(0.6 + 0.1 * i, tuple(E[i]), 0.01 * i, (STANCE.x, STANCE.y)) for i in range(5)]
            args = (STANCE, Side.RIGHT, (FOOT1, FOOT2), rng.uniform(-0.02, 0.02, 4), B, candidates, terrain)
            a, b = compiled.solve(*args)[0], python.solve(*args)[0]
            assert (a is None) == (b is None)
            if a is not None:
                np.testing.assert_allclose(a[1], b[1], atol=1e-9)
                assert a[0] == pytest.approx(b[0], rel=1e-9, abs=1e-12) and a[3] == b[3] and a[4].name == b[4].name
                compared += 1
    assert compared >= 12


def test_replacing_the_rest_of_a_walk_validates_it_as_the_constructor_does():
    from dataclasses import replace as dc_replace

    from tvdcm_ocp.references.footsteps import Footstep, FootstepPlan

    plan = walk_footsteps(6, 0.25)
    steps = list(plan.steps)
    steps[3] = Footstep(steps[3].side, FootPose(steps[3].pose.x + 0.05, steps[3].pose.y - 0.02, 0.0, 0.1), 0.3, 0.9)
    fast = plan.replaced_from(2, steps[2:])
    assert fast == FootstepPlan(plan.initial_left, plan.initial_right, tuple(steps), plan.sole,
                                plan.final_ds_duration, plan.final_hold)
    assert plan.replaced_from(0, plan.steps) == plan and plan.replaced_from(6, ()) == plan
    stance = steps[2].pose  # footstep 3's stance: footstep 2 lands there
    steps[3] = dc_replace(steps[3], pose=FootPose(stance.x + 0.02, stance.y, 0.0, 0.0))
    for build in (lambda: plan.replaced_from(3, steps[3:]),
                  lambda: FootstepPlan(plan.initial_left, plan.initial_right, tuple(steps), plan.sole)):
        with pytest.raises(ConfigError, match=r"^footsteps\.steps\[3\]: .* sole overlaps"):
            build()
    steps[3] = dc_replace(steps[3], ss_duration=float("nan"))
    with pytest.raises(ConfigError, match=r"^footsteps\.steps\[3\]\.ss_duration"):
        plan.replaced_from(3, steps[3:])


def test_the_plan_ahead_equals_the_constructors_and_refuses_what_it_refuses():
    """FootstepPlan.ahead (the controller's preview on every re-plan) checks only what can differ
    from its plan: the feet where they landed, the hold, the steps taken from them."""
    from tvdcm_ocp.references.footsteps import FootstepPlan

    plan = walk_footsteps(6, 0.25)
    feet = {"left": plan.initial_left, "right": plan.initial_right}
    for first in range(len(plan.steps) + 1):
        left, right = (FootPose(p.x + 0.01, p.y - 0.005, p.z, p.yaw + 0.02) for p in feet.values())  # slipped
        for count, hold in ((3, 0.4), (1, 0.0), (10, 1.2)):
            expected = FootstepPlan(left, right, plan.steps[first:first + count], plan.sole, plan.final_ds_duration, hold)
            assert plan.ahead(first, left, right, count, hold) == expected
        if first < len(plan.steps):
            step = plan.steps[first]
            feet[step.side.value] = step.pose
    left, right = plan.initial_left, plan.initial_right
    landed = FootPose(left.x, left.y - 0.1, left.z, left.yaw)  # the left foot slid onto the right one
    step = plan.steps[0]
    under = FootPose(step.pose.x + 0.03, step.pose.y, step.pose.z, step.pose.yaw)  # the other foot under footstep 0
    feet = (under, right) if step.side.value == "right" else (left, under)
    for pair, match in (((landed, right), r"^footsteps\.initial: left and right soles overlap"),
                        (feet, r"^footsteps\.steps\[0\]: .* sole overlaps")):
        for build in (lambda: plan.ahead(0, *pair, 3, 0.0),
                      lambda: FootstepPlan(*pair, plan.steps[:3], plan.sole, plan.final_ds_duration, 0.0)):
            with pytest.raises(ConfigError, match=match):
                build()
    with pytest.raises(ConfigError, match=r"^footsteps\.final_hold"):
        plan.ahead(0, left, right, 3, -0.1)


def test_a_surface_without_a_feasible_foothold_is_refused_by_the_compiled_search_too():
    """A QP without a solution fails the compiled call as a whole: the search then solves that
    surface's candidates one at a time and refuses with the same reason as the Python path."""
    terrain = Terrain((Box((0.35, -0.085), (0.12, 2.0), 0.1, name="beam"),), 1.0)
    for options in (CodegenOptions(), VM):
        adj = StepAdjuster(StepAdjustmentParams(enabled=True, surface_margin=0.02, timings=3), SOLE, options)
        candidates = [Candidate(0.8 + 0.1 * i, (0.06, 0.0), 0.0, (STANCE.x, STANCE.y)) for i in range(3)]
        best, n_qps, reason = adj.solve(STANCE, Side.RIGHT, (FOOT1, FOOT2), np.zeros(4), B, candidates, terrain)
        assert best is None and n_qps >= 3
        assert "straddle" in reason or "QP" in reason
