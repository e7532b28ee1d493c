"""A dense QP  min 1/2 x^T H x + g^T x  s.t.  lba <= A x <= uba, lbx <= x <= ubx  via CasADi ``conic``.

One solver instance per problem shape; every call is warm-started from the previous solution
(primal and dual), and active-set backends (qpOASES) additionally hot-start internally.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from tvdcm_ocp.errors import ConfigError

BACKENDS = ("qpoases", "daqp", "proxqp", "osqp")


def _options(backend: str) -> dict:
    common = {"error_on_fail": False}
    if backend == "qpoases":
        return {**common, "printLevel": "none", "sparse": False, "schur": False,
                "enableRegularisation": True, "terminationTolerance": 1e-9}
    if backend == "daqp":
        return {**common}
    if backend == "osqp":
        return {**common, "warm_start_primal": True, "warm_start_dual": True,
                "osqp": {"verbose": False, "eps_abs": 1e-8, "eps_rel": 1e-8, "polish": True,
                         "max_iter": 20000}}
    if backend == "proxqp":
        return {**common, "warm_start_primal": True, "warm_start_dual": True,
                "proxqp": {"eps_abs": 1e-9, "backend": "dense"}}
    raise ConfigError("wbc.backend", f"must be one of {', '.join(BACKENDS)}; got {backend!r}")


@dataclass(frozen=True)
class QpSolution:
    """x: (n,) primal, lam_a: (m,) constraint multipliers, success, status string, solve_time [s]."""

    x: np.ndarray
    lam_a: np.ndarray
    success: bool
    status: str
    solve_time: float


class DenseQp:
    """CasADi conic for a fixed (n, m) with dense H and A.

    Called through CasADi's zero-copy buffer interface (numpy arrays bound once), which removes the
    numpy -> DM conversion that otherwise costs more than the solve itself for this size.
    """

    def __init__(self, n: int, m: int, backend: str = "daqp", feasibility_tol: float = 1e-6):
        if backend not in BACKENDS:
            raise ConfigError("wbc.backend", f"must be one of {', '.join(BACKENDS)}; got {backend!r}")
        self.n, self.m, self.backend = n, m, backend
        self.feasibility_tol = feasibility_tol
        spec = {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity.dense(m, n)}
        self.solver = ca.conic("wbc", backend, spec, _options(backend))
        self._buffer, self._trigger = self.solver.buffer()
        self._in = {k: np.zeros(self.solver.nnz_in(k)) for k in self.solver.name_in()}
        self._out = {k: np.zeros(self.solver.nnz_out(k)) for k in self.solver.name_out()}
        for i, k in enumerate(self.solver.name_in()):
            self._buffer.set_arg(i, memoryview(self._in[k]))
        for i, k in enumerate(self.solver.name_out()):
            self._buffer.set_res(i, memoryview(self._out[k]))
        self._in["lbx"][:] = -np.inf
        self._in["ubx"][:] = np.inf

    def solve(self, H, g, A, lba, uba, lbx=None, ubx=None) -> QpSolution:
        """Solve; success needs the backend's flag, a finite x and lba - tol <= A x <= uba + tol."""
        inp, out = self._in, self._out
        start = time.perf_counter()
        inp["h"][:] = np.ravel(H, order="F")
        inp["a"][:] = np.ravel(A, order="F")  # CasADi stores dense matrices column-major
        inp["g"][:] = g
        inp["lba"][:] = lba
        inp["uba"][:] = uba
        if lbx is not None:
            inp["lbx"][:] = lbx
        if ubx is not None:
            inp["ubx"][:] = ubx
        inp["x0"][:] = out["x"]  # warm start from the previous solution
        inp["lam_x0"][:] = out["lam_x"]
        inp["lam_a0"][:] = out["lam_a"]
        try:
            self._trigger()
            stats = self._buffer.stats()
            success = bool(stats.get("success", False))
            status = str(stats.get("return_status", "unknown"))
        except RuntimeError as exc:  # a backend may still throw on malformed data
            success, status = False, f"exception: {str(exc).splitlines()[-1][:80]}"
        elapsed = time.perf_counter() - start
        x = out["x"].copy()
        lam_a = out["lam_a"].copy()
        if success:
            if not np.isfinite(x).all():
                success, status = False, f"{status} (non-finite x)"
            else:
                r = A @ x
                viol = max(float(np.max(lba - r, initial=0.0)), float(np.max(r - uba, initial=0.0)))
                if viol > self.feasibility_tol * max(1.0, float(np.max(np.abs(r), initial=0.0))):
                    success, status = False, f"{status} (constraint violation {viol:.2e})"
        if not success:  # never warm-start from a failed solution
            for k in ("x", "lam_x", "lam_a"):
                out[k][:] = 0.0
        return QpSolution(x, lam_a, success, status, elapsed)
