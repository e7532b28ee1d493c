"""Constrained DCM MPC: eq. 19 with the ZMP kept inside the support polygon, x and y in one QP.

The VRP of window sample k (k = 1 .. N) is y_k = phi_y0 x_0 + phi_yu u (per axis, see
:mod:`tvdcm_ocp.planning.mpc_problem`). The horizontal eCMP equals the horizontal VRP (eq. 11
only shifts z), and eq. 14 gives the ZMP, r_zmp,xy = r_vrp,xy - d_k with the moment offset
d_k = [tau_y, -tau_x] / (m (g + zdd)) (zero when the planned moments are zero). With the polygon
G_k p <= h_k of sample k (unit normals) the constraints, softened by one slack per sample, are

    G_k (y_xy,k - d_k) <= h_k + s_k,  s_k >= 0,

and the cost adds w1 sum s_k + w2/2 sum s_k^2 (an exact L1 penalty: s = 0 whenever the hard
problem is feasible and w1 exceeds its multipliers). Three formulations of the same QP, solved with
CasADi ``conic``: "condensed" (inputs and slacks only, :func:`build_zmp_qp`) for the dense
active-set backends, "stagewise" (states kept, banded, :func:`build_stagewise_zmp_qp`) for HPIPM's
Riccati-based interior point, and "rows" (the default, :func:`solve_by_row_generation`): the
condensed QP without slacks over only the polygon rows that can matter, grown until every row holds,
then checked against the exact-penalty condition, with the slacked condensed QP as the fallback. All
three return the optimum of the same slacked QP (see :func:`solve_by_row_generation` for why).
The z axis stays unconstrained; it is solved with the same cached condensed factorisation.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Sequence

import casadi as ca
import numpy as np

from tvdcm_ocp.errors import ConfigError, SolverError
from tvdcm_ocp.planning.mpc_problem import (
    MpcParams,
    MpcSolution,
    MpcWindow,
    output_rows,
    prediction_matrices,
    solution_from_inputs,
    transition,
)
from tvdcm_ocp.planning.support_polygon import Polygon

BACKENDS = ("daqp", "qpoases", "osqp", "proxqp", "hpipm")
DEFAULT_BACKEND = "daqp"  # with row generation: fastest measured at N = 100 (README, mpc section)
FORMULATIONS = ("condensed", "stagewise", "rows")
# hpipm needs the stage-wise OCP structure; posed as one dense stage it hit its iteration limit
# after 0.2-4 s on N = 100 windows (measured), so "auto" gives it the stage-wise QP. DAQP re-factors
# the whole QP on every call (CasADi's plugin has no warm start) at a cost ~ rows x variables per
# active-set iteration, which row generation keeps small.
_AUTO_FORMULATION = {"daqp": "rows", "qpoases": "condensed", "osqp": "condensed", "proxqp": "condensed",
                     "hpipm": "stagewise"}
_ROW_TOLERANCE = 1e-10  # [m] a polygon row violated by more than this joins the working rows
_SEED_MARGIN = 0.02  # [m] rows this close to violation at the unconstrained optimum seed the working rows
# (with the look-ahead, measured at N = 100 on 0.05-0.125 m pushes: 1 round instead of 2-4; row
# generation stays exact for any seed)
_MAX_ROUNDS = 20  # row-generation rounds before falling back to the slacked condensed QP


@dataclass(frozen=True)
class ZmpQpParams:
    """Options of the constrained MPC.

    backend: CasADi conic plugin, one of BACKENDS.
    slack_linear_weight, slack_quadratic_weight: w1 [1/m], w2 [1/m^2] on the polygon slack, > 0.
        w1 = 1e7 exceeds the terminal weight F = 1e6: the ZMP leaves the polygon only when no input
        keeps it inside, not to buy a smaller DCM error at the end of the window.
    warm_start: start each solve from the previous solution: the primal/dual guess of ``warm`` for
        every backend, and qpOASES additionally hot-starts from its own last active set (CasADi keeps
        the solver object); "rows" seeds its working rows with the rows active in ``warm``. False
        builds a fresh backend per call and seeds nothing from ``warm``: a true cold start.
    tolerance: feasibility/optimality tolerance handed to the iterative backends (osqp, proxqp, hpipm).
    max_iter: iteration limit of the backend.
    formulation: "condensed" (inputs only, dense, whitened Hessian), "stagewise" (states and inputs,
        sparse banded, the OCP structure HPIPM's Riccati solver needs), "rows" (condensed, row
        generation, no slack variables unless needed; dense backends) or "auto" (per backend).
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
        if self.backend == "daqp" and self.formulation == "stagewise":
            raise ConfigError("formulation", "daqp needs a positive definite Hessian: use condensed or rows")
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


@dataclass(frozen=True)
class CondensedFactors:
    """What eq. 19 in whitened inputs needs that depends only on omega over the window (and dt, weights).

    With H = L L^T (one N x N Hessian for every axis, :func:`condense`) and v = L^T u:
    l_inv_t (N, N): L^{-T}, u = l_inv_t @ v; y_v (N, N): VRP of samples 1..N per unit of v
    (phi_yu L^{-T}); phi_y0 (N, 2), phi_x0_last (2, 2): VRP and x_N per unit of x_0; phi_yu (N, N)
    and last (2, N) = S_N phi_xu for the gradient.
    """

    l_inv_t: np.ndarray
    y_v: np.ndarray
    phi_y0: np.ndarray
    phi_x0_last: np.ndarray
    phi_yu: np.ndarray
    last: np.ndarray
    params: MpcParams

    def whitened_gradient(self, window: MpcWindow) -> np.ndarray:
        """L^{-1} g for the three axes -> (N, 3); the unconstrained optimum is v = -this.

        Same arithmetic as :func:`condense` then L^{-1} (bitwise the previous assembly: OSQP at
        tolerance 1e-9 is sensitive to 1e-11 changes of g, measured).
        """
        x0 = np.stack([window.xi0, window.xi_dot0])  # (2, 3)
        q = self.params.vrp_weight
        f = np.array([self.params.terminal_dcm_weight, self.params.terminal_dcm_velocity_weight])
        y_err0 = self.phi_y0 @ x0 - window.vrp[1:]
        x_err0 = self.phi_x0_last @ x0 - np.stack([window.dcm[-1], window.dcm_dot[-1]])
        gradient = q * self.phi_yu.T @ y_err0 + self.last.T @ (f[:, None] * x_err0)
        return self.l_inv_t.T @ gradient


@lru_cache(maxsize=64)
def _factors(omega: bytes, omega_dot: bytes, dt: float, params: MpcParams) -> CondensedFactors:
    om, omd = np.frombuffer(omega), np.frombuffer(omega_dot)
    n = om.size - 1
    phi_x0, phi_xu, phi_y0, phi_yu = prediction_matrices(om, omd, dt)
    f = np.array([params.terminal_dcm_weight, params.terminal_dcm_velocity_weight])
    last = phi_xu[-2:, :]
    hessian = params.vrp_weight * phi_yu.T @ phi_yu + last.T @ (f[:, None] * last) \
        + params.input_weight * np.eye(n)  # as in condense()
    from scipy.linalg import cholesky, solve_triangular  # scipy only where a constrained MPC is solved

    chol = cholesky(hessian, lower=True)
    l_inv_t = solve_triangular(chol, np.eye(n), lower=True).T
    out = CondensedFactors(l_inv_t, phi_yu @ l_inv_t, phi_y0, phi_x0[-2:, :], phi_yu, last, params)
    for a in (out.l_inv_t, out.y_v, out.phi_y0, out.phi_x0_last, out.phi_yu, out.last):
        a.setflags(write=False)
    return out


def condensed_factors(window: MpcWindow, params: MpcParams) -> CondensedFactors:
    """Factors of the window, built once per omega trajectory and reused (warm restarts, push sweeps)."""
    return _factors(window.omega.tobytes(), window.omega_dot.tobytes(), window.dt, params)


def _polygon_rhs(factors: CondensedFactors, window: MpcWindow, constraints: ZmpConstraints) -> np.ndarray:
    """h_k - G_k (y_free,k - d_k): the polygon rows as G_k y_v v_k <= rhs -> (N, M) [m]."""
    y_free = factors.phi_y0 @ np.stack([window.xi0[:2], window.xi_dot0[:2]])  # (N, 2) VRP xy at v = 0
    return constraints.offsets - np.einsum("kmi,ki->km", constraints.normals, y_free - constraints.moment_offset[1:])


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
    fac = condensed_factors(window, params)
    h = np.eye(3 * n)
    h[2 * n:, 2 * n:] *= options.slack_quadratic_weight
    gw = fac.whitened_gradient(window)
    g = np.concatenate([gw[:, 0], gw[:, 1], options.slack_linear_weight * np.ones(n)])
    gx, gy = constraints.normals[..., 0], constraints.normals[..., 1]  # (N, M)
    a = np.zeros((n, m, 3 * n))
    a[:, :, :n] = gx[..., None] * fac.y_v[:, None, :]
    a[:, :, n:2 * n] = gy[..., None] * fac.y_v[:, None, :]
    a[np.arange(n), :, 2 * n + np.arange(n)] = -1.0
    rhs = _polygon_rhs(fac, window, constraints)
    lbx = np.concatenate([-np.inf * np.ones(2 * n), np.zeros(n)])
    return ZmpQp(h, g, a.reshape(n * m, 3 * n), np.full(n * m, -np.inf), rhs.reshape(-1), lbx,
                 np.full(3 * n, np.inf), n, m, "condensed", fac.l_inv_t)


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
    # batched over stages (a loop over k cost 2.7 ms at N = 100, measured)
    cxy = np.zeros((n + 1, 2, 4))  # VRP xy of sample k from x_k
    cxy[:, 0, :2], cxy[:, 1, 2:] = c, c
    ks = np.arange(1, n + 1)
    ix = 7 * ks[:, None] - 4 + np.arange(4)  # columns of x_k, k = 1..N
    h[ix[:, :, None], ix[:, None, :]] += q * np.einsum("kji,kjl->kil", cxy[1:], cxy[1:])  # VRP error of 1..N
    g[ix] -= q * np.einsum("kji,kj->ki", cxy[1:], window.vrp[1:, :2])
    h[ix[-1], ix[-1]] += f  # terminal DCM error
    g[ix[-1]] -= f * np.array([window.dcm[n, 0], window.dcm_dot[n, 0], window.dcm[n, 1], window.dcm_dot[n, 1]])
    iu = 7 * np.arange(n)[:, None] + np.arange(3)  # columns of u_k, k = 0..N-1
    h[iu, iu] = [r, r, options.slack_quadratic_weight]
    g[7 * np.arange(n) + 2] = options.slack_linear_weight
    row0 = (4 + m) * np.arange(n)
    dyn = row0[:, None] + np.arange(4)  # rows of the dynamics of stage k
    pol = row0[:, None] + 4 + np.arange(m)  # rows of the polygon of sample k + 1
    am[dyn[:, :, None], iu[:, None, :]] = b
    am[dyn, 7 * np.arange(n)[:, None] + 3 + np.arange(4)] = -1.0
    through = np.einsum("kmi,kij->kmj", constraints.normals, cxy[1:])  # G_{k+1} C_xy,k+1, (N, M, 4)
    am[pol[:, :, None], iu[:, None, :]] = through @ b
    am[pol, 7 * np.arange(n)[:, None] + 2] -= 1.0
    am[pol[1:, :, None], ix[:-1, None, :]] = through[1:] @ a
    am[dyn[1:, :, None], ix[:-1, None, :]] = a
    lba[pol] = -np.inf
    uba[pol] = constraints.offsets + np.einsum("kmi,ki->km", constraints.normals, constraints.moment_offset[1:])
    lba[dyn[0]] = uba[dyn[0]] = -a @ x0  # x_0 is data
    uba[pol[0]] -= through[0] @ a @ x0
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


@lru_cache(maxsize=None)
def _sparsities(n: int, m: int, formulation: str) -> tuple[ca.Sparsity, ca.Sparsity]:
    """Sparsity of H and A; "rows": the hard condensed QP over m working rows (no slack variables)."""
    if formulation == "stagewise":
        return _stagewise_sparsity(n, m)
    if formulation == "rows":
        return ca.Sparsity.diag(2 * n), ca.Sparsity.dense(m, 2 * n)
    a = np.zeros((n, m, 3 * n))
    a[:, :, :2 * n] = 1.0
    a[np.arange(n), :, 2 * n + np.arange(n)] = 1.0
    return ca.Sparsity.diag(3 * n), _pattern(a.reshape(n * m, 3 * n))


_NONZERO_INDEX: dict = {}  # Sparsity.hash() -> (sparsity, rows, cols)


def _nonzero_index(sp: ca.Sparsity) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of every nonzero in CasADi's (column-major) order."""
    key = sp.hash()
    hit = _NONZERO_INDEX.get(key)
    if hit is None or hit[0] != sp:
        rows, cols = sp.get_triplet()
        hit = _NONZERO_INDEX[key] = (sp, np.asarray(rows, dtype=np.intp), np.asarray(cols, dtype=np.intp))
    return hit[1], hit[2]


def _nonzeros(dense: np.ndarray, sp: ca.Sparsity) -> np.ndarray:
    """The entries of a dense array at the nonzeros of the solver's sparsity: a gather, not
    ``ca.DM(dense)`` + project (measured 75 ms for the 800 x 700 stage-wise A at N = 100)."""
    if sp.is_dense():
        return np.asarray(dense).ravel(order="F")
    rows, cols = _nonzero_index(sp)
    return dense[rows, cols]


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


@lru_cache(maxsize=256)
def _conic(backend: str, n: int, m: int, options: ZmpQpParams, formulation: str | None = None) -> ca.Function:
    """The conic Function for n window samples and m rows; formulation defaults to options'."""
    formulation = formulation or options.formulation
    hs, asp = _sparsities(n, m, formulation)
    opts = _backend_options(options, n, m)
    if formulation == "stagewise" and backend == "qpoases":
        opts["sparse"] = True
    return ca.conic(f"zmp_qp_{backend}", backend, {"h": hs, "a": asp}, opts)


@dataclass(frozen=True)
class ZmpQpResult:
    """Solution of the constrained MPC and how the solve went.

    solution: trajectories (x, y from the QP, z unconstrained); zmp: (N+1, 2) [m];
    slack: (N,) [m]; violation: (N,) max edge violation of the ZMP per sample [m] (hard polygon);
    max_violation [m]; status: backend status string; success; iterations (-1 if not reported);
    solve_time: wall time of the backend calls (buffered, no conversions), summed [s]; backend; primal, lam_x,
    lam_a: for warm starts, in the layout of the slacked condensed QP for "rows" (lam_a (N M,) of the
    polygon rows); wall_time: the whole call including assembly [s]; rounds: conic calls made
    (row generation: one per round, plus one if it fell back to the slacked QP); working_rows:
    polygon rows in the last row-generation round (all N M rows otherwise).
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
    wall_time: float = 0.0
    rounds: int = 1
    working_rows: int = -1


@dataclass(frozen=True)
class _Solve:
    """Internal: the x-y inputs of one formulation's solve and its bookkeeping."""

    u_xy: np.ndarray  # (N, 2)
    slack: np.ndarray  # (N,)
    primal: np.ndarray
    lam_x: np.ndarray
    lam_a: np.ndarray
    status: str
    iterations: int
    solve_time: float
    rounds: int
    working_rows: int


class _BufferedConic:
    """A conic Function called through ``Function.buffer()`` on preallocated nonzero arrays.

    The ordinary call converts every numpy argument to a DM (~60 ns per entry: 0.75 ms for a
    60 x 200 A, measured) and back; here the arguments are copied into fixed arrays the Function reads
    in place. Inputs are the nonzeros in CasADi's column-major order; absent bounds are infinite and
    absent guesses zero, as in the ordinary call. ``buffered=False``: the ordinary call on DMs built
    from those nonzeros, for hpipm, whose buffered re-calls return the first call's solution
    whatever the new data (CasADi 3.8.2, measured; the ordinary re-call is correct).
    """

    _DEFAULTS = {"lba": -np.inf, "lbx": -np.inf, "uba": np.inf, "ubx": np.inf}

    def __init__(self, solver: ca.Function, buffered: bool = True):
        self.solver = solver
        self.names = solver.name_in()
        self.inputs = [np.zeros(solver.nnz_in(i)) for i in range(solver.n_in())]
        self.outputs = {name: np.zeros(solver.nnz_out(i)) for i, name in enumerate(solver.name_out())}
        self.buffer = self.trigger = None
        if not buffered:
            return
        self.buffer, self.trigger = solver.buffer()
        for i, a in enumerate(self.inputs):
            self.buffer.set_arg(i, memoryview(a))
        for i, name in enumerate(solver.name_out()):
            self.buffer.set_res(i, memoryview(self.outputs[name]))

    def __call__(self, **args) -> tuple[dict, dict, float]:
        for name, a in zip(self.names, self.inputs):
            np.copyto(a, args.get(name, self._DEFAULTS.get(name, 0.0)))
        if self.buffer is None:
            return self._plain_call()
        start = time.perf_counter()
        self.trigger()
        elapsed = time.perf_counter() - start
        stats = self.buffer.stats()  # its t_wall_* accumulate over the buffer's calls: timed here instead
        return {k: v.copy() for k, v in self.outputs.items()}, stats, elapsed

    def _plain_call(self) -> tuple[dict, dict, float]:
        args = {name: ca.DM(self.solver.sparsity_in(i), a) for i, (name, a) in enumerate(zip(self.names, self.inputs))}
        start = time.perf_counter()
        out = self.solver(**args)
        elapsed = time.perf_counter() - start
        return {k: np.asarray(v).ravel() for k, v in out.items()}, self.solver.stats(), elapsed


@lru_cache(maxsize=256)
def _buffered(backend: str, n: int, m: int, options: ZmpQpParams, formulation: str) -> _BufferedConic:
    return _BufferedConic(_conic(backend, n, m, options, formulation), buffered=backend != "hpipm")


def _status(stats: dict) -> str:
    return str(stats.get("return_status", stats.get("unified_return_status", "unknown")))


def _solve_assembled(window, params, constraints, options, warm, formulation) -> _Solve:
    """One conic call on the slacked QP ("condensed" or "stagewise")."""
    build = build_stagewise_zmp_qp if formulation == "stagewise" else build_zmp_qp
    qp = build(window, params, constraints, options)
    if options.warm_start:
        solver = _buffered(options.backend, qp.n, qp.rows, options, formulation)
    else:  # a fresh backend: a true cold start
        solver = _BufferedConic(_conic.__wrapped__(options.backend, qp.n, qp.rows, options, formulation),
                                buffered=options.backend != "hpipm")
    hs, asp = _sparsities(qp.n, qp.rows, formulation)
    args = dict(h=_nonzeros(qp.h, hs), g=qp.g, a=_nonzeros(qp.a, asp), lba=qp.lba, uba=qp.uba, lbx=qp.lbx, ubx=qp.ubx)
    if options.warm_start and warm is not None and warm.primal.size == qp.g.size and warm.lam_a.size == qp.uba.size \
            and warm.lam_x.size == qp.g.size:
        args.update(x0=warm.primal, lam_x0=warm.lam_x, lam_a0=warm.lam_a)
    out, stats, elapsed = solver(**args)
    w = np.asarray(out["x"]).ravel()
    if not stats.get("success", False) or not np.all(np.isfinite(w)):
        raise SolverError(options.backend, _status(stats), qp)
    ux, uy, slack = qp.split(w)
    return _Solve(np.stack([ux, uy], axis=1), slack, w, np.asarray(out["lam_x"]).ravel(),
                  np.asarray(out["lam_a"]).ravel(), _status(stats), int(stats.get("iter_count", -1)), elapsed,
                  1, qp.n * qp.rows)


def _lookahead(work: np.ndarray, new: np.ndarray) -> np.ndarray:
    """Rows worth adding before they are violated: (N, M) mask.

    Active rows come in runs over consecutive samples (the ZMP slides along an edge), and a run
    grows a little each round when only violated rows are added (measured at N = 200: 6 rounds for
    one edge active on every sample). Each row index that gained rows is extended past its last new
    sample by as many samples as it now has working rows (geometric growth: O(log N) rounds). Extra
    rows change nothing but the subproblem size: the optimum is checked against every row anyway.
    """
    n = work.shape[0]
    extra = np.zeros_like(work)
    for i in np.nonzero(new.any(axis=0))[0]:
        last = int(np.nonzero(new[:, i])[0][-1])
        extra[last + 1:min(n, last + 1 + int(work[:, i].sum())), i] = True
    return extra


def _verify_active_set(active, normals, y_v, g, rhs, row_excess):
    """(v, lambda) if the rows ``active`` (N, M) are an optimal active set of the hard QP, else None.

    Equality-constrained optimum on those rows (H = I): v = -(g + A_W^T lambda) with
    A_W A_W^T lambda = -A_W g - rhs_W (Cholesky; a linearly dependent set is rejected). It is the
    optimum of the hard QP over all rows iff lambda >= 0, every row holds and the active rows are
    tight (KKT), all checked here; otherwise row generation runs as usual.
    """
    k, i = np.nonzero(active)
    if k.size == 0:
        return None
    from scipy.linalg import cho_factor, cho_solve

    rows = np.hstack([normals[k, i, 0, None] * y_v[k], normals[k, i, 1, None] * y_v[k]])
    try:
        lam_w = cho_solve(cho_factor(rows @ rows.T), -(rows @ g) - rhs[k, i])
    except np.linalg.LinAlgError:
        return None
    if not np.all(lam_w >= 0) or not np.all(np.isfinite(lam_w)):
        return None
    n = y_v.shape[0]
    v = -(g + rows.T @ lam_w).reshape(2, n).T
    excess = row_excess(v)
    if np.max(excess) > _ROW_TOLERANCE or np.max(np.abs(excess[k, i])) > _ROW_TOLERANCE:
        return None
    lam = np.zeros(active.shape)
    lam[k, i] = lam_w
    return v, lam


def solve_by_row_generation(window: MpcWindow, params: MpcParams, constraints: ZmpConstraints,
                            options: ZmpQpParams, warm: "ZmpQpResult | None" = None) -> _Solve:
    """The slacked condensed QP of :func:`build_zmp_qp`, solved through small hard QPs.

    1. Hard QP (no slacks) in the whitened inputs v over a working set W of polygon rows: the rows
       the unconstrained optimum v = -L^{-1} g violates or nearly violates (within 2 cm), extended
       along their runs (:func:`_lookahead`), plus the rows active in ``warm``; no row at all when
       that optimum is feasible (it is then the optimum). A relaxation
       of the hard QP over all N M rows: if its optimum satisfies every row (to 1e-10 m), it is the
       optimum of the full hard QP (a feasible minimiser of a relaxation). Otherwise the violated rows
       (and a look-ahead along their runs, :func:`_lookahead`) join W and it is solved again (W only
       grows: at most N M rows, in practice 1-3 rounds).
    2. Exact penalty: (v*, s = 0) with the rows' multipliers lambda and the slack bounds'
       mu_k = w1 - sum_i lambda_ki satisfies the KKT conditions of the slacked QP iff every mu_k >= 0,
       and that QP is strictly convex, so then it is its unique optimum. When some sample needs more
       than w1, or the hard QP is infeasible (a polygon the ZMP cannot reach), the slacked condensed
       QP is solved instead: the result is the optimum of the same QP in every case.
    With a warm start, the previous active set is first checked by one equality-constrained solve
    (:func:`_verify_active_set`, exact KKT check); when it is still optimal no backend is called.
    Every call hands the backend 2N variables and |W| rows instead of 3N and N M.
    """
    n, m = window.n, constraints.rows
    fac = condensed_factors(window, params)
    gw = fac.whitened_gradient(window)[:, :2]  # (N, 2)
    rhs = _polygon_rhs(fac, window, constraints)  # (N, M)
    normals = constraints.normals

    def row_excess(v):  # G_k y_v v - rhs for every row, (N, M) [m]
        return np.einsum("kmi,ki->km", normals, fac.y_v @ v) - rhs

    v = -gw
    excess = row_excess(v)
    lam = np.zeros((n, m))
    rounds, iterations, solve_time, status = 0, 0, 0.0, "unconstrained optimum feasible"
    g = gw.T.ravel()  # [v_x, v_y]
    work = np.zeros((n, m), dtype=bool)
    if np.any(excess > _ROW_TOLERANCE):  # else the unconstrained optimum is feasible, hence optimal
        work = excess > -_SEED_MARGIN
        work |= _lookahead(work, work)
        if options.warm_start and warm is not None and warm.lam_a.size == n * m:
            active = warm.lam_a.reshape(n, m) > 0
            verified = _verify_active_set(active, normals, fac.y_v, g, rhs, row_excess)
            if verified is not None:  # the previous active set is optimal here too: no backend call
                v, lam = verified
                work, status = active, "warm active set verified (KKT)"
            else:
                work |= active
    while work.any() and status != "warm active set verified (KKT)":
        rounds += 1
        if rounds > _MAX_ROUNDS:
            status = "fallback"
            break
        k, i = np.nonzero(work)
        rows = np.hstack([normals[k, i, 0, None] * fac.y_v[k], normals[k, i, 1, None] * fac.y_v[k]])
        # DAQP keeps no state between calls in CasADi's plugin (it sets up and frees its workspace in
        # every call), so the cached Function is no warm start: the working rows are.
        solver = _buffered(options.backend, n, k.size, options, "rows")
        out, stats, elapsed = solver(h=1.0, g=g, a=rows.ravel(order="F"), uba=rhs[k, i])
        solve_time += elapsed
        iterations += max(int(stats.get("iter_count", -1)), 0)
        x = np.asarray(out["x"]).ravel()
        if not stats.get("success", False) or not np.all(np.isfinite(x)):
            status = "fallback"  # e.g. infeasible: the slacks are needed
            break
        v = x.reshape(2, n).T
        lam[:] = 0.0
        lam[k, i] = np.asarray(out["lam_a"]).ravel()
        status = _status(stats)
        excess = row_excess(v)
        new = (excess > _ROW_TOLERANCE) & ~work
        if not new.any():
            break
        work |= new | _lookahead(work, new)
    mu = options.slack_linear_weight - lam.sum(axis=1)  # multipliers of s_k >= 0 at s = 0
    if status == "fallback" or np.any(mu < 0):
        full = _solve_assembled(window, params, constraints, options, None, "condensed")
        return _Solve(full.u_xy, full.slack, full.primal, full.lam_x, full.lam_a, f"{full.status} (slacked QP)",
                      full.iterations, solve_time + full.solve_time, rounds + 1, n * m)
    u_xy = fac.l_inv_t @ v
    primal = np.concatenate([v[:, 0], v[:, 1], np.zeros(n)])
    lam_x = np.concatenate([np.zeros(2 * n), -mu])  # CasADi's sign: negative at an active lower bound
    return _Solve(u_xy, np.zeros(n), primal, lam_x, lam.reshape(-1), status, iterations if rounds else 0,
                  solve_time, rounds, int(work.sum()))


def solve_zmp_qp(window: MpcWindow, params: MpcParams, constraints: ZmpConstraints,
                 options: ZmpQpParams = ZmpQpParams(), warm: ZmpQpResult | None = None) -> ZmpQpResult:
    """Solve the constrained MPC; warm-start from ``warm`` (a previous result of the same size).

    Raises SolverError when the backend fails or returns non-finite numbers: the slacks make the
    QP always feasible, so a failure is a numerical one.
    """
    start = time.perf_counter()
    n = window.n
    if constraints.n != n:
        raise ConfigError("polygons", f"need one polygon per window sample 1..N = {n}, got {constraints.n}")
    if options.formulation == "rows":
        sol = solve_by_row_generation(window, params, constraints, options, warm)
    else:
        sol = _solve_assembled(window, params, constraints, options, warm, options.formulation)
    fac = condensed_factors(window, params)
    u = np.zeros((n, 3))
    u[:, :2] = sol.u_xy
    u[:, 2] = -fac.l_inv_t @ fac.whitened_gradient(window)[:, 2]  # z unconstrained: H u = -g
    solution = solution_from_inputs(window, params, u, f"zmp_qp_{options.backend}")
    zmp = zmp_from_vrp(solution.vrp, constraints.moment_offset)
    violation = constraints.violation(zmp)
    return ZmpQpResult(solution, zmp, np.maximum(sol.slack, 0.0), violation, float(np.max(violation)),
                       sol.status, True, sol.iterations, sol.solve_time, options.backend, sol.primal,
                       sol.lam_x, sol.lam_a, time.perf_counter() - start, sol.rounds, sol.working_rows)
