"""The MPC variant of a walk's preview plans, one class per variant behind one interface, chosen
once when the controller is built (:func:`preview_variant`):

* :class:`Unconstrained`: the compiled planner's plan, its window blended by eqs. 18-19;
* :class:`ZmpPolygon`: the same, re-solved with the ZMP kept inside the support polygons where the
  unconstrained window's ZMP leaves them (:class:`~.params.ZmpLimit`), at every re-plan and, with
  ``replan: every_tick``, on every tick's window;
* :class:`OmegaBounds`: the CoM height and omega re-planned by the NLP of
  :mod:`tvdcm_ocp.planning.omega_nlp` where the nominal ones break omega > rho or omega^2 - omega_dot
  > beta (:class:`~.params.OmegaLimit`).
"""

from __future__ import annotations

import time

import numpy as np

from tvdcm_ocp.compiled.omega_nlp import solve_omega_nlp  # IPOPT or the compiled solver, by nlp.solver
from tvdcm_ocp.compiled.planner import CompiledPlanner
from tvdcm_ocp.control.walking.params import WalkingParams
from tvdcm_ocp.control.walking.records import HeightReplan, WalkLog
from tvdcm_ocp.errors import SolverError
from tvdcm_ocp.planning.mpc import plan_with_constrained_mpc, plan_with_mpc, unblended
from tvdcm_ocp.planning.mpc_problem import MpcWindow
from tvdcm_ocp.planning.omega_nlp import height_reference, plan_with_height, reverse_time_omega
from tvdcm_ocp.planning.plan import Plan
from tvdcm_ocp.planning.support_polygon import phase_rows
from tvdcm_ocp.planning.zmp_qp import ZmpConstraints, ZmpQpResult, solve_zmp_qp
from tvdcm_ocp.references.footsteps import FootstepPlan

_INACTIVE = 1e-9  # [m] a ZMP this close to the polygon counts as inside: the unconstrained optimum stands


class SupportRows:
    """The support polygons of a preview at every sample of its plan, padded rows G (K, M, 2),
    h (K, M) shrunk by ``margin`` [m], and the plan's moment offset (K, 2) of eq. 14: any MPC
    window's constraints are then a slice (12 ms to build for a 3-step preview)."""

    def __init__(self, plan: Plan, steps: FootstepPlan, margin: float):
        self.g, self.h = phase_rows(steps, plan.t, margin)
        self.moment = (plan.ecmp - plan.zmp)[:, :2]

    def window(self, k: np.ndarray) -> ZmpConstraints:
        """The constraints of the window on samples ``k`` (N + 1,): on the ZMP of samples 1 .. N."""
        return ZmpConstraints(self.g[k[1:]], self.h[k[1:]], self.moment[k])


class PreviewVariant:
    """How a preview is planned from the measured DCM state; the base is the unconstrained one.

    ``support``: the unshrunk polygons of the current plan when the variant keeps them (else None:
    whoever measures the ZMP against them builds them)."""

    support: SupportRows | None = None

    def __init__(self, params: WalkingParams, log: WalkLog):
        self.params, self.log = params, log

    def plan(self, t: float, planner: CompiledPlanner, steps: FootstepPlan, com0, xi, xi_dot) -> tuple[Plan, bool]:
        """(plan, checked) of the preview ``steps`` at walk time t [s], its MPC window starting from
        the DCM (xi, xi_dot) (3,); checked when the compiled planner made it (it refuses a
        non-finite plan, omega <= 0 or alpha^2 <= 0 itself)."""
        return planner.plan(steps, self.params.planner, com0=com0, dcm0=xi, dcm_dot0=xi_dot), True

    def window_input(self, t: float, plan: Plan, s, omega, omega_dot, rk2, xi, xi_dot, vrp):
        """(first input (3,), VRP (3, N+1)) replacing the every-tick MPC's unconstrained solution
        (VRP ``vrp``) on the window of ``plan``'s samples ``s``, or None to keep it."""
        return None


class Unconstrained(PreviewVariant):
    """Eqs. 18-19 as they are."""


class ZmpPolygon(PreviewVariant):
    """The ZMP kept inside the support polygons shrunk by ``zmp.margin``; a feasible unconstrained
    optimum is the constrained one, so a QP runs only where a constraint would be active."""

    def __init__(self, params: WalkingParams, log: WalkLog):
        super().__init__(params, log)
        self.rows: SupportRows | None = None  # shrunk by the margin
        self.warm: ZmpQpResult | None = None  # the last tick's solution, to warm-start the next

    def plan(self, t, planner, steps, com0, xi, xi_dot):
        plan, _ = super().plan(t, planner, steps, com0, xi, xi_dot)
        margin = self.params.zmp.margin
        self.support = SupportRows(plan, steps, 0.0)
        self.rows = SupportRows(plan, steps, margin) if margin > 0 else self.support
        n = self.params.mpc.horizon
        self.log.constraint_checks += 1
        k = np.arange(n + 1)
        if self.rows.window(k).violation(plan.zmp[: n + 1, :2]).max() <= _INACTIVE:
            return plan, False
        start = time.perf_counter()
        rk2 = unblended(plan)
        z = self.params.zmp
        try:
            constrained, result = plan_with_constrained_mpc(rk2, steps, self.params.mpc, xi, xi_dot, z.margin,
                                                            z.options)
        except SolverError as exc:  # keep the unconstrained plan; the record says so
            self.log.constrained_solve(t, None, rk2.dcm[n], time.perf_counter() - start, exc.status)
            return plan, False
        self.log.constrained_solve(t, result, rk2.dcm[n], time.perf_counter() - start)
        return constrained, False

    def window_input(self, t, plan, s, omega, omega_dot, rk2, xi, xi_dot, vrp):
        """Polygons and moment offsets: the plan's at the nearest samples of the window; None when
        the unconstrained window is feasible or the QP failed."""
        k = np.minimum(np.rint(s).astype(int), plan.n - 1)
        constraints = self.rows.window(k)
        self.log.constraint_checks += 1
        if constraints.violation(vrp[:2].T - constraints.moment_offset).max() <= _INACTIVE:
            self.warm = None
            return None
        start = time.perf_counter()
        omega, omega_dot, rk2 = omega.copy(), omega_dot.copy(), tuple(a.copy() for a in rk2)  # kept by the result
        xi, xi_dot = xi.copy(), xi_dot.copy()  # the tick kernel's outputs, overwritten next tick
        window = MpcWindow(omega[0], omega_dot[0], rk2[0].T, rk2[1].T, rk2[2].T, xi, xi_dot, plan.dt)
        try:
            result = solve_zmp_qp(window, self.params.mpc, constraints, self.params.zmp.options, self.warm)
        except SolverError as exc:
            self.warm = None
            self.log.constrained_solve(t, None, rk2[0][:, -1], time.perf_counter() - start, exc.status)
            return None
        self.warm = result
        self.log.constrained_solve(t, result, rk2[0][:, -1], time.perf_counter() - start)
        return result.solution.u[0], result.solution.vrp.T


class OmegaBounds(PreviewVariant):
    """The NLP's CoM height where the nominal one breaks the bounds; the compiled plan (the optimum,
    untouched) where it keeps them."""

    def plan(self, t, planner, steps, com0, xi, xi_dot):
        p, limit = self.params.planner, self.params.omega
        ref = height_reference(steps, p.dt, p.com_height, p.mass, p.zmp, p.com_height_descent)
        alpha2 = ref.alpha2
        if alpha2.min() > limit.bounds.beta and reverse_time_omega(alpha2, p.dt).min() > limit.bounds.rho:
            return super().plan(t, planner, steps, com0, xi, xi_dot)
        result = solve_omega_nlp(ref, limit.bounds, limit.nlp, self.params.codegen)  # SolverError: cannot go on
        self.log.height_replans.append(HeightReplan(t, result.active, result.max_height_change, result.solve_time,
                                                    result.status))
        rk2 = plan_with_height(steps, result, p)
        com = rk2.com.copy()
        com[0] = com0  # the blend integrates the CoM from the measured one, as the compiled planner does
        plan, _ = plan_with_mpc(rk2.replace(com=com), self.params.mpc, xi, xi_dot)
        return plan, False


_VARIANTS = {"unconstrained": Unconstrained, "zmp_polygon": ZmpPolygon, "omega_bounds": OmegaBounds}


def preview_variant(params: WalkingParams, log: WalkLog) -> PreviewVariant:
    """The variant ``params.variant`` names (validated by :class:`~.params.WalkingParams`)."""
    return _VARIANTS[params.variant](params, log)
