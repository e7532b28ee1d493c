"""The omega/height NLP (Sec. III: omega > rho, omega^2 - omega_dot > beta) solved by a compiled
primal-dual interior-point method.

Layer 3.5: joins the reverse-time formulation of layer 2.5
(:mod:`tvdcm_ocp.planning.omega_ocp`, same optimum as the IPOPT problem of
:mod:`tvdcm_ocp.planning.omega_nlp`) and the code generator of layer 3, which compiles its Newton
step (stage derivatives with the exact Hessian of the Lagrangian and a Riccati recursion, O(K))
into one :class:`~tvdcm_ocp.codegen.CompiledKernel`.

The iteration is Mehrotra's predictor-corrector on the condensed barrier system (one kernel call
per iteration: one Riccati factorization for the affine step and the centred corrector), with the fraction-to-the-boundary
rule tau = max(0.99, 1 - mu) on the inequality slacks t = G s + h (linear in the state: exact) and
their multipliers y. The equality constraints (eqs. 13/16 and the height integration) start
infeasible and are closed by Newton's method. If a Riccati pivot is not positive (the reduced
Hessian is indefinite), the step is recomputed with a diagonal regularization (10x per retry).

The cost is scaled by ``OBJECTIVE_SCALE`` = (1 cm)^-2 as IPOPT's (millimetre height changes make
it ~1e-4 m^2). Converged when, at the current iterate, the equality residual [m, m/s, m/s^2, 1/s],
the dual residual (gradient of the scaled Lagrangian) and the mean complementarity t'y / m are all
at most ``OmegaNlpParams.tolerance``; the centring target never goes below tolerance / 10 (IPOPT's
mu_min is likewise a tenth of its tolerance, 1e-11 for 1e-8 by default): smaller, the slacks of
active rows would fall to the rounding error of t = G s + h.

Use :func:`solve_omega_nlp` here: it runs either ``solver: compiled`` (this one) or
``solver: ipopt`` (:func:`tvdcm_ocp.planning.omega_nlp.solve_omega_nlp`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.codegen import CodegenOptions, CompiledKernel
from tvdcm_ocp.dynamics.horizon import omega_horizon
from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import SolverError
from tvdcm_ocp.planning import omega_nlp as _ipopt
from tvdcm_ocp.planning.omega_nlp import HeightReference, OmegaBounds, OmegaNlpParams, OmegaNlpResult, nlp_result
from tvdcm_ocp.planning.omega_ocp import newton_step_function

_MAX_REG = 1e2  # regularization beyond which the Newton step is given up


def _fixed_end_problems(ref: HeightReference, bounds: OmegaBounds) -> list[str]:
    """The ends keep the nominal height: the bounds they break make the NLP infeasible."""
    gap = ref.z - ref.z_ecmp
    alpha2 = ref.alpha2
    issues = []
    for i, where in ((0, "start"), (ref.z.size - 1, "end")):
        if alpha2[i] < bounds.beta:
            issues.append(f"alpha^2 = {alpha2[i]:.4g} 1/s^2 < beta at the {where}")
        if gap[i] < bounds.dz_min or gap[i] > bounds.dz_max:
            issues.append(f"height over the eCMP {gap[i]:.4g} m outside [dz_min, dz_max] at the {where}")
    if alpha2[-1] <= 0 or math.sqrt(alpha2[-1]) < bounds.rho:
        issues.append("omega_f = alpha_f < rho")
    return issues


class CompiledOmegaNlp:
    """The interior-point solver for windows of ``k`` samples (one compiled Newton-step kernel).

    Example::

        solver = CompiledOmegaNlp(ref.z.size)
        result = solver.solve(ref, OmegaBounds(rho=2.5), OmegaNlpParams(solver="compiled"))
    """

    def __init__(self, k: int, options: CodegenOptions = CodegenOptions()):
        self.k = int(k)
        self.kernel = CompiledKernel.build(newton_step_function(self.k), options)
        self._omega = CompiledKernel.build(omega_horizon(self.k), options)  # eq. 16 for the start

    @property
    def info(self):
        return self.kernel.info

    def solve(self, ref: HeightReference, bounds: OmegaBounds = OmegaBounds(),
              params: OmegaNlpParams = OmegaNlpParams()) -> OmegaNlpResult:
        """The NLP's optimum; raises SolverError (carrying ``ref``) when it is infeasible or the
        iteration does not converge within ``params.max_iter``."""
        k = ref.z.size
        if k != self.k:
            raise ValueError(f"this solver takes windows of {self.k} samples, got {k}")
        start = time.perf_counter()
        issues = _fixed_end_problems(ref, bounds)
        if issues:
            raise SolverError("compiled", "Infeasible_Problem_Detected: " + "; ".join(issues), ref)
        window = _Window.of(ref, bounds)
        s, u = self._start(ref, bounds, window)
        s, status, it, cost = self._iterate(window, ref, params, s, u)
        elapsed = time.perf_counter() - start
        if status != "Solve_Succeeded":
            raise SolverError("compiled", f"{status} after {it} iterations", ref)
        z, zd, a, om = (s[i, window.fw] for i in range(4))
        return nlp_result(ref, bounds, params, (z, zd, a, om), status, it, elapsed, cost / _ipopt.OBJECTIVE_SCALE)

    def _start(self, ref: HeightReference, bounds: OmegaBounds, window: "_Window") -> tuple[np.ndarray, np.ndarray]:
        """A strictly interior start (the inequalities are linear: they stay satisfied exactly):
        the state s (4, K) and input u (1, N) in reverse stage order."""
        n, fw, dt, beta, rho = self.k - 1, window.fw, float(ref.dt), bounds.beta, bounds.rho
        margin = min(1e-3, 0.25 * (bounds.dz_max - bounds.dz_min))
        z0 = np.clip(ref.z, ref.z_ecmp + bounds.dz_min + margin, ref.z_ecmp + bounds.dz_max - margin)
        a0 = np.maximum(ref.zdd, beta * (z0 - ref.z_ecmp) - GRAVITY + 1e-2)
        alpha2_0 = (a0 + GRAVITY) / (z0 - ref.z_ecmp)
        om0 = np.maximum(self._omega(alpha2_0, math.sqrt(alpha2_0[-1]), dt)[0].ravel(), rho + 1e-2)
        s = np.vstack([z0, ref.zd, a0, om0])[:, fw].copy()
        s[:, 0] = [ref.z[-1], ref.zd[-1], ref.zdd[-1], math.sqrt(ref.alpha2[-1])]
        s[:3, n] = np.array([ref.z[0], ref.zd[0], ref.zdd[0]])
        return s, a0[fw[1:]][None, :].copy()

    def _iterate(self, window: "_Window", ref: HeightReference, params: OmegaNlpParams, s: np.ndarray,
                 u: np.ndarray) -> tuple[np.ndarray, str, int, float]:
        """Mehrotra's iteration from (s, u): the final state, status, iterations and scaled cost."""
        n, mask, n_rows = self.k - 1, window.mask, window.n_rows
        glob = window.globals(ref, params)
        lam, nu = np.zeros((4, n)), np.zeros(3)
        t = window.slacks(s)
        if np.any(t[mask > 0] <= 0):
            raise SolverError("compiled", "Invalid_Starting_Point: no strictly interior start", ref)
        y = mask * 1.0 / t  # mu_0 = 1 on the scaled cost: fewest iterations on the hardest windows tried
        mu = float(np.sum(t * y)) / n_rows
        kern, tol, reg, cost = self.kernel, float(params.tolerance), 0.0, None
        status, it = "Maximum_Iterations_Exceeded", 0
        for it in range(int(params.max_iter) + 1):
            glob[5] = mu
            ds, du, dy, lam_new, nu_new, gap, cres, dual, cost, reg = self._newton(window, ref, glob, reg, it, s, u,
                                                                                    lam, nu, t, y)
            primal = max(float(np.max(np.abs(gap))), float(np.max(np.abs(cres))))
            dual_inf = float(np.max(np.abs(dual)))
            if not (np.isfinite(primal) and np.isfinite(dual_inf)):
                status = "Diverging_Iterates"
                break
            if primal <= tol and dual_inf <= tol and mu <= tol:
                status = "Solve_Succeeded"
                break
            if it == int(params.max_iter):
                break
            tau = max(0.99, 1.0 - mu)
            ap, ad = _max_step(t, window.slack_step(ds), tau), _max_step(y, dy, tau)
            s, u = s + ap * ds, u + ap * du
            lam = lam + ap * (lam_new - lam)
            nu = nu + ap * (nu_new.ravel() - nu)
            y = y + ad * dy
            t = window.slacks(s)
            mu = float(np.sum(mask * t * y)) / n_rows
            reg = reg / 10 if reg > 1e-9 else 0.0
        return s, status, it, float(cost[0, 0])

    def _newton(self, window: "_Window", ref: HeightReference, glob: np.ndarray, reg: float, it: int, *iterate):
        """One kernel call (the Newton step), regularized 10x per retry while a Riccati pivot is
        not positive; the step, residuals, cost and the regularization used."""
        while True:
            glob[4] = reg
            ds, du, dy, lam_new, nu_new, r_min, gap, cres, dual, cost, _ = self.kernel(
                *iterate, window.mask, window.ref_arr, window.d, glob)
            if float(r_min[0, 0]) > 0 and np.all(np.isfinite(ds)):
                return ds, du, dy, lam_new, nu_new, gap, cres, dual, cost, reg
            reg = max(1e-9, 10 * reg)
            if reg > _MAX_REG:
                raise SolverError("compiled", f"Regularization_Too_Large at iteration {it}", ref)


def _max_step(v: np.ndarray, dv: np.ndarray, tau: float) -> float:
    """The fraction-to-the-boundary step: the largest in (0, 1] keeping v + a dv >= (1 - tau) v."""
    neg = dv < 0
    return min(1.0, float(np.min(-tau * v[neg] / dv[neg]))) if neg.any() else 1.0


@dataclass(frozen=True)
class _Window:
    """One window's data in reverse stage order j (sample k = N - j): the eCMP heights ze, the
    kernel's reference array and the initial height state d, which rows hold (mask) and the bounds."""

    fw: np.ndarray
    ze: np.ndarray
    ref_arr: np.ndarray
    d: np.ndarray
    mask: np.ndarray
    n_rows: float
    bounds: OmegaBounds

    @classmethod
    def of(cls, ref: HeightReference, bounds: OmegaBounds) -> "_Window":
        k = ref.z.size
        n = k - 1
        fw = np.arange(n, -1, -1)  # reverse stage j -> sample k = N - j
        ref_arr = np.zeros((4, k))
        ref_arr[0], ref_arr[1], ref_arr[2] = ref.z[fw], ref.zdd[fw], ref.z_ecmp[fw]
        ref_arr[3, :n] = ref.z_ecmp[fw[1:]]
        mask = np.zeros((4, k))
        mask[:, 1:n] = 1.0
        mask[3, n] = 1.0
        return cls(fw, ref.z_ecmp[fw], ref_arr, np.array([ref.z[0], ref.zd[0], ref.zdd[0]]), mask,
                   float(mask.sum()), bounds)

    def globals(self, ref: HeightReference, params: OmegaNlpParams) -> np.ndarray:
        """The kernel's scalars: dt, weights, beta, regularization, mu, rows, mu_min, cost scale."""
        tol = float(params.tolerance)
        # IPOPT's mu_min is 1e-11 for its default tol 1e-8
        return np.array([float(ref.dt), params.acceleration_weight, params.jerk_weight, self.bounds.beta, 0.0, 0.0,
                         self.n_rows, tol / 10, _ipopt.OBJECTIVE_SCALE])

    def slacks(self, state: np.ndarray) -> np.ndarray:
        """t = G s + h of the rows (1 where no row holds)."""
        b = self.bounds
        dz = state[0] - self.ze
        t = np.vstack([state[2] + GRAVITY - b.beta * dz, dz - b.dz_min, b.dz_max - dz, state[3] - b.rho])
        return np.where(self.mask > 0, t, 1.0)

    def slack_step(self, step: np.ndarray) -> np.ndarray:
        return self.mask * np.vstack([step[2] - self.bounds.beta * step[0], step[0], -step[0], step[3]])


_SOLVERS: dict[tuple, CompiledOmegaNlp] = {}


def compiled_solver(k: int, options: CodegenOptions = CodegenOptions()) -> CompiledOmegaNlp:
    """The solver for windows of ``k`` samples, built (or loaded from the cache) once per process."""
    key = (int(k), options)
    if key not in _SOLVERS:
        _SOLVERS[key] = CompiledOmegaNlp(k, options)
    return _SOLVERS[key]


def solve_omega_nlp(ref: HeightReference, bounds: OmegaBounds = OmegaBounds(),
                    params: OmegaNlpParams = OmegaNlpParams(),
                    options: CodegenOptions = CodegenOptions()) -> OmegaNlpResult:
    """The NLP by the solver ``params.solver`` names: "compiled" (this module) or "ipopt"."""
    if params.solver == "ipopt":
        return _ipopt.solve_omega_nlp(ref, bounds, params)
    return compiled_solver(ref.z.size, options).solve(ref, bounds, params)
