"""Constrained DCM MPC: eq. 19 with the ZMP kept inside the support polygon, x and y in one QP.

The VRP of window sample k (k = 1 .. N) is y_k = phi_y0 x_0 + phi_yu u (per axis, see
:mod:`tvdcm_ocp.planning.mpc_problem`). The horizontal eCMP equals the horizontal VRP (eq. 11
only shifts z), and eq. 14 gives the ZMP, r_zmp,xy = r_vrp,xy - d_k with the moment offset
d_k = [tau_y, -tau_x] / (m (g + zdd)) (zero when the planned moments are zero). With the polygon
G_k p <= h_k of sample k (unit normals) the constraints, softened by one slack per sample, are

    G_k (y_xy,k - d_k) <= h_k + s_k,  s_k >= 0,

and the cost adds w1 sum s_k + w2/2 sum s_k^2 (an exact L1 penalty: s = 0 whenever the hard
problem is feasible and w1 exceeds its multipliers). Two formulations of the same QP, solved with
CasADi ``conic``: "condensed" (inputs and slacks only, :func:`build_zmp_qp`) for the dense
active-set backends, "stagewise" (states kept, banded, :func:`build_stagewise_zmp_qp`) for HPIPM's
Riccati-based interior point. The z axis stays unconstrained and is solved by the Riccati recursion.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Sequence

import casadi as ca
import numpy as np
from scipy.linalg import cholesky, solve_triangular

from tvdcm_ocp.errors import ConfigError, SolverError
from tvdcm_ocp.planning.mpc_problem import (
    MpcParams,
    MpcSolution,
    MpcWindow,
    condense,
    output_rows,
    solution_from_inputs,
    transition,
)
from tvdcm_ocp.planning.riccati import solve_riccati
from tvdcm_ocp.planning.support_polygon import Polygon

BACKENDS = ("daqp", "qpoases", "osqp", "proxqp", "hpipm")
DEFAULT_BACKEND = "hpipm"  # fastest measured on the N = 100 push sweeps: 4.7 ms median (README, mpc section)
FORMULATIONS = ("condensed", "stagewise")
# hpipm needs the stage-wise OCP structure; posed as one dense stage it hit its iteration limit
# after 0.2-4 s on N = 100 windows (measured), so "auto" gives it the stage-wise QP.
_AUTO_FORMULATION = {"daqp": "condensed", "qpoases": "condensed", "osqp": "condensed", "proxqp": "condensed",
                     "hpipm": "stagewise"}


@dataclass(frozen=True)
class ZmpQpParams:
    """Options of the constrained MPC.

    backend: CasADi conic plugin, one of BACKENDS.
    slack_linear_weight, slack_quadratic_weight: w1 [1/m], w2 [1/m^2] on the polygon slack, > 0.
        w1 = 1e7 exceeds the terminal weight F = 1e6: the ZMP leaves the polygon only when no input
        keeps it inside, not to buy a smaller DCM error at the end of the window.
    warm_start: start each solve from the previous solution: the primal/dual guess of ``warm`` for
        every backend, and qpOASES additionally hot-starts from its own last active set (CasADi keeps
        the solver object). False builds a fresh backend per call: a true cold start.
    tolerance: feasibility/optimality tolerance handed to the iterative backends (osqp, proxqp, hpipm).
    max_iter: iteration limit of the backend.
    formulation: "condensed" (inputs only, dense, whitened Hessian), "stagewise" (states and inputs,
        sparse banded, the OCP structure HPIPM's Riccati solver needs) or "auto" (per backend).
    """

    backend: str = DEFAULT_BACKEND
    slack_linear_weight: float = 1e7
    slack_quadratic_weight: float = 1e6
    warm_start: bool = True
    tolerance: float = 1e-9
    max_iter: int = 10000
    formulation: str = "auto"

    def __post_init__(self):
        if self.backend not in BACKENDS:
            raise ConfigError("backend", f"must be one of {', '.join(BACKENDS)}; got {self.backend!r}")
        if self.formulation not in (*FORMULATIONS, "auto"):
            raise ConfigError("formulation", f"must be one of auto, {', '.join(FORMULATIONS)}; got {self.formulation!r}")
        if self.formulation == "auto":
            object.__setattr__(self, "formulation", _AUTO_FORMULATION[self.backend])
        if self.backend == "hpipm" and self.formulation != "stagewise":
            raise ConfigError("formulation", "hpipm needs the stagewise formulation")
        if self.backend == "daqp" and self.formulation != "condensed":
            raise ConfigError("formulation", "daqp needs a positive definite Hessian: use condensed")
        for name in ("slack_linear_weight", "slack_quadratic_weight", "tolerance"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v <= 0:
                raise ConfigError(name, f"must be positive, got {v:g}")
            object.__setattr__(self, name, v)
        if isinstance(self.max_iter, bool) or int(self.max_iter) != self.max_iter or self.max_iter < 1:
            raise ConfigError("max_iter", f"must be an integer >= 1, got {self.max_iter!r}")


@dataclass(frozen=True)
class ZmpConstraints:
    """Padded polygons of window samples 1 .. N and the moment offset of eq. 14.

    normals: (N, M, 2) unit outward normals (padding rows zero); offsets: (N, M) [m];
    moment_offset: (N+1, 2) [m], r_zmp,xy = r_vrp,xy - moment_offset (row 0 unused).
    """

    normals: np.ndarray
    offsets: np.ndarray
    moment_offset: np.ndarray

    @classmethod
    def from_polygons(cls, polygons: Sequence[Polygon], moment_offset: np.ndarray | None = None,
                      rows: int | None = None) -> "ZmpConstraints":
        """polygons[k-1] is the support polygon of window sample k (k = 1 .. N).

        rows: constraint rows per sample (default: the most edges of any polygon in the window).
        """
        if len(polygons) < 1:
            raise ConfigError("polygons", "need one polygon per window sample, got none")
        rows = max(p.rows for p in polygons) if rows is None else rows
        padded = [p.padded(rows) for p in polygons]
        n = len(padded)
        d = np.zeros((n + 1, 2)) if moment_offset is None else np.asarray(moment_offset, dtype=float)
        if d.shape != (n + 1, 2) or not np.all(np.isfinite(d)):
            raise ConfigError("moment_offset", f"must be finite with shape ({n + 1}, 2), got {d.shape}")
        return cls(np.stack([g for g, _ in padded]), np.stack([h for _, h in padded]), d)

    @property
    def n(self) -> int:
        return self.normals.shape[0]

    @property
    def rows(self) -> int:
        return self.normals.shape[1]

    def violation(self, zmp_xy: np.ndarray) -> np.ndarray:
        """max_i (G_ki p_k - h_ki)^+ for the ZMP of samples 1..N, zmp_xy (N+1, 2) -> (N,) [m]."""
        g = np.einsum("kmi,ki->km", self.normals, zmp_xy[1:]) - self.offsets
        return np.maximum(np.max(g, axis=1), 0.0)


def zmp_from_vrp(vrp: np.ndarray, moment_offset: np.ndarray) -> np.ndarray:
    """Horizontal ZMP (K, 2) from the VRP (K, 3): eCMP_xy = VRP_xy (eq. 11), then eq. 14."""
    return np.asarray(vrp)[:, :2] - moment_offset


@dataclass(frozen=True)
class ZmpQp:
    """The assembled QP: minimise 1/2 w'Hw + g'w s.t. lba <= A w <= uba, lbx <= w <= ubx.

    ``split(w)`` maps a primal solution to (u_x, u_y, slack), each (N,).
    """

    h: np.ndarray
    g: np.ndarray
    a: np.ndarray
    lba: np.ndarray
    uba: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    n: int
    rows: int
    formulation: str
    whitening: np.ndarray | None = None  # condensed: L^{-T} (N, N), u_axis = whitening @ v_axis

    def split(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = self.n
        if self.formulation == "condensed":
            return self.whitening @ w[:n], self.whitening @ w[n:2 * n], w[2 * n:]
        u = w.reshape(n, 7)[:, :3]  # stage-wise [u_0 x_1 u_1 ... x_N]: u_k then x_{k+1}
        return u[:, 0], u[:, 1], u[:, 2]


def build_zmp_qp(window: MpcWindow, params: MpcParams, constraints: ZmpConstraints,
                 options: ZmpQpParams) -> ZmpQp:
    """Assemble the coupled x-y QP for the window (pure function, no solver).

    The condensed Hessian of eq. 19 has cond ~1e7 (F = 1e6, R = 1e-4), which stalls first-order and
    interior-point backends. The QP is therefore posed in whitened inputs v = L^T u (H = L L^T, per
    axis), where the cost Hessian is the identity: u = L^{-T} v is recovered by back substitution.
    Variables w = [v_x (N), v_y (N), s (N)].
    """
    n, m = window.n, constraints.rows
    if constraints.n != n:
        raise ConfigError("polygons", f"need one polygon per window sample 1..N = {n}, got {constraints.n}")
    cond = condense(window, params)
    chol = cholesky(cond.hessian, lower=True)
    l_inv_t = solve_triangular(chol, np.eye(n), lower=True).T  # L^{-T}
    h = np.eye(3 * n)
    h[2 * n:, 2 * n:] *= options.slack_quadratic_weight
    gw = l_inv_t.T @ cond.gradient[:, :2]  # L^{-1} g per axis
    g = np.concatenate([gw[:, 0], gw[:, 1], options.slack_linear_weight * np.ones(n)])
    y_free = cond.phi_y0 @ cond.x0[:, :2]  # (N, 2) VRP xy at u = 0
    y_v = cond.phi_yu @ l_inv_t  # VRP per unit of whitened input
    gx, gy = constraints.normals[..., 0], constraints.normals[..., 1]  # (N, M)
    a = np.zeros((n, m, 3 * n))
    a[:, :, :n] = gx[..., None] * y_v[:, None, :]
    a[:, :, n:2 * n] = gy[..., None] * y_v[:, None, :]
    a[np.arange(n), :, 2 * n + np.arange(n)] = -1.0
    rhs = constraints.offsets - np.einsum("kmi,ki->km", constraints.normals,
                                          y_free - constraints.moment_offset[1:])
    lbx = np.concatenate([-np.inf * np.ones(2 * n), np.zeros(n)])
    return ZmpQp(h, g, a.reshape(n * m, 3 * n), np.full(n * m, -np.inf), rhs.reshape(-1), lbx,
                 np.full(3 * n, np.inf), n, m, "condensed", l_inv_t)


def build_stagewise_zmp_qp(window: MpcWindow, params: MpcParams, constraints: ZmpConstraints,
                           options: ZmpQpParams) -> ZmpQp:
    """The same QP with states kept as variables: banded, O(N) for a structure-exploiting solver.

    Variables [u_0 x_1 u_1 ... x_{N-1} u_{N-1} x_N] with x_k = (xi_x, xi_dot_x, xi_y, xi_dot_y) and
    u_k = (xi_ddot_x, xi_ddot_y, s_{k+1}); the measured x_0 is not a variable (an equality-bounded
    state stalls interior-point solvers), its contribution moves into the bounds of stage 0. Rows per
    stage k: the dynamics A x_k + B u_k - x_{k+1} = 0 (eq. 18), then the polygon of sample k+1
    written through x_{k+1} = A x_k + B u_k, so every constraint of stage k involves stage k only
    (HPIPM's layout [gap_0 lincon_0 gap_1 lincon_1 ...]).
    """
    n, m = window.n, constraints.rows
    if constraints.n != n:
        raise ConfigError("polygons", f"need one polygon per window sample 1..N = {n}, got {constraints.n}")
    a1, b1 = transition(window.dt)
    a = np.kron(np.eye(2), a1)  # (4, 4)
    b = np.zeros((4, 3))
    b[:2, 0], b[2:, 1] = b1, b1
    c = output_rows(window.omega, window.omega_dot)  # (N+1, 2)
    q, r = params.vrp_weight, params.input_weight
    f = np.tile([params.terminal_dcm_weight, params.terminal_dcm_velocity_weight], 2)
    x0 = np.array([window.xi0[0], window.xi_dot0[0], window.xi0[1], window.xi_dot0[1]])
    nv, nr = 7 * n, n * (4 + m)
    h = np.zeros((nv, nv))
    g = np.zeros(nv)
    am = np.zeros((nr, nv))
    lba, uba = np.zeros(nr), np.zeros(nr)

    def cxy(k):
        out = np.zeros((2, 4))
        out[0, :2], out[1, 2:] = c[k], c[k]
        return out

    for k in range(1, n + 1):  # VRP error of samples 1..N and the terminal DCM error
        ix = slice(7 * k - 4, 7 * k)
        h[ix, ix] += q * cxy(k).T @ cxy(k)
        g[ix] -= q * cxy(k).T @ window.vrp[k, :2]
    ix = slice(7 * n - 4, 7 * n)
    h[ix, ix] += np.diag(f)
    g[ix] -= f * np.array([window.dcm[n, 0], window.dcm_dot[n, 0], window.dcm[n, 1], window.dcm_dot[n, 1]])
    for k in range(n):
        iu = slice(7 * k, 7 * k + 3)
        h[iu, iu] = np.diag([r, r, options.slack_quadratic_weight])
        g[7 * k + 2] = options.slack_linear_weight
        row = k * (4 + m)
        gk = constraints.normals[k]  # polygon of sample k + 1, (M, 2)
        rows = slice(row + 4, row + 4 + m)
        am[row:row + 4, iu] = b
        am[row:row + 4, 7 * k + 3:7 * k + 7] = -np.eye(4)
        am[rows, iu] = gk @ cxy(k + 1) @ b
        am[rows, 7 * k + 2] -= 1.0
        lba[rows] = -np.inf
        uba[rows] = constraints.offsets[k] + gk @ constraints.moment_offset[k + 1]
        if k == 0:  # x_0 is data
            lba[row:row + 4] = uba[row:row + 4] = -a @ x0
            uba[rows] -= gk @ cxy(1) @ a @ x0
        else:
            ix = slice(7 * k - 4, 7 * k)
            am[row:row + 4, ix] = a
            am[rows, ix] = gk @ cxy(k + 1) @ a
    lbx, ubx = np.full(nv, -np.inf), np.full(nv, np.inf)
    lbx[2:nv:7] = 0.0  # slacks
    return ZmpQp(h, g, am, lba, uba, lbx, ubx, n, m, "stagewise")


@lru_cache(maxsize=None)
def _stagewise_sparsity(n: int, m: int) -> tuple[ca.Sparsity, ca.Sparsity]:
    nv, nr = 7 * n, n * (4 + m)
    h = np.zeros((nv, nv))
    a = np.zeros((nr, nv))
    for k in range(n):
        h[7 * k:7 * k + 3, 7 * k:7 * k + 3] = np.eye(3)
        h[7 * k + 3:7 * k + 7, 7 * k + 3:7 * k + 7] = 1.0
        row = k * (4 + m)
        a[row:row + 4 + m, max(7 * k - 4, 0):7 * k + 3] = 1.0
        a[row:row + 4, 7 * k + 3:7 * k + 7] = np.eye(4)
    return _pattern(h), _pattern(a)


def _pattern(mask: np.ndarray) -> ca.Sparsity:
    """Sparsity of the nonzeros of a 0/1 mask (``ca.DM(dense).sparsity()`` would be dense)."""
    rows, cols = np.nonzero(mask)
    return ca.Sparsity.triplet(mask.shape[0], mask.shape[1], rows.tolist(), cols.tolist())


def _sparsities(n: int, m: int, formulation: str) -> tuple[ca.Sparsity, ca.Sparsity]:
    if formulation == "stagewise":
        return _stagewise_sparsity(n, m)
    a = np.zeros((n, m, 3 * n))
    a[:, :, :2 * n] = 1.0
    a[np.arange(n), :, 2 * n + np.arange(n)] = 1.0
    return ca.Sparsity.diag(3 * n), _pattern(a.reshape(n * m, 3 * n))


def _backend_options(options: ZmpQpParams, n: int, m: int) -> dict:
    tol, it = options.tolerance, int(options.max_iter)
    base = {"error_on_fail": False}
    if options.backend == "qpoases":
        return {**base, "printLevel": "none", "nWSR": it, "sparse": False}
    if options.backend == "daqp":
        return {**base, "daqp": {"iter_limit": it}}
    if options.backend == "osqp":
        return {**base, "warm_start_primal": options.warm_start, "warm_start_dual": options.warm_start,
                "osqp": {"verbose": False, "eps_abs": tol, "eps_rel": tol, "max_iter": it,
                         "polish": True}}
    if options.backend == "proxqp":
        return {**base, "proxqp": {"eps_abs": tol, "eps_rel": 0.0, "max_iter": it}}
    # hpipm: stage-wise structure, 4 states and 3 inputs per stage, M polygon rows per stage.
    # "inf": one-sided rows get a finite far bound; CasADi's default 1e8 keeps the complementarity
    # residual of the unused side above any tolerance (measured: iteration limit instead of 26 its).
    return {**base, "inf": 1e4, "N": n, "nx": [0] + [4] * n, "nu": [3] * n + [0], "ng": [m] * n + [0],
            "hpipm": {"iter_max": it, "res_g_max": tol, "res_b_max": tol, "res_d_max": tol,
                      "res_m_max": tol, "mode": "robust", "warm_start": int(options.warm_start)}}


@lru_cache(maxsize=None)
def _conic(backend: str, n: int, m: int, options: ZmpQpParams) -> ca.Function:
    hs, asp = _sparsities(n, m, options.formulation)
    opts = _backend_options(options, n, m)
    if options.formulation == "stagewise" and backend == "qpoases":
        opts["sparse"] = True
    return ca.conic(f"zmp_qp_{backend}", backend, {"h": hs, "a": asp}, opts)


@dataclass(frozen=True)
class ZmpQpResult:
    """Solution of the constrained MPC and how the solve went.

    solution: trajectories (x, y from the QP, z from the Riccati recursion); zmp: (N+1, 2) [m];
    slack: (N,) [m]; violation: (N,) max edge violation of the ZMP per sample [m] (hard polygon);
    max_violation [m]; status: backend status string; success; iterations (-1 if not reported);
    solve_time: wall time of the conic call [s]; backend; primal, lam_x, lam_a: for warm starts.
    """

    solution: MpcSolution
    zmp: np.ndarray
    slack: np.ndarray
    violation: np.ndarray
    max_violation: float
    status: str
    success: bool
    iterations: int
    solve_time: float
    backend: str
    primal: np.ndarray = field(repr=False)
    lam_x: np.ndarray = field(repr=False)
    lam_a: np.ndarray = field(repr=False)


def solve_zmp_qp(window: MpcWindow, params: MpcParams, constraints: ZmpConstraints,
                 options: ZmpQpParams = ZmpQpParams(), warm: ZmpQpResult | None = None) -> ZmpQpResult:
    """Solve the constrained MPC; warm-start from ``warm`` (a previous result of the same size).

    Raises SolverError when the backend fails or returns non-finite numbers: the slacks make the
    QP always feasible, so a failure is a numerical one.
    """
    build = build_stagewise_zmp_qp if options.formulation == "stagewise" else build_zmp_qp
    qp = build(window, params, constraints, options)
    solver = _conic(options.backend, qp.n, qp.rows, options) if options.warm_start \
        else _conic.__wrapped__(options.backend, qp.n, qp.rows, options)
    args = dict(h=qp.h, g=qp.g, a=qp.a, lba=qp.lba, uba=qp.uba, lbx=qp.lbx, ubx=qp.ubx)
    if options.warm_start and warm is not None and warm.primal.size == qp.g.size and warm.lam_a.size == qp.uba.size:
        args.update(x0=warm.primal, lam_x0=warm.lam_x, lam_a0=warm.lam_a)
    start = time.perf_counter()
    out = solver(**args)
    elapsed = time.perf_counter() - start
    stats = solver.stats()
    elapsed = float(stats.get("t_wall_solver", 0.0)) or elapsed  # backend time without CasADi copies
    status = str(stats.get("return_status", stats.get("unified_return_status", "unknown")))
    w = np.asarray(out["x"]).ravel()
    if not stats.get("success", False) or not np.all(np.isfinite(w)):
        raise SolverError(options.backend, status, qp)
    n = qp.n
    u = np.zeros((n, 3))
    u[:, 0], u[:, 1], slack = qp.split(w)
    u[:, 2] = solve_riccati(window, params).u[:, 2]
    solution = solution_from_inputs(window, params, u, f"zmp_qp_{options.backend}")
    zmp = zmp_from_vrp(solution.vrp, constraints.moment_offset)
    violation = constraints.violation(zmp)
    return ZmpQpResult(solution, zmp, np.maximum(slack, 0.0), violation, float(np.max(violation)),
                       status, True, int(stats.get("iter_count", -1)), elapsed, options.backend, w,
                       np.asarray(out["lam_x"]).ravel(), np.asarray(out["lam_a"]).ravel())
