"""Random cinder-block courses are reproducible and walkable by construction; walk pushes are
placed in the gait and aimed relative to the stance foot."""

import math

import numpy as np
import pytest

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.experiments.walk_pushes import aimed, walk_pushes
from tvdcm_ocp.references.footsteps import Side, SoleGeometry
from tvdcm_ocp.references.generators import check_on_terrain, walk_footsteps
from tvdcm_ocp.references.random_course import CourseParams, random_course

SOLE = SoleGeometry(0.105, 0.105, 0.13)
PARAMS = CourseParams(step_width=0.17)  # Talos's stance (without initial feet, a course needs one)


def test_a_course_is_the_same_for_the_same_seed_and_differs_for_another():
    a, ta = random_course(7, PARAMS, SOLE)
    b, tb = random_course(7, PARAMS, SOLE)
    c, _ = random_course(8, PARAMS, SOLE)
    assert a == b and ta == tb
    assert [s.pose for s in a.steps] != [s.pose for s in c.steps]


def test_every_foothold_of_100_courses_is_flat_on_one_surface_within_the_drawn_ranges():
    params = PARAMS
    for seed in range(100):
        plan, terrain = random_course(seed, params, SOLE)
        check_on_terrain(plan, terrain, tolerance=1e-12)  # no sole across a block edge
        assert len(plan.steps) == params.n_steps
        z = np.array([s.pose.z for s in plan.steps])
        assert z.min() >= 0.0 and z.max() <= params.height[1]
        assert all(abs(b.yaw - s.pose.yaw) <= params.block_yaw + 1e-12
                   for b, s in zip(terrain.boxes, [s for s in plan.steps if s.pose.z > 0]))
        heading = [0.0] + [s.pose.yaw for s in plan.steps]
        assert max(abs(np.diff(heading))) <= params.turn + 1e-12


def test_a_bad_course_parameter_names_its_field():
    with pytest.raises(ConfigError, match="footsteps.generator.stride"):
        CourseParams(stride=(0.3, 0.2))
    with pytest.raises(ConfigError, match="footsteps.generator.seed"):
        random_course(-1)


def test_a_placed_push_lands_at_its_fraction_of_the_support_phase():
    plan = walk_footsteps(4, 0.25, 0.17, ds_duration=0.32, ss_duration=1.28)
    secs = [Section({"at": {"step": 1, "phase": "single", "fraction": 0.25}, "direction": "forward", "speed": 0.3},
                    "pushes[0]"),
            Section({"at": {"step": 2, "phase": "double", "fraction": 0.5}, "direction": "inward", "speed": 0.2},
                    "pushes[1]"),
            Section({"time": 0.1, "delta_velocity": [0.0, 0.1, 0.0]}, "pushes[2]")]
    pushes = walk_pushes(secs, plan, plan.duration)
    assert [p.time for p in pushes] == pytest.approx([0.1, 1.6 + 0.32 + 0.25 * 1.28, 3.2 + 0.16], abs=1e-12)
    assert pushes[1].delta_velocity == pytest.approx((0.3, 0.0, 0.0), abs=1e-15)
    # footstep 2 swings the right foot (right first): inward points to the right, -y
    assert plan.steps[2].side is Side.RIGHT and pushes[2].delta_velocity == pytest.approx((0.0, -0.2, 0.0), abs=1e-15)


def test_directions_turn_with_the_stance_foot():
    yaw = math.radians(30)
    fwd = aimed("forward", 1.0, yaw, Side.LEFT)
    out = aimed("outward", 1.0, yaw, Side.LEFT)  # left swings: outward is away from it, to the right
    assert fwd == pytest.approx((math.cos(yaw), math.sin(yaw), 0.0), abs=1e-15)
    assert out == pytest.approx((math.sin(yaw), -math.cos(yaw), 0.0), abs=1e-15)


@pytest.mark.parametrize("push, field", [
    ({"at": {"step": 9, "phase": "single"}, "direction": "forward", "speed": 0.1}, "pushes[0].at.step"),
    ({"at": {"step": 1, "fraction": 1.0}, "direction": "forward", "speed": 0.1}, "pushes[0].at.fraction"),
    ({"at": {"step": 1}, "direction": "up", "speed": 0.1}, "pushes[0].direction"),
    ({"at": {"step": 1}, "direction": "forward", "speed": 20.0}, "pushes[0].speed"),
])
def test_a_bad_walk_push_names_its_field(push, field):
    plan = walk_footsteps(4, 0.25, 0.17)
    with pytest.raises(ConfigError) as exc:
        walk_pushes([Section(push, "pushes[0]")], plan, plan.duration)
    assert exc.value.field == field


def test_a_swing_clears_a_block_under_its_path_not_only_its_footholds():
    from tvdcm_ocp.control.walking.swing import SwingParams, SwingTrajectory, swept_height
    from tvdcm_ocp.references.footsteps import FootPose
    from tvdcm_ocp.references.terrain import Box, Terrain

    start, target = FootPose(0.0, 0.085, 0.0, 0.0), FootPose(0.5, 0.085, 0.05, 0.0)
    beside = Terrain((Box((0.25, -0.02), (0.3, 0.17), 0.12),))  # the stance foot's block reaches under the path
    clear = Terrain((Box((0.25, -0.2), (0.3, 0.17), 0.12),))  # 0.2 m aside: not under the swept sole
    assert swept_height(beside, start, target, SOLE) == 0.12
    assert swept_height(clear, start, target, SOLE) == 0.0  # only the ground under the path
    swing = SwingTrajectory(start, target, 1.28, SwingParams(), swept_height(beside, start, target, SOLE))
    assert swing.apex == pytest.approx(0.12 + SwingParams().clearance, abs=1e-15)
    assert swing(0.64).position[2] == pytest.approx(swing.apex, abs=1e-12)
