"""DCM references for balancing: standing still and shifting the weight from foot to foot.

Both come from a CoM trajectory c(t) at constant natural frequency omega = sqrt(g / dz):
xi_r = c + c_dot / omega, xi_dot_r = c_dot + c_ddot / omega (eq. 6 and its derivative).
The walking layer replaces these by samples of a full plan (:class:`~tvdcm_ocp.control.reference.PlanSampler`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.control.dcm_controller import DcmReference
from tvdcm_ocp.control.reference import ControlTarget
from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import ConfigError


def natural_frequency(com_height: float) -> float:
    """omega_0 = sqrt(g / dz) [1/s] for a CoM dz [m] above the VRP's ground projection."""
    if not math.isfinite(com_height) or com_height <= 0:
        raise ConfigError("reference.com_height", f"must be positive, got {com_height}")
    return math.sqrt(GRAVITY / com_height)


def _min_jerk(s: float) -> tuple[float, float, float]:
    """Position, velocity and acceleration of the quintic 0 -> 1 on s in [0, 1] (per unit time)."""
    s = min(max(s, 0.0), 1.0)
    return (10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4,
            60 * s - 180 * s**2 + 120 * s**3)


@dataclass(frozen=True)
class CoMWaypointReference:
    """CoM moving through waypoints (k, 3) [m] with min-jerk segments of ``move_time`` [s] separated
    by holds of ``hold_time`` [s]; the first waypoint is held first. ``__call__(t) -> ControlTarget``."""

    waypoints: np.ndarray
    move_time: float
    hold_time: float
    omega: float

    def __post_init__(self):
        w = np.atleast_2d(np.asarray(self.waypoints, dtype=float))
        if w.ndim != 2 or w.shape[1] != 3 or not np.all(np.isfinite(w)):
            raise ConfigError("reference.waypoints", "must be a finite (k, 3) array")
        object.__setattr__(self, "waypoints", w)
        if self.move_time <= 0 or self.hold_time < 0 or self.omega <= 0:
            raise ConfigError("reference.move_time", "needs move_time > 0, hold_time >= 0, omega > 0")

    def com(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CoM position, velocity, acceleration at t [s]."""
        w = self.waypoints
        period = self.hold_time + self.move_time
        k = int(max(t, 0.0) // period)
        if k >= len(w) - 1:
            return w[-1].copy(), np.zeros(3), np.zeros(3)
        tau = max(t, 0.0) - k * period - self.hold_time
        if tau <= 0:
            return w[k].copy(), np.zeros(3), np.zeros(3)
        s, ds, dds = _min_jerk(tau / self.move_time)
        d = w[k + 1] - w[k]
        return w[k] + s * d, ds / self.move_time * d, dds / self.move_time**2 * d

    def __call__(self, t: float) -> ControlTarget:
        c, cd, cdd = self.com(t)
        xi = c + cd / self.omega
        xid = cd + cdd / self.omega
        return ControlTarget(DcmReference(xi, xid, self.omega, 0.0))


def standing_reference(com: np.ndarray, omega: float) -> CoMWaypointReference:
    """Hold the CoM (3,) [m] still: xi_r = com, xi_dot_r = 0."""
    return CoMWaypointReference(np.asarray(com, dtype=float)[None, :], 1.0, 0.0, omega)
