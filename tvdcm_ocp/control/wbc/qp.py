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
    """x: (n,) primal, lam_a: (m,) constraint multipliers, success, status string, solve_time [s];
    rows: (m,) A x when the feasibility check computed it (else None)."""

    x: np.ndarray
    lam_a: np.ndarray
    success: bool
    status: str
    solve_time: float
    rows: np.ndarray | None = None


class DenseQp:
    """CasADi conic for a fixed (n, m): H and A dense, or with fixed sparsity patterns.

    Called through CasADi's zero-copy buffer interface (numpy arrays bound once), which removes the
    numpy -> DM conversion that otherwise costs more than the solve itself for this size.

    The bound input arrays are attributes: ``h`` and ``a`` (the nonzeros of H and A, column-major),
    ``g``, ``lba``, ``uba``, ``lbx``, ``ubx``. A caller may fill them in place (the compiled
    whole-body assembly writes them directly) and call :meth:`solve` without arguments.
    ``rows(x)`` gives A x from the bound nonzeros (a compiled product for sparse A). A sparse A's
    product is ``rows_function`` (default :func:`~tvdcm_ocp.control.wbc.assembly.product_function`):
    (a, x, lba, uba, ...) -> (r, violation, r_max, ...), its further inputs and outputs bound to the
    arrays of ``rows_extra`` (the whole-body controller gets its torques from the same call).
    """

    def __init__(self, n: int, m: int, backend: str = "daqp", feasibility_tol: float = 1e-6,
                 h_pattern: ca.Sparsity | None = None, a_pattern: ca.Sparsity | None = None,
                 rows_function: ca.Function | None = None, rows_extra: dict | None = None):
        if backend not in BACKENDS:
            raise ConfigError("wbc.backend", f"must be one of {', '.join(BACKENDS)}; got {backend!r}")
        self.n, self.m, self.backend = n, m, backend
        self.feasibility_tol = feasibility_tol
        self.h_pattern = h_pattern if h_pattern is not None else ca.Sparsity.dense(n, n)
        self.a_pattern = a_pattern if a_pattern is not None else ca.Sparsity.dense(m, n)
        if self.h_pattern.shape != (n, n) or self.a_pattern.shape != (m, n):
            raise ValueError(f"patterns {self.h_pattern.shape}, {self.a_pattern.shape} do not fit n = {n}, m = {m}")
        options = {**_options(backend), "error_on_fail": True}  # a failed solve raises: no stats() per call
        self.solver = ca.conic("wbc", backend, {"h": self.h_pattern, "a": self.a_pattern}, options)
        self._buffer, self._trigger = self.solver.buffer()
        self._in = {k: np.zeros(self.solver.nnz_in(k)) for k in self.solver.name_in()}
        self._out = {k: np.zeros(self.solver.nnz_out(k)) for k in self.solver.name_out()}
        for i, k in enumerate(self.solver.name_in()):
            self._buffer.set_arg(i, memoryview(self._in[k]))
        for i, k in enumerate(self.solver.name_out()):
            self._buffer.set_res(i, memoryview(self._out[k]))
        self._in["lbx"][:] = -np.inf
        self._in["ubx"][:] = np.inf
        self.h, self.g, self.a = self._in["h"], self._in["g"], self._in["a"]
        self.lba, self.uba, self.lbx, self.ubx = self._in["lba"], self._in["uba"], self._in["lbx"], self._in["ubx"]
        # positions of the nonzeros in a column-major dense matrix (to load dense H and A)
        self._h_index = _dense_index(self.h_pattern)
        self._a_index = _dense_index(self.a_pattern)
        self._dense_a = self.a_pattern.is_dense()
        self._r = np.zeros(m)
        self._rows = None
        if not self._dense_a:
            from tvdcm_ocp.control.wbc.assembly import BufferCall, product_function

            fn = rows_function if rows_function is not None else product_function(self.a_pattern)
            self._x_rows = np.zeros(n)
            self._viol, self._rmax = np.zeros(1), np.zeros(1)
            extra = dict(rows_extra or {})  # further arguments and results of rows_function, by name
            args = {"a": self.a, "x": self._x_rows, "lba": self.lba, "uba": self.uba}
            results = {"r": self._r, "violation": self._viol, "r_max": self._rmax}
            args.update({k: extra[k] for k in fn.name_in() if k not in args})
            results.update({k: extra[k] for k in fn.name_out() if k not in results})
            self._rows = BufferCall(fn, args, results)
        self._success_status: str | None = None  # the backend's status of a successful solve

    def dense_h(self) -> np.ndarray:
        """H (n, n) from the bound nonzeros."""
        return _densify(self.h, self.h_pattern)

    def dense_a(self) -> np.ndarray:
        """A (m, n) from the bound nonzeros."""
        return _densify(self.a, self.a_pattern)

    def rows(self, x: np.ndarray) -> np.ndarray:
        """A x (m,) for the bound A (a buffer overwritten by the next call)."""
        if self._dense_a:
            return np.dot(self.a.reshape(self.n, self.m).T, x, out=self._r)
        self._x_rows[:] = x
        self._rows()
        return self._r

    def _violation(self, x: np.ndarray) -> tuple[float, float]:
        """(max(0, lba - A x, A x - uba), max(1, |A x|))."""
        r = self.rows(x)
        if self._dense_a:
            viol = max(0.0, float((self.lba - r).max()), float((r - self.uba).max()))
            return viol, max(1.0, float(np.abs(r).max()))
        return float(self._viol[0]), float(self._rmax[0])

    def solve(self, H=None, g=None, A=None, lba=None, uba=None, lbx=None, ubx=None) -> QpSolution:
        """Solve; success needs the backend's flag, a finite x and lba - tol <= A x <= uba + tol.

        Arguments given (dense H (n, n), A (m, n), vectors) are copied into the bound inputs first;
        those left out are used as they are."""
        inp, out = self._in, self._out
        start = time.perf_counter()
        if H is not None:
            inp["h"][:] = np.ravel(H, order="F")[self._h_index]  # CasADi stores matrices column-major
        if A is not None:
            inp["a"][:] = np.ravel(A, order="F")[self._a_index]
        if g is not None:
            inp["g"][:] = g
        if lba is not None:
            inp["lba"][:] = lba
        if uba is not None:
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
            success = True
            if self._success_status is None:
                self._success_status = str(self._buffer.stats().get("return_status", "unknown"))
            status = self._success_status
        except RuntimeError as exc:
            success = False
            message = str(exc)
            if "process failed" in message:  # the backend's own failure (error_on_fail)
                status = str(self._buffer.stats().get("return_status", "unknown"))
            else:  # a backend may still throw on malformed data
                status = f"exception: {message.splitlines()[-1][:80]}"
        elapsed = time.perf_counter() - start
        x = out["x"].copy()
        lam_a = out["lam_a"].copy()
        rows = None
        if success:
            if not np.isfinite(x).all():
                success, status = False, f"{status} (non-finite x)"
            else:
                viol, scale = self._violation(x)
                rows = self._r.copy()
                if viol > self.feasibility_tol * scale:
                    success, status = False, f"{status} (constraint violation {viol:.2e})"
        if not success:  # never warm-start from a failed solution
            for k in ("x", "lam_x", "lam_a"):
                out[k][:] = 0.0
        return QpSolution(x, lam_a, success, status, elapsed, rows if success else None)


def _dense_index(pattern: ca.Sparsity) -> np.ndarray:
    rows, cols = pattern.get_triplet()
    return np.asarray(rows, dtype=np.intp) + pattern.size1() * np.asarray(cols, dtype=np.intp)


def _densify(nonzeros: np.ndarray, pattern: ca.Sparsity) -> np.ndarray:
    dense = np.zeros(pattern.size1() * pattern.size2())
    dense[_dense_index(pattern)] = nonzeros
    return dense.reshape(pattern.size2(), pattern.size1()).T
