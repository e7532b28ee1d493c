"""The compiled control tick computes what the readable one does: the compiled QP assembly equals
the numpy assembly of the task and constraint objects, the least-distance form handed to DAQP is
the same QP, and the faster state read, contact forces, Pinocchio terms and DCM law give the numbers
of their direct formulations."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from tvdcm_ocp.codegen.options import CodegenOptions
from tvdcm_ocp.control.balance_reference import CoMWaypointReference
from tvdcm_ocp.control.dcm_controller import DcmController, DcmGains, DcmReference
from tvdcm_ocp.control.wbc import assembly as asm
from tvdcm_ocp.control.wbc.controller import WbcCommand, WbcConfig, WholeBodyController
from tvdcm_ocp.control.wbc.problem import RobotTerms
from tvdcm_ocp.control.wbc.qp import _densify
from tvdcm_ocp.references.terrain import Terrain
from tvdcm_ocp.robot.mjcf import SimConfig, build_mujoco_model
from tvdcm_ocp.robot.state_map import mujoco_to_pinocchio
from tvdcm_ocp.robot.talos import load_talos
from tvdcm_ocp.sim import loop
from tvdcm_ocp.sim.mujoco_sim import Simulator

VM = CodegenOptions(mode="vm")  # the same Function as the compiled C, on CasADi's VM (no compiler needed)


@pytest.fixture(scope="module")
def robot():
    return load_talos()


@pytest.fixture(scope="module")
def plain(robot):
    """The compiled assembly of the QP as it is (the form the other backends get)."""
    return WholeBodyController(robot, WbcConfig(backend="qpoases"), codegen=VM)


@pytest.fixture(scope="module")
def ldp(robot):
    """The least-distance form (DAQP)."""
    return WholeBodyController(robot, WbcConfig(backend="daqp"), codegen=VM)


def _state(robot, rng):
    q = robot.q_standing.copy()
    q[7:] += rng.normal(scale=0.05, size=robot.nu)
    q[3:7] = pin.Quaternion(pin.exp3(rng.normal(scale=0.1, size=3))).coeffs()
    return q, rng.normal(scale=0.3, size=robot.model.nv)


def _commands(wbc, rng):
    """Double support, each foot swinging (with and without a target), a load limit, a posture."""
    right = wbc.terms.foot_pose[1].copy()
    right.translation = right.translation + np.array([0.02, -0.01, 0.05])
    right.rotation = pin.exp3(np.array([0.03, -0.02, 0.05])) @ right.rotation
    rot = [pin.exp3(rng.normal(scale=0.1, size=3)) for _ in range(2)]
    lmom = rng.normal(scale=20.0, size=3)
    yield WbcCommand(lmom)
    yield WbcCommand(lmom, (True, False), {"right": (right, rng.normal(size=6), rng.normal(size=6))}, rot[0], rot[1])
    yield WbcCommand(lmom, (False, True), {}, rot[1], rot[0], normal_force_limit=(np.inf, 250.0))
    yield WbcCommand(lmom, normal_force_limit=(120.0, 0.3),
                     posture=wbc.robot.q_standing[7:] + rng.normal(scale=0.02, size=wbc.robot.nu))


def _same(new, old, tol=1e-12):
    """Equal infinities, finite entries equal to tol relative to the largest entry."""
    fin = np.isfinite(old)
    assert np.array_equal(np.isfinite(new), fin) and np.array_equal(new[~fin], old[~fin])
    return np.abs(new[fin] - old[fin]).max() <= tol * max(1.0, np.abs(old[fin]).max())


@pytest.mark.parametrize("form", ["plain", "ldp"])
def test_compiled_assembly_equals_the_numpy_assembly_of_the_tasks_and_constraints(robot, plain, ldp, form):
    wbc = {"plain": plain, "ldp": ldp}[form]
    rng = np.random.default_rng(3)
    try:
        for _ in range(3):
            q, v = _state(robot, rng)
            wbc.update(q, v)
            for cmd in _commands(wbc, rng):
                new, old = wbc.build(cmd), wbc.build_numpy(cmd)
                for name, a, b in zip(("H", "g", "A", "lba", "uba"), new, old):
                    assert _same(a, b), name  # measured 2.9e-16 (plain), 6.3e-16 (least-distance, back)
    finally:
        wbc.posture.reference = robot.q_standing[7:].copy()  # a command's posture persists


def test_assembly_follows_parameters_changed_after_construction(robot, plain):
    rng = np.random.default_rng(5)
    q, v = _state(robot, rng)
    plain.update(q, v)
    cmd = WbcCommand(np.array([3.0, -2.0, 10.0]))
    try:
        plain.friction.max_normal_force, plain.friction.mu = 900.0, 0.5
        plain.pelvis.weight, plain.angular_momentum.gain = 7.0, 2.0
        for a, b in zip(plain.build(cmd), plain.build_numpy(cmd)):
            assert _same(a, b)
    finally:
        plain.friction.max_normal_force, plain.friction.mu = 2000.0, plain.config.friction
        plain.pelvis.weight, plain.angular_momentum.gain = plain.config.w_pelvis, plain.config.k_angular_momentum


def test_least_distance_form_is_the_same_qp(robot, ldp, plain):
    """L L^T = H[o, o], M L^T = A[:, o], L v = g[o] in the elimination order o; DAQP's least-distance
    solution mapped back solves the QP: its torques match qpOASES on the plain form."""
    rng = np.random.default_rng(8)
    q, v = _state(robot, rng)
    cmd = WbcCommand(np.array([5.0, 5.0, 5.0]))
    ldp.update(q, v)
    H, g, A, _, _ = ldp.build_numpy(cmd)
    ldp.assembler.load(cmd)
    L = _densify(ldp.assembler._L, ldp.assembler._call.function.sparsity_out(0))
    o = ldp.assembler._order
    assert np.allclose(L, np.tril(L), rtol=0, atol=0)
    np.testing.assert_allclose(L @ L.T, H[np.ix_(o, o)], rtol=0, atol=1e-12 * np.abs(H).max())
    np.testing.assert_allclose(ldp.qp.dense_a() @ L.T, A[:, o], rtol=0, atol=1e-12 * np.abs(A).max())
    np.testing.assert_allclose(L @ ldp.qp.g, g[o], rtol=0, atol=1e-12 * np.abs(g).max())
    np.testing.assert_array_equal(ldp.qp.dense_h(), np.eye(ldp.nx))
    tau_ldp = ldp.step(q, v, cmd).tau
    tau_plain = plain.step(q, v, cmd).tau
    np.testing.assert_allclose(tau_ldp, tau_plain, rtol=0, atol=1e-7)  # measured 1.6e-8 N m (DAQP vs qpOASES)


def test_compiled_and_numpy_controllers_give_the_same_torques(robot, ldp):
    numpy_path = WholeBodyController(robot, WbcConfig(backend="daqp"), assembly="numpy")
    rng = np.random.default_rng(13)
    for _ in range(3):
        q, v = _state(robot, rng)
        cmd = WbcCommand(rng.normal(scale=10.0, size=3))
        a, b = ldp.step(q, v, cmd), numpy_path.step(q, v, cmd)
        assert a.success and b.success
        # the same QP to 1e-15, solved in two forms by DAQP (tolerance 1e-6 on the rows); measured 5e-8 N m, 1e-7 N
        np.testing.assert_allclose(a.tau, b.tau, rtol=0, atol=1e-6)
        np.testing.assert_allclose(a.forces, b.forces, rtol=0, atol=1e-6)


def test_non_finite_qp_data_falls_back(robot, plain):
    plain.update(robot.q_standing, np.zeros(robot.model.nv))
    plain.terms.M[3, 3] = np.inf  # as if Pinocchio had returned it
    out = plain.solve(WbcCommand(np.zeros(3)))
    assert out.fallback and out.status == "non-finite QP data"
    assert np.all(np.isfinite(out.tau))


def test_compiled_c_matches_the_vm(robot, ldp):
    compiled = WholeBodyController(robot, WbcConfig(backend="daqp"))
    if compiled.assembler.info.mode != "compiled":
        pytest.skip("no C compiler")
    q, v = _state(robot, np.random.default_rng(1))
    cmd = WbcCommand(np.array([1.0, 2.0, 3.0]))
    for wbc in (compiled, ldp):
        wbc.update(q, v)
        wbc.assembler.load(cmd)
    for name in ("a", "g", "lba", "uba"):
        np.testing.assert_allclose(getattr(compiled.qp, name), getattr(ldp.qp, name), rtol=1e-14, atol=1e-14)


def test_terms_equal_a_direct_pinocchio_computation(robot):
    """One pass (computeAllTerms) gives the drifts of forwardKinematics(q, v, 0) exactly."""
    terms = RobotTerms(robot)
    model, data = robot.model, robot.model.createData()
    rng = np.random.default_rng(2)
    rf = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for _ in range(3):
        q, v = _state(robot, rng)
        terms.update(q, v)
        pin.crba(model, data, q)
        M = np.triu(data.M) + np.triu(data.M, 1).T
        np.testing.assert_allclose(terms.M, M, rtol=0, atol=1e-12 * np.abs(M).max())
        np.testing.assert_allclose(terms.h, pin.nonLinearEffects(model, data, q, v), rtol=0, atol=1e-10)
        np.testing.assert_allclose(terms.com, pin.centerOfMass(model, data, q), rtol=0, atol=1e-14)
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for k, fid in enumerate(terms.frame_ids):
            np.testing.assert_array_equal(terms.J[k], pin.getFrameJacobian(model, data, fid, rf))
            np.testing.assert_array_equal(terms.drift[k], pin.getFrameClassicalAcceleration(model, data, fid, rf).np)
        for i, fid in enumerate(terms.foot_ids):
            np.testing.assert_array_equal(terms.foot_R[i], data.oMf[fid].rotation)
            np.testing.assert_array_equal(terms.foot_pose[i].translation, data.oMf[fid].translation)


def test_jacobians_and_mass_matrix_are_zero_outside_the_patterns_the_assembly_uses(robot):
    terms = RobotTerms(robot)
    pattern = asm.mass_matrix_pattern(robot.model)
    outside = np.ones((robot.model.nv, robot.model.nv), dtype=bool)
    rows, cols = pattern.get_triplet()
    outside[rows, cols] = False
    for q, v in (_state(robot, np.random.default_rng(s)) for s in range(3)):
        terms.update(q, v)
        assert np.all(terms.M[outside] == 0.0)
        for k, fid in enumerate(terms.frame_ids):
            others = np.setdiff1d(np.arange(robot.model.nv), asm.supporting_dofs(robot.model, fid))
            assert np.all(terms.J[k][:, others] == 0.0)


def _sole_contacts_by_definition(sim):
    """The per-contact loop: world force on each sole and the |f_z|-weighted contact point."""
    forces, moment, total = np.zeros((2, 3)), np.zeros(2), 0.0
    f6 = np.zeros(6)
    left, right = sim.sole_geoms
    for i in range(sim.data.ncon):
        c = sim.data.contact[i]
        side = 0 if left in (c.geom1, c.geom2) else 1 if right in (c.geom1, c.geom2) else -1
        if side < 0:
            continue
        mujoco.mj_contactForce(sim.model, sim.data, i, f6)
        force = f6[:3] @ c.frame.reshape(3, 3)
        force = force if c.geom2 == sim.sole_geoms[side] else -force
        forces[side] += force
        total += abs(force[2])
        moment += abs(force[2]) * c.pos[:2]
    return forces, (moment / total if total > 1e-6 else np.full(2, np.nan))


@pytest.mark.parametrize("cone", ["pyramidal", "elliptic"])
def test_state_read_and_sole_contacts_equal_their_definitions(robot, cone):
    model = build_mujoco_model(robot, Terrain(), SimConfig(visual_meshes=False))
    model.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC if cone == "elliptic" else mujoco.mjtCone.mjCONE_PYRAMIDAL
    sim = Simulator(robot, model)
    sim.reset(robot.q_standing)
    wbc = WholeBodyController(robot)
    seen = set()
    for k in range(150):
        q, v = sim.state()
        q0, v0 = mujoco_to_pinocchio(sim.data.qpos, sim.data.qvel)
        np.testing.assert_array_equal(q, q0)
        np.testing.assert_array_equal(v, v0)
        forces, cop = sim.sole_contacts()
        forces0, cop0 = _sole_contacts_by_definition(sim)
        np.testing.assert_allclose(forces, forces0, rtol=0, atol=1e-12 * max(1.0, np.abs(forces0).max()))
        np.testing.assert_allclose(cop, cop0, rtol=0, atol=1e-14)
        seen.add(sim.data.ncon)
        sim.step(wbc.step(q, v, WbcCommand(np.zeros(3))).tau, 2)
        if k == 60:
            sim.push([0.4, 0.2, 0.0])  # the contact set changes
    assert len(seen) > 1


def test_dcm_law_gives_the_vector_formula_to_the_bit():
    rng = np.random.default_rng(0)
    for _ in range(50):
        gains = DcmGains(rng.uniform(0, 5), rng.uniform(0, 2), rng.uniform(1e-3, 0.1))
        ctrl, integral = DcmController(90.0, gains), np.zeros(3)
        for _ in range(20):
            ref = DcmReference(rng.normal(size=3), rng.normal(size=3), 3 + rng.uniform(), rng.uniform(-1, 1))
            com, vel, dt = rng.normal(size=3), rng.normal(size=3), 0.002
            cmd = ctrl.step(com, vel, ref, dt)
            xi = com + vel / ref.omega
            err = ref.dcm - xi
            integral = np.clip(integral + err * dt, -gains.integral_limit, gains.integral_limit)
            rate = ref.omega - ref.omega_rate / ref.omega
            vrp = xi - (ref.dcm_rate + gains.k_xi * err + gains.k_Xi * integral) / rate
            np.testing.assert_array_equal(cmd.vrp, vrp)
            np.testing.assert_array_equal(cmd.momentum_rate, 90.0 * (ref.omega**2 - ref.omega_rate) * (com - vrp))
            np.testing.assert_array_equal(ctrl.integral, integral)


def test_held_reference_targets_are_the_formula():
    ref = CoMWaypointReference(np.array([[0.0, 0.0, 0.9], [0.05, 0.1, 0.88]]), 1.0, 0.5, 3.3)
    for t in (0.1, 0.3, 0.1, 0.9, 1.7, 2.5, 2.5):
        c, cd, cdd = ref.com(t)
        target = ref(t)
        np.testing.assert_array_equal(target.dcm.dcm, c + cd / 3.3)
        np.testing.assert_array_equal(target.dcm.dcm_rate, cd + cdd / 3.3)


def test_blas_runs_on_the_pinned_thread_count_inside_the_loop_and_is_restored():
    before = loop.blas_thread_counts()
    if not before:
        pytest.skip("no OpenBLAS in this process")
    with loop.blas_threads(1):
        assert all(n == 1 for n in loop.blas_thread_counts())
    assert loop.blas_thread_counts() == before
    with loop.blas_threads(None):
        assert loop.blas_thread_counts() == before

