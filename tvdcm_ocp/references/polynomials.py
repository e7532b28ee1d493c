"""Piecewise polynomials in local time, with Hermite construction for cubic and quintic segments."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.errors import ConfigError


@dataclass(frozen=True)
class PiecewisePolynomial:
    """p(t) = sum_j coeffs[i, j] (t - breaks[i])^j on [breaks[i], breaks[i+1]).

    breaks: (M + 1,) strictly increasing [s]
    coeffs: (M, degree + 1, dim) ascending powers of local time
    Outside [breaks[0], breaks[-1]] the first/last segment is extrapolated.
    """

    breaks: np.ndarray
    coeffs: np.ndarray

    def __post_init__(self):
        b = np.asarray(self.breaks, dtype=float)
        c = np.asarray(self.coeffs, dtype=float)
        if b.ndim != 1 or b.size < 2 or np.any(np.diff(b) <= 0):
            raise ConfigError("breaks", "must be a strictly increasing 1-D array of >= 2 times")
        if c.ndim != 3 or c.shape[0] != b.size - 1:
            raise ConfigError("coeffs", f"must have shape (M, degree+1, dim) with M = {b.size - 1}, got {c.shape}")
        b.setflags(write=False)
        c.setflags(write=False)
        object.__setattr__(self, "breaks", b)
        object.__setattr__(self, "coeffs", c)

    @property
    def degree(self) -> int:
        return self.coeffs.shape[1] - 1

    @property
    def dim(self) -> int:
        return self.coeffs.shape[2]

    def segment(self, t: np.ndarray) -> np.ndarray:
        """Index of the segment holding each time; a break belongs to the segment it starts."""
        idx = np.searchsorted(self.breaks, np.asarray(t, dtype=float), side="right") - 1
        return np.clip(idx, 0, self.coeffs.shape[0] - 1)

    def __call__(self, t, derivative: int = 0) -> np.ndarray:
        """Evaluate the ``derivative``-th derivative at times t (K,) -> (K, dim)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        idx = self.segment(t)
        tau = t - self.breaks[idx]
        deg = self.degree
        out = np.zeros((t.size, self.dim))
        for j in range(derivative, deg + 1):
            factor = np.prod(np.arange(j - derivative + 1, j + 1)) if derivative else 1.0
            out += factor * self.coeffs[idx, j, :] * (tau ** (j - derivative))[:, None]
        return out


def hermite_coefficients(duration: float, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Ascending power coefficients of the polynomial matching derivatives at both ends.

    start, end: (K, dim) — value, 1st, ..., (K-1)-th derivative at tau = 0 and tau = duration.
    Returns (2K, dim): a cubic for K = 2, a quintic for K = 3.
    """
    start = np.atleast_2d(np.asarray(start, dtype=float))
    end = np.atleast_2d(np.asarray(end, dtype=float))
    k = start.shape[0]
    n = 2 * k
    m = np.zeros((n, n))
    for d in range(k):
        for j in range(d, n):
            fact = np.prod(np.arange(j - d + 1, j + 1)) if d else 1.0
            if j == d:
                m[d, j] = fact
            m[k + d, j] = fact * duration ** (j - d)
    return np.linalg.solve(m, np.vstack([start, end]))


def piecewise_hermite(breaks, knots: np.ndarray, order: int) -> PiecewisePolynomial:
    """Piecewise polynomial through knots with zero higher derivatives at every knot.

    breaks: (M + 1,) times [s]; knots: (M + 1, dim) values at the breaks;
    order 3 -> C1 cubic (zero velocity at knots), order 5 -> C2 quintic (zero velocity and
    acceleration at knots).
    """
    if order not in (3, 5):
        raise ValueError("order must be 3 (cubic) or 5 (quintic)")
    breaks = np.asarray(breaks, dtype=float)
    knots = np.asarray(knots, dtype=float)
    k = (order + 1) // 2
    zeros = np.zeros((k - 1, knots.shape[1]))
    coeffs = [
        hermite_coefficients(breaks[i + 1] - breaks[i], np.vstack([knots[i], zeros]), np.vstack([knots[i + 1], zeros]))
        for i in range(breaks.size - 1)
    ]
    return PiecewisePolynomial(breaks, np.array(coeffs))


def min_jerk(s: float) -> tuple[float, float, float]:
    """(p, dp/ds, d2p/ds2) of the minimum-jerk quintic 0 -> 1 (zero rate and curvature at both ends)
    on s in [0, 1], clamped outside."""
    if s <= 0.0:
        return 0.0, 0.0, 0.0
    if s >= 1.0:
        return 1.0, 0.0, 0.0
    s2 = s * s
    return (s2 * s * (10 - 15 * s + 6 * s2), 30 * s2 * (1 - 2 * s + s2), 60 * s * (1 - 3 * s + 2 * s2))


def min_jerk_integral(s: float) -> float:
    """int_0^s p(u) du of :func:`min_jerk` for s >= 0 (p = 1 beyond 1)."""
    if s <= 1.0:
        return s**4 * (2.5 - 3 * s + s * s)
    return 0.5 + (s - 1.0)
