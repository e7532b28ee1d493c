"""The whole-body QP written by one generated CasADi function into the solver's input buffers.

The function (:func:`~tvdcm_ocp.control.wbc.assembly.assembly_function`) is the QP of
:mod:`~tvdcm_ocp.control.wbc.numpy_assembly` posed symbolically: this class only packs the tick's
command and the tasks' weights into its inputs, calls it, and maps the solution to torques.
For DAQP it returns the least-distance form (H = I), whose factor the assembly computes cheaply.
"""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin

from tvdcm_ocp.control.wbc import assembly as asm
from tvdcm_ocp.control.wbc import problem
from tvdcm_ocp.control.wbc.command import WbcCommand
from tvdcm_ocp.control.wbc.problem import RobotTerms
from tvdcm_ocp.control.wbc.qp import DenseQp, QpSolution, _densify
from tvdcm_ocp.control.wbc.task_set import WbcTasks
from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.robot.model import Robot

LDP_BACKENDS = ("daqp",)  # backends given the least-distance form
# the files the kernels' graphs are built from (assembly.py and the tvdcm_ocp modules it imports):
# a cached library is found by their digest, so an edit to any of them must change the key
GENERATOR_SOURCES = (asm.__file__, problem.__file__)
_KERNELS: dict = {}  # assembly and product Functions per robot structure and codegen options (by value)


def _kernels(terms: RobotTerms, model, nu: int, ldp: bool, options):
    """(assembly, build info, rows product) compiled once per process for this structure. The
    libraries are found by what the graphs are made of (sizes, supports, sole corners, the mass
    matrix pattern, the source of GENERATOR_SOURCES): building the graphs and printing them as C to find
    them cost 0.5 s a process, loading them a few ms."""
    from tvdcm_ocp.codegen.build import compile_keyed
    from tvdcm_ocp.codegen.cache import sources_digest

    supports = tuple(tuple(asm.supporting_dofs(model, fid)) for fid in terms.frame_ids)
    pattern = asm.mass_matrix_pattern(model)
    rows, cols = (list(map(int, v)) for v in pattern.get_triplet())
    parts = {"nv": terms.nv, "nu": nu, "supports": supports, "corners": terms.corners_local.tolist(),
             "mass_matrix_pattern": [rows, cols], "ldp": ldp, "generator": sources_digest(GENERATOR_SOURCES)}
    key = (json.dumps(parts, sort_keys=True), options)
    if key not in _KERNELS:
        name = "wbc_assembly_ldp" if ldp else "wbc_assembly"
        compiled, info = compile_keyed(name, parts, lambda: asm.assembly_function(
            terms.nv, nu, [list(s) for s in supports], terms.corners_local, pattern, ldp=ldp), options)
        a_pattern = compiled.sparsity_out("A")
        # the feasibility check's product A x also gives the torques (least-distance: and the QP's x)
        order = asm.elimination_order(terms.nv, terms.nv + terms.nf) if ldp else None
        product_parts = {"of": info.key or name, "nu": nu, "ldp": ldp, "generator": parts["generator"]}
        product, _ = compile_keyed("wbc_rows", product_parts, lambda: asm.product_function(
            a_pattern, nu, compiled.sparsity_out(0), order) if ldp else asm.product_function(a_pattern, nu), options)
        _KERNELS[key] = (compiled, info, product)
    return _KERNELS[key]


class CompiledAssembly:
    """Owns the assembly's input and output buffers; :meth:`load` fills the solver's inputs."""

    def __init__(self, tasks: WbcTasks, terms: RobotTerms, robot: Robot, backend: str, codegen=None):
        import casadi as ca

        from tvdcm_ocp.codegen.options import CodegenOptions

        # straight-line code: -O1 runs as fast as -O2 here and compiles in half the time
        options = codegen if codegen is not None else CodegenOptions(flags=("-O1", "-fPIC", "-shared"))
        self.tasks, self.terms, self.robot = tasks, terms, robot
        nx, nu = terms.nv + terms.nf, robot.nu
        # DAQP factors a general H itself, in dense loops (~3/4 of its time here); given the
        # least-distance form (H = I, found diagonal) it skips that: the factor comes from the
        # assembly, where H's structure makes it cheap. Other backends get the QP as it is.
        self.ldp = backend in LDP_BACKENDS
        compiled, self.info, rows = _kernels(terms, robot.model, nu, self.ldp, options)
        self._b, self._tau, self._x = np.zeros(nu), np.zeros(nu), np.zeros(nx)
        self._L = np.zeros(compiled.nnz_out(0) if self.ldp else 0)
        self._order = asm.elimination_order(terms.nv, nx) if self.ldp else None
        h_pattern = ca.Sparsity.diag(nx) if self.ldp else compiled.sparsity_out("H")
        self.qp = qp = DenseQp(nx, WbcTasks.rows(nu), backend, h_pattern=h_pattern,
                               a_pattern=compiled.sparsity_out("A"), rows_function=rows,
                               rows_extra={"b": self._b, "tau": self._tau, "L": self._L, "x_qp": self._x})
        if self.ldp:
            qp.h[:] = 1.0  # the identity, for every tick
        self._cmd, self._par = np.zeros(asm.N_CMD), np.zeros(len(asm.PARAMS))
        self._qref = tasks.posture.reference.copy()
        self._damping, self._effort, self._checksum = np.zeros(nu), np.zeros(nu), np.zeros(1)
        self._qlo, self._qhi = np.zeros(nu), np.zeros(nu)
        self._call = asm.BufferCall(compiled, {
            "M": terms.M, "h": terms.h, "v": terms.v, "qj": terms.q[7:], "qref": self._qref, "J": terms.J,
            "drift": terms.drift, "foot_R": terms.foot_R, "foot_p": terms.foot_p, "com": terms.com, "hg": terms.hg,
            "cmd": self._cmd, "par": self._par, "damping": self._damping, "effort": self._effort,
            "qlo": self._qlo, "qhi": self._qhi},
            {"L" if self.ldp else "H": self._L if self.ldp else qp.h, "g": qp.g, "A": qp.a, "lba": qp.lba,
             "uba": qp.uba, "b": self._b, "checksum": self._checksum})

    def _parameters(self) -> None:
        """The tasks' weights, gains and limits into the assembly's inputs, read every tick (a few
        dozen floats: cheaper than telling whether one changed)."""
        t = self.tasks
        sl, sr, pe, to, po, fr = t.swing["left"], t.swing["right"], t.pelvis, t.torso, t.posture, t.friction
        self._par[:] = (t.linear_momentum.weight, t.angular_momentum.weight, t.angular_momentum.gain,
                        sl.weight, sl.kp, sl.kd, sr.weight, sr.kp, sr.kd, pe.weight, pe.kp, pe.kd, to.weight, to.kp,
                        to.kd, po.weight, po.kp, po.kd, t.regularization.acceleration_weight,
                        t.regularization.force_weight, t.contacts.kd, fr.mu, fr.min_normal_force,
                        fr.max_normal_force, self.robot.mass * GRAVITY, t.joint_ranges.horizon,
                        t.joint_ranges.max_deceleration)
        self._qlo[:], self._qhi[:] = t.joint_ranges.inner_limits()
        self._effort[:] = t.torque_limits.limit
        self._damping[:] = t.torque_limits.damping

    def _command(self, command: WbcCommand) -> None:
        """The tick's command into the assembly's command vector (layout: ``assembly.CMD_*``)."""
        terms, c, t = self.terms, self._cmd, self.tasks
        c[0:3] = command.linear_momentum_rate
        for k, name, target in ((3, "pelvis", command.pelvis_rotation), (6, "torso", command.torso_rotation)):
            R = terms.frame[name][0].rotation
            # a level target (None) is the identity: its error rotation is R^T, no product
            c[k:k + 3] = pin.log3(R.T if target is None else np.asarray(target, dtype=float) @ R.T)
        k = asm.CMD_FRAME_VA
        for a in (t.pelvis.target_velocity, t.pelvis.target_acceleration, t.torso.target_velocity,
                  t.torso.target_acceleration):
            c[k:k + 3] = a[3:]
            k += 3
        for i, side in enumerate(("left", "right")):
            k = asm.CMD_FOOT + 18 * i
            c[k:k + 18] = 0.0
            if command.stance[i]:
                continue
            foot = terms.foot_pose[i]
            if side in command.foot_targets:
                pose, vel, acc = command.foot_targets[side]
                c[k:k + 3] = pose.translation - foot.translation
                c[k + 3:k + 6] = pin.log3(pose.rotation @ foot.rotation.T)
                c[k + 6:k + 12] = vel
                c[k + 12:k + 18] = acc
            else:  # no target given: hold the foot where it is
                c[k + 3:k + 6] = pin.log3(foot.rotation @ foot.rotation.T)
        c[asm.CMD_STANCE:asm.CMD_STANCE + 2] = [1.0 if s else 0.0 for s in command.stance]
        c[asm.CMD_LIMIT:asm.CMD_LIMIT + 2] = command.normal_force_limit

    def load(self, command: WbcCommand) -> bool:
        """Write the QP of the current terms and command into the solver's inputs; whether its
        data is finite (one checksum over every entry, computed by the assembly)."""
        self._parameters()
        if command.posture is not None:
            self.tasks.posture.reference = np.asarray(command.posture, dtype=float)
        self._qref[:] = self.tasks.posture.reference
        self._command(command)
        self._call()
        return bool(np.isfinite(self._checksum[0]))

    def solve(self) -> QpSolution:
        return self.qp.solve()

    def torques(self, sol: QpSolution) -> tuple[np.ndarray, QpSolution]:
        """(tau (nu,) [N m], the solution in x = [a; f]): the torque rows of A x plus b, from the
        feasibility check's product (done for sol.x); least-distance: x mapped back too."""
        if sol.rows is None:
            self.qp.rows(sol.x)
        if self.ldp:
            sol = QpSolution(self._x.copy(), sol.lam_a, sol.success, sol.status, sol.solve_time)
        return self._tau.copy(), sol

    def build(self, command: WbcCommand):
        """(H, g, A, lba, uba) as dense copies (read back from the solver's inputs; least-distance
        form mapped back: H = L L^T, g = L v, A = M L^T in the original variable order)."""
        self.load(command)
        qp = self.qp
        H, g, A = qp.dense_h(), qp.g.copy(), qp.dense_a()
        if self.ldp:
            L, order = _densify(self._L, self._call.function.sparsity_out(0)), self._order
            H, g, A = np.empty_like(H), np.empty_like(g), np.empty_like(A)
            H[np.ix_(order, order)] = L @ L.T
            g[order] = L @ qp.g
            A[:, order] = qp.dense_a() @ L.T
        return H, g, A, qp.lba.copy(), qp.uba.copy()
