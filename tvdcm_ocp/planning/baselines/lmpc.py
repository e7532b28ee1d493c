"""Wieber's linear MPC of the ZMP (Wieber 2006, "Trajectory free linear model predictive control
for stable walking in the presence of strong perturbations", Humanoids) on the cart-table of
:mod:`.cart_table`, both horizontal axes in one QP.

Over a horizon of n periods T, with the jerks U_a = (u_0 .. u_{n-1}) of axis a and the predicted
ZMPs Z_a = P_zs x_0,a + P_zu U_a (samples 1..n), the QP is

    min_U  sum_a  Q/2 |Z_a - Z_ref,a|^2 + R/2 |U_a|^2 + F/2 (xi_n,a - Z_ref,n,a)^2
    s.t.   G_j (Z_j - d_j) <= h_j,  j = 1..n   (the ZMP in the support polygon at t + j T),

with d_j the eCMP-to-ZMP moment offset of eq. 14 (Z is the cart-table's CMP) and xi_n = c_n + c_dot_n /
omega the DCM at the end of the horizon. F = 0 is Wieber's formulation; Q = 0 his trajectory-free
variant (jerk only, CentroidalControlCollection's LinearMpcZmp). The divergent mode c ~ e^{omega t}
has a zero ZMP, so the ZMP cost cannot see it: with F = 0, Q = 1, R = 1e-6 the receding-horizon
loop diverged (measured: period 0.1 s, horizon 1.6 s on 0.2 s double supports; 0.02 s, 1.2 s on
CCC's scenario). The terminal DCM term (a soft form of Sherikov et al. 2014's capturability
constraint) makes it visible; F = 1e3 by default. The QP is solved with CasADi ``conic`` and the backends of
:mod:`tvdcm_ocp.planning.zmp_qp` (``ZmpQpParams``: backend, tolerance, iteration limit).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from tvdcm_ocp.errors import ConfigError, SolverError
from tvdcm_ocp.planning.baselines.cart_table import CartTable
from tvdcm_ocp.planning.zmp_qp import ZmpQpParams, _backend_options, _BufferedConic  # the toolbox's QP backends

DENSE_BACKENDS = ("daqp", "qpoases", "osqp", "proxqp")  # hpipm needs the stage-wise OCP structure


@dataclass(frozen=True)
class LmpcParams:
    """horizon_time [s] and period T [s] of the MPC (a multiple of the plan's dt; re-solved every T);
    zmp_weight Q [1/m^2] (0: trajectory-free), jerk_weight R [s^6/m^2] > 0; margin: the support polygon
    shrunk by this [m]; qp: the QP backend (a dense one: daqp, qpoases, osqp, proxqp)."""

    horizon_time: float = 1.6
    period: float = 0.05
    zmp_weight: float = 1.0
    jerk_weight: float = 1e-6
    terminal_dcm_weight: float = 1e3
    margin: float = 0.01
    qp: ZmpQpParams = field(default_factory=ZmpQpParams)

    def __post_init__(self):
        for name in ("horizon_time", "period", "jerk_weight"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
                raise ConfigError(f"planner.lmpc.{name}", f"must be a positive number, got {v!r}")
        for name in ("zmp_weight", "terminal_dcm_weight", "margin"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v < 0:
                raise ConfigError(f"planner.lmpc.{name}", f"must be a non-negative number, got {v!r}")
        if self.horizon_time < self.period - 1e-12:
            raise ConfigError("planner.lmpc.horizon_time", f"{self.horizon_time:g} s is shorter than one period "
                                                           f"({self.period:g} s)")
        if self.qp.backend not in DENSE_BACKENDS:
            raise ConfigError("planner.lmpc.backend", f"must be one of {', '.join(DENSE_BACKENDS)}; "
                                                      f"got {self.qp.backend!r}")

    @property
    def steps(self) -> int:
        return int(round(self.horizon_time / self.period))


@dataclass(frozen=True)
class LmpcSolution:
    """jerk (n, 2) [m/s^3], zmp (n, 2) predicted at samples 1..n [m], status, solve_time [s]."""

    jerk: np.ndarray
    zmp: np.ndarray
    status: str
    solve_time: float


class LinearMpc:
    """The QP of the module docstring for one horizon length and polygon row count; owns its solver."""

    def __init__(self, model: CartTable, params: LmpcParams, rows: int):
        self.model, self.params, self.rows = model, params, rows
        n = self.n = params.steps
        pxs, pxu, self.pzs, self.pzu = model.prediction(n)
        to_dcm = np.array([1.0, 1.0 / model.omega, 0.0])
        self.dcm_s, self.dcm_u = to_dcm @ pxs[-3:], to_dcm @ pxu[-3:]  # xi_n = dcm_s x_0 + dcm_u U
        hx = params.zmp_weight * self.pzu.T @ self.pzu + params.jerk_weight * np.eye(n) \
            + params.terminal_dcm_weight * np.outer(self.dcm_u, self.dcm_u)
        self.hessian = np.kron(np.eye(2), hx)
        opts = _backend_options(params.qp, 2 * n, n * rows)
        conic = ca.conic("lmpc", params.qp.backend, {"h": ca.Sparsity.dense(2 * n, 2 * n),
                                                     "a": ca.Sparsity.dense(n * rows, 2 * n)}, opts)
        self.solver = _BufferedConic(conic)  # arguments copied into fixed buffers: no DM conversion per call
        self._h = self.hessian.ravel(order="F")

    def matrices(self, x0: np.ndarray, zref: np.ndarray, normals: np.ndarray, offsets: np.ndarray,
                 moment_offset: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(H (2n, 2n), g (2n,), A (n M, 2n), ub (n M,)) for the state x0 (2, 3), references zref (n, 2),
        polygons G (n, M, 2), h (n, M) and moment offsets d (n, 2) of samples 1..n; U = (U_x, U_y)."""
        n, p = self.n, self.params
        free = x0 @ self.pzs.T  # (2, n): the ZMP with zero jerk
        g = p.zmp_weight * (self.pzu.T @ (free - zref.T).T).T  # (2, n)
        g += p.terminal_dcm_weight * np.outer(x0 @ self.dcm_s - zref[-1], self.dcm_u)
        g = g.ravel()  # axis-major
        d = np.zeros((n, 2)) if moment_offset is None else moment_offset
        a = np.concatenate([normals[..., 0:1] * self.pzu[:, None, :], normals[..., 1:2] * self.pzu[:, None, :]],
                           axis=2).reshape(n * self.rows, 2 * n)
        ub = (offsets - np.einsum("jmi,ji->jm", normals, free.T - d)).ravel()
        return self.hessian, g, a, ub

    def solve(self, x0, zref, normals, offsets, moment_offset=None) -> LmpcSolution:
        x0 = np.asarray(x0, dtype=float)
        h, g, a, ub = self.matrices(x0, np.asarray(zref, dtype=float), np.asarray(normals, dtype=float),
                                    np.asarray(offsets, dtype=float), moment_offset)
        out, stats, elapsed = self.solver(h=self._h, g=g, a=a.ravel(order="F"), uba=ub)
        u = np.asarray(out["x"]).ravel()
        status = str(stats.get("return_status", stats.get("unified_return_status", "unknown")))
        if not stats.get("success", False) or not np.all(np.isfinite(u)):
            raise SolverError(self.params.qp.backend, status, (h, g, a, ub))
        jerk = u.reshape(2, self.n).T
        zmp = (x0 @ self.pzs.T).T + self.pzu @ jerk
        return LmpcSolution(jerk, zmp, status, elapsed)
