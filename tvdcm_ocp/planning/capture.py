"""Capture with the time-varying DCM: where the DCM will be at touch-down, and how footholds move it.

Two linear maps, both exact for the discrete plans of this package:

* **Forward, during a step** (eq. 10): with the stance foot fixed, the DCM error e = xi - xi_plan
  obeys e_dot = s(t) (e - dr), s = omega - omega_dot / omega, dr the CoP/VRP offset the feedback
  adds to the plan. From plan time tau to T, for a constant dr::

      e(T) = Phi e(tau) - (Phi - 1) dr,      Phi = exp(int_tau^T s dt)

  (the constant-omega capture point is the special case Phi = exp(omega (T - tau))).
* **Backward, over the plan** (eq. 17): the reverse-time RK2 recursion is linear in the VRP, so the
  planned DCM at sample K is sum_m W_m vrp_m + W_f xi_f; and the ZMP (hence the horizontal VRP,
  eq. 14 with no moments) is a Hermite blend of points fixed on the feet. Translating foot j by d
  therefore moves the planned DCM at K by b_j d, with a scalar b_j (:func:`foot_sensitivity`).

A step adjustment chooses foot translations d_j with sum_j b_j d_j equal to the DCM offset the
current step cannot absorb (:func:`capture_offset`).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.references.footsteps import FootstepPlan, Side
from tvdcm_ocp.references.zmp import ZmpParams


def dcm_rate_coefficient(omega: np.ndarray, omega_dot: np.ndarray) -> np.ndarray:
    """s = omega - omega_dot / omega of eq. 10 (N,) [1/s]."""
    return np.asarray(omega) - np.asarray(omega_dot) / np.asarray(omega)


def dcm_weights(omega: np.ndarray, omega_dot: np.ndarray, dt: float, k: int) -> tuple[np.ndarray, float]:
    """(W (N,), W_f): the reverse-time RK2 DCM of eq. 17 at sample k is sum_m W_m vrp_m + W_f xi_f.

    omega, omega_dot: (N,) [1/s], [1/s^2]; dt [s]. W_m = 0 for m < k. The Heun step from k+1 to k
    (:data:`tvdcm_ocp.dynamics.symbolic.dcm_rk2_reverse_step`) expands to
    xi_k = a_k xi_{k+1} + c_k v_{k+1} + d_k v_k, whose products give the weights.
    """
    n = np.size(omega)
    if not 0 <= k < n:
        raise ValueError(f"sample {k} outside the plan's 0 .. {n - 1}")
    w = np.zeros(n)
    w[k:], w_f = _weights_from(omega, omega_dot, dt, k)
    return w, w_f


def _weights_from(omega: np.ndarray, omega_dot: np.ndarray, dt: float, k: int) -> tuple[np.ndarray, float]:
    """(W_m for m >= k (N - k,), W_f) of :func:`dcm_weights`: the samples before k carry none."""
    s = dcm_rate_coefficient(omega[k:], omega_dot[k:])
    s0, s1 = s[:-1], s[1:]
    a = 1.0 - 0.5 * dt * (s1 + s0 * (1.0 - dt * s1))
    c = 0.5 * dt * s1 * (1.0 - dt * s0)
    d = 0.5 * dt * s0
    p = np.ones(s.size)  # p[i] = prod_{k <= j < k + i} a_j
    p[1:] = np.cumprod(a)
    w = np.zeros(s.size)
    w[:-1] += p[:-1] * d
    w[1:] += p[:-1] * c
    return w, float(p[-1])


def zmp_foot_weights(footsteps: FootstepPlan, t: np.ndarray, params: ZmpParams = ZmpParams()) -> np.ndarray:
    """Share of each foot in the ZMP of :func:`~tvdcm_ocp.references.zmp.zmp_trajectory` (N, F).

    Feet: 0 the initial left, 1 the initial right, 2 + j footstep j. Translating foot f by d moves
    the ZMP at t_i by share[i, f] d (every ZMP knot is a point fixed on a foot, or the middle of two,
    and the cubic between knots is the blend (1 - h) K_a + h K_b, h = 3u^2 - 2u^3).
    """
    times, owners = _knot_owners(footsteps, params)
    t = np.asarray(t, dtype=float)
    i, h = _blend(times, t)
    return (1.0 - h[:, None]) * owners[i] + h[:, None] * owners[i + 1]


def _knot_owners(footsteps: FootstepPlan, params: ZmpParams) -> tuple[np.ndarray, np.ndarray]:
    """The ZMP knots' times (M + 1,) [s] (the phase boundaries of ``footsteps.phases()``) and each
    knot's share of every foot (M + 1, F): a point on one foot, or the middle of two."""
    times, owned = _knots(footsteps, params)
    owners = np.zeros((len(times), 2 + len(footsteps.steps)))
    for row, on in enumerate(owned):
        for foot in on:
            owners[row, foot] += 1.0 / len(on)
    return np.array(times), owners


def _knots(footsteps: FootstepPlan, params: ZmpParams) -> tuple[list[float], list[tuple[int, ...]]]:
    """The knots' times [s] and the foot (or the two feet) each knot lies on."""
    params.check_within(footsteps)
    feet = {Side.LEFT: 0, Side.RIGHT: 1}
    times, owned, t = [0.0], [(0, 1)], 0.0  # owned: the foot (or the two feet) each knot lies on
    for j, step in enumerate(footsteps.steps):
        stance = (feet[step.side.other],)  # the double support moves the ZMP to it, the single stays
        t += step.ds_duration
        times.append(t)
        owned.append(stance)
        t += step.ss_duration
        times.append(t)
        owned.append(stance)
        feet[step.side] = 2 + j  # lands at the end of the single support
    t += footsteps.final_ds_duration
    last = (feet[Side.LEFT], feet[Side.RIGHT])
    times.append(t)
    owned.append(last)
    if footsteps.final_hold > 0:
        times.append(t + footsteps.final_hold)
        owned.append(last)
    return times, owned


def _blend(times: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(segment i, Hermite blend h = 3u^2 - 2u^3) of each time t between the knots ``times``."""
    i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, times.size - 2)
    u = np.clip((t - times[i]) / (times[i + 1] - times[i]), 0.0, 1.0)
    return i, u * u * (3.0 - 2.0 * u)


def _mid(feet: dict, n: int) -> np.ndarray:
    out = np.zeros(n)
    out[feet[Side.LEFT]] += 0.5
    out[feet[Side.RIGHT]] += 0.5
    return out


def terminal_foot_weights(footsteps: FootstepPlan) -> np.ndarray:
    """Share of each foot (F,) in the terminal DCM: the middle of the final soles
    (:func:`tvdcm_ocp.planning.planner.terminal_dcm`)."""
    feet = {Side.LEFT: 0, Side.RIGHT: 1}
    for j, step in enumerate(footsteps.steps):
        feet[step.side] = 2 + j
    return _mid(feet, 2 + len(footsteps.steps))


def foot_sensitivity(footsteps: FootstepPlan, t: np.ndarray, omega: np.ndarray, omega_dot: np.ndarray,
                     dt: float, k: int, zmp: ZmpParams = ZmpParams()) -> np.ndarray:
    """b (F,): translating foot f horizontally by d [m] moves the plan's DCM at sample k by b_f d.

    t, omega, omega_dot: the plan's grid (N,) [s, 1/s, 1/s^2] (the foot's height, which shapes
    omega, is held). Feet numbered as in :func:`zmp_foot_weights`.
    """
    wk, w_f = _weights_from(omega, omega_dot, dt, k)
    times, owned = _knots(footsteps, zmp)
    i, h = _blend(np.array(times), np.asarray(t, dtype=float)[k:])
    # sum_m w_m share_m = sum over knots of the weight each one gets through the blends next to it
    per_knot = (np.bincount(i, wk * (1.0 - h), minlength=len(times))
                + np.bincount(i + 1, wk * h, minlength=len(times))).tolist()
    b = [0.0] * (2 + len(footsteps.steps))
    for weight, on in zip(per_knot, owned):  # knot by knot, in time order
        share = weight * (1.0 / len(on))
        for foot in on:
            b[foot] += share
    return np.array(b) + w_f * terminal_foot_weights(footsteps)


def transition(t: np.ndarray, omega: np.ndarray, omega_dot: np.ndarray, tau: float, end: float) -> float:
    """Phi = exp(int_tau^end s dt) of eq. 10, s linear between the plan's samples (exact for it) [-]."""
    i0, i1 = np.searchsorted(t, (tau, end), side="right")
    i1 = max(i1, i0)
    lo, hi = max(i0 - 1, 0), min(i1 + 1, t.size)  # the samples that bracket [tau, end]
    s = dcm_rate_coefficient(omega[lo:hi], omega_dot[lo:hi])
    grid = np.concatenate(([tau], t[i0:i1][t[i0:i1] < end], [end]))
    v = np.interp(grid, t[lo:hi], s)
    return math.exp(float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(grid))))


class RateIntegral:
    """int_0^t s dt of eq. 10's rate s = omega - omega_dot / omega, s linear between the plan's
    samples: computed once per plan, so :meth:`transition` costs O(1) per call (the same value as
    :func:`transition`, to rounding)."""

    def __init__(self, t: np.ndarray, omega: np.ndarray, omega_dot: np.ndarray):
        self.t = np.asarray(t, dtype=float)
        self.s = dcm_rate_coefficient(omega, omega_dot)
        self.slope = np.diff(self.s) / np.diff(self.t)
        self.cumulative = np.concatenate(([0.0], np.cumsum(0.5 * (self.s[1:] + self.s[:-1]) * np.diff(self.t))))
        # floats: a bisect and a few float operations per call, no numpy scalars (the same numbers)
        self._t, self._s, self._slope = self.t.tolist(), self.s.tolist(), self.slope.tolist()
        self._cumulative = self.cumulative.tolist()

    def __call__(self, time_: float) -> float:
        t = self._t
        k = min(max(bisect.bisect_right(t, time_) - 1, 0), len(t) - 2)
        h = min(max(time_, t[0]), t[-1]) - t[k]
        return self._cumulative[k] + self._s[k] * h + 0.5 * self._slope[k] * h * h

    def transition(self, tau: float, end: float) -> float:
        """Phi = exp(int_tau^end s dt) [-]."""
        return math.exp(self(end) - self(tau))

    def transitions(self, tau: float, ends) -> list[float]:
        """Phi from tau to each of ``ends`` [s]: :meth:`transition` for every candidate touch-down
        time (a handful: float arithmetic beats numpy's per-call overhead)."""
        start = self(tau)
        return [math.exp(self(float(end)) - start) for end in ends]


def constant_omega_transition(omega: float, tau: float, end: float) -> float:
    """Phi of the constant-omega capture point, exp(omega (end - tau)) [-]."""
    return math.exp(omega * (end - tau))


@dataclass(frozen=True)
class CopAuthority:
    """The CoP offset the DCM feedback may add to the plan, as a box in the stance foot's frame:
    heading ``yaw`` [rad], ``low``/``high`` (2 floats) [m] along (forward, left)."""

    yaw: float
    low: tuple[float, float]
    high: tuple[float, float]

    def __post_init__(self):
        object.__setattr__(self, "_rotation", (math.cos(self.yaw), math.sin(self.yaw)))  # used per candidate

    @classmethod
    def on_sole(cls, zmp: np.ndarray, ankle: np.ndarray, yaw: float, heel: float, toe: float, width: float,
                share: float) -> "CopAuthority":
        """``share`` [0, 1] of the way from the planned ZMP (2,) to each edge of the stance sole."""
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = zmp[0] - ankle[0], zmp[1] - ankle[1]
        u, v = c * dx + s * dy, -s * dx + c * dy
        low = (min(share * (-heel - u), 0.0), min(share * (-0.5 * width - v), 0.0))
        high = (max(share * (toe - u), 0.0), max(share * (0.5 * width - v), 0.0))
        return cls(yaw, low, high)  # floats: built on every single-support tick


def capture_offset(error: np.ndarray, phi: float, cop: CopAuthority | None = None) -> np.ndarray:
    """DCM offset (2,) [m] from the plan left at touch-down: e(T) = Phi e - (Phi - 1) dr, with the
    constant CoP offset dr inside ``cop`` that brings e(T) closest to 0 (None: dr = 0).

    error: measured minus planned DCM now (2,) [m]; phi: :func:`transition` to touch-down."""
    return np.array(capture_offset_xy(float(error[0]), float(error[1]), float(phi), cop))


def capture_offset_xy(ex: float, ey: float, phi: float, cop: CopAuthority | None = None) -> tuple[float, float]:
    """:func:`capture_offset` of the error (ex, ey) [m] as two floats (the per-tick path)."""
    if cop is None or phi <= 1.0:
        return phi * ex, phi * ey
    c, s = cop._rotation
    gain = phi / (phi - 1.0)  # the offset that would cancel e(T), in the foot frame (R^T e gain), clipped
    (low_u, low_v), (high_u, high_v) = cop.low, cop.high
    u = min(max((c * ex + s * ey) * gain, low_u), high_u)
    v = min(max((-s * ex + c * ey) * gain, low_v), high_v)
    return phi * ex - (phi - 1.0) * (c * u - s * v), phi * ey - (phi - 1.0) * (s * u + c * v)
