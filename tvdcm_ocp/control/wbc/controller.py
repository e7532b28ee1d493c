"""The whole-body controller: build the QP from Pinocchio terms, solve it, fall back safely.

Build, then solve: the QP (H, g, A, lba, uba) is assembled from the tasks and constraints;
:meth:`WholeBodyController.step` solves it and returns torques that are always finite and within
the effort limits (the fallback is reported in :class:`WbcOutput`).

Two assemblies give the same QP (to rounding, tested to 1e-12): ``"compiled"`` (the default), one
generated CasADi function writing the solver's input buffers in place
(:mod:`~tvdcm_ocp.control.wbc.assembly`), and ``"numpy"`` (:meth:`WholeBodyController.build_numpy`),
the task and constraint objects summed in numpy: the readable definition, and the baseline.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from tvdcm_ocp.control.wbc import assembly as asm
from tvdcm_ocp.control.wbc.constraints import FloatingBaseDynamics, FrictionPyramids, StanceFeetFixed, TorqueLimits
from tvdcm_ocp.control.wbc.problem import N_CORNERS, RobotTerms
from tvdcm_ocp.control.wbc.qp import BACKENDS, DenseQp, QpSolution
from tvdcm_ocp.control.reference import _IDENTITY
from tvdcm_ocp.control.wbc.tasks import (AngularMomentumTask, FrameTask, LinearMomentumTask, PostureTask,
                                         RegularizationTask)
from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.robot.model import Robot

ASSEMBLIES = ("compiled", "numpy")
_KERNELS: dict = {}  # compiled assembly and product Functions, per robot structure and codegen options


@dataclass(frozen=True)
class WbcConfig:
    """Weights and gains of the whole-body QP (weights are relative; gains in 1/s^2 and 1/s)."""

    backend: str = "daqp"
    friction: float = 0.7
    w_linear_momentum: float = 1.0
    w_angular_momentum: float = 0.05
    k_angular_momentum: float = 5.0
    w_swing_foot: float = 100.0
    kp_swing_foot: float = 400.0
    kd_swing_foot: float = 40.0
    w_pelvis: float = 50.0
    w_torso: float = 20.0
    kp_orientation: float = 100.0
    kd_orientation: float = 20.0
    w_posture: float = 1.0
    kp_posture: float = 50.0
    kd_posture: float = 14.0
    w_acceleration: float = 1e-4
    w_force: float = 1e-4
    contact_kd: float = 10.0
    min_normal_force: float = 1.0
    fallback_hold_ticks: int = 50  # reuse the last good torques this long, then hold the posture

    def __post_init__(self):
        if self.backend not in BACKENDS:
            raise ConfigError("wbc.backend", f"must be one of {', '.join(BACKENDS)}; got {self.backend!r}")
        for name, value in self.__dict__.items():
            if name == "backend":
                continue
            if not np.isfinite(value) or value < 0:
                raise ConfigError(f"wbc.{name}", f"must be a non-negative finite number, got {value}")
        if self.friction <= 0:
            raise ConfigError("wbc.friction", f"must be positive, got {self.friction}")
        if self.w_force <= 0 or self.w_acceleration <= 0:
            raise ConfigError("wbc.w_force", "regularization weights must be positive")


@dataclass
class WbcCommand:
    """What the balance/walking layer asks for in one tick.

    linear_momentum_rate: l_dot_d (3,) [N] (e.g. from :class:`DcmController`)
    stance: (left, right) feet in contact
    foot_targets: per swing foot, (pose SE3, velocity (6,), acceleration (6,)), world-aligned;
        a swing foot without a target holds its current pose
    pelvis_rotation, torso_rotation: (3, 3) desired world orientations
    posture: (nu,) joint reference [rad] or None for the robot's standing posture
    normal_force_limit: (left, right) bound on each foot's total normal force [N]; ramp it to zero
        before lift-off and up after touch-down
    """

    linear_momentum_rate: np.ndarray
    stance: tuple[bool, bool] = (True, True)
    foot_targets: dict = field(default_factory=dict)
    pelvis_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    torso_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    posture: np.ndarray | None = None
    normal_force_limit: tuple[float, float] = (np.inf, np.inf)


@dataclass(frozen=True)
class WbcOutput:
    """tau (nu,) [N m] always finite and within limits; forces (2, 4, 3) commanded corner forces [N];
    qdd (nv,) planned accelerations; success of the QP, status string, fallback flag;
    timings [s]: terms (Pinocchio), build (matrix assembly), qp (solver call)."""

    tau: np.ndarray
    forces: np.ndarray
    qdd: np.ndarray
    success: bool
    status: str
    fallback: bool
    time_terms: float
    time_build: float
    time_qp: float


class WholeBodyController:
    """Momentum-based whole-body QP over x = [a (nv); f (24)] for the robot (24: 4 sole corners x 3 force components x 2 feet).

    assembly: ``"compiled"`` (default) or ``"numpy"`` (the reference path, see the module doc);
    codegen: how the compiled assembly is evaluated (:class:`~tvdcm_ocp.codegen.options.CodegenOptions`,
    default: compiled C, cached on disk; CasADi's VM without a C compiler).
    """

    LDP_BACKENDS = ("daqp",)  # backends given the least-distance form by the compiled assembly

    def __init__(self, robot: Robot, config: WbcConfig | None = None, assembly: str = "compiled",
                 codegen=None):
        self.robot = robot
        self.config = config = config or WbcConfig()
        self.terms = RobotTerms(robot)
        nv, nf = self.terms.nv, self.terms.nf
        self.nx = nv + nf
        self.dynamics = FloatingBaseDynamics()
        self.contacts = StanceFeetFixed(kd=config.contact_kd)
        self.friction = FrictionPyramids(config.friction, config.min_normal_force)
        self.torque_limits = TorqueLimits(robot.effort_limit, robot.damping)
        self.linear_momentum = LinearMomentumTask(config.w_linear_momentum)
        self.angular_momentum = AngularMomentumTask(config.w_angular_momentum, config.k_angular_momentum)
        self.swing = {side: FrameTask(f"{side}_foot", config.w_swing_foot, config.kp_swing_foot,
                                      config.kd_swing_foot) for side in ("left", "right")}
        self.pelvis = FrameTask("pelvis", config.w_pelvis, config.kp_orientation, config.kd_orientation,
                                orientation_only=True)
        self.torso = FrameTask("torso", config.w_torso, config.kp_orientation, config.kd_orientation,
                               orientation_only=True)
        self.posture = PostureTask(config.w_posture, config.kp_posture, config.kd_posture,
                                   robot.q_standing[7:].copy())
        self.regularization = RegularizationTask(config.w_acceleration, config.w_force)
        self.m = 6 + 12 + FrictionPyramids.rows() + robot.nu
        if assembly not in ASSEMBLIES:
            raise ConfigError("wbc.assembly", f"must be one of {', '.join(ASSEMBLIES)}; got {assembly!r}")
        self.assembly = assembly
        if assembly == "numpy":
            self.qp = DenseQp(self.nx, self.m, config.backend)
        else:
            self._setup_compiled(codegen)
        self.last_tau: np.ndarray | None = None
        self.ticks_since_success = 10**9
        self.n_fallbacks = 0
        self._finite_state = False
        self._time_terms = 0.0

    @property
    def state_is_finite(self) -> bool:
        """Whether the state of the last :meth:`update` was finite (terms are valid)."""
        return self._finite_state

    @property
    def com(self) -> np.ndarray:
        """(3,) CoM of the last update [m] (a copy)."""
        return self.terms.com.copy()

    @property
    def com_velocity(self) -> np.ndarray:
        """(3,) CoM velocity of the last update (linear centroidal momentum / m) [m/s]."""
        return self.terms.hg[:3] / self.robot.mass

    # -- compiled assembly -------------------------------------------------------------------
    def _setup_compiled(self, codegen) -> None:
        import casadi as ca

        from tvdcm_ocp.codegen.build import compile_function
        from tvdcm_ocp.codegen.options import CodegenOptions

        # straight-line code: -O1 runs as fast as -O2 here and compiles in half the time
        options = codegen if codegen is not None else CodegenOptions(flags=("-O1", "-fPIC", "-shared"))
        terms, model, nx, nu = self.terms, self.robot.model, self.nx, self.robot.nu
        supports = tuple(tuple(asm.supporting_dofs(model, fid)) for fid in terms.frame_ids)
        # DAQP factors a general H itself, in dense loops (~3/4 of its time here); given the
        # least-distance form (H = I, found diagonal) it skips that: the factor comes from the
        # assembly, where H's structure makes it cheap. Other backends get the QP as it is.
        self.ldp = self.config.backend in self.LDP_BACKENDS
        pattern = asm.mass_matrix_pattern(model)
        key = (terms.nv, nu, supports, terms.corners_local.tobytes(), tuple(pattern.get_triplet()[0]),
               tuple(pattern.get_triplet()[1]), self.ldp, options)
        if key not in _KERNELS:  # the graphs and the cache lookup cost ~1 s: once per process
            function = asm.assembly_function(terms.nv, nu, [list(s) for s in supports], terms.corners_local,
                                             pattern, ldp=self.ldp)
            compiled, info = compile_function(function, options)
            a_pattern = function.sparsity_out("A")
            order = asm.elimination_order(terms.nv, nx)
            # the feasibility check's product A x also gives the torques (least-distance: and the QP's x)
            product = asm.product_function(a_pattern, nu, function.sparsity_out(0), order) if self.ldp \
                else asm.product_function(a_pattern, nu)
            _KERNELS[key] = (compiled, info, compile_function(product, options)[0])
        compiled, self.assembly_info, rows = _KERNELS[key]
        a_pattern = compiled.sparsity_out("A")
        self._b, self._tau, self._x = np.zeros(nu), np.zeros(nu), np.zeros(nx)
        self._L = np.zeros(compiled.nnz_out(0) if self.ldp else 0)
        if self.ldp:
            h_pattern = ca.Sparsity.diag(nx)
            self._order = asm.elimination_order(terms.nv, nx)
        else:
            h_pattern = compiled.sparsity_out("H")
        self.qp = DenseQp(nx, self.m, self.config.backend, h_pattern=h_pattern, a_pattern=a_pattern,
                          rows_function=rows, rows_extra={"b": self._b, "tau": self._tau, "L": self._L,
                                                          "x_qp": self._x})
        if self.ldp:
            self.qp.h[:] = 1.0  # the identity, for every tick
        self._cmd = np.zeros(asm.N_CMD)
        self._par = np.zeros(len(asm.PARAMS))
        self._par_key = None
        self._qref = self.posture.reference.copy()
        self._limits = (None, None)
        self._frame_va = (None,) * 4
        self._damping = np.zeros(self.robot.nu)
        self._effort = np.zeros(self.robot.nu)
        self._checksum = np.zeros(1)
        qp = self.qp
        self._assemble = asm.BufferCall(compiled, {
            "M": terms.M, "h": terms.h, "v": terms.v, "qj": terms.q[7:], "qref": self._qref, "J": terms.J,
            "drift": terms.drift, "foot_R": terms.foot_R, "foot_p": terms.foot_p, "com": terms.com, "hg": terms.hg,
            "cmd": self._cmd, "par": self._par, "damping": self._damping, "effort": self._effort},
            {"L" if self.ldp else "H": self._L if self.ldp else qp.h, "g": qp.g, "A": qp.a, "lba": qp.lba,
             "uba": qp.uba, "b": self._b, "checksum": self._checksum})

    def _parameters(self) -> None:
        """Copy the weights, gains and limits into the assembly's inputs when they changed."""
        sl, sr, pe, to, po = self.swing["left"], self.swing["right"], self.pelvis, self.torso, self.posture
        fr = self.friction
        key = (self.linear_momentum.weight, self.angular_momentum.weight, self.angular_momentum.gain,
               sl.weight, sl.kp, sl.kd, sr.weight, sr.kp, sr.kd, pe.weight, pe.kp, pe.kd, to.weight, to.kp, to.kd,
               po.weight, po.kp, po.kd, self.regularization.acceleration_weight, self.regularization.force_weight,
               self.contacts.kd, fr.mu, fr.min_normal_force, fr.max_normal_force, self.robot.mass * GRAVITY)
        if key != self._par_key:
            self._par[:] = key
            self._par_key = key
        limits = (self.torque_limits.limit, self.torque_limits.damping)
        if limits[0] is not self._limits[0] or limits[1] is not self._limits[1]:
            self._effort[:] = limits[0]
            self._damping[:] = limits[1]
            self._limits = limits

    def _assemble_in_place(self, command: WbcCommand) -> None:
        """Write the QP of the current terms and command into the solver's inputs.

        Scalar weights, gains and limits are read from the task and constraint objects every tick;
        array-valued ones (the effort limits and damping, the pelvis and torso target velocity and
        acceleration) when the object holds a new array: assign a new array to change them."""
        terms, c = self.terms, self._cmd
        self._parameters()
        if command.posture is not None:
            self.posture.reference = np.asarray(command.posture, dtype=float)
        self._qref[:] = self.posture.reference
        c[0:3] = command.linear_momentum_rate
        for k, name, target in ((3, "pelvis", command.pelvis_rotation), (6, "torso", command.torso_rotation)):
            R = terms.frame[name][0].rotation
            # I @ R^T is R^T to the bit: skip the product for the default (identity) orientation
            c[k:k + 3] = pin.log3(R.T if target is _IDENTITY else np.asarray(target, dtype=float) @ R.T)
        frame_va = (self.pelvis.target_velocity, self.pelvis.target_acceleration, self.torso.target_velocity,
                    self.torso.target_acceleration)
        if any(a is not b for a, b in zip(frame_va, self._frame_va)):  # the arrays of these tasks were replaced
            k = asm.CMD_FRAME_VA
            for a in frame_va:
                c[k:k + 3] = a[3:]
                k += 3
            self._frame_va = frame_va
        stance = command.stance
        for i, side in enumerate(("left", "right")):
            k = asm.CMD_FOOT + 18 * i
            if stance[i]:
                c[k:k + 18] = 0.0
                continue
            if side in command.foot_targets:
                pose, vel, acc = command.foot_targets[side]
                foot = terms.foot_pose[i]
                c[k:k + 3] = pose.translation - foot.translation
                c[k + 3:k + 6] = pin.log3(pose.rotation @ foot.rotation.T)
                c[k + 6:k + 12] = vel
                c[k + 12:k + 18] = acc
            else:  # no target given: hold the foot where it is
                c[k:k + 18] = 0.0
                c[k + 3:k + 6] = pin.log3(terms.foot_pose[i].rotation @ terms.foot_pose[i].rotation.T)
        c[asm.CMD_STANCE] = 1.0 if stance[0] else 0.0
        c[asm.CMD_STANCE + 1] = 1.0 if stance[1] else 0.0
        c[asm.CMD_LIMIT] = command.normal_force_limit[0]
        c[asm.CMD_LIMIT + 1] = command.normal_force_limit[1]
        self._assemble()

    # -- build -------------------------------------------------------------------------------
    def build(self, command: WbcCommand):
        """(H, g, A, lba, uba) of the QP for the current terms and command, dense copies (the
        compiled assembly writes them into the solver's inputs; this reads them back)."""
        if self.assembly == "numpy":
            return self.build_numpy(command)
        self._assemble_in_place(command)
        qp = self.qp
        H, g, A = qp.dense_h(), qp.g.copy(), qp.dense_a()
        if self.ldp:  # back from the least-distance form: H_o = L L^T, g_o = L v, A_o = M L^T
            from tvdcm_ocp.control.wbc.qp import _densify

            L, order = _densify(self._L, self._ldp_pattern()), self._order
            H, g, A = np.empty_like(H), np.empty_like(g), np.empty_like(A)
            H[np.ix_(order, order)] = L @ L.T
            g[order] = L @ qp.g
            A[:, order] = qp.dense_a() @ L.T
        return H, g, A, qp.lba.copy(), qp.uba.copy()

    def _ldp_pattern(self):
        return self._assemble.function.sparsity_out(0)

    def build_numpy(self, command: WbcCommand):
        """(H, g, A, lba, uba) summed from the task and constraint objects in numpy (the reference
        definition of the QP; also sets the torque map tau = G x + b used by the numpy path)."""
        terms = self.terms
        JcT = terms.contact_jacobian_transpose()
        self.linear_momentum.target = np.asarray(command.linear_momentum_rate, dtype=float)
        self.pelvis.target.rotation = np.asarray(command.pelvis_rotation, dtype=float)
        self.torso.target.rotation = np.asarray(command.torso_rotation, dtype=float)
        if command.posture is not None:
            self.posture.reference = np.asarray(command.posture, dtype=float)
        # Stacked least squares: tasks on the same block are summed as one J^T W J product;
        # the Hessians of the momentum-rate, posture and regularization tasks are constant.
        stacked = [self.pelvis, self.torso]
        for i, side in enumerate(("left", "right")):
            if not command.stance[i]:
                task = self.swing[side]
                if side in command.foot_targets:
                    pose, vel, acc = command.foot_targets[side]
                else:  # no target given: hold the foot where it is
                    pose, vel, acc = terms.foot_pose[i], np.zeros(6), np.zeros(6)
                task.target, task.target_velocity, task.target_acceleration = pose, vel, acc
                stacked.append(task)
        nv = terms.nv
        H = self._constant_hessian(terms).copy()
        g = self.linear_momentum.objective(terms).c  # (nf,) on the force block
        g = np.concatenate([self.posture_gradient(terms), g])
        Js, rs = [], []
        for task in stacked:
            J, r = task.residual(terms)
            w = np.sqrt(task.weight)
            Js.append(w * J)
            rs.append(w * r)
        J = np.vstack(Js)
        r = np.concatenate(rs)
        H[:nv, :nv] += J.T @ J
        g[:nv] -= J.T @ r
        am = self.angular_momentum.objective(terms)
        am.add_to(H, g)
        self._torque_map = self.torque_limits.torque_map(terms, JcT)
        cons = [self.dynamics.constraint(terms, JcT), self.contacts.constraint(terms, command.stance),
                self.friction.constraint(terms, command.stance, command.normal_force_limit),
                self.torque_limits.constraint(terms, JcT, self._torque_map)]
        A = np.vstack([c.G for c in cons])
        lba = np.concatenate([c.lower for c in cons])
        uba = np.concatenate([c.upper for c in cons])
        return H, g, A, lba, uba

    def _constant_hessian(self, terms) -> np.ndarray:
        """Sum of the state-independent Hessians (linear momentum, posture, regularization)."""
        key = (self.linear_momentum.weight, self.posture.weight, self.regularization.acceleration_weight,
               self.regularization.force_weight)
        if getattr(self, "_H_key", None) != key:
            H, g = self.regularization.objective(terms).full(self.nx)
            for task in (self.linear_momentum, self.posture):
                task.objective(terms).add_to(H, g)
            self._H_const, self._H_key = H, key
        return self._H_const

    def posture_gradient(self, terms) -> np.ndarray:
        """(nv,) gradient of the posture task on the acceleration block."""
        g = np.zeros(terms.nv)
        g[6:] = -self.posture.weight * self.posture.target_acceleration(terms)  # Hessian is constant
        return g

    # -- solve -------------------------------------------------------------------------------
    def _fallback(self, status: str, t_terms: float, t_build: float, t_qp: float) -> WbcOutput:
        self.n_fallbacks += 1
        self.ticks_since_success += 1
        if self.last_tau is not None and self.ticks_since_success <= self.config.fallback_hold_ticks:
            tau = self.last_tau.copy()
        else:
            tau = self._posture_hold()
        tau = np.clip(np.nan_to_num(tau, nan=0.0, posinf=0.0, neginf=0.0),
                      -self.robot.effort_limit, self.robot.effort_limit)
        return WbcOutput(tau, np.zeros((2, N_CORNERS, 3)), np.zeros(self.terms.nv), False, status, True,
                         t_terms, t_build, t_qp)

    def _posture_hold(self) -> np.ndarray:
        """Stiff joint PD to the posture reference (20x / 5x the task gains as N m/rad, N m s/rad):
        keeps a robot in the air or a collapsing one from flailing until the QP recovers."""
        q, v = self.terms.q, self.terms.v
        if not (np.isfinite(q).all() and np.isfinite(v).all()):
            return np.zeros(self.robot.nu)
        c = self.config
        return c.kp_posture * 20.0 * (self.posture.reference - q[7:]) - c.kd_posture * 5.0 * v[6:]

    def update(self, q: np.ndarray, v: np.ndarray) -> bool:
        """Compute this tick's Pinocchio terms from the measured state (q (nq,), v (nv,), Pinocchio
        convention); False (and nothing computed) if the state is not finite."""
        start = time.perf_counter()
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        self._finite_state = bool(np.isfinite(q).all() and np.isfinite(v).all())
        if self._finite_state:
            self.terms.update(q, v)
        else:  # kept for the posture hold; the buffers are bound to the assembly: copy, do not rebind
            self.terms.q[:] = q
            self.terms.v[:] = v
        self._time_terms = time.perf_counter() - start
        return self._finite_state

    def solve(self, command: WbcCommand) -> WbcOutput:
        """Torques for the command, using the terms of the last :meth:`update`."""
        t_terms = self._time_terms
        if not self._finite_state or not np.isfinite(command.linear_momentum_rate).all():
            return self._fallback("non-finite input", t_terms, 0.0, 0.0)
        t1 = time.perf_counter()
        qp = self.qp
        if self.assembly == "numpy":
            H, g, A, lba, uba = self.build_numpy(command)
            finite = np.isfinite(H).all() and np.isfinite(g).all() and np.isfinite(A).all()
        else:
            self._assemble_in_place(command)
            finite = math.isfinite(self._checksum[0])
        t2 = time.perf_counter()
        if not finite:
            return self._fallback("non-finite QP data", t_terms, t2 - t1, 0.0)
        sol = qp.solve(H, g, A, lba, uba) if self.assembly == "numpy" else qp.solve()
        t3 = time.perf_counter()
        if not sol.success:
            return self._fallback(f"qp failed: {sol.status}", t_terms, t2 - t1, t3 - t2)
        if self.assembly == "numpy":
            G, b = self._torque_map
            tau = G @ sol.x + b
        else:  # the torque rows of A x plus b, from the feasibility check's product (done for sol.x)
            if sol.rows is None:
                qp.rows(sol.x)
            tau = self._tau.copy()
            if self.ldp:  # the QP's x from the least-distance solution
                sol = QpSolution(self._x.copy(), sol.lam_a, sol.success, sol.status, sol.solve_time)
        if not np.isfinite(tau).all():
            return self._fallback("non-finite torque", t_terms, t2 - t1, t3 - t2)
        limit = self.robot.effort_limit
        tau = tau.clip(-limit, limit, out=tau)
        self.last_tau = tau
        self.ticks_since_success = 0
        nv = self.terms.nv
        return WbcOutput(tau, sol.x[nv:].reshape(2, N_CORNERS, 3), sol.x[:nv], True, sol.status, False,
                         t_terms, t2 - t1, t3 - t2)

    def step(self, q: np.ndarray, v: np.ndarray, command: WbcCommand) -> WbcOutput:
        """:meth:`update` then :meth:`solve`."""
        self.update(q, v)
        return self.solve(command)
