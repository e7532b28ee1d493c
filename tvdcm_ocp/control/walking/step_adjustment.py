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

import numpy as np

from tvdcm_ocp.codegen import CodegenOptions
from tvdcm_ocp.control.walking.params import StepAdjustmentParams
from tvdcm_ocp.control.walking.step_qp import N_ROWS
from tvdcm_ocp.control.walking.step_search import surface_search
from tvdcm_ocp.control.walking.surfaces import flat_on, surface_of, surfaces_near
from tvdcm_ocp.control.walking.touchdown import Candidate
from tvdcm_ocp.planning.support_polygon import hull_of_sorted
from tvdcm_ocp.references.footsteps import FootPose, Side, SoleGeometry
from tvdcm_ocp.references.terrain import Terrain


class StepAdjuster:
    """Solves the adjustment QP over the candidate surfaces and step times (see the module doc)."""

    def __init__(self, params: StepAdjustmentParams, sole: SoleGeometry, options: CodegenOptions = CodegenOptions()):
        self.params, self.sole = params, sole
        self.search = surface_search(params, options)  # the QPs of one surface, by the backend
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
            found, solved, failure = self.search(data, candidates, rows_on, second, surface.name)
            n_qps += solved
            reason = failure or reason
            ranked += [(cost, surface, i, x) for cost, i, x in found]
        ranked.sort(key=lambda item: item[0])  # the cheapest admissible one; ties: the first surface, step time
        return self._first_admissible(ranked, stance, feet[0], b, candidates, terrain, n_qps, reason)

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
