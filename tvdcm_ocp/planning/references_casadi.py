"""The reference generation of :mod:`tvdcm_ocp.references` as one CasADi Function.

A fixed-size *footstep window* (S steps) is packed into a flat vector so that the whole
pipeline footsteps -> references -> plan can be a single ``casadi.Function`` (and so C code).
The numbers are those of the numpy references (``zmp_knots``/``zmp_trajectory``,
``com_height_trajectory``, ``sample_references`` without desired moments):

- phases: per step a double support (ZMP to the new stance foot) then a single support (ZMP to
  the toe-off point), then the final double support (ZMP to the middle of the feet) and a hold;
- ZMP: C1 piecewise cubic with zero velocity at the phase boundaries (Sec. IV-A);
- CoM height: C2 piecewise quintic, rising to ``com_height`` above the stance foot in single
  support (less ``descent`` times a step down onto the swing foot's foothold, a build-time constant:
  ``ComHeightDescent.fraction``), constant in double support;
- alpha^2 = (zdd + g) / (z - z_ecmp) (eq. 13), eCMP = ZMP (eq. 14 with zero moments).

Per sample the segment is found with ``low`` (a binary/linear search, the same tie rule as
``numpy.searchsorted(side="right") - 1``), its coefficients are gathered with one indexed read,
and an SX function evaluates the polynomials: no unrolling over samples or phases.

Window layout (:func:`pack_window`, length ``13 + 7 S``)::

    [0:4]   initial left foot  x, y, z, yaw      [m, rad]
    [4:8]   initial right foot x, y, z, yaw
    [8:11]  sole heel, toe, width                [m]
    [11]    final double-support duration        [s]
    [12]    final hold                           [s]
    [13 + 7 i : 20 + 7 i]  step i: side (0 left, 1 right swing foot), x, y, z, yaw, ds, ss

Parameter layout (:func:`pack_params`): ``[dt, com_height, mass, zmp_ds_end, zmp_ss_end]``.
"""

from __future__ import annotations

import math

from functools import lru_cache

import casadi as ca
import numpy as np

from tvdcm_ocp.dynamics.symbolic import GRAVITY, alpha_squared
from tvdcm_ocp.references.footsteps import FootstepPlan, Side

HEADER_SIZE = 13
STEP_SIZE = 7
PARAM_NAMES = ("dt", "com_height", "mass", "zmp_ds_end", "zmp_ss_end")
# segment table rows: start time, end time (the next break), 1 / duration, ZMP start and change,
# CoM height start and change, the change per duration and per duration^2, phase kind, step: the
# per-segment constants of the per-sample polynomials, computed once per segment
_ROWS = ("t0", "t1", "inv_T", "p0x", "p0y", "p0z", "dpx", "dpy", "dpz", "z0", "dz", "dz_T", "dz_T2", "kind", "step")
N_ROWS = len(_ROWS)


def window_size(n_steps: int) -> int:
    return HEADER_SIZE + STEP_SIZE * n_steps


def n_segments(n_steps: int) -> int:
    """Two phases per step, the final double support and the hold (possibly of zero length)."""
    return 2 * n_steps + 2


def window_values(plan: FootstepPlan) -> list[float]:
    """The window vector of :func:`pack_window` as a list of floats (13 + 7 S)."""
    left, right, sole = plan.initial_left, plan.initial_right, plan.sole
    out = [left.x, left.y, left.z, left.yaw, right.x, right.y, right.z, right.yaw,
           sole.heel, sole.toe, sole.width, plan.final_ds_duration, plan.final_hold]
    left_side = Side.LEFT
    for step in plan.steps:
        p = step.pose
        out += (0.0 if step.side is left_side else 1.0, p.x, p.y, p.z, p.yaw, step.ds_duration, step.ss_duration)
    return out


def pack_window(plan: FootstepPlan) -> np.ndarray:
    """A footstep plan as the flat window vector of the module docstring (13 + 7 S,)."""
    return np.array(window_values(plan), dtype=float)


def pack_params(dt: float, com_height: float, mass: float, zmp_ds_end: float, zmp_ss_end: float) -> np.ndarray:
    """The parameter vector (5,) in the order of :data:`PARAM_NAMES`."""
    return np.array([dt, com_height, mass, zmp_ds_end, zmp_ss_end], dtype=float)


def n_samples(duration: float, dt: float) -> int:
    """Grid size of :func:`tvdcm_ocp.references.sampled.time_grid` for a plan of ``duration``."""
    return math.floor(duration / dt + 1e-9) + 1  # math, not numpy: the controller asks on every re-plan


def _point(pose, forward):
    """World point ``forward`` along the foot x-axis on the sole plane (FootPose.point). (3,)"""
    x, y, z, yaw = pose[0], pose[1], pose[2], pose[3]
    return ca.vertcat(x + ca.cos(yaw) * forward, y + ca.sin(yaw) * forward, z)


@lru_cache(maxsize=None)
def segment_table(n_steps: int, descent: float = 0.0) -> ca.Function:
    """Footstep window -> per-segment table (15, 2S + 2), the breaks (1, 2S + 3) [s] and the
    sample count floor(duration / dt + 1e-9) + 1 (:func:`n_samples`, as a float).

    descent: the fraction of a step down the CoM descends in the single support swinging onto it
    (:func:`~tvdcm_ocp.references.com_height.single_support_end_height`); 0 gives the graph without it.

    Columns are segments in time order; rows: t0, t1 (the next break) [s], 1 / T [1/s], ZMP start
    (3) and change (3) [m], CoM height start and change [m], the change per T [m/s] and per T^2
    [m/s^2], phase kind (0 double, 1 single), step index (-1 final). Breaks are the cumulative
    phase times summed in the same order as ``FootstepPlan.phases``.
    """
    if int(n_steps) != n_steps or n_steps < 0:
        raise ValueError(f"n_steps must be a non-negative integer, got {n_steps}")
    if not 0.0 <= descent <= 1.0:
        raise ValueError(f"descent must be in [0, 1], got {descent}")
    window = ca.SX.sym("window", window_size(n_steps))
    params = ca.SX.sym("params", len(PARAM_NAMES))
    height, ds_end, ss_end = params[1], params[3], params[4]
    left, right = window[0:4], window[4:8]
    heel, toe = window[8], window[9]
    centre = 0.5 * (toe - heel)  # SoleGeometry.center_offset

    def middle(lf, rf):
        return 0.5 * (_point(lf, centre) + _point(rf, centre))

    t = ca.SX(0.0)
    z = height + 0.5 * (left[2] + right[2])
    p = middle(left, right)
    cols = []

    def segment(duration, p_end, z_end, kind, step):
        nonlocal t, p, z
        # a zero-length hold is only ever looked up at its start, where both ends coincide
        inv = 1.0 / ca.fmax(duration, 1e-9)
        dz = z_end - z
        cols.append(ca.vertcat(t, t + duration, inv, p, p_end - p, z, dz, dz * inv, (dz * inv) * inv, kind, step))
        t = t + duration
        p, z = p_end, z_end

    for i in range(n_steps):
        s = window[HEADER_SIZE + STEP_SIZE * i: HEADER_SIZE + STEP_SIZE * (i + 1)]
        side, pose, ds, ss = s[0], s[1:5], s[5], s[6]
        swing_is_right = side > 0.5
        stance = ca.if_else(swing_is_right, left, right)  # the foot that stays: the other side
        segment(ds, _point(stance, centre + ds_end), z, 0.0, float(i))
        z_end = stance[2] + height
        if descent > 0.0:
            z_end = z_end - descent * ca.fmax(stance[2] - pose[2], 0.0)
        segment(ss, _point(stance, centre + ss_end), z_end, 1.0, float(i))
        left = ca.if_else(swing_is_right, left, pose)
        right = ca.if_else(swing_is_right, pose, right)
    mid = middle(left, right)
    segment(window[11], mid, z, 0.0, -1.0)
    segment(window[12], mid, z, 0.0, -1.0)  # the hold; zero length when final_hold = 0
    table = ca.horzcat(*cols)
    breaks = ca.horzcat(table[0, :], t)
    total = ca.SX(0.0)  # FootstepPlan.duration's sum, in its order
    for i in range(n_steps):
        total = total + (window[HEADER_SIZE + STEP_SIZE * i + 5] + window[HEADER_SIZE + STEP_SIZE * i + 6])
    total = (total + window[11]) + window[12]
    samples = ca.floor(total / params[0] + 1e-9) + 1  # n_samples: inf (refused) where dt underflows
    return ca.Function("segment_table", [window, params], [table, breaks, samples],
                       ["window", "params"], ["table", "breaks", "samples"])


@lru_cache(maxsize=None)
def _sample_function(with_moments: bool = True) -> ca.Function:
    """One sample: segment column, sample index k, params and desired moments -> the references.

    t = k dt; the ZMP (C1 cubic), CoM height (C2 quintic), the eCMP of eq. 14, alpha^2 of eq. 13,
    alpha, phase and step of the segment; ``next`` = 1 where t lies at or past the segment's end
    (the sample belongs to a later segment: t1 is the next break);
    ``code`` = 0 where admissible, 3 where the CoM is not above the eCMP, 4 where it falls faster
    than free fall (zdd + g <= 0), the C planner's status codes. Without ``with_moments`` the
    moments input is unused and the eCMP is the ZMP: the numbers of zero moments (zmp + 0 scale
    is zmp), without eq. 14's divisions.
    """
    col, k = ca.SX.sym("segment", N_ROWS), ca.SX.sym("k")
    params, tau = ca.SX.sym("params", len(PARAM_NAMES)), ca.SX.sym("moments", 2)
    t = k * params[0]  # time_grid: dt * arange(n)
    t0, t1, inv = col[0], col[1], col[2]
    p0, dp, z0, dz, dz_t, dz_t2 = col[3:6], col[6:9], col[9], col[10], col[11], col[12]
    s = ca.fmin(ca.fmax((t - t0) * inv, 0.0), 1.0)
    zmp = p0 + dp * (s * s * (3.0 - 2.0 * s))  # zero-velocity Hermite cubic
    z = z0 + dz * (s**3 * (10.0 + s * (-15.0 + 6.0 * s)))  # zero-velocity, zero-acceleration quintic
    zd = dz_t * (s**2 * (30.0 + s * (-60.0 + 30.0 * s)))
    zdd = dz_t2 * (s * (60.0 + s * (-180.0 + 120.0 * s)))
    ecmp = zmp
    if with_moments:
        scale = 1.0 / (params[2] * (GRAVITY + zdd))  # eq. 14 (ecmp_from_zmp's operations)
        ecmp = ca.vertcat(zmp[0] + tau[1] * scale, zmp[1] - tau[0] * scale, zmp[2])
    alpha2 = alpha_squared(z, zdd, ecmp[2])  # eq. 13
    code = ca.if_else(z - ecmp[2] > 0, ca.if_else(zdd + GRAVITY > 0, 0.0, 4.0), 3.0)
    return ca.Function("reference_sample", [col, k, params, tau],
                       [t, zmp, ecmp, ca.vertcat(z, zd, zdd), alpha2, ca.sqrt(alpha2), col[13], col[14],
                        t >= t1, code],
                       ["segment", "k", "params", "moments"],
                       ["t", "zmp", "ecmp", "com_height", "alpha2", "alpha", "phase", "step_index", "next", "code"])


def reference_sample(with_moments: bool = True) -> ca.Function:
    """The per-sample SX Function: segment column (15,) of :func:`segment_table`, sample index k,
    params (5,) and desired moments (tau_x, tau_y) [N m] -> t [s], zmp (3), ecmp (3, eq. 14),
    com_height (3) z, zd, zdd, alpha2 (eq. 13), alpha, phase, step_index, next, code.
    ``with_moments`` False: the same for zero moments (the moments input unused)."""
    return _sample_function(bool(with_moments))


def _column_indices() -> ca.Function:
    """Segment j -> flat indices 15 j + (0..14) of its column in the column-major table."""
    j = ca.SX.sym("segment")
    return ca.Function("segment_column", [j], [N_ROWS * j + ca.DM(np.arange(N_ROWS))], ["segment"], ["index"])


def gather_segments(table: ca.MX, breaks: ca.MX, t: ca.MX) -> ca.MX:
    """Columns of ``table`` (15, M) selected per sample time ``t`` (1, n) -> (15, n).

    The segment holding t is the last one starting at or before t, clamped to [0, M - 1]: the
    rule of ``numpy.searchsorted(breaks, t, side="right") - 1`` (ties go to the later segment).
    """
    n = t.shape[1]
    segment = ca.low(breaks.T, t, {"lookup_mode": "binary"})  # (1, n)
    index = _column_indices().map(n)(segment)  # (15, n)
    return ca.reshape(ca.vec(table)[ca.vec(index)], N_ROWS, n)


def reference_graph(n_steps: int, n: int, window: ca.MX, params: ca.MX, descent: float = 0.0,
                    moments: ca.MX | None = None) -> tuple[ca.MX, ...]:
    """The expressions of :func:`reference_samples` on symbolic ``window``, ``params`` and the
    desired moments (2, n) [N m] (None: zero moments, eq. 14 gives eCMP = ZMP).

    For embedding in a larger Function without a call node (whose outputs would be copied).
    Returns t, zmp, ecmp, com_height, alpha2, alpha, phase, step_index, duration.
    """
    if int(n) != n or n < 2:
        raise ValueError(f"n must be an integer >= 2, got {n}")
    table, breaks, _ = segment_table(n_steps, descent)(window, params)
    k = ca.DM(np.arange(n)).T
    t = k * params[0]
    tau = ca.MX.zeros(2, n) if moments is None else moments
    out = _sample_function().map(n)(gather_segments(table, breaks, t), k, params, tau)
    return (*out[:8], breaks[-1])


@lru_cache(maxsize=None)
def reference_samples(n_steps: int, n: int, descent: float = 0.0, with_moments: bool = False) -> ca.Function:
    """Footstep window + params (+ desired moments) -> references on the grid t_k = k dt, k = 0..n-1.

    Inputs:  window (13 + 7 S,); params (5,) (see the module docstring); with ``with_moments``
             moments (2, n) desired (tau_x, tau_y) about the CoM [N m] (else zero).
    Outputs: t (1, n) [s]; zmp (3, n) [m]; com_height (3, n) nominal z, zd, zdd
             [m, m/s, m/s^2]; alpha2 (1, n) [1/s^2] (eq. 13); phase (1, n) 0 double / 1 single;
             step_index (1, n) (-1 in the final double support and hold); duration (1, 1) [s];
             ecmp (3, n) [m] (eq. 14).
    ``n`` must equal ``n_samples(duration, dt)`` for the numbers to be those of
    :func:`~tvdcm_ocp.references.sampled.sample_references` (checked by the callers);
    ``descent`` as in :func:`segment_table`.
    """
    window = ca.MX.sym("window", window_size(n_steps))
    params = ca.MX.sym("params", len(PARAM_NAMES))
    moments = [ca.MX.sym("moments", 2, n)] if with_moments else []
    t, zmp, ecmp, height, alpha2, _, phase, step, duration = reference_graph(n_steps, n, window, params, descent,
                                                                             *moments)
    return ca.Function("references", [window, params, *moments], [t, zmp, height, alpha2, phase, step, duration, ecmp],
                       ["window", "params", *(["moments"] if with_moments else [])],
                       ["t", "zmp", "com_height", "alpha2", "phase", "step_index", "duration", "ecmp"])


__all__ = [
    "GRAVITY", "HEADER_SIZE", "PARAM_NAMES", "STEP_SIZE", "gather_segments", "n_samples", "n_segments",
    "pack_params", "pack_window", "reference_graph", "reference_sample", "reference_samples", "segment_table",
    "window_size",
]
