"""A random block course fits the robot that walks it: footholds as far apart as its standing feet
(not Talos's 0.17 m), strides and block heights scaled by its leg."""

import math

import numpy as np
import pinocchio as pin
import pytest

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.references.footsteps import FootPose, Side, SoleGeometry
from tvdcm_ocp.references.random_course import CourseParams, random_course
from tvdcm_ocp.robot import load_robot, named_robot

SOLE = SoleGeometry(0.05, 0.12, 0.06)


def test_without_a_step_width_the_footholds_are_as_far_apart_as_the_initial_feet():
    h, w = 0.4, 0.06  # feet 0.12 m apart, facing 0.4 rad, around (0.3, -0.2)
    c, s = math.cos(h), math.sin(h)
    mid = np.array([0.3, -0.2])
    left = FootPose(*(mid + w * np.array([-s, c])), 0.0, h)
    right = FootPose(*(mid - w * np.array([-s, c])), 0.0, h)
    params = CourseParams(n_steps=3, stride=(0.25, 0.25), turn=0.0, block_yaw=0.0, ground_share=1.0)
    plan, _ = random_course(5, params, SOLE, left, right)
    for i, step in enumerate(plan.steps):  # right, left, right: straight ahead, 0.25 m each
        side = -1.0 if step.side is Side.RIGHT else 1.0
        expected = mid + 0.25 * (i + 1) * np.array([c, s]) + side * w * np.array([-s, c])
        np.testing.assert_allclose([step.pose.x, step.pose.y], expected, atol=1e-12)
        assert step.pose.yaw == pytest.approx(h, abs=1e-12)


def test_a_course_with_neither_a_step_width_nor_initial_feet_names_the_step_width():
    with pytest.raises(ConfigError) as info:
        random_course(1, CourseParams(), SOLE)
    assert info.value.field == "footsteps.generator.step_width"
    with pytest.raises(ConfigError, match="footsteps.generator.step_width"):
        CourseParams(step_width=-0.1)


@pytest.mark.parametrize("name, com_height", [("g1", 0.58), ("icub", 0.46)])
def test_a_random_blocks_walk_without_widths_or_strides_takes_the_robots_stance_and_leg(name, com_height):
    from tvdcm_ocp.experiments.walk import parse

    robot = load_robot(named_robot(name))
    talos = load_robot(named_robot("talos"))
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_standing)
    soles = [data.oMf[robot.model.getFrameId(f)].translation for f in robot.foot_frames]
    stance = float(np.linalg.norm(soles[0][:2] - soles[1][:2]))  # the standing feet's distance
    scale = robot.geometry.leg_length / talos.geometry.leg_length
    config = {"name": "t", "kind": "walk", "robot": name,
              "footsteps": {"generator": {"type": "random_blocks", "seed": 11, "n_steps": 6, "turn_deg": 0,
                                          "block_yaw_deg": 0}, "final_hold": 0.5},
              "planner": {"dt": 0.005, "com_height": com_height, "com_height_descent": {"fraction": 1.0}},
              "video": {"enabled": False}}
    setup, _, _ = parse(Section(config, ""))
    steps = setup.footsteps.steps
    y0 = 0.5 * (soles[0][1] + soles[1][1])
    for step in steps:  # straight ahead: every foothold half the stance off the path
        side = 1.0 if step.side is Side.LEFT else -1.0
        assert step.pose.y - y0 == pytest.approx(side * stance / 2, abs=1e-6)
    x = np.array([0.5 * (soles[0][0] + soles[1][0])] + [s.pose.x for s in steps])
    strides = np.diff(x)
    assert strides.min() >= 0.20 * scale - 1e-12 and strides.max() <= 0.35 * scale + 1e-12
    assert max(s.pose.z for s in steps) <= 0.15 * scale + 1e-12
    assert abs(stance - 0.17) > 1e-3  # the check above tells the robot's stance from Talos's
