"""Constrained CoM-height and omega planning: omega > rho and omega^2 - omega_dot > beta (Sec. III).

The reverse-time omega plan (eqs. 15-16) is admissible only if the nominal CoM height keeps
alpha^2 = (zdd + g) / (z - z_ecmp) (eq. 13) away from zero; a fast step down (zdd near -g) breaks
it. This NLP re-plans the CoM height as close as possible to the nominal quintic while

    omega_k = RK2 reverse step(omega_{k+1}, alpha2_{k+1}, alpha2_k)   (eq. 16, Heun),  omega_f = alpha_f
    omega_k >= rho,    omega_k^2 - omega_dot_k = alpha2_k >= beta    (eq. 15 makes these equal)
    dz_min <= z_k - z_ecmp,k <= dz_max                               (leg length)

Decision variables on the grid t_k = k dt (k = 0..K-1): CoM height z, velocity zd, acceleration
a (piecewise linear: exact integration below) and omega. The height starts and ends as the nominal
one (position, velocity, acceleration) so the plan joins the footstep plan at both ends.
Cost: sum (z - z_nom)^2 + w_acc dt^2 sum (a - a_nom)^2 + w_jerk dt^2 sum (a_{k+1} - a_k)^2.
Solved with IPOPT through CasADi ``nlpsol`` (SX graph) here, or (``OmegaNlpParams.solver:
compiled``) by the generated interior-point method of :mod:`tvdcm_ocp.compiled.omega_nlp` on the
equivalent reverse-time formulation of :mod:`tvdcm_ocp.planning.omega_ocp` (same optimum).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from tvdcm_ocp.dynamics.horizon import omega_horizon
from tvdcm_ocp.dynamics.symbolic import GRAVITY, omega_rk2_reverse_step
from tvdcm_ocp.errors import ConfigError, SolverError


@dataclass(frozen=True)
class OmegaBounds:
    """rho [1/s] and beta [1/s^2] (both > 0), CoM height above the eCMP in [dz_min, dz_max] [m]."""

    rho: float = 1.0
    beta: float = 2.0
    dz_min: float = 0.55
    dz_max: float = 1.2

    def __post_init__(self):
        for name in ("rho", "beta", "dz_min", "dz_max"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v <= 0:
                raise ConfigError(name, f"must be positive, got {v:g}")
            object.__setattr__(self, name, v)
        if self.dz_max <= self.dz_min:
            raise ConfigError("dz_max", f"must exceed dz_min = {self.dz_min:g}, got {self.dz_max:g}")


SOLVERS = ("ipopt", "compiled")
OBJECTIVE_SCALE = 1e4  # [1/m^2] IPOPT's objective scaling: (1 cm)^-2


@dataclass(frozen=True)
class OmegaNlpParams:
    """Weights (acc, jerk: >= 0, relative to the height error), solver tolerance and iteration limit,
    the margin [same units as the bound] at which a bound counts as active, and the solver:
    "ipopt" (this module, IPOPT over the SX graph) or "compiled" (the generated interior-point
    method of :mod:`tvdcm_ocp.compiled.omega_nlp`, same optimum)."""

    acceleration_weight: float = 1e-4
    jerk_weight: float = 1e-3
    tolerance: float = 1e-10
    max_iter: int = 500
    active_margin: float = 1e-4
    solver: str = "ipopt"

    def __post_init__(self):
        if self.solver not in SOLVERS:
            raise ConfigError("solver", f"must be one of {', '.join(SOLVERS)}, got {self.solver!r}")
        for name in ("acceleration_weight", "jerk_weight"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v < 0:
                raise ConfigError(name, f"must be a non-negative weight, got {v:g}")
        for name in ("tolerance", "active_margin"):
            if not float(getattr(self, name)) > 0:
                raise ConfigError(name, f"must be positive, got {getattr(self, name)!r}")
        if int(self.max_iter) != self.max_iter or self.max_iter < 1:
            raise ConfigError("max_iter", f"must be an integer >= 1, got {self.max_iter!r}")


@dataclass(frozen=True)
class HeightReference:
    """Nominal CoM height on the grid: z, zd, zdd (K,) [m, m/s, m/s^2]; z_ecmp (K,) [m]; dt [s]."""

    z: np.ndarray
    zd: np.ndarray
    zdd: np.ndarray
    z_ecmp: np.ndarray
    dt: float

    def __post_init__(self):
        k = np.asarray(self.z).size
        if k < 3:
            raise ConfigError("height.z", f"needs >= 3 samples, got {k}")
        for name in ("z", "zd", "zdd", "z_ecmp"):
            v = np.array(getattr(self, name), dtype=float).reshape(-1)
            if v.size != k or not np.all(np.isfinite(v)):
                raise ConfigError(f"height.{name}", f"must be {k} finite samples")
            v.setflags(write=False)
            object.__setattr__(self, name, v)
        if not float(self.dt) > 0:
            raise ConfigError("height.dt", f"must be positive, got {self.dt!r}")

    @property
    def alpha2(self) -> np.ndarray:
        """eq. 13 of the nominal height (K,) [1/s^2]."""
        return (self.zdd + GRAVITY) / (self.z - self.z_ecmp)


@dataclass(frozen=True)
class OmegaNlpResult:
    """z, zd, zdd, omega, omega_dot, alpha2 (K,) of the solution; status, success, iterations,
    solve_time [s], cost; active: number of samples at each bound (rho, beta, dz_min, dz_max) and
    active_times: the (first, last) time [s] each bound is active, or None; max_height_change [m]."""

    z: np.ndarray
    zd: np.ndarray
    zdd: np.ndarray
    omega: np.ndarray
    omega_dot: np.ndarray
    alpha2: np.ndarray
    status: str
    success: bool
    iterations: int
    solve_time: float
    cost: float
    active: dict
    active_times: dict
    max_height_change: float


def reverse_time_omega(alpha2: np.ndarray, dt: float) -> np.ndarray:
    """omega (K,) by reverse RK2 of eq. 16 from omega_f = alpha_f (the unconstrained plan)."""
    omega, _ = omega_horizon(alpha2.size)(alpha2[None, :], math.sqrt(alpha2[-1]), dt)
    return np.asarray(omega).ravel()


@lru_cache(maxsize=8)
def _solver(k: int, max_iter: int, tol: float):
    z, zd, a, om = (ca.SX.sym(s, k) for s in ("z", "zd", "a", "omega"))
    z_nom, a_nom, z_e = (ca.SX.sym(s, k) for s in ("z_nom", "a_nom", "z_ecmp"))
    dt, w_acc, w_jerk = ca.SX.sym("dt"), ca.SX.sym("w_acc"), ca.SX.sym("w_jerk")
    alpha2 = (a + GRAVITY) / (z - z_e)  # eq. 13
    # exact integration of a piecewise-linear acceleration
    g_zd = zd[1:] - zd[:-1] - dt * (a[:-1] + a[1:]) / 2
    g_z = z[1:] - z[:-1] - dt * zd[:-1] - dt**2 * (2 * a[:-1] + a[1:]) / 6
    step = omega_rk2_reverse_step.map(k - 1)
    g_om = om[:-1] - step(om[1:].T, alpha2[1:].T, alpha2[:-1].T, dt).T  # eq. 16, Heun
    g_omf = om[-1] ** 2 - alpha2[-1]  # omega_f = alpha_f (omega_dot_f = 0), with omega_f > 0 bound
    cost = ca.sumsqr(z - z_nom) + w_acc * dt**2 * ca.sumsqr(a - a_nom) + w_jerk * dt**2 * ca.sumsqr(a[1:] - a[:-1])
    x = ca.vertcat(z, zd, a, om)
    g = ca.vertcat(g_zd, g_z, g_om, g_omf, alpha2, z - z_e)
    p = ca.vertcat(z_nom, a_nom, z_e, dt, w_acc, w_jerk)
    # The cost is in m^2 of millimetre height changes (~1e-4): scaled by (1 cm)^-2 so that IPOPT's
    # absolute tolerances act on a cost of order one. Unscaled, IPOPT stops with the barrier still
    # 1.5e-6 (relative) above the optimum of the fast step down; scaled, 2.5e-10, in as many iterations.
    opts = {"ipopt": {"print_level": 0, "tol": tol, "max_iter": max_iter, "sb": "yes",
                      "mu_strategy": "adaptive", "constr_viol_tol": tol, "obj_scaling_factor": OBJECTIVE_SCALE},
            "print_time": False, "error_on_fail": False}
    return ca.nlpsol("omega_nlp", "ipopt", {"x": x, "f": cost, "g": g, "p": p}, opts)


def solve_omega_nlp(ref: HeightReference, bounds: OmegaBounds = OmegaBounds(),
                    params: OmegaNlpParams = OmegaNlpParams()) -> OmegaNlpResult:
    """Plan CoM height and omega together within the bounds (see module docstring), with IPOPT.

    ``params.solver == "compiled"`` is run by :func:`tvdcm_ocp.compiled.omega_nlp.solve_omega_nlp`
    (a layer above this one), which also runs this path for "ipopt"."""
    if params.solver != "ipopt":
        raise ConfigError("solver", "the compiled solver is tvdcm_ocp.compiled.omega_nlp.solve_omega_nlp")
    k, dt = ref.z.size, float(ref.dt)
    solver = _solver(k, int(params.max_iter), float(params.tolerance))
    inf = np.inf
    n_dyn = 3 * (k - 1) + 1
    lbg = np.concatenate([np.zeros(n_dyn), np.full(k, bounds.beta), np.full(k, bounds.dz_min)])
    ubg = np.concatenate([np.zeros(n_dyn), np.full(k, inf), np.full(k, bounds.dz_max)])
    lbx = np.full(4 * k, -inf)
    ubx = np.full(4 * k, inf)
    lbx[3 * k:] = bounds.rho
    for block, values in ((0, ref.z), (1, ref.zd), (2, ref.zdd)):  # rest-to-rest boundary conditions
        for idx in (0, k - 1):
            lbx[block * k + idx] = ubx[block * k + idx] = values[idx]
    # initial guess: the nominal height, clipped into the leg limits, and a feasible omega
    z0 = np.clip(ref.z, ref.z_ecmp + bounds.dz_min, ref.z_ecmp + bounds.dz_max)
    a0 = np.maximum(ref.zdd, bounds.beta * (z0 - ref.z_ecmp) - GRAVITY)
    om0 = np.maximum(reverse_time_omega(np.maximum((a0 + GRAVITY) / (z0 - ref.z_ecmp), bounds.beta), dt),
                     bounds.rho)
    x0 = np.concatenate([z0, ref.zd, a0, om0])
    p = np.concatenate([ref.z, ref.zdd, ref.z_ecmp, [dt, params.acceleration_weight, params.jerk_weight]])
    start = time.perf_counter()
    sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, p=p)
    elapsed = time.perf_counter() - start
    stats = solver.stats()
    x = np.asarray(sol["x"]).ravel()
    status = str(stats.get("return_status", "unknown"))
    if not stats.get("success", False) or not np.all(np.isfinite(x)):
        raise SolverError("ipopt", status, ref)
    z, zd, a, om = (x[i * k:(i + 1) * k] for i in range(4))
    return nlp_result(ref, bounds, params, (z, zd, a, om), status, int(stats.get("iter_count", -1)), elapsed,
                      float(sol["f"]))


def nlp_result(ref: HeightReference, bounds: OmegaBounds, params: OmegaNlpParams, solution, status: str,
               iterations: int, solve_time: float, cost: float) -> OmegaNlpResult:
    """The :class:`OmegaNlpResult` of a solution (z, zd, a, omega) (K,) each, whichever solver found it:
    alpha^2 by eq. 13, omega_dot = omega^2 - alpha^2 by eq. 15, the active bounds within the margin."""
    z, zd, a, om = (np.asarray(v, dtype=float) for v in solution)
    dt = float(ref.dt)
    alpha2 = (a + GRAVITY) / (z - ref.z_ecmp)
    gap = z - ref.z_ecmp
    m = params.active_margin
    masks = {"rho": om <= bounds.rho + m, "beta": alpha2 <= bounds.beta + m,
             "dz_min": gap <= bounds.dz_min + m, "dz_max": gap >= bounds.dz_max - m}
    t = dt * np.arange(z.size)
    active = {name: int(mask.sum()) for name, mask in masks.items()}
    active_times = {name: (float(t[mask][0]), float(t[mask][-1])) if mask.any() else None
                    for name, mask in masks.items()}
    return OmegaNlpResult(z, zd, a, om, om**2 - alpha2, alpha2, status, True, iterations, solve_time, cost,
                          active, active_times, float(np.max(np.abs(z - ref.z))))


def height_reference(footsteps, dt: float, com_height: float, mass: float, zmp=None, descent=None) -> HeightReference:
    """Nominal quintic CoM height and eCMP height of a footstep plan, without the admissibility
    check of :func:`tvdcm_ocp.references.sample_references` (the NLP is what repairs it); descent:
    the height's early descent onto lower footholds (``ComHeightDescent``, default none)."""
    from tvdcm_ocp.references.com_height import NO_DESCENT
    from tvdcm_ocp.references.sampled import sample_references
    from tvdcm_ocp.references.zmp import ZmpParams

    refs = sample_references(footsteps, dt=dt, com_height=com_height, mass=mass, zmp=zmp or ZmpParams(),
                             check=False, descent=descent or NO_DESCENT)
    z, zd, zdd = refs.com_height.T
    return HeightReference(z, zd, zdd, refs.ecmp[:, 2], dt)


def plan_with_height(footsteps, result: OmegaNlpResult, params):
    """The reverse-time plan (``plan_from_references``) of a footstep plan with the NLP's CoM height.

    params: ``PlannerParams`` (dt, com_height, mass, zmp as for :func:`height_reference`; moments
    are not supported here). The plan's omega reproduces ``result.omega`` (same RK2, same omega_f).
    """
    from tvdcm_ocp.planning.planner import plan_from_references
    from tvdcm_ocp.references.sampled import references_from_height, time_grid

    if params.moments is not None:
        raise ConfigError("planner.moments", "the omega NLP plans zero-moment references only")
    t = time_grid(footsteps.duration, params.dt)
    if t.size != result.z.size:
        raise ConfigError("planner.dt", f"NLP result has {result.z.size} samples, the grid {t.size}")
    refs = references_from_height(footsteps, t, np.column_stack([result.z, result.zd, result.zdd]),
                                  mass=params.mass, zmp=params.zmp)
    return plan_from_references(footsteps, refs, params)
