"""The walking controller: footsteps -> per-tick :class:`~tvdcm_ocp.control.reference.ControlTarget`.

Each tick it (1) advances the :class:`~.gait.GaitStateMachine` on the measured sole forces and
positions, (2) at the start of every double support (a touch-down, or t = 0) plans a preview of
``preview_steps`` footsteps from the *landed* feet with the compiled planner, whose MPC window
(eqs. 18-19) starts from the measured DCM and its velocity, (3) samples the DCM reference of that
plan at the plan clock (or, with ``replan: every_tick``, re-solves the MPC from the measured DCM on
the window that starts now), and (4) adds the swing-foot target and the normal-force bounds that
unload a foot before lift-off and load it after touch-down.

The measured DCM is xi = x + x_dot / omega (eq. 6); its velocity is estimated by eq. 10,
xi_dot = (omega - omega_dot / omega) (xi - r_vrp), with the VRP commanded at the previous tick
(a force-sensor VRP carries the impact spikes of every touch-down into the MPC).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from tvdcm_ocp.codegen import CodegenOptions, CompiledKernel
from tvdcm_ocp.compiled.planner import CompiledPlanner
from tvdcm_ocp.control.dcm_controller import DcmReference
from tvdcm_ocp.control.reference import ControlTarget, Measurement, PlanSampler
from tvdcm_ocp.control.walking.footstep_update import preview
from tvdcm_ocp.control.walking.gait import ContactParams, GaitPhase, GaitStateMachine, Transition
from tvdcm_ocp.control.walking.footstep_update import adjusted_plan
from tvdcm_ocp.control.walking.step_adjustment import (StepAdjuster, StepAdjustment, StepAdjustmentParams,
                                                       points_across, predict_touchdown)
from tvdcm_ocp.control.walking.swing import RetargetedSwing, SwingParams, SwingTrajectory, swept_height
from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import ConfigError, SolverError
from tvdcm_ocp.planning.mpc import plan_with_constrained_mpc, plan_with_mpc, unblended
from tvdcm_ocp.compiled.omega_nlp import solve_omega_nlp  # IPOPT or the compiled solver, by nlp.solver
from tvdcm_ocp.planning.omega_nlp import (OmegaBounds, OmegaNlpParams, height_reference, plan_with_height,
                                          reverse_time_omega)
from tvdcm_ocp.planning.capture import RateIntegral, foot_sensitivity
from tvdcm_ocp.planning.mpc_problem import MpcParams, MpcWindow
from tvdcm_ocp.planning.plan import Plan
from tvdcm_ocp.planning.planner import PlannerParams
from tvdcm_ocp.planning.references_casadi import n_samples
from tvdcm_ocp.planning.riccati import riccati_function
from tvdcm_ocp.planning.support_polygon import phase_rows
from tvdcm_ocp.planning.zmp_qp import ZmpConstraints, ZmpQpParams, ZmpQpResult, solve_zmp_qp
from tvdcm_ocp.references.footsteps import FootPose, FootstepPlan, Side, mean_yaw, pose_of, yaw_matrix
from tvdcm_ocp.references.polynomials import min_jerk
from tvdcm_ocp.references.terrain import Terrain

REPLAN_MODES = ("double_support", "every_tick")
VARIANTS = ("unconstrained", "zmp_polygon", "omega_bounds")
_INACTIVE = 1e-9  # [m] a ZMP this close to the polygon counts as inside: the unconstrained optimum stands


@dataclass(frozen=True)
class ZmpLimit:
    """The ``zmp_polygon`` variant: the MPC window keeps the ZMP (eq. 14) inside the support
    polygon of the preview's contacts, shrunk by ``margin`` [m]. ``step_change_gap`` [m]: a
    horizontal DCM gap to the plan at the end of the window beyond which the solve is flagged:
    no ZMP inside the polygon brings the DCM back, only a different step would."""

    margin: float = 0.0  # pushed mid-swing at 0.3 m/s, 1 cm made the robot fall where 0 did not
    options: ZmpQpParams = ZmpQpParams(backend="daqp")
    step_change_gap: float = 0.01

    def __post_init__(self):
        if not 0.0 <= self.margin <= 0.05:
            raise ConfigError("mpc.margin", f"must lie in [0, 0.05] m, got {self.margin}")
        if not self.step_change_gap > 0.0:
            raise ConfigError("mpc.step_change_gap", f"must be positive, got {self.step_change_gap}")


@dataclass(frozen=True)
class OmegaLimit:
    """The ``omega_bounds`` variant: at every replan whose nominal CoM height breaks omega > rho or
    omega^2 - omega_dot > beta (or is inadmissible, alpha^2 <= 0), the CoM height and omega of the
    preview are re-planned by the NLP of :mod:`tvdcm_ocp.planning.omega_nlp` within ``bounds``."""

    bounds: OmegaBounds = OmegaBounds(rho=2.5, beta=2.0)
    nlp: OmegaNlpParams = OmegaNlpParams()


@dataclass(frozen=True)
class HeightReplan:
    """One NLP re-plan of the CoM height: walk time [s], samples at each bound (rho, beta, dz_min,
    dz_max), largest height change from the nominal quintic [m], NLP solve time [s], IPOPT status."""

    time: float
    active: dict
    max_height_change: float
    solve_time: float
    status: str


@dataclass(frozen=True)
class ConstrainedSolve:
    """One solve of the ZMP-constrained window: walk time [s], horizontal DCM gap to the plan at the
    window's end [m], largest ZMP distance outside the shrunk polygon [m], backend status, wall
    time [s], and whether the unconstrained solution was used instead (the QP failed)."""

    time: float
    dcm_gap_end: float
    max_violation: float
    status: str
    wall_time: float
    fallback: bool = False


@dataclass(frozen=True)
class WalkingParams:
    """planner: the reverse-time planner; mpc: the blending MPC (eqs. 18-19);
    replan: "double_support" (plan + MPC at each touch-down) or "every_tick" (MPC re-solved from
    the measured DCM at every control tick on top of that); variant: "unconstrained" (eqs. 18-19)
    or "zmp_polygon" (the ZMP kept in the support polygon, see :class:`ZmpLimit`) or "omega_bounds"
    (omega > rho, omega^2 - omega_dot > beta, see :class:`OmegaLimit`); preview_steps: footsteps per plan;
    load_fraction: share of a double support over which the landed foot's normal-force bound ramps
    up [-]; full_load: that bound once loaded, in body weights [-]; step_adjustment: moving the next
    footholds and shortening the swing after a push (see :mod:`.step_adjustment`)."""

    planner: PlannerParams
    mpc: MpcParams = MpcParams()
    replan: str = "double_support"
    variant: str = "unconstrained"
    zmp: ZmpLimit = ZmpLimit()
    omega: OmegaLimit = OmegaLimit()
    preview_steps: int = 3
    swing: SwingParams = SwingParams()
    contact: ContactParams = ContactParams()
    load_fraction: float = 0.4
    full_load: float = 1.5
    codegen: CodegenOptions = CodegenOptions()
    step_adjustment: StepAdjustmentParams = StepAdjustmentParams()

    def __post_init__(self):
        if self.replan not in REPLAN_MODES:
            raise ConfigError("walking.replan", f"must be one of {', '.join(REPLAN_MODES)}; got {self.replan!r}")
        if self.variant not in VARIANTS:
            raise ConfigError("mpc.variant", f"must be one of {', '.join(VARIANTS)}; got {self.variant!r}")
        if isinstance(self.preview_steps, bool) or int(self.preview_steps) != self.preview_steps \
                or not 1 <= self.preview_steps <= 10:
            raise ConfigError("walking.preview_steps", f"must be an integer in [1, 10], got {self.preview_steps!r}")
        if not 0.0 < self.load_fraction <= 1.0:
            raise ConfigError("walking.load_fraction", f"must lie in (0, 1], got {self.load_fraction}")
        if not 1.0 <= self.full_load <= 5.0:
            raise ConfigError("walking.full_load", f"must lie in [1, 5] body weights, got {self.full_load}")


@dataclass(frozen=True)
class Replan:
    """One preview plan: walk time [s], first footstep, footsteps planned, wall time [s], the DCM
    the MPC started from and the reverse-time plan's own DCM at that instant (3,) [m]."""

    time: float
    step: int
    n_steps: int
    wall_time: float
    dcm_measured: np.ndarray
    dcm_planned: np.ndarray


@dataclass(frozen=True)
class Landing:
    """A touch-down: footstep, walk time [s], timing (early | on_time | late | forced), the planned
    and the measured (landed) sole pose."""

    step: int
    time: float
    timing: str
    target: FootPose
    landed: FootPose

    @property
    def error(self) -> float:
        """Horizontal landing error [m]."""
        return math.hypot(self.landed.x - self.target.x, self.landed.y - self.target.y)


def _timing(footsteps: FootstepPlan) -> tuple[float, ...]:
    """The phase durations of a footstep plan [s]: with omega, all the foot sensitivity depends on."""
    return tuple(d for s in footsteps.steps for d in (s.ds_duration, s.ss_duration)) + (
        footsteps.final_ds_duration, footsteps.final_hold)


def _same_omega(a: Plan, b: Plan) -> bool:
    """True when two plans have the same omega(t) to the bit (a step adjustment that moves footholds
    but keeps the timing and heights keeps it: what is computed from omega alone carries over)."""
    return a is b or (a.n == b.n and a.dt == b.dt and np.array_equal(a.omega, b.omega)
                      and np.array_equal(a.omega_dot, b.omega_dot))


class WalkingController:
    """``controller(t, measurement) -> ControlTarget`` for a walk over ``footsteps``.

    t is the walk time [s] (0 at the start). The footsteps' initial feet must be where the robot
    stands. Public state for logging: ``gait`` (phases, transitions), ``replans``, ``plan`` (the
    current preview, :class:`Plan`), ``plan_start`` (its t = 0 in walk time [s]).
    """

    def __init__(self, footsteps: FootstepPlan, params: WalkingParams, control_period: float = 0.002,
                 terrain: Terrain | None = None):
        self.footsteps = footsteps
        self.terrain = terrain  # swings clear the terrain under their path (None: only the footholds)
        self.control_period = control_period
        self.params = params
        self.gait = GaitStateMachine(footsteps, params.contact)
        self.replans: list[Replan] = []
        self.landings: list[Landing] = []
        self.plan: Plan | None = None
        self._sampler: PlanSampler | None = None
        self.plan_start = 0.0
        self.swing: SwingTrajectory | None = None
        self._planners: dict[tuple[int, int], CompiledPlanner] = {}
        self._full_load = params.full_load * params.planner.mass * GRAVITY
        self._mpc_kernel = None
        self._mpc_weights = np.array([params.mpc.vrp_weight, params.mpc.input_weight,
                                      params.mpc.terminal_dcm_weight, params.mpc.terminal_dcm_velocity_weight])
        if params.replan == "every_tick":
            self._mpc_kernel = CompiledKernel.build(riccati_function(params.mpc.horizon), params.codegen)
        self.mpc_wall_time: list[float] = []
        self.constrained: list[ConstrainedSolve] = []
        self.height_replans: list[HeightReplan] = []
        self._warm: ZmpQpResult | None = None
        self._rows = None  # polygon rows at every sample of the current plan (zmp_polygon)
        self._true_rows = None  # the same without the margin
        self.mpc_zmp_outside = math.nan  # [m] the every-tick MPC's ZMP at its sample 1 outside the support
        self.constraint_checks = 0  # windows checked against the polygons (zmp_polygon)
        self.nominal = footsteps  # the footsteps as given; self.footsteps follows the adjustments
        self.adjustments: list[StepAdjustment] = []
        self.adjuster = (StepAdjuster(params.step_adjustment, footsteps.sole, params.codegen)
                         if params.step_adjustment.enabled else None)
        self._preview: FootstepPlan | None = None  # the footsteps of the current plan
        self._start_state = None  # (com, xi, xi_dot) the current plan started from
        self._sensitivity = None  # (plan, touch-down sample, preview timing, b) for the step adjustment
        self._rate = None  # (plan, samples, RateIntegral of eq. 10's rate over them)
        self._adjusting = -1  # the footstep whose adjustment has started
        self.refused_ticks = 0  # ticks on which the adjustment found no admissible candidate
        self._refused_steps: set[int] = set()
        # (t, |DCM error| now, |offset at touch-down|, the same by the constant-omega capture point) [s, m]
        self.capture_log: list[tuple[float, float, float, float]] = []
        feet = [footsteps.initial_left, footsteps.initial_right]
        for i in range(len(footsteps.steps) + 1):  # build every kernel the walk needs before it starts
            self._planner_for(preview(footsteps, i, (feet[0], feet[1]), params.preview_steps))
            if i < len(footsteps.steps):
                feet[0 if footsteps.steps[i].side is Side.LEFT else 1] = footsteps.steps[i].pose

    # -- planning -----------------------------------------------------------------------------
    def _planner_for(self, plan: FootstepPlan) -> CompiledPlanner:
        key = (len(plan.steps), n_samples(plan.duration, self.params.planner.dt))
        if key not in self._planners:
            self._planners[key] = CompiledPlanner(key[0], key[1], self.params.mpc, self.params.codegen,
                                                  self.params.planner.com_height_descent)
        return self._planners[key]

    def _omega_now(self, tau: float) -> tuple[float, float]:
        """(omega, omega_dot) of the current plan at plan time tau, nominal before the first plan."""
        if self._sampler is None:
            return math.sqrt(GRAVITY / self.params.planner.com_height), 0.0
        return self._sampler.omega_at(tau)

    def measured_dcm(self, m: Measurement, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """(xi, xi_dot) (3,) from the measured CoM (eq. 6) and the last commanded VRP (eq. 10)."""
        omega, omega_dot = self._omega_now(tau)
        xi = m.com + m.com_velocity / omega
        if not np.isfinite(m.vrp_command).all():
            return xi, np.zeros(3)
        return xi, (omega - omega_dot / omega) * (xi - m.vrp_command)

    def _replan(self, t: float, m: Measurement, tau_old: float) -> None:
        xi, xi_dot = self.measured_dcm(m, tau_old)
        feet = tuple(self.gait.landed)
        steps = preview(self.footsteps, self.gait.step, feet, self.params.preview_steps)
        start = time.perf_counter()
        plan, checked = self._plan_preview(t, steps, m.com, xi, xi_dot)
        wall = time.perf_counter() - start
        # a copy: a view would keep the plan's result buffer from the planner's reuse for the whole walk
        self.replans.append(Replan(t, self.gait.step, len(steps.steps), wall, xi, plan.extra["dcm_rk2"][0].copy()))
        self._start_state = (m.com, xi, xi_dot)
        self._install(plan, steps, t, checked=checked)

    def _plan_preview(self, t: float, steps: FootstepPlan, com0, xi, xi_dot) -> tuple[Plan, bool]:
        """(plan, checked): the preview's plan by the variant, its MPC window starting from (xi,
        xi_dot); checked when it is the compiled planner's, which refuses a non-finite plan or one
        with omega <= 0 or alpha^2 <= 0 itself."""
        plan = self._height_plan(t, steps, com0, xi, xi_dot) if self.params.variant == "omega_bounds" else None
        checked = plan is None
        if plan is None:
            plan = self._planner_for(steps).plan(steps, self.params.planner, com0=com0, dcm0=xi, dcm_dot0=xi_dot)
        if self.params.variant == "zmp_polygon":
            plan, checked = self._constrained_plan(t, plan, steps, xi, xi_dot), False
        return plan, checked

    def _install(self, plan: Plan, steps: FootstepPlan, start: float, diagnostics: bool = True,
                 checked: bool = False) -> None:
        self.plan, self.plan_start, self._preview = plan, start, steps
        self._sampler = PlanSampler(plan.t, plan.dcm, plan.dcm_dot, plan.omega, plan.omega_dot, checked=checked)
        if diagnostics and self.params.replan == "every_tick" and self.params.variant == "unconstrained":
            self._polygon_rows(plan, steps)  # for the diagnostics of the MPC's ZMP (12 ms)

    # -- the omega-bounds variant ----------------------------------------------------------------
    def _height_plan(self, t: float, steps: FootstepPlan, com0, xi, xi_dot) -> Plan | None:
        """The preview planned with the NLP's CoM height where the nominal one breaks the bounds;
        None where it keeps them (the compiled plan is then the optimum, untouched)."""
        p, limit = self.params.planner, self.params.omega
        ref = height_reference(steps, p.dt, p.com_height, p.mass, p.zmp, p.com_height_descent)
        alpha2 = ref.alpha2
        if alpha2.min() > limit.bounds.beta and reverse_time_omega(alpha2, p.dt).min() > limit.bounds.rho:
            return None
        result = solve_omega_nlp(ref, limit.bounds, limit.nlp, self.params.codegen)  # SolverError: cannot go on
        self.height_replans.append(HeightReplan(t, result.active, result.max_height_change, result.solve_time,
                                                result.status))
        rk2 = plan_with_height(steps, result, p)
        com = rk2.com.copy()
        com[0] = com0  # the blend integrates the CoM from the measured one, as the compiled planner does
        plan, _ = plan_with_mpc(rk2.replace(com=com), self.params.mpc, xi, xi_dot)
        return plan

    # -- the ZMP-constrained variant ---------------------------------------------------------
    @staticmethod
    def _rows_of(plan: Plan, steps: FootstepPlan, margin: float) -> tuple[np.ndarray, ...]:
        return (*phase_rows(steps, plan.t, margin), (plan.ecmp - plan.zmp)[:, :2])

    def _polygon_rows(self, plan: Plan, steps: FootstepPlan) -> None:
        """Padded polygon rows (G (K, M, 2), h (K, M)) at every sample of the plan, and its moment
        offset (K, 2) of eq. 14: any window's constraints are then a slice. The unshrunk polygons
        measure how far the MPC's ZMP leaves the support, whatever the variant."""
        margin = self.params.zmp.margin
        self._true_rows = self._rows_of(plan, steps, 0.0)
        self._rows = self._rows_of(plan, steps, margin) if margin > 0 else self._true_rows

    def _window_constraints(self, k: np.ndarray, rows=None) -> ZmpConstraints:
        g, h, moment = self._rows if rows is None else rows
        return ZmpConstraints(g[k[1:]], h[k[1:]], moment[k])

    def _record(self, t: float, result: ZmpQpResult | None, target: np.ndarray, wall: float,
                status: str = "") -> None:
        if result is None:
            self.constrained.append(ConstrainedSolve(t, math.nan, math.nan, status, wall, fallback=True))
            return
        gap = float(np.linalg.norm(result.solution.dcm[-1, :2] - target[:2]))
        self.constrained.append(ConstrainedSolve(t, gap, result.max_violation, result.status, wall))

    def _constrained_plan(self, t: float, plan: Plan, steps: FootstepPlan, xi, xi_dot) -> Plan:
        """The compiled plan, or, where its ZMP leaves the polygons of the preview's feet, its window
        re-solved with the ZMP kept inside. A feasible unconstrained optimum is the constrained one,
        so the QP runs only when a constraint would be active."""
        self._polygon_rows(plan, steps)
        n = self.params.mpc.horizon
        self.constraint_checks += 1
        k = np.arange(n + 1)
        if self._window_constraints(k).violation(plan.zmp[: n + 1, :2]).max() <= _INACTIVE:
            return plan
        start = time.perf_counter()
        rk2 = unblended(plan)
        z = self.params.zmp
        try:
            constrained, result = plan_with_constrained_mpc(rk2, steps, self.params.mpc, xi, xi_dot, z.margin,
                                                            z.options)
        except SolverError as exc:  # keep the unconstrained plan; the record says so
            self._record(t, None, rk2.dcm[n], time.perf_counter() - start, exc.status)
            return plan
        self._record(t, result, rk2.dcm[n], time.perf_counter() - start)
        return constrained

    def _constrained_input(self, t, s, omega, omega_dot, rk2, xi, xi_dot, vrp):
        """(first input (3,), VRP (3, N+1)) of the ZMP-constrained window; None when the unconstrained
        one (VRP ``vrp`` (3, N+1)) is feasible or the QP failed. Polygons and moment offsets: the
        plan's at the nearest samples of the window."""
        p, z = self.plan, self.params.zmp
        k = np.minimum(np.rint(s).astype(int), p.n - 1)
        constraints = self._window_constraints(k)
        self.constraint_checks += 1
        if constraints.violation(vrp[:2].T - constraints.moment_offset).max() <= _INACTIVE:
            self._warm = None
            return None
        start = time.perf_counter()
        window = MpcWindow(omega[0], omega_dot[0], rk2[0].T, rk2[1].T, rk2[2].T, xi, xi_dot, p.dt)
        try:
            result = solve_zmp_qp(window, self.params.mpc, constraints, z.options, self._warm)
        except SolverError as exc:
            self._warm = None
            self._record(t, None, rk2[0][:, -1], time.perf_counter() - start, exc.status)
            return None
        self._warm = result
        self._record(t, result, rk2[0][:, -1], time.perf_counter() - start)
        return result.solution.u[0], result.solution.vrp.T

    # -- step adjustment ---------------------------------------------------------------------
    def _touchdown_sensitivity(self, k: int):
        """b (F,) of the current plan's DCM at sample k to each foot of its preview (cached): a tuple
        of floats from the compiled path, an array from the Python one."""
        p, cached = self.plan, self._sensitivity
        if cached is not None and cached[0] is p and cached[1] == k:  # the same plan: its preview too
            return cached[3]
        timing = _timing(self._preview)
        if cached is None or cached[1] != k or cached[2] != timing or not _same_omega(cached[0], p):
            compiled = self.adjuster.compiled
            if compiled is not None:  # the same numbers in C
                b = compiled.sensitivity(self._preview, p, k, self.params.planner.zmp)
            else:
                b = foot_sensitivity(self._preview, p.t, p.omega, p.omega_dot, p.dt, k, self.params.planner.zmp)
            self._sensitivity = cached = (p, k, timing, b)
        elif cached[0] is not p:  # the same omega and timing: later ticks find this plan by identity
            self._sensitivity = cached = (p, k, timing, cached[3])
        return cached[3]

    def _adjust(self, t: float, m: Measurement, tau: float) -> None:
        """Predict the DCM offset at touch-down; past the trigger, move the next footholds and
        shorten the swing (QP of :mod:`.step_adjustment`), re-plan and retarget the swing."""
        start = time.perf_counter()
        gait, p, plan, sole = self.gait, self.params.step_adjustment, self.plan, self.footsteps.sole
        j = gait.step
        elapsed = gait.phase_time(t)
        ss_now = self.footsteps.steps[j].ss_duration
        if ss_now - elapsed < p.freeze:
            return
        ds = self._preview.steps[0].ds_duration
        touchdown = ds + ss_now  # plan time
        omega_now, _ = self._omega_now(tau)
        side = gait.swing_side
        stance = gait.landed[1 if side is Side.LEFT else 0]
        nominal_ss = self.nominal.steps[j].ss_duration
        upto = min(int((ds + max(ss_now, nominal_ss)) / plan.dt) + 3, plan.n)  # latest touch-down
        if self._rate is None or self._rate[1] != upto or not _same_omega(self._rate[0], plan):
            self._rate = (plan, upto, RateIntegral(plan.t[:upto], plan.omega[:upto], plan.omega_dot[:upto]))
        elif self._rate[0] is not plan:  # the same omega: later ticks find this plan by identity
            self._rate = (plan, upto, self._rate[2])
        rate = self._rate[2]
        (cx, cy, _), (vx, vy, _) = m.com.tolist(), m.com_velocity.tolist()
        values = (tau, ds, ss_now, elapsed, nominal_ss, omega_now, cx, cy, vx, vy, stance.x, stance.y, stance.yaw,
                  sole.heel, sole.toe, sole.width, p.cop_share, p.min_swing, p.min_remaining, p.timings,
                  p.time_weight, plan.dt)
        compiled = self.adjuster.compiled
        if compiled is not None:  # the same numbers as predict_touchdown
            head, candidates = compiled.predict(plan, rate, values)
            error, now, const = head[0:2], head[2:4], head[4:6]
        else:
            (error, now, const), candidates = predict_touchdown(plan.extra["dcm_rk2"], plan.extra["vrp_rk2"], rate,
                                                                values)
        self.capture_log.append((t, math.hypot(*error), math.hypot(*now), math.hypot(*const)))
        if self._adjusting != j and math.hypot(*now) <= p.trigger:
            return
        if points_across(now, stance, side, p.across):
            self._record_adjustment(t, j, now, (), ss_now, math.nan, "", 0, start,
                                    "refused: the DCM heads beyond the stance foot (no crossing): balance only")
            return
        self._adjusting = j
        k = min(int(round(touchdown / plan.dt)), plan.n - 1)
        b = self._touchdown_sensitivity(k)
        n_next = len(self._preview.steps)
        foot2 = self.footsteps.steps[j + 1].pose if n_next > 1 and p.steps == 2 else None
        b2 = float(b[3]) if foot2 is not None else 0.0
        feet = (self.footsteps.steps[j].pose, foot2)
        nominal1 = self.nominal.steps[j].pose
        prior = [feet[0].x - nominal1.x, feet[0].y - nominal1.y, 0.0, 0.0]  # offsets already applied [m]
        if foot2 is not None:
            nominal2 = self.nominal.steps[j + 1].pose
            prior[2:] = [foot2.x - nominal2.x, foot2.y - nominal2.y]
        qp_start = time.perf_counter()
        solve = self.adjuster.solve if compiled is None else self.adjuster.solve_compiled
        best, n_qps, reason = solve(stance, side, feet, prior, (float(b[2]), b2), candidates, self.terrain)
        qp_time = time.perf_counter() - qp_start
        if best is None:
            self._record_adjustment(t, j, now, (), ss_now, math.nan, "", n_qps, start, f"refused: {reason}",
                                    qp_time)
            return
        _, x, residual, duration, surface = best
        if max(abs(x[0]), abs(x[1]), abs(x[2]), abs(x[3]), abs((duration - ss_now) * 10.0)) < p.min_change:
            return
        poses = (pose_of(feet[0].x + x[0], feet[0].y + x[1], surface.height, feet[0].yaw),)
        shift = {side: x[:2]}
        if foot2 is not None:
            poses += (pose_of(foot2.x + x[2], foot2.y + x[3], foot2.z, foot2.yaw),)
            shift[side.other] = x[2:]
        try:
            if compiled is not None:  # the same plans, their numbers and checks in C
                footsteps, steps = compiled.adjusted(self.footsteps, j, poses, duration, shift, self.terrain,
                                                     tuple(gait.landed), self.params.preview_steps,
                                                     self._preview.duration)
            else:
                footsteps = adjusted_plan(self.footsteps, j, poses, duration, shift, self.terrain)
                steps = preview(footsteps, j, tuple(gait.landed), self.params.preview_steps, self._preview.duration)
        except ConfigError as exc:  # soles that would overlap, a hold that would go negative
            self._record_adjustment(t, j, now, poses, duration, residual, surface.name, n_qps, start,
                                    f"refused: {exc.reason}", qp_time)
            return
        self.footsteps = gait.footsteps = footsteps
        now_swing = self.swing(elapsed)
        floor = -math.inf
        if self.terrain is not None:  # the swing foot clears what lies ahead of it
            floor = swept_height(self.terrain, FootPose(*now_swing.position, now_swing.yaw), poses[0], sole)
        self.swing = RetargetedSwing(now_swing, elapsed, poses[0], duration, self.params.swing,
                                     max(floor, self.swing.floor))
        # the polygon diagnostics keep the touch-down's rows: the stance sole, which is what they measure, stays
        replan_start = time.perf_counter()
        plan, checked = self._plan_preview(self.plan_start, steps, *self._start_state)
        self._install(plan, steps, self.plan_start, diagnostics=False, checked=checked)
        self._record_adjustment(t, j, now, poses, duration, residual, surface.name, n_qps, start, "adjusted",
                                qp_time, time.perf_counter() - replan_start)

    def _record_adjustment(self, t, j, offset, poses, duration, residual, surface, n_qps, start, status,
                           qp_time=0.0, replan_time=0.0):
        if status.startswith("refused"):
            self.refused_ticks += 1
            if j in self._refused_steps:
                return  # the first refusal of a step is recorded, the rest counted
            self._refused_steps.add(j)
        self.adjustments.append(StepAdjustment(t, j, np.asarray(offset, dtype=float), poses, duration, residual,
                                               surface, n_qps, time.perf_counter() - start, status,
                                               qp_time, replan_time))

    # -- the DCM reference --------------------------------------------------------------------
    def _mpc_now(self, tau: float, m: Measurement, dt_tick: float) -> DcmReference:
        """Eq. 19 re-solved on the window starting at plan time tau from the measured DCM; the
        reference is its solution one control tick ahead (the first input held for dt_tick)."""
        start = time.perf_counter()
        p, n = self.plan, self.params.mpc.horizon
        s = np.minimum(tau / p.dt + np.arange(n + 1), p.n - 1.0)
        i = np.minimum(s.astype(int), p.n - 2)
        w = (s - i)[:, None]

        def window(a):
            a = a if a.ndim == 2 else a[:, None]
            return ((1 - w) * a[i] + w * a[i + 1]).T

        omega, omega_dot = window(p.omega), window(p.omega_dot)
        xi, xi_dot = self.measured_dcm(m, tau)
        rk2 = window(p.extra["dcm_rk2"]), window(p.extra["dcm_dot_rk2"]), window(p.extra["vrp_rk2"])
        u, _, _, vrp = self._mpc_kernel(omega, omega_dot, *rk2, xi, xi_dot, p.dt, *self._mpc_weights)
        u0, vrp = u[:, 0], np.asarray(vrp)
        if self.params.variant == "zmp_polygon":
            constrained = self._constrained_input(self.plan_start + tau, s, omega, omega_dot, rk2, xi, xi_dot, vrp)
            if constrained is not None:
                u0, vrp = constrained
        k = np.minimum(np.rint(s[:2]).astype(int), p.n - 1)  # the window's sample 1 leaves the support?
        true = self._window_constraints(k, self._true_rows)
        self.mpc_zmp_outside = float(true.violation(vrp[:2, :2].T - true.moment_offset)[0])
        h = dt_tick
        ref = DcmReference(xi + xi_dot * h + 0.5 * u0 * h * h, xi_dot + u0 * h,
                           float(omega[0, 0]), float(omega_dot[0, 0]))
        self.mpc_wall_time.append(time.perf_counter() - start)  # window, measurement and solve
        return ref

    # -- the tick -------------------------------------------------------------------------------
    def plan_time(self, t: float) -> float:
        """Time into the current plan [s]; held at the end of a late swing."""
        return self.gait.phase_start - self.plan_start + self.gait.plan_time(t)

    def __call__(self, t: float, m: Measurement) -> ControlTarget:
        gait = self.gait
        tau_before = self.plan_time(t) if self.plan is not None else 0.0
        transitions: list[Transition] = gait.update(t, m.sole_forces[:, 2], m.sole_positions, m.sole_yaws)
        for tr in transitions:
            step = self.footsteps.steps[tr.step] if tr.kind != "stop" else None
            i = 0 if step is not None and step.side is Side.LEFT else 1
            if tr.kind == "lift_off":  # from where the foot is, which is where it landed up to slip
                start = FootPose(*m.sole_positions[i], float(m.sole_yaws[i]))
                floor = -math.inf if self.terrain is None else swept_height(self.terrain, start, step.pose,
                                                                            self.footsteps.sole)
                self.swing = SwingTrajectory(start, step.pose, step.ss_duration, self.params.swing, floor)
            elif tr.kind == "touchdown":
                self.landings.append(Landing(tr.step, tr.time, tr.timing, step.pose, gait.landed[i]))
                self.swing = None
        if self.plan is None or any(tr.kind == "touchdown" for tr in transitions):
            self._replan(t, m, tau_before)
        if self.adjuster is not None and gait.phase is GaitPhase.SINGLE:
            self._adjust(t, m, self.plan_time(t))
        tau = self.plan_time(t)
        if self._mpc_kernel is not None:
            dcm = self._mpc_now(tau, m, self.control_period)
        else:
            dcm = self._sampler.reference(tau)
        return self._target(t, dcm, tau)

    def _target(self, t: float, dcm: DcmReference, tau: float) -> ControlTarget:
        gait, fs = self.gait, self.footsteps
        limits = [math.inf, math.inf]
        targets = {}
        swing_target = np.full(3, np.nan)
        yaws = [gait.landed[0].yaw, gait.landed[1].yaw]
        phase_t = gait.phase_time(t)
        if gait.phase is GaitPhase.SINGLE:
            side = gait.swing_side
            i = 0 if side is Side.LEFT else 1
            s = self.swing(phase_t)
            pose = pin.SE3(yaw_matrix(s.yaw), s.position)
            targets[side.value] = (pose, s.velocity, s.acceleration)
            swing_target = s.position
            yaws[i] = s.yaw
        else:
            ds = fs.final_ds_duration if gait.phase is GaitPhase.STOP else fs.steps[gait.step].ds_duration
            if gait.phase is GaitPhase.DOUBLE:  # unload the foot that leaves next
                leaving = 0 if fs.steps[gait.step].side is Side.LEFT else 1
                limits[leaving] = self._full_load * (1.0 - min_jerk(phase_t / ds)[0])
            if gait.step > 0:  # load the foot that just landed
                landed = 0 if fs.steps[gait.step - 1].side is Side.LEFT else 1
                ramp = self.params.load_fraction * ds
                if phase_t < ramp:
                    limits[landed] = self._full_load * min_jerk(phase_t / ramp)[0]
        R = yaw_matrix(mean_yaw(*yaws))
        k = min(int(round(tau / self.plan.dt)), self.plan.n - 1)
        p = self.plan
        info = {"phase": {GaitPhase.DOUBLE: 0, GaitPhase.SINGLE: 1, GaitPhase.STOP: 2}[gait.phase],
                "step": gait.step, "plan_time": tau, "stance": np.array(gait.stance, dtype=float),
                "vrp": p.vrp[k], "dcm_plan": p.dcm[k],
                "dcm_rk2": p.extra["dcm_rk2"][k], "vrp_rk2": p.extra["vrp_rk2"][k],
                "omega": dcm.omega, "omega_dot": dcm.omega_rate, "swing_target": swing_target,
                "mpc_zmp_outside": self.mpc_zmp_outside}
        return ControlTarget(dcm, gait.stance, targets, R, R, (limits[0], limits[1]), info)
