"""The step adjustment's QPs on one candidate surface, one class per way of solving them behind
one interface (``search(data, candidates, rows_on, second, name) -> (found, QPs solved, last
failure)``), chosen once by the backend (:func:`surface_search`):

* :class:`MappedDaqp`: every step-time candidate in one compiled call, DAQP mapped over them
  inside the CasADi Function (:func:`~.step_qp.step_search_function`);
* :class:`EachCandidate`: any dense backend, the unconstrained optimum where it keeps every row,
  else one QP per candidate (:func:`~.step_qp.step_qp_function` gives the data).

``found``: (cost, candidate index, x (4,)) of every candidate solved.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from tvdcm_ocp.codegen import CodegenOptions, CompiledKernel, bundled_solver_flags, packed_inputs
from tvdcm_ocp.control.wbc.qp import DenseQp
from tvdcm_ocp.control.walking.params import StepAdjustmentParams
from tvdcm_ocp.control.walking.step_qp import N_ROWS, step_qp_function, step_search_function
from tvdcm_ocp.control.walking.touchdown import Candidate
from tvdcm_ocp.errors import CodegenError


class EachCandidate:
    """A QP of the backend per candidate whose unconstrained optimum breaks a row."""

    def __init__(self, params: StepAdjustmentParams, options: CodegenOptions = CodegenOptions()):
        self.params = params
        self.kernel = CompiledKernel.build(step_qp_function(), options)
        self.qp = DenseQp(4, N_ROWS, params.backend)

    def __call__(self, data: dict, candidates: list[Candidate], rows_on, second: bool, name: str):
        k = len(candidates)
        E = np.array([c.offset for c in candidates])  # (k, 2) offsets, one per step time
        X, costs, (solved, failure) = self._solve(data, E, np.array([c.time_cost for c in candidates]), rows_on,
                                                  second, name)
        return [(float(costs[i]), i, X[i].tolist()) for i in range(k) if np.isfinite(costs[i])], solved, failure

    def _solve(self, data, E, time_cost, rows_on, second, name):
        """(X (k, 4), costs (k,) (nan where the QP failed), (QPs solved, last failure or "")) on the
        Python path: the unconstrained optimum where it keeps every row, else a QP of the backend."""
        p = self.params
        lbx, ubx = np.full(4, -np.inf), np.full(4, np.inf)
        if not second:
            lbx[2:] = ubx[2:] = 0.0
        free = np.ones(4, dtype=bool) if second else np.array([True, True, False, False])
        fixed = p.dcm_weight * np.einsum("ij,ij->i", E, E) + time_cost  # (k,)
        H, g0, A, lba, uba, c0 = (np.array(v) for v in self.kernel(e=np.zeros(2), **data))
        on = np.asarray(rows_on) > 0
        lba, uba = np.where(on, lba.ravel(), -np.inf), np.where(on, uba.ravel(), np.inf)
        b = np.asarray(data["b"], dtype=float)
        G = g0.ravel() - 2.0 * p.dcm_weight * np.hstack([b[0] * E, b[1] * E])  # (k, 4) gradients
        X = np.zeros_like(G)
        X[:, free] = -G[:, free] @ np.linalg.inv(H[np.ix_(free, free)])  # unconstrained optima (H symmetric)
        R = X @ A.T
        keeps = np.all(R >= lba - 1e-9, axis=1) & np.all(R <= uba + 1e-9, axis=1)
        n, failure = 0, ""
        for i in np.flatnonzero(~keeps):
            sol = self.qp.solve(g=G[i]) if n else self.qp.solve(H, G[i], A, lba, uba, lbx, ubx)
            n += 1
            X[i] = sol.x if sol.success else np.nan
            if not sol.success:
                failure = f"{name}: QP {sol.status}"
        costs = 0.5 * np.einsum("ij,jk,ik->i", X, H, X) + np.einsum("ij,ij->i", G, X) + c0.flat[0] + fixed
        return X, costs, (n, failure)


class MappedDaqp:
    """Every candidate of a surface in one compiled call (the solver linked in, the inputs packed
    into one vector: one copy per call instead of fifteen); a call that fails as a whole (a QP
    without a solution) is solved one candidate at a time by :class:`EachCandidate`."""

    def __init__(self, params: StepAdjustmentParams, options: CodegenOptions = CodegenOptions()):
        self.params = params
        search = step_search_function(params.timings)
        self.inputs = search.name_in()  # the packed input's parts, in order
        self.kernel = CompiledKernel.build(packed_inputs(search), replace(
            options, link_flags=options.link_flags + bundled_solver_flags("daqp")))
        self.each = EachCandidate(params, options)

    def __call__(self, data: dict, candidates: list[Candidate], rows_on, second: bool, name: str):
        k = len(candidates)
        pad = [candidates[min(i, k - 1)] for i in range(self.params.timings)]  # fewer: the last repeated
        named = dict(data, E=[v for c in pad for v in c.offset], time_cost=[c.time_cost for c in pad],
                     rows_on=rows_on, second=(1.0 if second else 0.0,))
        try:
            X, costs, violation = self.kernel([v for part in self.inputs for v in named[part]])
        except CodegenError:  # a QP without a solution fails the whole call: then one at a time
            return self.each(data, candidates, rows_on, second, name)
        X, costs, violation = X.T.tolist(), costs.ravel().tolist(), violation.ravel().tolist()
        found, failure, tol = [], "", self.each.qp.feasibility_tol
        for i in range(k):  # a failed solve shows as rows it breaks, or non-finite numbers
            x = X[i]  # a NaN or an infinity anywhere makes the sum non-finite (so would |x| ~ 1e308)
            if violation[i] <= tol and math.isfinite(costs[i] + x[0] + x[1] + x[2] + x[3]):
                found.append((costs[i], i, x))
            else:
                failure = f"{name}: QP without a feasible foothold (row violation {violation[i]:.2e} m)"
        return found, k, failure


def surface_search(params: StepAdjustmentParams, options: CodegenOptions = CodegenOptions()):
    """:class:`MappedDaqp` for DAQP, :class:`EachCandidate` for the other backends."""
    return MappedDaqp(params, options) if params.backend == "daqp" else EachCandidate(params, options)
