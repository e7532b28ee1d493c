"""One walking tick of the every-tick MPC as one CasADi Function (``replan: every_tick``).

Per control tick, from the current preview plan (its samples packed once per plan) and the
measurement:

1. the plan's omega, omega_dot at the plan clock tau (linear between samples, held outside the
   plan: :class:`~tvdcm_ocp.control.reference.PlanSampler`'s rule);
2. the measured DCM xi = x + x_dot / omega (eq. 6) and its velocity by eq. 10 from the VRP
   commanded at the previous tick (zero before the first: that VRP is NaN);
3. the window of eq. 19 on the plan samples tau / dt + 0 .. N (linear between samples, clamped at
   the plan's end) of the reverse-time plan (omega, omega_dot, DCM, its velocity, VRP);
4. eq. 19 solved on it by :func:`~tvdcm_ocp.planning.riccati.riccati_function` from (xi, xi_dot);
5. the reference one control period h ahead, the first input held (:func:`dcm_ahead_function`),
   and how far the window's ZMP at its sample 1 lies outside that sample's support polygon
   (:func:`zmp_outside_function`, the plan's polygon at the nearest sample).

Generated C of this Function is the walking tick's MPC (one call, buffers owned by the caller):
:class:`~tvdcm_ocp.control.walking.dcm_source.EveryTickMpc`. The plan is padded to a fixed
``capacity`` of samples (``n`` of them used) and its polygons to ``edges`` rows.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from tvdcm_ocp.dynamics.symbolic import dcm_rate
from tvdcm_ocp.planning.riccati import riccati_function

# plan rows per sample: omega, omega_dot, the reverse-time DCM (3), its velocity (3), its VRP (3)
WINDOW_ROWS = 11


def support_rows(edges: int) -> int:
    """Rows per sample of the packed support polygons: G (edges, 2) row-major, h (edges), the
    moment offset of eq. 14 (2)."""
    return 3 * edges + 2


@lru_cache(maxsize=None)
def measured_dcm_function() -> ca.Function:
    """(com, com_velocity (3,) [m, m/s], vrp_command (3,) [m], omega [1/s], omega_dot [1/s^2]) ->
    the measured DCM xi = x + x_dot / omega (eq. 6) and its velocity by eq. 10 from the VRP commanded
    at the previous tick, zero while that VRP is not finite (NaN before the first command)."""
    com, com_velocity, vrp = ca.SX.sym("com", 3), ca.SX.sym("com_velocity", 3), ca.SX.sym("vrp_command", 3)
    omega, omega_dot = ca.SX.sym("omega"), ca.SX.sym("omega_dot")
    xi = com + com_velocity / omega  # eq. 6
    known = ca.mmin(ca.fabs(vrp) < ca.inf)
    xi_dot = ca.if_else(known, dcm_rate(xi, vrp, omega, omega_dot), ca.DM.zeros(3))
    return ca.Function("measured_dcm", [com, com_velocity, vrp, omega, omega_dot], [xi, xi_dot],
                       ["com", "com_velocity", "vrp_command", "omega", "omega_dot"], ["xi", "xi_dot"])


@lru_cache(maxsize=None)
def dcm_ahead_function() -> ca.Function:
    """(xi, xi_dot (3,), u0 (3,) [m/s^2], h [s]) -> the DCM and its velocity h later with u0 held
    (eq. 18's transition, one period): xi + xi_dot h + u0 h^2 / 2, xi_dot + u0 h."""
    xi, xi_dot, u0, h = ca.MX.sym("xi", 3), ca.MX.sym("xi_dot", 3), ca.MX.sym("u0", 3), ca.MX.sym("h")
    return ca.Function("dcm_ahead", [xi, xi_dot, u0, h], [xi + xi_dot * h + 0.5 * u0 * h * h, xi_dot + u0 * h],
                       ["xi", "xi_dot", "u0", "h"], ["dcm", "dcm_rate"])


@lru_cache(maxsize=None)
def zmp_outside_function(edges: int) -> ca.Function:
    """(VRP (2,) [m], polygon column (support_rows(edges),)) -> max(max_i (G_i z - h_i), 0) [m], z
    the ZMP: the VRP's x, y less the moment offset of eq. 14 (ZmpConstraints.violation, one sample)."""
    vrp, poly = ca.MX.sym("vrp_xy", 2), ca.MX.sym("polygon", support_rows(edges))
    zmp = vrp - poly[3 * edges:3 * edges + 2]
    g = ca.reshape(poly[:2 * edges], 2, edges).T  # row-major (edges, 2)
    dist = g[:, 0] * zmp[0] + g[:, 1] * zmp[1] - poly[2 * edges:3 * edges]
    return ca.Function("zmp_outside", [vrp, poly], [ca.fmax(ca.mmax(dist), 0.0)], ["vrp_xy", "polygon"],
                       ["outside"])


def _columns(data: ca.MX, rows: int, index: ca.MX, first: int = 0, count: int | None = None) -> ca.MX:
    """Rows first .. first+count of the columns ``index`` (1, K) of the column-major ``data``
    (rows, C): a symbolic gather (NaN for an index outside the data)."""
    count = rows - first if count is None else count
    return data.get_nz(False, ca.Slice(first, first + count), rows * index)


def _truncate(x: ca.MX) -> ca.MX:
    """x rounded toward zero (numpy's astype(int))."""
    return ca.if_else(x >= 0, ca.floor(x), ca.ceil(x))


def _round_half_even(x: ca.MX) -> ca.MX:
    """numpy's rint: to the nearest integer, ties to even."""
    low = ca.floor(x)
    frac = x - low
    odd = ca.fmod(low, 2) != 0
    return low + ca.if_else(frac > 0.5, 1, ca.if_else(frac < 0.5, 0, ca.if_else(odd, 1, 0)))


@lru_cache(maxsize=None)
def _lerp() -> ca.Function:
    """(a, b (WINDOW_ROWS,), w) -> (1 - w) a + w b: one window column between two plan samples."""
    a, b, w = ca.SX.sym("a", WINDOW_ROWS), ca.SX.sym("b", WINDOW_ROWS), ca.SX.sym("w")
    return ca.Function("lerp", [a, b, w], [(1 - w) * a + w * b])


def plan_segment(t: ca.MX, n: ca.MX, tau: ca.MX, dt: ca.MX) -> tuple[ca.MX, ca.MX]:
    """(i, s): tau between samples i and i + 1 of the plan times t (C, 1) (the first n used), s in
    [0, 1]; (0, 0) before the plan, (n - 2, 1) after it. i is numpy's searchsorted(t, tau, "right") - 1
    for times on the plan grid t_k = k dt (to within a sample: the guess floor(tau / dt) is corrected
    by one sample either way), read from three samples instead of a pass over the plan."""
    guess = ca.fmin(ca.fmax(ca.floor(tau / dt), 0), n - 2)
    j = guess - (_columns(t, 1, guess) > tau) + (_columns(t, 1, guess + 1) <= tau)
    t_j, t_next, t_last = _columns(t, 1, j), _columns(t, 1, j + 1), _columns(t, 1, n - 1)
    inside = (tau - t_j) / (t_next - t_j)
    before, after = tau <= t[0], tau >= t_last
    i = ca.if_else(before, 0, ca.if_else(after, n - 2, j))
    s = ca.if_else(before, 0, ca.if_else(after, 1, inside))
    return i, s


@lru_cache(maxsize=None)
def every_tick_mpc_function(horizon: int, capacity: int, edges: int) -> ca.Function:
    """The walking tick's MPC (module docstring) over a window of ``horizon`` steps, plans of up to
    ``capacity`` samples and support polygons of up to ``edges`` edges.

    Inputs:  t (capacity,) the plan's sample times [s], +inf past the n used; plan (WINDOW_ROWS,
             capacity) column k: sample k's (omega, omega_dot, dcm_rk2, dcm_dot_rk2, vrp_rk2);
             support (support_rows(edges), capacity) column k: sample k's polygon;
             n samples used; tau plan time [s]; com, com_velocity (3,) [m, m/s]; vrp_command (3,) [m];
             h control period [s]; dt plan period [s]; q, r, f_pos, f_vel (eq. 19's weights).
    Outputs: reference (8,): DCM (3) and its velocity (3) h ahead, omega, omega_dot at the window's
             start; zmp_outside [m]; xi, xi_dot (3,); u (3, N) eq. 19's inputs; vrp (3, N+1);
             s (1, N+1) the window's fractional plan samples; window (WINDOW_ROWS, N+1).
    """
    if int(capacity) != capacity or capacity < horizon + 1 or capacity < 2:
        raise ValueError(f"capacity must be an integer >= max(2, horizon + 1) = {max(2, horizon + 1)}, "
                         f"got {capacity}")
    if int(edges) != edges or edges < 1:
        raise ValueError(f"edges must be an integer >= 1, got {edges}")
    n_w = int(horizon)
    t, plan = ca.MX.sym("t", capacity), ca.MX.sym("plan", WINDOW_ROWS, capacity)
    support = ca.MX.sym("support", support_rows(edges), capacity)
    n, tau, h, dt = (ca.MX.sym(s) for s in ("n", "tau", "h", "dt"))
    com, com_velocity, vrp_command = (ca.MX.sym(s, 3) for s in ("com", "com_velocity", "vrp_command"))
    q, r, f_pos, f_vel = (ca.MX.sym(s) for s in ("q", "r", "f_pos", "f_vel"))

    # 1-2. omega at the plan clock, the measured DCM and its velocity
    i, s = plan_segment(t, n, tau, dt)
    w_i, w_next = _columns(plan, WINDOW_ROWS, i, 0, 2), _columns(plan, WINDOW_ROWS, i + 1, 0, 2)
    omega_now = (1 - s) * w_i + s * w_next  # (2, 1): omega, omega_dot
    xi, xi_dot = measured_dcm_function()(com, com_velocity, vrp_command, omega_now[0], omega_now[1])

    # 3. the window, linear between the plan's samples
    positions = ca.fmin(tau / dt + ca.DM(np.arange(n_w + 1)).T, n - 1.0)  # (1, N+1)
    lower = ca.fmin(_truncate(positions), n - 2)
    w = positions - lower
    window = _lerp().map(n_w + 1)(_columns(plan, WINDOW_ROWS, lower), _columns(plan, WINDOW_ROWS, lower + 1), w)

    # 4. eq. 19
    u, _, _, vrp = riccati_function(n_w)(window[0, :], window[1, :], window[2:5, :], window[5:8, :],
                                         window[8:11, :], xi, xi_dot, dt, q, r, f_pos, f_vel)
    # 5. the reference h ahead and the ZMP at the window's sample 1 against the plan's polygon there
    dcm, rate = dcm_ahead_function()(xi, xi_dot, u[:, 0], h)
    nearest = ca.fmin(_round_half_even(positions[0, 1]), n - 1)
    polygon = _columns(support, support_rows(edges), nearest)
    outside = zmp_outside_function(edges)(vrp[:2, 1], polygon)
    reference = ca.vertcat(dcm, rate, window[0, 0], window[1, 0])
    names_in = ["t", "plan", "support", "n", "tau", "com", "com_velocity", "vrp_command", "h", "dt", "q", "r", "f_pos",
                "f_vel"]
    return ca.Function("every_tick_mpc", [t, plan, support, n, tau, com, com_velocity, vrp_command, h, dt, q, r,
                                          f_pos, f_vel],
                       [reference, outside, xi, xi_dot, u, vrp, positions, window], names_in,
                       ["reference", "zmp_outside", "xi", "xi_dot", "u", "vrp", "s", "window"])
