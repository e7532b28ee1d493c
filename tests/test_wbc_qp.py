"""The whole-body QP's solution satisfies the robot's dynamics and every constraint to the tolerance
of its backend.

Residuals are checked against independent Pinocchio paths (RNEA for the dynamics, forward
kinematics with the solved accelerations for the feet), not against the matrices the QP was built from.
"""

import numpy as np
import pinocchio as pin
import pytest

from tvdcm_ocp.control.wbc.controller import WbcCommand, WbcConfig, WholeBodyController
from tvdcm_ocp.control.wbc.problem import Objective
from tvdcm_ocp.robot.talos import load_talos


@pytest.fixture(scope="module")
def robot():
    return load_talos()


def _perturbed_state(robot, seed):
    rng = np.random.default_rng(seed)
    q = robot.q_standing.copy()
    q[7:] += rng.normal(scale=0.03, size=robot.nu)
    v = rng.normal(scale=0.1, size=robot.model.nv)
    return q, v


# Row residual each backend guarantees, in the QP's own row units (N and N m for the floating base,
# m/s^2 and rad/s^2 for the feet, N for the force rows), with the worst residual measured on the
# cases below (3 double-support seeds, single support, a foot load limit).
ROW_TOL = {
    "daqp": 1e-6,  # DAQP's default primal_tol; measured 7.0e-8 N, 4.6e-10 m/s^2
    "qpoases": 1e-9,  # terminationTolerance 1e-9 (control/wbc/qp.py); measured 3.4e-13 N, 1.8e-15 m/s^2
    "proxqp": 1e-9,  # eps_abs 1e-9 (control/wbc/qp.py); measured 5.8e-11 N, 1.5e-12 m/s^2
    # eps_abs + eps_rel * max |A x| = 1e-8 + 1e-8 * ~900 N (the weight on the normal-force rows);
    # measured 3.1e-7 N, 6.0e-8 m/s^2
    "osqp": 1e-5,
}


def _check_solution(robot, wbc, q, v, out, stance):
    model, data = robot.model, robot.model.createData()
    a = out.qdd
    f = out.forces  # (2, 4, 3) world-frame corner forces
    tol = ROW_TOL[wbc.config.backend]
    # generalized contact force from corner points, computed from scratch
    pin.forwardKinematics(model, data, q, v, a)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    gen_force = np.zeros(model.nv)
    for i, frame in enumerate(robot.foot_frames):
        fid = model.getFrameId(frame)
        oMf = data.oMf[fid]
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        for k, c in enumerate(robot.foot_corners()):
            r = oMf.rotation @ c
            Jp = J[:3] - pin.skew(r) @ J[3:]
            gen_force += Jp.T @ f[i, k]
    tau_full = pin.rnea(model, data, q, v, a)  # M a + h by recursion
    # floating base: no actuation on the first six rows
    assert np.abs(tau_full[:6] - gen_force[:6]).max() <= tol
    tau = tau_full[6:] + robot.damping * v[6:] - gen_force[6:]
    assert np.abs(tau - out.tau).max() <= tol  # the torques are this very row: measured <= 4.3e-14 N m
    assert np.all(np.abs(out.tau) <= robot.effort_limit * (1 + 1e-9))
    pin.forwardKinematics(model, data, q, v, a)
    pin.updateFramePlacements(model, data)
    for i, frame in enumerate(robot.foot_frames):
        fid = model.getFrameId(frame)
        acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).np
        vel = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED).np
        R = data.oMf[fid].rotation
        local = f[i] @ R  # forces in the sole frame
        if stance[i]:
            np.testing.assert_allclose(acc, -wbc.config.contact_kd * vel, rtol=0, atol=tol)
            mu = wbc.config.friction / np.sqrt(2)
            assert np.all(local[:, 2] >= wbc.config.min_normal_force - tol)
            assert np.all(np.abs(local[:, 0]) <= mu * local[:, 2] + tol)
            assert np.all(np.abs(local[:, 1]) <= mu * local[:, 2] + tol)
        else:
            assert np.abs(f[i]).max() <= tol


@pytest.mark.parametrize("backend", ["daqp", "qpoases", "proxqp", "osqp"])
def test_qp_solution_satisfies_dynamics_contacts_friction_and_torque_limits(robot, backend):
    wbc = WholeBodyController(robot, WbcConfig(backend=backend))
    for seed in range(3):
        q, v = _perturbed_state(robot, seed)
        out = wbc.step(q, v, WbcCommand(np.array([20.0, -15.0, 30.0])))
        assert out.success and not out.fallback, out.status
        _check_solution(robot, wbc, q, v, out, (True, True))


def test_single_support_solution_leaves_the_swing_foot_force_free(robot):
    wbc = WholeBodyController(robot)
    q, v = _perturbed_state(robot, 7)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    right = data.oMf[robot.model.getFrameId(robot.foot_frames[1])]
    target = pin.SE3(np.eye(3), right.translation + np.array([0.0, 0.0, 0.05]))
    cmd = WbcCommand(np.zeros(3), stance=(True, False), foot_targets={"right": (target, np.zeros(6), np.zeros(6))})
    out = wbc.step(q, v, cmd)
    assert out.success, out.status
    _check_solution(robot, wbc, q, v, out, (True, False))


def test_commanded_momentum_rate_is_met_when_feasible(robot):
    wbc = WholeBodyController(robot)
    q, v = robot.q_standing.copy(), np.zeros(robot.model.nv)
    ldot = np.array([15.0, -10.0, 25.0])
    out = wbc.step(q, v, WbcCommand(ldot))
    total = out.forces.sum(axis=(0, 1))
    # Newton: sum f = l_dot + m g; the task is weighted against the force regularization
    # (w_force / w_linear_momentum = 1e-4), which biases the total by about 1e-3 of the weight
    np.testing.assert_allclose(total, ldot + np.array([0, 0, robot.mass * 9.81]), atol=1e-3 * robot.mass * 9.81)


def test_all_backends_agree_on_the_same_problem(robot):
    q, v = _perturbed_state(robot, 11)
    sols = {}
    for backend in ("daqp", "qpoases", "proxqp"):
        wbc = WholeBodyController(robot, WbcConfig(backend=backend))
        sols[backend] = wbc.step(q, v, WbcCommand(np.array([5.0, 5.0, 5.0]))).tau
    # the same strictly convex QP: measured 1.4e-8 N m (qpoases), 3.5e-9 N m (proxqp) from daqp
    np.testing.assert_allclose(sols["qpoases"], sols["daqp"], rtol=0, atol=1e-7)
    np.testing.assert_allclose(sols["proxqp"], sols["daqp"], rtol=0, atol=1e-7)


def test_least_squares_objective_matches_its_definition():
    rng = np.random.default_rng(0)
    J, r, x = rng.normal(size=(4, 3)), rng.normal(size=4), rng.normal(size=5)
    o = Objective.least_squares(J, r, 2.5, start=1)
    H, c = o.full(5)
    cost = 0.5 * x @ H @ x + c @ x
    direct = 0.5 * 2.5 * np.sum((J @ x[1:4] - r) ** 2) - 0.5 * 2.5 * r @ r
    assert abs(cost - direct) <= 1e-12 * max(1.0, abs(direct))


def test_foot_normal_force_limit_bounds_the_total_load_of_that_foot(robot):
    wbc = WholeBodyController(robot)
    q, v = _perturbed_state(robot, 3)
    out = wbc.step(q, v, WbcCommand(np.zeros(3), normal_force_limit=(120.0, np.inf)))
    assert out.success, out.status
    _check_solution(robot, wbc, q, v, out, (True, True))
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    n_left = data.oMf[robot.model.getFrameId(robot.foot_frames[0])].rotation[:, 2]
    assert out.forces[0].sum(axis=0) @ n_left <= 120.0 + ROW_TOL["daqp"]  # measured 120 - 7e-14 N
    assert out.forces[1].sum(axis=0) @ n_left > robot.mass * 9.81 - 130.0  # the right foot takes the rest
