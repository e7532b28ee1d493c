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
from tvdcm_ocp.control.reference import ControlTarget, Measurement
from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.references.polynomials import min_jerk


def natural_frequency(com_height: float) -> float:
    """omega_0 = sqrt(g / dz) [1/s] for a CoM dz [m] above the VRP's ground projection."""
    if not math.isfinite(com_height) or com_height <= 0:
        raise ConfigError("reference.com_height", f"must be positive, got {com_height}")
    return math.sqrt(GRAVITY / com_height)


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
        object.__setattr__(self, "_holds", {})  # waypoint -> its (constant) target while held

    def _held(self, t: float) -> int | None:
        """The waypoint held at t [s], None while moving."""
        period = self.hold_time + self.move_time
        k = int(max(t, 0.0) // period)
        if k >= len(self.waypoints) - 1:
            return len(self.waypoints) - 1
        return k if max(t, 0.0) - k * period - self.hold_time <= 0 else None

    def com(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CoM position, velocity, acceleration at t [s]."""
        w = self.waypoints
        held = self._held(t)
        if held is not None:
            return w[held].copy(), np.zeros(3), np.zeros(3)
        period = self.hold_time + self.move_time
        k = int(max(t, 0.0) // period)
        tau = max(t, 0.0) - k * period - self.hold_time
        s, ds, dds = min_jerk(tau / self.move_time)
        d = w[k + 1] - w[k]
        return w[k] + s * d, ds / self.move_time * d, dds / self.move_time**2 * d

    def __call__(self, t: float, measurement: Measurement | None = None) -> ControlTarget:
        held = self._held(t)
        if held is not None and held in self._holds:  # the same target for the whole hold
            return self._holds[held]
        c, cd, cdd = self.com(t)
        xi = c + cd / self.omega
        xid = cd + cdd / self.omega
        target = ControlTarget(DcmReference(xi, xid, self.omega, 0.0))
        if held is not None:
            self._holds[held] = target
        return target


def standing_reference(com: np.ndarray, omega: float) -> CoMWaypointReference:
    """Hold the CoM (3,) [m] still: xi_r = com, xi_dot_r = 0."""
    return CoMWaypointReference(np.asarray(com, dtype=float)[None, :], 1.0, 0.0, omega)


@dataclass(frozen=True)
class FootLiftReference:
    """Weight shifting with the unloaded foot lifted while the CoM is held over the other sole.

    com: the CoM waypoint reference; over_foot: (k,) per waypoint, 0 = over the left sole,
    1 = over the right, -1 = neither; feet: initial sole poses (left, right) as pin.SE3;
    lift_height [m]; margin [s] between the start (end) of a hold and lift-off (touch-down);
    the swing foot's normal-force bound ramps from ``full_load`` [N] to zero over ``ramp`` [s] before
    lift-off and back over ``ramp`` after touch-down.
    """

    com: CoMWaypointReference
    over_foot: tuple[int, ...]
    feet: tuple
    lift_height: float
    full_load: float = 1000.0
    margin: float = 0.25
    ramp: float = 0.2

    def __post_init__(self):
        if len(self.over_foot) != len(self.com.waypoints):
            raise ConfigError("reference.over_foot", "needs one entry per waypoint")
        if not 0 < self.ramp <= self.margin:
            raise ConfigError("reference.ramp", f"must lie in (0, margin = {self.margin}] s, got {self.ramp}")
        if self.com.hold_time <= 2 * self.margin + 0.2:
            raise ConfigError("weight_shift.hold_time", f"must exceed {2 * self.margin + 0.2:g} s to lift a foot")
        if not 0 < self.lift_height <= 0.2:
            raise ConfigError("weight_shift.lift_height", f"must lie in (0, 0.2] m, got {self.lift_height}")

    def __call__(self, t: float, measurement: Measurement | None = None) -> ControlTarget:
        base = self.com(t)
        period = self.com.move_time + self.com.hold_time
        k = int(max(t, 0.0) // period)
        if k >= len(self.over_foot) or self.over_foot[k] < 0:
            return base
        tau = t - k * period - self.margin
        duration = self.com.hold_time - 2 * self.margin
        swing = 1 - self.over_foot[k]
        if not 0 <= tau <= duration:
            # unload before lift-off (tau in [-ramp, 0)), reload after touch-down (tau - duration in (0, ramp])
            lag = -tau if tau < 0 else tau - duration
            if lag >= self.ramp or tau < -self.margin:
                return base
            limit = [np.inf, np.inf]
            limit[swing] = self.full_load * lag / self.ramp
            return ControlTarget(base.dcm, normal_force_limit=(limit[0], limit[1]))
        # up and down: z = h * s(2 tau / T) on the way up, mirrored on the way down (min-jerk each)
        half = duration / 2
        u = tau / half if tau <= half else (duration - tau) / half
        sign = 1.0 if tau <= half else -1.0
        s, ds, dds = min_jerk(u)
        pose0 = self.feet[swing]
        pose = pose0.copy()
        pose.translation = pose0.translation + np.array([0.0, 0.0, self.lift_height * s])
        vel = np.zeros(6)
        acc = np.zeros(6)
        vel[2] = sign * self.lift_height * ds / half
        acc[2] = self.lift_height * dds / half**2
        stance = (True, False) if swing == 1 else (False, True)
        side = "left" if swing == 0 else "right"
        return ControlTarget(base.dcm, stance, {side: (pose, vel, acc)})
