"""A user's URDF with continuous joints (no position limits): each becomes one angle, unlimited in
both engines, its torque limit the URDF's (or its group's)."""

import math
from dataclasses import replace

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.references.terrain import Terrain
from tvdcm_ocp.robot import load_robot, named_robot
from tvdcm_ocp.robot.files import installed_file
from tvdcm_ocp.robot.mjcf import SimConfig, build_mujoco_model

G1_URDF = "g1_description/urdf/g1_29dof_rev_1_0.urdf"
LEFT = ('<joint name="left_wrist_yaw_joint" type="revolute">',
        '<limit effort="5" velocity="22" lower="-1.614429558" upper="1.614429558"/>')
RIGHT = ('<joint name="right_wrist_yaw_joint" type="revolute">',
         '<limit effort="5" velocity="22" lower="-1.614429558" upper="1.614429558"/>')


def _g1_with_continuous_wrists(tmp_path, right_limit: bool):
    """G1's URDF with the left wrist yaw continuous (its effort kept, no range) and the right one
    continuous too, with (right_limit) or without a limit element."""
    text = installed_file("example-robot-data", G1_URDF, "urdf").read_text()
    for (head, limit), keep_limit in ((LEFT, True), (RIGHT, right_limit)):
        start = text.index(head)
        end = text.index("</joint>", start)
        joint = text[start:end].replace('type="revolute"', 'type="continuous"')
        joint = joint.replace(limit, '<limit effort="5" velocity="22"/>' if keep_limit else "")
        text = text[:start] + joint + text[end:]
    path = tmp_path / "g1_continuous.urdf"
    path.write_text(text)
    return replace(named_robot("g1"), urdf=str(path), package=None)


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_a_continuous_joint_is_one_unlimited_angle_in_both_engines_with_the_urdfs_torque_limit(tmp_path):
    g1 = load_robot(named_robot("g1"))
    robot = load_robot(_g1_with_continuous_wrists(tmp_path, right_limit=True))
    model = robot.model
    assert model.nq == g1.model.nq and model.nv == g1.model.nv  # one angle each, not (cos, sin)
    k = robot.joint_names.index("left_wrist_yaw_joint")
    jid = model.getJointId("left_wrist_yaw_joint")
    assert model.lowerPositionLimit[7 + k] == -math.inf and model.upperPositionLimit[7 + k] == math.inf
    assert robot.effort_limit[k] == 5.0  # the URDF's <limit effort="5">
    assert robot.mass == pytest.approx(g1.mass, abs=1e-12)
    np.testing.assert_allclose(robot.q_standing, g1.q_standing, atol=1e-12)
    # the joint turns its child about its axis (z) by the angle, any angle: the child's placement
    # relative to its parent joint is the URDF origin (0.046 0 0) times Rz(a); 2 pi is no turn
    data = model.createData()
    for a in (0.3, 4.0, -5.5, 2 * math.pi):
        q = robot.q_standing.copy()
        q[7 + k] = a
        pin.forwardKinematics(model, data, q)
        rel = data.oMi[model.parents[jid]].actInv(data.oMi[jid])
        np.testing.assert_allclose(rel.rotation, _rz(a), atol=1e-12)
        np.testing.assert_allclose(rel.translation, [0.046, 0.0, 0.0], atol=1e-12)
    mj = build_mujoco_model(robot, Terrain((), 0.8), SimConfig(visual_meshes=False))
    limited = {mj.joint(i).name: bool(mj.jnt_limited[i]) for i in range(1, mj.njnt)}
    assert not limited["left_wrist_yaw_joint"] and not limited["right_wrist_yaw_joint"]
    assert sum(limited.values()) == len(limited) - 2  # every other joint keeps its range
    np.testing.assert_allclose(mj.body_mass.sum(), robot.mass, atol=1e-9)
    # MuJoCo turns the hinge past the old range with no limit force: at 4 rad the constraint solver
    # has no limit row (the floor is not in this model's contact list: the robot hangs free)
    d = mujoco.MjData(mj)
    d.qpos[7 + k] = 4.0
    mujoco.mj_forward(mj, d)
    assert not np.any(d.efc_type == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT)


def test_a_continuous_joint_without_a_torque_limit_asks_its_group_for_one(tmp_path):
    description = _g1_with_continuous_wrists(tmp_path, right_limit=False)
    with pytest.raises(ConfigError) as info:
        load_robot(description)
    assert info.value.field == "robot.joints.wrist.effort" and "right_wrist_yaw_joint" in str(info.value)
    groups = tuple(replace(g, effort=4.0) if g.name == "wrist" else g for g in description.groups)
    robot = load_robot(replace(description, groups=groups))
    assert robot.effort_limit[robot.joint_names.index("right_wrist_yaw_joint")] == 4.0
