"""Footstep generators for every direction a humanoid user walks: backwards, sideways, turning on
the spot, stairs up and down; each generator's terrain; and the refusals that say what to change.

Every expected foothold is computed here by hand from the generator's definition (the mid-frame of
the feet moved and turned, the foot on the side of the motion first), not read from the code."""

import math

import numpy as np
import pytest
import yaml

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.experiments.walk import parse
from tvdcm_ocp.references.footsteps import Side, SoleGeometry
from tvdcm_ocp.references.generators import (side_steps, stair_terrain, stairs, surface_under, terrain_for,
                                             turn_in_place, walk_footsteps)

SOLE = SoleGeometry(0.08, 0.12, 0.13)  # heel and toe differ: a sole centre ahead of the ankle


def _poses(plan):
    return [(s.side, s.pose.x, s.pose.y, s.pose.z, s.pose.yaw) for s in plan.steps]


def test_a_negative_stride_walks_backwards_on_the_same_lateral_offsets():
    plan = walk_footsteps(3, -0.2, 0.18, close_feet=True, sole=SOLE)
    expected = [(Side.RIGHT, -0.2, -0.09), (Side.LEFT, -0.4, 0.09), (Side.RIGHT, -0.6, -0.09), (Side.LEFT, -0.6, 0.09)]
    assert [(s, round(x, 12), round(y, 12)) for s, x, y, _, _ in _poses(plan)] == expected
    assert all(yaw == 0.0 for *_, yaw in _poses(plan))


def test_a_backward_arc_turns_the_feet_the_other_way_along_the_same_circle():
    radius, stride = 1.5, -0.25
    plan = walk_footsteps(2, stride, 0.2, turn_radius=radius)
    pose = plan.steps[1].pose  # left foot, arc length 2 * stride
    heading = 2 * stride / radius
    centre = (radius * math.sin(heading), radius * (1 - math.cos(heading)))
    np.testing.assert_allclose([pose.x, pose.y, pose.yaw],
                               [centre[0] - 0.1 * math.sin(heading), centre[1] + 0.1 * math.cos(heading), heading],
                               rtol=0, atol=1e-12)
    assert heading < 0  # walking backwards on a left circle turns the feet clockwise


def test_a_zero_stride_with_a_turn_radius_is_refused_and_points_to_turn_in_place():
    with pytest.raises(ConfigError) as e:
        walk_footsteps(2, 0.0, 0.2, turn_radius=1.0)
    assert e.value.field == "footsteps.generator.stride" and "turn_in_place" in e.value.reason


@pytest.mark.parametrize("lateral", [0.12, -0.07])
def test_side_steps_move_the_leading_foot_out_first_and_close_the_other_one_to_the_stance_width(lateral):
    w = 0.17
    plan = side_steps(2, lateral, w)
    lead = Side.LEFT if lateral > 0 else Side.RIGHT
    y_of = {Side.LEFT: 0.5 * w, Side.RIGHT: -0.5 * w}
    expected = []
    for k in (1, 2):
        for side in (lead, lead.other):
            expected.append((side, 0.0, k * lateral + y_of[side], 0.0, 0.0))
    np.testing.assert_allclose([p[1:] for p in _poses(plan)], [e[1:] for e in expected], rtol=0, atol=1e-12)
    assert [p[0] for p in _poses(plan)] == [e[0] for e in expected]
    for step in plan.steps[1::2]:  # after each pair the feet are the stance width apart again
        other = plan.steps[plan.steps.index(step) - 1].pose
        assert abs(abs(step.pose.y - other.y) - w) < 1e-12


def test_turning_in_place_rotates_both_feet_about_their_midpoint_outer_foot_first():
    w, angle, n = 0.2, math.radians(-75.0), 3
    plan = turn_in_place(n, angle, w)
    assert [s.side for s in plan.steps] == [Side.RIGHT, Side.LEFT] * n  # a right turn opens the right foot
    for k in range(n):
        theta = (k + 1) * angle / n
        for j, side in enumerate((Side.RIGHT, Side.LEFT)):
            half = 0.5 * w if side is Side.LEFT else -0.5 * w
            pose = plan.steps[2 * k + j].pose
            np.testing.assert_allclose([pose.x, pose.y, pose.yaw], [-half * math.sin(theta), half * math.cos(theta),
                                                                    theta], rtol=0, atol=1e-12)
    assert abs(plan.steps[-1].pose.yaw - angle) < 1e-12


def test_stairs_up_and_down_land_on_integer_multiples_of_the_rise_and_every_sole_is_flat_on_its_tread():
    rise, tread, w = 0.17, 0.28, 0.2
    plan = stairs(4, rise, tread, down_steps=4, step_width=w, close_feet=True, sole=SOLE)
    heights = [s.pose.z for s in plan.steps]
    assert heights == [rise, 2 * rise, 3 * rise, 4 * rise, 3 * rise, 2 * rise, rise, 0.0, 0.0]
    terrain = stair_terrain(plan, tread, w)
    assert len(terrain.boxes) == 7  # one tread per raised foothold
    for step in plan.steps:
        assert surface_under(step.pose, SOLE, terrain) == step.pose.z
    for foot in (plan.initial_left, plan.initial_right):
        assert surface_under(foot, SOLE, terrain) == 0.0


def test_stairs_down_start_on_a_platform_as_high_as_the_flight_and_end_on_the_ground():
    rise, tread, w = -0.15, 0.3, 0.2
    plan = stairs(3, rise, tread, step_width=w, close_feet=True)
    assert plan.initial_left.z == plan.initial_right.z == 3 * 0.15
    assert [s.pose.z for s in plan.steps] == [2 * 0.15, 0.15, 0.0, 0.0]
    terrain = stair_terrain(plan, tread, w)
    assert sorted(b.height for b in terrain.boxes) == [0.15, 2 * 0.15, 3 * 0.15]
    for foot in (plan.initial_left, plan.initial_right):
        assert surface_under(foot, plan.sole, terrain) == 3 * 0.15
    for step in plan.steps:
        assert surface_under(step.pose, plan.sole, terrain) == step.pose.z


def test_a_tread_shallower_than_the_sole_is_refused_naming_the_stride():
    plan = stairs(2, 0.1, 0.19, sole=SOLE)
    with pytest.raises(ConfigError) as e:
        stair_terrain(plan, 0.19, 0.2)
    assert e.value.field == "footsteps.generator.stride" and "0.2 m" in e.value.reason


def test_blocks_of_a_cinder_block_plan_hold_each_raised_sole_flat_at_its_height():
    plan = walk_footsteps(3, 0.3, 0.2, heights=[0.1, 0.2, 0.0], sole=SOLE)
    terrain = terrain_for(plan)
    assert [b.height for b in terrain.boxes] == [0.1, 0.2]
    for step in plan.steps:
        assert surface_under(step.pose, SOLE, terrain) == step.pose.z


# -- the YAML edge ------------------------------------------------------------------------------------

def _walk(generator: str, extra: str = "", planner: str = "{backend: compiled, com_height: 0.81}", hold: float = 1.0):
    text = (f"name: g\nkind: walk\nfootsteps:\n  generator: {generator}\n  final_ds_duration: 0.32\n"
            f"  final_hold: {hold}\nplanner: {planner}\n{extra}")
    return parse(Section(yaml.safe_load(text), ""))


def _refusal(*args, **kw) -> ConfigError:
    with pytest.raises(ConfigError) as e:
        _walk(*args, **kw)
    return e.value


def test_a_stairs_walk_without_boxes_builds_its_treads_where_the_robot_stands():
    setup, _, _ = _walk("{type: stairs, n_steps: 2, rise: 0.1, stride: 0.28, down_steps: 2, close_feet: true, "
                        "ds_duration: 0.32, ss_duration: 1.28}")
    fs, terrain = setup.footsteps, setup.terrain
    assert len(terrain.boxes) == 3
    for step in fs.steps:  # the plan was moved to the robot's feet, the treads with it
        assert surface_under(step.pose, fs.sole, terrain) == pytest.approx(step.pose.z, abs=1e-12)


def test_a_step_width_other_than_the_robots_stance_is_refused_at_parse_time_naming_the_generator_field():
    err = _refusal("{type: walk, n_steps: 2, stride: 0.2, step_width: 0.25}")
    assert err.field == "footsteps.generator.step_width"
    assert "robot stands with its soles" in err.reason and err.reason.startswith("0.25 m")


def test_a_turn_in_place_faster_than_45_degrees_a_pair_names_the_angle_and_the_steps_it_needs():
    err = _refusal("{type: turn_in_place, n_steps: 2, angle_deg: 100}")
    assert err.field == "footsteps.generator.angle_deg" and "at least 3" in err.reason


def test_a_side_step_of_zero_is_refused_naming_lateral():
    err = _refusal("{type: side_steps, n_steps: 1, lateral: 0.0}")
    assert err.field == "footsteps.generator.lateral"


def test_a_staircase_down_out_of_reach_names_the_com_descent_then_the_rise_not_the_stride():
    gen = "{type: stairs, n_steps: 6, rise: 0.17, stride: 0.28, down_steps: 6, close_feet: true, " \
          "ds_duration: 0.32, ss_duration: 1.28}"
    err = _refusal(gen)
    assert err.field == "planner.com_height_descent" and "steps[6]" in err.reason  # the first step down
    err = _refusal(gen, planner="{backend: compiled, com_height: 0.84, com_height_descent: {fraction: 0.5}}")
    assert err.field == "footsteps.generator.rise"  # with the descent on, the drop itself is too large


def test_a_swing_too_fast_for_its_rise_says_the_swing_fractions_fix_it():
    err = _refusal("{type: stairs, n_steps: 2, rise: 0.2, stride: 0.28, ds_duration: 0.1, ss_duration: 0.3}",
                   planner="{backend: compiled, com_height: 0.81, dt: 0.005}")
    assert err.field == "footsteps.generator.ss_duration"
    assert "swing.rise_fraction" in err.reason and "swing.descent_fraction" in err.reason


def test_a_variant_may_switch_from_a_generator_to_listed_steps():
    setup, variants, _ = _walk("{type: walk, n_steps: 2, stride: 0.2, ds_duration: 0.32, ss_duration: 1.28}",
                               extra="variants:\n  - name: listed\n    footsteps:\n"
                                     "      initial: {left: [-0.0125, 0.085, 0.0, 0.0], right: [-0.0125, -0.085, 0.0, 0.0]}\n"
                                     "      steps: [{side: right, position: [0.2, -0.085, 0.0], ds_duration: 0.32, "
                                     "ss_duration: 1.28}]\n")
    assert len(setup.footsteps.steps) == 2
    (name, listed), = variants
    assert name == "listed" and len(listed.footsteps.steps) == 1
    assert listed.footsteps.steps[0].pose.x == 0.2


def test_a_variants_refusal_names_the_variant():
    err = _refusal("{type: walk, n_steps: 2, stride: 0.2}", extra="variants:\n  - {name: fast, walking: {replan: "
                                                                  "sometimes}}\n")
    assert err.field == "variants[0].walking.replan" and "variant 'fast'" in err.reason


def test_a_turn_in_place_whose_opening_heel_lands_on_the_other_sole_names_n_steps():
    err = _refusal("{type: turn_in_place, n_steps: 3, angle_deg: 90}")
    assert err.field == "footsteps.generator.n_steps" and "30.0 degrees per pair" in err.reason


# -- walked in MuJoCo --------------------------------------------------------------------------------

_TIMING = "ds_duration: 0.32, ss_duration: 1.28"


@pytest.mark.slow
@pytest.mark.parametrize("generator", [
    f"{{type: walk, n_steps: 2, stride: -0.2, close_feet: true, {_TIMING}}}",
    f"{{type: side_steps, n_steps: 1, lateral: -0.1, {_TIMING}}}",
    f"{{type: turn_in_place, n_steps: 1, angle_deg: -15, {_TIMING}}}",
    f"{{type: stairs, n_steps: 1, rise: 0.1, stride: 0.28, down_steps: 1, close_feet: true, {_TIMING}}}",
], ids=["backward", "side_steps_right", "turn_in_place_right", "stairs_up_down"])
def test_talos_walks_each_generator_motion_onto_its_planned_footholds(generator):
    from tvdcm_ocp.sim.walk_metrics import walk_metrics
    from tvdcm_ocp.sim.walking import simulate_walk

    setup, _, _ = _walk(generator, extra="settle: 0.3\nsim: {cone: elliptic, impratio: 10.0}\n",
                        planner="{backend: compiled, com_height: 0.81, zmp: {ds_end: 0.0, ss_end: 0.0}, "
                                "com_height_descent: {fraction: 0.5}}")
    result = simulate_walk(setup)
    m = walk_metrics(setup, result)
    assert not result.loop.fell, result.loop.fall_reason
    assert m["steps_completed"] == len(setup.footsteps.steps)
    assert m["landing_error_m"]["max"] < 0.01
    assert m["qp_failures"] == 0
    end = result.loop.log["foot_pos"][-1]  # both soles where the plan ends, at the plan's heights
    planned = {s.side: s.pose for s in setup.footsteps.steps}
    for k, side in enumerate((Side.LEFT, Side.RIGHT)):
        pose = planned.get(side, setup.footsteps.initial_left if side is Side.LEFT else setup.footsteps.initial_right)
        np.testing.assert_allclose(end[k], pose.position, atol=0.01)


def test_a_final_hold_too_short_for_the_last_mpc_window_is_refused_before_the_walk():
    # 0.32 s of final double support + 0.175 s of hold = 99 samples < the 101 of a 100-step window at 5 ms
    gen = "{type: walk, n_steps: 2, stride: 0.2, close_feet: true}"
    err = _refusal(gen, hold=0.175)
    assert err.field == "footsteps.final_hold" and "(100 samples)" in err.reason and "at least 0.18 s" in err.reason
    _walk(gen, hold=0.18)  # exactly the window's 101 samples: accepted
