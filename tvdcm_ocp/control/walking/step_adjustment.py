"""Step adjustment: move the next footholds (and shorten the swing) when a push leaves the DCM
where the stance foot cannot bring it back.

Each control tick of a single support the walking controller predicts the DCM offset from the
plan at touch-down with the time-varying DCM (:mod:`tvdcm_ocp.planning.capture`): the measured
error grows by Phi = exp(int s dt) and the stance foot's CoP takes off what it can. When the rest
exceeds ``trigger``, the QP below chooses translations d_1 (the swinging foot) and d_2 (the one
after) so that the planned DCM at touch-down moves by the same offset, b_1 d_1 + b_2 d_2 = e
(b from the planner's exact sensitivity), and stays close to the nominal footholds:

    min  w_dcm |b_1 d_1 + b_2 d_2 - e|^2 + w_1 |o_1 + d_1|^2 + w_2 |o_2 + d_2|^2
    s.t. reach:    -max_backward <= forward(p_1 - p_stance) <= max_forward,
                   min_width <= outward(p_1 - p_stance) <= max_width      (no crossing),
                   the same for p_2 from p_1,
         surface:  every sole corner inside the top of its block, shrunk by surface_margin,

with o the offsets already applied (the cost is measured from the original footholds). It is
posed once as a CasADi Function (Hessian, gradient and constraint rows by automatic
differentiation), compiled through :mod:`tvdcm_ocp.codegen`. A step time is chosen among
``timings`` candidates between the shortest admissible swing and the nominal one (each changes e,
not the QP's matrices), with cost w_time dT^2; each candidate surface (the ground, and every block
within reach) is one more set of QPs. With DAQP (the default) every candidate of a surface is
solved in one compiled call, the solver mapped over them inside the Function
(:func:`step_search_function`); the other dense QP backends solve a QP per candidate whose
unconstrained optimum breaks a row, from Python. A foothold that does not land flat
on its surface, or whose predicted DCM lies outside the next double-support polygon, is discarded;
no admissible candidate is a refusal, recorded. An offset heading beyond the stance foot
(:func:`points_across`) is not stepped for at all: without crossing, balance alone must take it.

The decision has one definition: the prediction of every single-support tick in
:mod:`.touchdown`, the search here (its QPs generated from :mod:`.step_qp`), the footstep update in
:mod:`.footstep_update`; the controller's :class:`~.adjusting.StepAdjusting` runs them.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from tvdcm_ocp.codegen import CodegenOptions, CompiledKernel, bundled_solver_flags, packed_inputs
from tvdcm_ocp.control.wbc.qp import DenseQp
from tvdcm_ocp.control.walking.params import StepAdjustmentParams
from tvdcm_ocp.control.walking.step_qp import N_ROWS, step_qp_function, step_search_function
from tvdcm_ocp.control.walking.surfaces import flat_on, surface_of, surfaces_near
from tvdcm_ocp.control.walking.touchdown import Candidate
from tvdcm_ocp.errors import CodegenError
from tvdcm_ocp.planning.support_polygon import hull_of_sorted
from tvdcm_ocp.references.footsteps import FootPose, Side, SoleGeometry
from tvdcm_ocp.references.terrain import Terrain


class StepAdjuster:
    """Solves the adjustment QP over the candidate surfaces and step times (see the module doc)."""

    def __init__(self, params: StepAdjustmentParams, sole: SoleGeometry, options: CodegenOptions = CodegenOptions()):
        self.params, self.sole = params, sole
        self.kernel = CompiledKernel.build(step_qp_function(), options)
        self.search = None  # DAQP: the whole search compiled, the solver linked in (other backends: Python)
        search = step_search_function(params.timings)
        self._search_inputs = search.name_in()  # the packed input's parts, in order
        if params.backend == "daqp":
            # its inputs packed into one vector: one copy per call instead of fifteen
            self.search = CompiledKernel.build(packed_inputs(search), replace(
                options, link_flags=options.link_flags + bundled_solver_flags("daqp")))
        self.qp = DenseQp(4, N_ROWS, params.backend)
        self.searches = 0  # searches run (solve calls): per-tick statistics
        p = params
        self._reach = (p.max_forward, p.max_backward, p.min_width, p.max_width)
        self._weights = (p.dcm_weight, p.step_weight, p.next_step_weight)
        self._sole = (sole.heel, sole.toe, sole.width)
        self._rows_on = {}  # (ground, foot 2 moves, foot 2 on the ground) -> rows that apply (N_ROWS,)
        for ground in (False, True):
            for second in (False, True):
                for ground2 in (False, True):
                    on = np.ones(N_ROWS)
                    on[4:12] = 0.0 if ground else 1.0
                    on[2:4] = 1.0 if second else 0.0
                    on[12:] = 0.0 if ground2 else 1.0
                    self._rows_on[(ground, second, ground2)] = on.tolist()

    def solve(self, stance: FootPose, side: Side, feet: tuple[FootPose, FootPose | None], prior: np.ndarray,
              b: tuple[float, float], candidates: list[Candidate], terrain: Terrain | None):
        """(best, n_qps, reason): best = (cost, x (4,), residual [m], duration [s], Surface) over the
        surfaces x step times, or None (then ``reason`` says why). n_qps counts the QPs solved: with
        DAQP one per candidate, all in one compiled call (:func:`step_search_function`); with the
        other backends one per candidate whose unconstrained optimum breaks a row.

        stance: the stance foot; side: the swinging foot's; feet: current footholds 1 and 2 (2 None
        when there is no next step or steps = 1); prior (4,): offsets already applied to them [m];
        b: their sensitivities [-]; candidates: the step times of :func:`~.touchdown.predict_touchdown`."""
        p = self.params
        self.searches += 1
        second = feet[1] is not None and p.steps == 2
        f2 = feet[1] if second else feet[0]
        surface2 = surface_of(terrain, f2, self.sole) if second else None
        n_qps, reason = 0, "no candidate surface within reach"
        ranked = []  # (cost, surface, candidate index, x (4,))
        for surface in surfaces_near(terrain, stance.x, stance.y, p.reach):
            rows_on = self._rows_on[(surface.box is None, second, surface2 is None or surface2.box is None)]
            data = {"b": b, "w": self._weights, "prior": prior, "stance": _xyyaw(stance), "foot1": _xyyaw(feet[0]),
                    "foot2": _xyyaw(f2), "side": (1.0 if side is Side.LEFT else -1.0,), "reach": self._reach,
                    "box1": surface.rows(p.surface_margin), "box2": (surface2 or surface).rows(p.surface_margin),
                    "sole": self._sole}
            found, solved, failure = self._search_surface(data, candidates, rows_on, second, surface.name)
            n_qps += solved
            reason = failure or reason
            ranked += [(cost, surface, i, x) for cost, i, x in found]
        ranked.sort(key=lambda item: item[0])  # the cheapest admissible one; ties: the first surface, step time
        return self._first_admissible(ranked, stance, feet[0], b, candidates, terrain, n_qps, reason)

    def _search_surface(self, data: dict, candidates: list[Candidate], rows_on, second: bool, name: str):
        """([(cost, candidate index, x (4,))] of the solved candidates, QPs solved, last failure or "")
        on one surface: with DAQP every candidate in one compiled call, else one QP per candidate
        whose unconstrained optimum breaks a row."""
        k = len(candidates)
        if self.search is not None:  # every candidate in one compiled call (DAQP inside)
            pad = [candidates[min(i, k - 1)] for i in range(self.params.timings)]  # fewer: the last repeated
            named = dict(data, E=[v for c in pad for v in c.offset], time_cost=[c.time_cost for c in pad],
                         rows_on=rows_on, second=(1.0 if second else 0.0,))
            try:
                X, costs, violation = self.search([v for part in self._search_inputs for v in named[part]])
            except CodegenError:  # a QP without a solution fails the whole call: then one at a time
                pass
            else:
                X, costs, violation = X.T.tolist(), costs.ravel().tolist(), violation.ravel().tolist()
                found, failure = [], ""
                for i in range(k):  # a failed solve shows as rows it breaks, or non-finite numbers
                    x = X[i]  # a NaN or an infinity anywhere makes the sum non-finite (so would |x| ~ 1e308)
                    if violation[i] <= self.qp.feasibility_tol and math.isfinite(costs[i] + x[0] + x[1] + x[2] + x[3]):
                        found.append((costs[i], i, x))
                    else:
                        failure = f"{name}: QP without a feasible foothold (row violation {violation[i]:.2e} m)"
                return found, k, failure
        E = np.array([c.offset for c in candidates])  # (k, 2) offsets, one per step time
        X, costs, (solved, failure) = self._solve_each(data, E, np.array([c.time_cost for c in candidates]), rows_on,
                                                       second, name)
        return [(float(costs[i]), i, X[i].tolist()) for i in range(k) if np.isfinite(costs[i])], solved, failure

    def _first_admissible(self, ranked, stance: FootPose, foot: FootPose, b, candidates: list[Candidate],
                          terrain: Terrain | None, n_qps: int, reason: str):
        """The cheapest of ``ranked`` whose foothold lands flat on its surface and whose predicted DCM
        the next double-support polygon (stance and adjusted soles) holds, to ``capture_margin``: a
        DCM beyond it the swing foot cannot reach (no crossing), so landing there would not help."""
        p = self.params
        stance_corners = stance.sole_xy(self.sole)
        for cost, surface, i, x in ranked:
            duration, e, _, dcm = candidates[i]
            pose = FootPose(foot.x + x[0], foot.y + x[1], surface.height, foot.yaw)
            if not flat_on(terrain, pose, self.sole, surface.height, 0.5 * p.surface_margin):
                reason = f"{surface.name}: the foothold would straddle an edge"
                continue
            outside = 0.0 if _on_sole(dcm, stance, self.sole) or _on_sole(dcm, pose, self.sole) else \
                distance_outside_hull(dcm, stance_corners + pose.sole_xy(self.sole))  # on a sole: in the hull
            if outside > p.capture_margin:
                reason = (f"the DCM at touch-down would be {outside:.3f} m outside the next support polygon "
                          f"(beyond the stance foot: no crossing)")
                continue
            residual = math.hypot(b[0] * x[0] + b[1] * x[2] - e[0], b[0] * x[1] + b[1] * x[3] - e[1])
            return (cost, np.array(x), residual, duration, surface), n_qps, reason
        return None, n_qps, reason

    def _solve_each(self, data, E, time_cost, rows_on, second, name):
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


def _on_sole(point, pose: FootPose, sole: SoleGeometry) -> bool:
    """True when ``point`` (x, y) [m] lies on the sole rectangle at ``pose``."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    dx, dy = point[0] - pose.x, point[1] - pose.y
    u, v = c * dx + s * dy, -s * dx + c * dy
    return -sole.heel <= u <= sole.toe and abs(v) <= 0.5 * sole.width


def _xyyaw(pose: FootPose) -> tuple[float, float, float]:
    return pose.x, pose.y, pose.yaw


def distance_outside_hull(point, corners) -> float:
    """Distance [m] from ``point`` (x, y) to the convex hull of ``corners`` ((x, y), ...); 0 inside.
    In float arithmetic: it runs on every candidate of an adjusting tick (the support polygon's own
    constructor also checks its inradius by an LP, 5 ms)."""
    px, py = float(point[0]), float(point[1])
    hull = hull_of_sorted(sorted((float(c[0]), float(c[1])) for c in corners))  # counter-clockwise
    edges = [(ax, ay, bx - ax, by - ay) for (ax, ay), (bx, by) in zip(hull, hull[1:] + hull[:1])]
    if all(ex * (py - ay) - ey * (px - ax) >= 0.0 for ax, ay, ex, ey in edges):
        return 0.0  # inside (the usual case for a candidate): no distances needed
    best = math.inf
    for ax, ay, ex, ey in edges:
        u = min(max(((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey), 0.0), 1.0)
        best = min(best, math.hypot(ax + u * ex - px, ay + u * ey - py))
    return best


def points_across(offset: np.ndarray, stance: FootPose, swing: Side, share: float) -> bool:
    """True when ``offset`` (2,) [m] points toward the stance foot's outer side with a lateral share
    (of its length) beyond ``share``."""
    norm = math.hypot(offset[0], offset[1])
    if norm == 0.0:
        return False
    outer = 1.0 if swing is Side.RIGHT else -1.0  # the stance foot's outer side, in its frame (+y: left)
    lateral = -math.sin(stance.yaw) * offset[0] + math.cos(stance.yaw) * offset[1]
    return outer * lateral > share * norm
