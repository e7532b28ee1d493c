"""The whole-body controller: build the QP from Pinocchio terms, solve it, fall back safely.

Build, then solve: the QP (H, g, A, lba, uba) is assembled from the tasks and constraints of
:class:`~tvdcm_ocp.control.wbc.task_set.WbcTasks`; :meth:`WholeBodyController.step` solves it and
returns torques that are always finite and within the effort limits (the fallback is reported in
:class:`WbcOutput`).

Two assemblies give the same QP (to rounding, tested to 1e-12), chosen once when the controller is
built: ``"compiled"`` (the default, :class:`~tvdcm_ocp.control.wbc.compiled_assembly.CompiledAssembly`),
one generated CasADi function writing the solver's input buffers in place, and ``"numpy"``
(:class:`~tvdcm_ocp.control.wbc.numpy_assembly.NumpyAssembly`), the task and constraint objects
summed in numpy: the readable definition, and the baseline.
"""

from __future__ import annotations

import time

import numpy as np

from tvdcm_ocp.control.wbc.command import WbcCommand, WbcConfig, WbcOutput
from tvdcm_ocp.control.wbc.compiled_assembly import LDP_BACKENDS, CompiledAssembly
from tvdcm_ocp.control.wbc.numpy_assembly import NumpyAssembly
from tvdcm_ocp.control.wbc.problem import N_CORNERS, RobotTerms
from tvdcm_ocp.control.wbc.task_set import WbcTasks
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.robot.model import Robot

ASSEMBLIES = ("compiled", "numpy")


class WholeBodyController:
    """Momentum-based whole-body QP over x = [a (nv); f (24)] for the robot (24: 4 sole corners x 3
    force components x 2 feet).

    assembly: ``"compiled"`` (default) or ``"numpy"`` (the reference path, see the module doc);
    codegen: how the compiled assembly is evaluated (:class:`~tvdcm_ocp.codegen.options.CodegenOptions`,
    default: compiled C, cached on disk; CasADi's VM without a C compiler).
    The tasks and constraints are :attr:`tasks`; their weights may be changed between ticks.
    """

    LDP_BACKENDS = LDP_BACKENDS

    def __init__(self, robot: Robot, config: WbcConfig | None = None, assembly: str = "compiled",
                 codegen=None):
        if assembly not in ASSEMBLIES:
            raise ConfigError("wbc.assembly", f"must be one of {', '.join(ASSEMBLIES)}; got {assembly!r}")
        self.robot = robot
        self.config = config = config or WbcConfig()
        self.terms = RobotTerms(robot)
        self.nx = self.terms.nv + self.terms.nf
        self.tasks = WbcTasks.of(robot, config)
        self.m = WbcTasks.rows(robot.nu)
        self.assembly = assembly
        self.reference = NumpyAssembly(self.tasks, self.terms, robot.nu, config.backend)
        self.assembler = self.reference if assembly == "numpy" else \
            CompiledAssembly(self.tasks, self.terms, robot, config.backend, codegen)
        self.qp = self.assembler.qp
        self.last_tau: np.ndarray | None = None
        self.ticks_since_success = 10**9
        self.n_fallbacks = 0
        self._finite_state = False
        self._time_terms = 0.0

    # the tasks and constraints, by name
    dynamics = property(lambda self: self.tasks.dynamics)
    contacts = property(lambda self: self.tasks.contacts)
    friction = property(lambda self: self.tasks.friction)
    joint_ranges = property(lambda self: self.tasks.joint_ranges)
    torque_limits = property(lambda self: self.tasks.torque_limits)
    linear_momentum = property(lambda self: self.tasks.linear_momentum)
    angular_momentum = property(lambda self: self.tasks.angular_momentum)
    swing = property(lambda self: self.tasks.swing)
    pelvis = property(lambda self: self.tasks.pelvis)
    torso = property(lambda self: self.tasks.torso)
    posture = property(lambda self: self.tasks.posture)
    regularization = property(lambda self: self.tasks.regularization)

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

    def build(self, command: WbcCommand):
        """(H, g, A, lba, uba) of the QP for the current terms and command, dense copies."""
        return self.assembler.build(command)

    def build_numpy(self, command: WbcCommand):
        """(H, g, A, lba, uba) summed from the task and constraint objects in numpy: the reference
        definition of the QP, whichever assembly the controller runs."""
        return self.reference.build(command)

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
        finite = self.assembler.load(command)
        t2 = time.perf_counter()
        if not finite:
            return self._fallback("non-finite QP data", t_terms, t2 - t1, 0.0)
        sol = self.assembler.solve()
        t3 = time.perf_counter()
        if not sol.success:
            return self._fallback(f"qp failed: {sol.status}", t_terms, t2 - t1, t3 - t2)
        tau, sol = self.assembler.torques(sol)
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
