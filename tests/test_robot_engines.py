"""Pinocchio and MuJoCo describe the same robot, for every named one: mass, CoM, M(q), bias forces,
feet, state map, forward dynamics."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from tvdcm_ocp.references.terrain import Terrain
from tvdcm_ocp.robot.mjcf import SimConfig, body_name, build_mujoco_model
from tvdcm_ocp.robot.state_map import mujoco_to_pinocchio, pinocchio_to_mujoco, velocity_map
from tvdcm_ocp.robot import load_robot, named_robot

# the masses example-robot-data's documentation and the issue give (about), and the actuated joints
EXPECTED = {"talos": (90.0, 32), "g1": (33.0, 29), "icub": (28.0, 29), "romeo": (40.0, 31)}


@pytest.fixture(scope="module", params=sorted(EXPECTED))
def engines(request):
    robot = load_robot(named_robot(request.param))
    mj = build_mujoco_model(robot, Terrain(), SimConfig(visual_meshes=False))
    return robot, mj


def _random_states(robot, n, seed=0):
    rng = np.random.default_rng(seed)
    model = robot.model
    for _ in range(n):
        q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        q[:3] = rng.uniform(-1, 1, 3)
        v = rng.normal(size=model.nv)
        yield q, v


def _mj_state(mj, q, v):
    data = mujoco.MjData(mj)
    data.qpos[:], data.qvel[:] = pinocchio_to_mujoco(q, v)
    mujoco.mj_forward(mj, data)
    return data


def test_joint_order_and_body_names_agree(engines):
    robot, mj = engines
    model = robot.model
    names = [mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(mj.njnt)]
    assert names == [model.names[j] for j in range(1, model.njoints)]
    assert [mj.jnt_dofadr[i] for i in range(1, mj.njnt)] == [model.joints[j].idx_v for j in range(2, model.njoints)]
    assert mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, 1) == body_name(model, 1)
    assert mj.nu == robot.nu == EXPECTED[robot.name][1]
    np.testing.assert_array_equal(mj.actuator_ctrlrange[:, 1], robot.effort_limit)
    assert [mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(mj.nu)] == list(robot.joint_names)


def test_nothing_holds_the_robot_up(engines):
    _, mj = engines
    assert mj.neq == 0 and mj.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert mj.body_parentid[1] == 0


def test_total_mass_and_com_agree_at_random_states(engines):
    robot, mj = engines
    model, data = robot.model, robot.model.createData()
    assert abs(robot.mass - mj.body_subtreemass[0]) <= 1e-9 * robot.mass
    assert abs(robot.mass - EXPECTED[robot.name][0]) < 0.1 * EXPECTED[robot.name][0]
    np.testing.assert_allclose(mj.body_mass.sum(), robot.mass, rtol=1e-12)
    for q, v in _random_states(robot, 5):
        d = _mj_state(mj, q, v)
        com = pin.centerOfMass(model, data, q)
        assert np.linalg.norm(d.subtree_com[0] - com) <= 1e-9 * max(1.0, np.linalg.norm(com))


def test_mass_matrix_and_bias_agree_to_1e_6_relative(engines):
    robot, mj = engines
    model, data = robot.model, robot.model.createData()
    for q, v in _random_states(robot, 5, seed=1):
        d = _mj_state(mj, q, v)
        M_mj = np.zeros((mj.nv, mj.nv))
        mujoco.mj_fullM(mj, d, M_mj)
        T = velocity_map(d.qpos, mj.nv)
        # qvel = T v, so qacc = T a + Tdot v with Tdot v = [R (w x v_lin); 0]
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(T.T @ M_mj @ T, M, rtol=0, atol=1e-6 * np.abs(M).max())
        Tdv = np.zeros(mj.nv)
        Tdv[:3] = T[:3, :3] @ np.cross(v[3:6], v[:3])
        b_from_mj = T.T @ (d.qfrc_bias + M_mj @ Tdv)
        b = pin.nonLinearEffects(model, data, q, v)
        np.testing.assert_allclose(b_from_mj, b, rtol=0, atol=1e-6 * np.abs(b).max())


def test_armature_is_on_both_sides(engines):
    robot, mj = engines
    np.testing.assert_array_equal(mj.dof_armature, robot.model.armature)
    np.testing.assert_array_equal(mj.dof_damping[6:], robot.damping)
    assert robot.model.armature[6:].min() > 0


def test_foot_frames_agree_to_1e_9(engines):
    robot, mj = engines
    model, data = robot.model, robot.model.createData()
    for q, v in _random_states(robot, 5, seed=2):
        d = _mj_state(mj, q, v)
        pin.framesForwardKinematics(model, data, q)
        for frame in robot.foot_frames:
            oMf = data.oMf[model.getFrameId(frame)]
            site = mj.site(frame).id
            np.testing.assert_allclose(d.site_xpos[site], oMf.translation, rtol=0, atol=1e-9)
            np.testing.assert_allclose(d.site_xmat[site].reshape(3, 3), oMf.rotation, rtol=0, atol=1e-9)


def test_state_map_round_trips_and_matches_finite_differences(engines):
    robot, mj = engines
    model = robot.model
    for q, v in _random_states(robot, 3, seed=3):
        qpos, qvel = pinocchio_to_mujoco(q, v)
        q2, v2 = mujoco_to_pinocchio(qpos, qvel)
        np.testing.assert_allclose(q2, q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(v2, v, rtol=0, atol=1e-12)
        # integrate both engines for a tiny step: the same motion means the same velocity convention
        h = 1e-7
        q_next = pin.integrate(model, q, v * h)
        qpos_next = qpos.copy()
        mujoco.mj_integratePos(mj, qpos_next, qvel, h)
        q_from_mj, _ = mujoco_to_pinocchio(qpos_next, qvel)
        np.testing.assert_allclose(q_from_mj[:3], q_next[:3], rtol=0, atol=1e-12)
        dq = pin.difference(model, q_next, q_from_mj)
        assert np.linalg.norm(dq) < 1e-12


def test_quaternion_order_is_wxyz_in_mujoco(engines):
    robot, mj = engines
    q = robot.q_standing.copy()
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.1, -0.2, 0.3)).coeffs()  # x y z w
    d = _mj_state(mj, q, np.zeros(robot.model.nv))
    np.testing.assert_allclose(d.xmat[1].reshape(3, 3), pin.rpy.rpyToMatrix(0.1, -0.2, 0.3), atol=1e-12)
    assert d.qpos[3] == q[6]


def test_forward_dynamics_agree_in_the_air_with_motor_torques_and_damping(engines):
    """MuJoCo's qacc (motors, damping, armature) is Pinocchio's ABA mapped through the state map."""
    robot, mj = engines
    model, data = robot.model, robot.model.createData()
    rng = np.random.default_rng(5)
    for _ in range(3):
        q = robot.q_standing.copy()
        q[2] = 3.0  # no contact
        q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(*rng.uniform(-0.5, 0.5, 3))).coeffs()
        q[7:] += rng.uniform(-0.05, 0.05, robot.nu)
        q[7:] = np.clip(q[7:], model.lowerPositionLimit[7:] + 0.02, model.upperPositionLimit[7:] - 0.02)
        v = rng.normal(scale=0.5, size=model.nv)
        ctrl = rng.uniform(-0.5, 0.5, robot.nu) * robot.effort_limit
        d = mujoco.MjData(mj)
        d.qpos[:], d.qvel[:] = pinocchio_to_mujoco(q, v)
        d.ctrl[:] = ctrl
        mujoco.mj_forward(mj, d)
        assert d.ncon == 0 and d.nefc == 0
        tau = np.concatenate([np.zeros(6), ctrl - robot.damping * v[6:]])
        a = pin.aba(model, data, q, v, tau)
        T = velocity_map(d.qpos, mj.nv)
        Tdv = np.zeros(mj.nv)
        Tdv[:3] = T[:3, :3] @ np.cross(v[3:6], v[:3])
        expected = T @ a + Tdv
        np.testing.assert_allclose(d.qacc, expected, rtol=0, atol=1e-6 * np.abs(expected).max())


def test_controller_terms_use_the_same_symmetric_mass_matrix_as_mujoco(engines):
    from tvdcm_ocp.control.wbc.problem import RobotTerms

    robot, mj = engines
    terms = RobotTerms(robot)
    for q, v in _random_states(robot, 2, seed=9):
        terms.update(q, v)
        np.testing.assert_array_equal(terms.M, terms.M.T)
        d = _mj_state(mj, q, v)
        M_mj = np.zeros((mj.nv, mj.nv))
        mujoco.mj_fullM(mj, d, M_mj)
        T = velocity_map(d.qpos, mj.nv)
        np.testing.assert_allclose(T.T @ M_mj @ T, terms.M, rtol=0, atol=1e-6 * np.abs(terms.M).max())
