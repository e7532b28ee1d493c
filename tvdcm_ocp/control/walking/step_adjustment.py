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

With DAQP and a C compiler the whole decision runs in C (:mod:`.step_decision`): the prediction
of every single-support tick (:func:`predict_touchdown`), the search with its ranking and checks
(:meth:`StepAdjuster.solve_compiled`), the foot sensitivity b, and the adjusted footsteps with their
preview (:func:`adjusted_plan`); the Python functions here are its reference, the same doubles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from tvdcm_ocp.codegen import CodegenOptions, CompiledKernel, bundled_solver_flags, packed_inputs
from tvdcm_ocp.control.wbc.qp import BACKENDS, DenseQp
from tvdcm_ocp.control.walking.step_qp import N_ROWS, step_qp_function, step_search_function
from tvdcm_ocp.control.walking.surfaces import (GROUND, Surface, _block, flat_on, near_boxes, surface_of,
                                                surfaces_near)
from tvdcm_ocp.control.walking.step_decision import (CAND, MAX_SURFACES, R_EDGE, R_INFEASIBLE, R_NO_SURFACE,
                                                     CompiledStepDecision, candidate_tuples, residual)
from tvdcm_ocp.errors import CodegenError, ConfigError
from tvdcm_ocp.planning.capture import CopAuthority, RateIntegral, capture_offset_xy, constant_omega_transition
from tvdcm_ocp.planning.support_polygon import hull_of_sorted
from tvdcm_ocp.references.footsteps import FootPose, Side, SoleGeometry
from tvdcm_ocp.references.terrain import Terrain


@dataclass(frozen=True)
class StepAdjustmentParams:
    """Config section ``walking.step_adjustment``.

    enabled: adjust at all; steps: footholds adjusted, 1 (the swinging foot) or 2 (and the next);
    trigger: DCM offset at touch-down the stance foot cannot absorb that starts an adjustment [m];
    cop_share: share of the way from the planned ZMP to the sole's edges that the DCM feedback is
    counted on to use [-]; max_forward, max_backward, min_width, max_width: foothold range from the
    stance foot, along its heading and outward from it [m]; min_swing: shortest single support [s];
    min_remaining: shortest time from now to the adjusted touch-down [s]; freeze: no change in the
    last seconds of a swing [s]; timings: step-time candidates [-]; dcm_weight [1/m^2],
    step_weight, next_step_weight [1/m^2], time_weight [1/s^2]: the QP's cost; surface_margin: how
    far a sole stays inside a block's top [m]; reach: blocks farther from the stance foot are not
    candidates [m]; min_change: smaller changes are not applied [m, and s / 10]; capture_margin: how
    far outside the next double-support polygon (stance and adjusted soles) the predicted DCM at
    touch-down may lie for a candidate to count as capturing [m]; across: an offset pointing toward
    the stance foot's side with a lateral share beyond this (0.5: within 60 degrees of the lateral
    axis) is not stepped for: the swing foot cannot get under it without crossing, and landing it
    sooner would only take support away from the DCM [-]; backend: QP solver.
    """

    enabled: bool = False
    steps: int = 2
    trigger: float = 0.02
    cop_share: float = 0.5
    max_forward: float = 0.5
    max_backward: float = 0.35
    min_width: float = 0.15
    max_width: float = 0.45
    min_swing: float = 0.5
    min_remaining: float = 0.2
    freeze: float = 0.12
    timings: int = 5
    dcm_weight: float = 1000.0
    step_weight: float = 1.0
    next_step_weight: float = 1.0
    time_weight: float = 1.0
    surface_margin: float = 0.02
    reach: float = 0.9
    min_change: float = 0.005
    capture_margin: float = 0.0
    across: float = 0.5
    backend: str = "daqp"

    def __post_init__(self):
        f = "walking.step_adjustment"
        if self.steps not in (1, 2) or isinstance(self.steps, bool):
            raise ConfigError(f"{f}.steps", f"must be 1 or 2, got {self.steps!r}")
        if isinstance(self.timings, bool) or int(self.timings) != self.timings or not 1 <= self.timings <= 20:
            raise ConfigError(f"{f}.timings", f"must be an integer in [1, 20], got {self.timings!r}")
        for name in ("trigger", "max_forward", "max_backward", "min_width", "max_width", "min_swing",
                     "min_remaining", "dcm_weight", "step_weight", "next_step_weight", "reach", "min_change"):
            v = getattr(self, name)
            if not math.isfinite(v) or v <= 0:
                raise ConfigError(f"{f}.{name}", f"must be positive, got {v}")
        for name in ("freeze", "time_weight", "surface_margin", "capture_margin"):
            v = getattr(self, name)
            if not math.isfinite(v) or v < 0:
                raise ConfigError(f"{f}.{name}", f"must be non-negative, got {v}")
        if not 0.0 <= self.across <= 1.0:
            raise ConfigError(f"{f}.across", f"must lie in [0, 1], got {self.across}")
        if not 0.0 <= self.cop_share <= 1.0:
            raise ConfigError(f"{f}.cop_share", f"must lie in [0, 1], got {self.cop_share}")
        if self.min_width >= self.max_width:
            raise ConfigError(f"{f}.min_width", f"must be below max_width ({self.max_width}), got {self.min_width}")
        if self.backend not in BACKENDS:
            raise ConfigError(f"{f}.backend", f"must be one of {', '.join(BACKENDS)}; got {self.backend!r}")


@dataclass(frozen=True)
class StepAdjustment:
    """One adjustment (or refusal): walk time [s]; footstep adjusted first; the DCM offset to absorb
    at the nominal touch-down (2,) [m]; the new footholds; the new single-support duration [s];
    the capture residual |b d - e| [m]; the first foothold's surface; QPs solved; wall time of the
    whole adjustment [s]; status: "adjusted" or "refused: <why>"; of which the QP search and the
    re-plan (compiled planner, plan installed) [s]."""

    time: float
    step: int
    offset: np.ndarray
    poses: tuple[FootPose, ...]
    ss_duration: float
    residual: float
    surface: str
    candidates: int
    solve_time: float
    status: str
    qp_time: float = 0.0
    replan_time: float = 0.0


class StepAdjuster:
    """Solves the adjustment QP over the candidate surfaces and step times (see the module doc)."""

    def __init__(self, params: StepAdjustmentParams, sole: SoleGeometry, options: CodegenOptions = CodegenOptions()):
        self.params, self.sole = params, sole
        self.kernel = CompiledKernel.build(step_qp_function(), options)
        self.search = None  # DAQP: the whole search compiled, the solver linked in (other backends: Python)
        if params.backend == "daqp":
            # its inputs packed into one vector: one copy per call instead of fifteen
            self.search = CompiledKernel.build(packed_inputs(step_search_function(params.timings)), replace(
                options, link_flags=options.link_flags + bundled_solver_flags("daqp")))
        self.qp = DenseQp(4, N_ROWS, params.backend)
        # DAQP compiled: the prediction and the whole decision in C (None: the Python path)
        self.compiled = CompiledStepDecision.build(params.timings, options) if self.search is not None else None
        # (terrain, stance x, y, surfaces, (address, size) of their box indices, those (int64, -1 the ground))
        self._near = None
        self.searches = 0  # searches run (solve or solve_compiled calls): per-tick statistics
        p = params
        # floats: they go into the packed search input on every adjusting tick
        self._reach = tuple(map(float, (p.max_forward, p.max_backward, p.min_width, p.max_width)))
        self._weights = tuple(map(float, (p.dcm_weight, p.step_weight, p.next_step_weight)))
        self._sole = tuple(map(float, (sole.heel, sole.toe, sole.width)))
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
              b: tuple[float, float], candidates: list[tuple[float, np.ndarray, float, np.ndarray]],
              terrain: Terrain | None):
        """(best, n_qps, reason): best = (cost, x (4,), residual [m], duration [s], Surface) over the
        surfaces x step times, or None (then ``reason`` says why). n_qps counts the QPs solved: with
        DAQP one per candidate, all in one compiled call (:func:`step_search_function`); with the
        other backends one per candidate whose unconstrained optimum breaks a row.

        stance: the stance foot; side: the swinging foot's; feet: current footholds 1 and 2 (2 None
        when there is no next step or steps = 1); prior (4,): offsets already applied to them [m];
        b: their sensitivities [-]; candidates: (single-support duration [s], offset e (2,) [m] to
        absorb if the foot lands then, time cost, the DCM predicted then (2,) [m]) per step time. A
        candidate whose predicted DCM lies more than ``capture_margin`` outside the double-support
        polygon of the stance and the adjusted sole does not capture it: the swing foot cannot
        reach it (no crossing), so landing there (or sooner) would not help; it is discarded."""
        p = self.params
        self.searches += 1
        second = feet[1] is not None and p.steps == 2
        f2 = feet[1] if second else feet[0]
        surface2 = surface_of(terrain, f2, self.sole) if second else None
        k = len(candidates)
        time_cost = [float(c[2]) for c in candidates]
        n_qps, reason = 0, "no candidate surface within reach"
        ranked = []  # (cost, surface, candidate index, x (4,))
        for surface in surfaces_near(terrain, stance.x, stance.y, p.reach):
            rows_on = self._rows_on[(surface.box is None, second, surface2 is None or surface2.box is None)]
            poses = (_xyyaw(stance), _xyyaw(feet[0]), _xyyaw(f2))
            sign = 1.0 if side is Side.LEFT else -1.0
            boxes = (surface.rows(p.surface_margin), (surface2 or surface).rows(p.surface_margin))
            data = (b, self._weights, prior, *poses, sign, self._reach, *boxes, self._sole)
            searched = None
            if self.search is not None:  # every candidate in one compiled call (DAQP inside)
                pad = [min(i, k - 1) for i in range(p.timings)]  # fewer candidates: the last one repeated
                packed = [*b, *self._weights, *prior, *poses[0], *poses[1], *poses[2], sign, *self._reach,
                          *boxes[0], *boxes[1], *self._sole]  # data, flat, in order
                for i in pad:
                    packed.extend(candidates[i][1])  # E (2, k) column-major
                packed.extend([time_cost[i] for i in pad])
                packed.extend(rows_on)
                packed.append(1.0 if second else 0.0)
                try:
                    searched = self.search(packed)
                except CodegenError:  # a QP without a solution fails the whole call: then one at a time
                    searched = None
            if searched is not None:
                X, costs, violation = (searched[0].T.tolist(), searched[1].ravel().tolist(),
                                       searched[2].ravel().tolist())
                n_qps += k
                for i in range(k):  # a failed solve shows as rows it breaks, or non-finite numbers
                    x = X[i]  # a NaN or an infinity anywhere makes the sum non-finite (so would |x| ~ 1e308)
                    if violation[i] <= self.qp.feasibility_tol and math.isfinite(costs[i] + x[0] + x[1] + x[2] + x[3]):
                        ranked.append((costs[i], surface, i, X[i]))
                    else:
                        reason = f"{surface.name}: QP without a feasible foothold (row violation {violation[i]:.2e} m)"
            else:  # a QP per candidate whose unconstrained optimum breaks a row
                E = np.array([c[1] for c in candidates])  # (k, 2) offsets, one per step time
                X, costs, solved = self._solve_each(data, E, np.array(time_cost), rows_on, second, surface.name)
                n_qps += solved[0]
                reason = solved[1] or reason
                ranked += [(float(costs[i]), surface, i, X[i].tolist()) for i in range(k) if np.isfinite(costs[i])]
        ranked.sort(key=lambda item: item[0])  # the cheapest admissible one; ties: the first surface, step time
        stance_corners = stance.sole_xy(self.sole)
        for cost, surface, i, x in ranked:
            duration, e, _, dcm = candidates[i]
            pose = FootPose(feet[0].x + x[0], feet[0].y + x[1], surface.height, feet[0].yaw)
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

    def solve_compiled(self, stance: FootPose, side: Side, feet: tuple[FootPose, FootPose | None], prior,
                       b: tuple[float, float], candidates: tuple[float, ...], terrain: Terrain | None):
        """:meth:`solve` in C (:mod:`.step_decision`) on ``candidates``, the flat candidates of the
        compiled prediction just made (CAND floats each): the same (best, n_qps, reason)."""
        p = self.params
        second = feet[1] is not None and p.steps == 2
        f2 = feet[1] if second else feet[0]
        near = self._near
        if near is None or near[0] is not terrain or near[1] != stance.x or near[2] != stance.y:
            boxes = near_boxes(terrain, stance.x, stance.y, p.reach)  # the stance foot stays for a swing
            surfaces = [GROUND] + [_block(terrain, i) for i in boxes]
            indices = np.array([-1] + boxes, dtype=np.int64)
            self._near = near = (terrain, stance.x, stance.y, surfaces, (indices.ctypes.data, indices.size), indices)
        surfaces = near[3]
        if len(surfaces) > MAX_SURFACES:  # a terrain crowded with blocks within reach
            return self.solve(stance, side, feet, prior, b, candidate_tuples(candidates), terrain)
        out = self.compiled.search(
            (*b, *self._weights, *prior, stance.x, stance.y, stance.yaw, feet[0].x, feet[0].y, feet[0].yaw,
             f2.x, f2.y, f2.yaw, 1.0 if side is Side.LEFT else -1.0, *self._reach, *self._sole,
             1.0 if second else 0.0, p.surface_margin, p.capture_margin, self.qp.feasibility_tol, p.timings),
            terrain, near[4])
        status, n_qps, cost, x0, x1, x2, x3, i, surface, code, reason_surface, value = out
        if status < 0:  # a QP without a solution failed the compiled call: the Python path, one at a time
            return self.solve(stance, side, feet, prior, b, candidate_tuples(candidates), terrain)
        self.searches += 1
        if code == R_NO_SURFACE:
            reason = "no candidate surface within reach"
        elif code == R_INFEASIBLE:
            reason = f"{surfaces[int(reason_surface)].name}: QP without a feasible foothold (row violation {value:.2e} m)"
        elif code == R_EDGE:
            reason = f"{surfaces[int(reason_surface)].name}: the foothold would straddle an edge"
        else:
            reason = (f"the DCM at touch-down would be {value:.3f} m outside the next support polygon "
                      f"(beyond the stance foot: no crossing)")
        if status == 0:
            return None, int(n_qps), reason
        x, c = (x0, x1, x2, x3), CAND * int(i)
        best = (cost, x, residual(b, x, candidates[c + 1:c + 3]), candidates[c], surfaces[int(surface)])
        return best, int(n_qps), reason

    def _solve_each(self, data, E, time_cost, rows_on, second, name):
        """(X (k, 4), costs (k,) (nan where the QP failed), (QPs solved, last failure or "")) on the
        Python path: the unconstrained optimum where it keeps every row, else a QP of the backend."""
        p = self.params
        lbx, ubx = np.full(4, -np.inf), np.full(4, np.inf)
        if not second:
            lbx[2:] = ubx[2:] = 0.0
        free = np.ones(4, dtype=bool) if second else np.array([True, True, False, False])
        fixed = p.dcm_weight * np.einsum("ij,ij->i", E, E) + time_cost  # (k,)
        H, g0, A, lba, uba, c0 = (np.array(v) for v in self.kernel(np.asarray(data[0], dtype=float), np.zeros(2),
                                                                       *data[1:]))
        on = np.asarray(rows_on) > 0
        lba, uba = np.where(on, lba.ravel(), -np.inf), np.where(on, uba.ravel(), np.inf)
        b = np.asarray(data[0], dtype=float)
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


def predict_touchdown(rk2: np.ndarray, vrp: np.ndarray, rate: RateIntegral, values: tuple):
    """((error (2), offset now (2), constant-omega offset (2)), candidates): the prediction of a
    single-support tick in Python, the reference of the compiled one (``tvdcm_step_predict`` of
    step_decision.c, the same inputs and numbers).

    rk2, vrp (n, 3): the plan's reverse-time DCM and VRP [m] on its uniform grid; rate: its
    :class:`RateIntegral`; values: (plan time tau [s], double support ds [s], current and elapsed
    single support [s], nominal single support [s], omega now [1/s], CoM x, y [m], CoM velocity x,
    y [m/s], stance x, y [m], yaw [rad], sole heel, toe, width [m], cop_share, min_swing [s],
    min_remaining [s], timings, time_weight [1/s^2], dt [s]). The error is the measured DCM (eq. 6)
    minus the plan's now; the offsets are at the nominal touch-down with the time-varying DCM
    (eq. 10's transition) and with the constant-omega capture point. Candidates: (single-support
    duration [s], offset to absorb (2,) [m], time cost, predicted DCM (2,) [m]) per step time.
    """
    (tau, ds, ss_now, elapsed, nominal_ss, omega, cx, cy, vx, vy, sx, sy, syaw, heel, toe, width, share,
     min_swing, min_remaining, timings, time_weight, dt) = values
    n = len(rk2)

    def at(a: np.ndarray, time_: float) -> tuple[float, float]:  # (x, y), linear on the plan's uniform grid
        i = min(max(int(time_ / dt), 0), n - 2)
        w = min(max(time_ / dt - i, 0.0), 1.0)
        x0, y0, _, x1, y1, _ = a[i:i + 2].ravel().tolist()
        return (1.0 - w) * x0 + w * x1, (1.0 - w) * y0 + w * y1

    touchdown = ds + ss_now
    xi = (cx + vx / omega, cy + vy / omega)  # eq. 6 in floats
    here, nominal_dcm = at(rk2, tau), at(rk2, touchdown)
    error = (xi[0] - here[0], xi[1] - here[1])
    zmp = at(vrp, tau)  # the reference ZMP (no moments): the blend's moves off the foot
    cop = CopAuthority.on_sole(zmp, (sx, sy), syaw, heel, toe, width, share)
    now = capture_offset_xy(*error, rate.transition(tau, touchdown), cop)
    const = capture_offset_xy(*error, constant_omega_transition(omega, tau, touchdown), cop)
    candidates = []
    durations = _durations(min_swing, min_remaining, timings, elapsed, ss_now, nominal_ss)
    for d, phi in zip(durations, rate.transitions(tau, [ds + d for d in durations])):
        (px, py), (ox, oy) = at(rk2, ds + d), capture_offset_xy(error[0], error[1], phi, cop)
        dcm = (px + ox, py + oy)
        candidates.append((d, (dcm[0] - nominal_dcm[0], dcm[1] - nominal_dcm[1]), time_weight * (nominal_ss - d) ** 2,
                           dcm))
    return (error, now, const), candidates


def _durations(min_swing: float, min_remaining: float, timings: int, elapsed: float, current: float,
               nominal: float) -> list[float]:
    shortest = max(min_swing, min(current, elapsed + min_remaining))
    if shortest >= nominal or timings == 1:
        return [nominal]
    k = timings - 1
    return [shortest + (nominal - shortest) * i / k for i in range(k)] + [nominal]


def time_budget(params: StepAdjustmentParams, elapsed: float, current: float, nominal: float) -> list[float]:
    """Candidate single-support durations [s], ``elapsed`` [s] into the swing: from the shortest
    admissible (min_swing, and min_remaining from now, or the ``current`` duration if that is
    sooner: a touch-down time once chosen stays available) to the ``nominal`` one."""
    return _durations(params.min_swing, params.min_remaining, params.timings, elapsed, current, nominal)

