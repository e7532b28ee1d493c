"""Preview re-planning: at the start of every double support (a touch-down, or t = 0) the next
``preview_steps`` footsteps are planned from the *landed* feet by the compiled planner, whose MPC
window (eqs. 18-19) starts from the measured DCM and its velocity; a step adjustment re-plans the
same preview, moved, from the same start.

The measured DCM is xi = x + x_dot / omega (eq. 6); its velocity is estimated by eq. 10,
xi_dot = (omega - omega_dot / omega) (xi - r_vrp), with the VRP commanded at the previous tick
(a force-sensor VRP carries the impact spikes of every touch-down into the MPC).
"""

from __future__ import annotations

import math
import time

import numpy as np

from tvdcm_ocp.compiled.planner import CompiledPlanner
from tvdcm_ocp.control.reference import Measurement, PlanSampler
from tvdcm_ocp.control.walking.footstep_update import preview
from tvdcm_ocp.control.walking.params import WalkingParams
from tvdcm_ocp.control.walking.records import Replan, WalkLog
from tvdcm_ocp.control.walking.variants import PreviewVariant
from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.planning.baselines import CART_TABLE_METHODS, make_planner
from tvdcm_ocp.planning.mpc_tick import measured_dcm_function  # eqs. 6, 10: the tick kernel's
from tvdcm_ocp.planning.plan import Plan
from tvdcm_ocp.planning.references_casadi import n_samples
from tvdcm_ocp.references.footsteps import FootPose, FootstepPlan, Side


class PreviewReplanner:
    """Owns the compiled planners of a walk (one per preview size, all built before it starts),
    the variant that plans with them, and the current preview: ``plan`` (:class:`Plan`), its
    footsteps ``preview``, its t = 0 in walk time ``plan_start`` [s] and its ``sampler``;
    ``capacity``: the most samples of the walk's previews as planned (adjusted steps may differ)."""

    def __init__(self, footsteps: FootstepPlan, params: WalkingParams, variant: PreviewVariant, log: WalkLog):
        self.params, self.variant, self.log = params, variant, log
        self.planners: dict[tuple[int, int], CompiledPlanner] = {}
        # planner.method preview / lmpc: one cart-table planner for every preview (same plan() signature)
        self.classic = make_planner(params.method) if params.method.name in CART_TABLE_METHODS else None
        self.plan: Plan | None = None
        self.preview: FootstepPlan | None = None
        self.sampler: PlanSampler | None = None
        self.plan_start = 0.0
        self.start_state = None  # (com, xi, xi_dot) the current plan started from
        self.version = 0  # counts the plans installed: who keeps numbers of the plan compares it
        self.capacity = 2  # the most samples of a preview plan of the walk (as planned)
        feet = [footsteps.initial_left, footsteps.initial_right]
        for i in range(len(footsteps.steps) + 1):  # build every kernel the walk needs before it starts
            steps = preview(footsteps, i, (feet[0], feet[1]), params.preview_steps)
            self.planner_for(steps)
            self.capacity = max(self.capacity, n_samples(steps.duration, params.planner.dt))
            if i < len(footsteps.steps):
                feet[0 if footsteps.steps[i].side is Side.LEFT else 1] = footsteps.steps[i].pose

    def planner_for(self, steps: FootstepPlan) -> CompiledPlanner:
        """The compiled planner for a preview of this many footsteps and samples (or the cart-table one)."""
        if self.classic is not None:
            return self.classic
        key = (len(steps.steps), n_samples(steps.duration, self.params.planner.dt))
        if key not in self.planners:
            self.planners[key] = CompiledPlanner(key[0], key[1], self.params.mpc, self.params.codegen,
                                                 self.params.planner.com_height_descent)
        return self.planners[key]

    def omega_now(self, tau: float) -> tuple[float, float]:
        """(omega, omega_dot) of the current plan at plan time tau, nominal before the first plan."""
        if self.sampler is None:
            return math.sqrt(GRAVITY / self.params.planner.com_height), 0.0
        return self.sampler.omega_at(tau)

    def measured_dcm(self, m: Measurement, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """(xi, xi_dot) (3,) from the measured CoM (eq. 6) and the last commanded VRP (eq. 10)."""
        omega, omega_dot = self.omega_now(tau)
        xi, xi_dot = measured_dcm_function()(m.com, m.com_velocity, m.vrp_command, omega, omega_dot)
        return np.asarray(xi).ravel(), np.asarray(xi_dot).ravel()

    def replan(self, t: float, m: Measurement, tau_old: float, footsteps: FootstepPlan, step: int,
               landed: tuple[FootPose, FootPose]) -> None:
        """Plan the preview of footstep ``step`` from the ``landed`` feet at walk time t [s], from the
        DCM measured at the old plan's time ``tau_old`` [s]."""
        xi, xi_dot = self.measured_dcm(m, tau_old)
        steps = preview(footsteps, step, landed, self.params.preview_steps)
        start = time.perf_counter()
        plan, checked = self.variant.plan(t, self.planner_for(steps), steps, m.com, xi, xi_dot)
        wall = time.perf_counter() - start
        # a copy: a view would keep the plan's result buffer from the planner's reuse for the whole walk
        self.log.replans.append(Replan(t, step, len(steps.steps), wall, xi, plan.extra["dcm_rk2"][0].copy()))
        self.start_state = (m.com, xi, xi_dot)
        self._install(plan, steps, t, checked)

    def replan_moved(self, steps: FootstepPlan) -> None:
        """Re-plan the current preview with its footsteps moved to ``steps`` (the same timing grid),
        from the state and walk time the current plan started from."""
        plan, checked = self.variant.plan(self.plan_start, self.planner_for(steps), steps, *self.start_state)
        self._install(plan, steps, self.plan_start, checked)

    def _install(self, plan: Plan, steps: FootstepPlan, start: float, checked: bool) -> None:
        self.plan, self.plan_start, self.preview = plan, start, steps
        self.version += 1
        self.sampler = PlanSampler(plan.t, plan.dcm, plan.dcm_dot, plan.omega, plan.omega_dot, checked=checked)
