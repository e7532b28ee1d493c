"""Swing-foot trajectories: C2 from the lift-off pose to the target, clear of block edges.

The motion is split in time so that the foot never moves sideways near the ground:

    z:           rise  [0, f_up T]  ->  hold at z_top  ->  descend [T - f_down T, T]
    x, y, yaw:   still [0, f_a T]   ->  min-jerk transfer  ->  still [T - f_a T, T]

with z_top = max(z_start, z_target, z_path) + clearance, z_path the highest terrain under the sole
swept from the start to the target (a block beside the stance foot, say; see :func:`swept_height`).  Each piece is a minimum-jerk quintic (zero
velocity and acceleration at both ends), so position, velocity and acceleration are continuous
everywhere (C2) and vanish at lift-off and touch-down.  Because the horizontal transfer starts
after the foot has risen part of the way and ends before it has come down, the toe and heel
rise and descend vertically over the edges of the footholds.

A late touch-down keeps the foot descending below the target until contact is sensed, by the law
``late_descent`` names (:mod:`.late_descent`): by default at a speed that depends on how far the
measured sole still is above the planned surface, meeting it at ``touchdown_speed``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.control.walking.late_descent import LATE_DESCENTS
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.references.footsteps import FootPose, SoleGeometry
from tvdcm_ocp.references.terrain import Terrain
from tvdcm_ocp.references.polynomials import min_jerk


@dataclass(frozen=True)
class SwingParams:
    """Shape of the swing.

    clearance: apex height above the higher of the two footholds [m]
    rise_fraction, descent_fraction: share of the swing time spent rising / descending [-]
    transfer_delay: share of the swing time at each end without horizontal motion [-]
    late_descent: the law of a foot that has not touched down at its planned time
        (:mod:`.late_descent`): ``approach`` (speed touchdown_speed + h / approach_time, h the
        measured sole above the planned surface [m]) or ``constant`` (late_descent_speed)
    touchdown_speed: speed at which an approaching late foot meets the planned surface [m/s]
    approach_time: time constant in which it closes the height left above that surface [s]
    sink_speed: speed at which its position command sinks under the planned surface [m/s]
    late_descent_speed: speed of the ``constant`` law [m/s]
    late_ramp: time to reach the late speed [s]; max_late_depth: how far below the target it goes [m]
    max_speed, max_acceleration: limits of the swing foot's vertical motion [m/s], [m/s^2]
        (a swing too short for its clearance is refused)
    """

    clearance: float = 0.06
    rise_fraction: float = 0.4
    descent_fraction: float = 0.4
    transfer_delay: float = 0.15
    late_descent: str = "approach"
    touchdown_speed: float = 0.10
    approach_time: float = 0.1
    sink_speed: float = 0.02
    late_descent_speed: float = 0.15
    late_ramp: float = 0.05
    max_late_depth: float = 0.05
    max_speed: float = 1.5
    max_acceleration: float = 30.0

    def __post_init__(self):
        if self.late_descent not in LATE_DESCENTS:
            raise ConfigError("swing.late_descent", f"must be one of {', '.join(LATE_DESCENTS)}; got {self.late_descent!r}")
        for name in ("clearance", "touchdown_speed", "approach_time", "sink_speed", "late_descent_speed", "late_ramp", "max_late_depth", "max_speed",
                     "max_acceleration"):
            v = getattr(self, name)
            if not math.isfinite(v) or v <= 0:
                raise ConfigError(f"swing.{name}", f"must be positive, got {v}")
        for name in ("rise_fraction", "descent_fraction"):
            v = getattr(self, name)
            if not 0.05 <= v <= 0.5:
                raise ConfigError(f"swing.{name}", f"must lie in [0.05, 0.5], got {v}")
        if not 0.0 <= self.transfer_delay < min(self.rise_fraction, self.descent_fraction):
            raise ConfigError("swing.transfer_delay", f"must lie in [0, min(rise_fraction, descent_fraction)), "
                                                      f"got {self.transfer_delay}")


@dataclass(frozen=True)
class SwingSample:
    """position (3,) [m], yaw [rad], velocity (6,) [m/s, rad/s], acceleration (6,) (world-aligned,
    linear then angular)."""

    position: np.ndarray
    yaw: float
    velocity: np.ndarray
    acceleration: np.ndarray


@dataclass(frozen=True)
class SwingTrajectory:
    """start, target: the ankle point on the sole at lift-off and at touch-down; duration [s]."""

    start: FootPose
    target: FootPose
    duration: float
    params: SwingParams = SwingParams()
    floor: float = -math.inf  # highest terrain under the swept sole [m] (-inf: only the footholds count)

    def __post_init__(self):
        if not math.isfinite(self.duration) or self.duration <= 0:
            raise ConfigError("swing.duration", f"must be positive, got {self.duration}")

    @property
    def apex(self) -> float:
        """z_top [m]."""
        return max(self.start.z, self.target.z, self.floor) + self.params.clearance

    def peak_vertical_speed(self) -> float:
        """Largest |z_dot| of the nominal swing [m/s] (min-jerk peak = 1.875 x distance / time)."""
        p, T = self.params, self.duration
        return 1.875 * max((self.apex - self.start.z) / (p.rise_fraction * T),
                           (self.apex - self.target.z) / (p.descent_fraction * T))

    def peak_vertical_acceleration(self) -> float:
        """Largest |z_ddot| of the nominal swing [m/s^2] (min-jerk peak = 5.774 x distance / time^2)."""
        p, T = self.params, self.duration
        return 10 / math.sqrt(3) * max((self.apex - self.start.z) / (p.rise_fraction * T) ** 2,
                                       (self.apex - self.target.z) / (p.descent_fraction * T) ** 2)

    def check_feasible(self, field: str) -> None:
        """ConfigError naming ``field`` when the swing is too short for its clearance."""
        v, a = self.peak_vertical_speed(), self.peak_vertical_acceleration()
        p = self.params
        if v > p.max_speed or a > p.max_acceleration:
            rise = self.apex - min(self.start.z, self.target.z)
            raise ConfigError(field, f"swing of {self.duration:.3f} s is too short for a {rise:.3f} m "
                                     f"rise: peak foot speed {v:.2f} m/s (limit {p.max_speed:g}), acceleration "
                                     f"{a:.1f} m/s^2 (limit {p.max_acceleration:g})")

    def __call__(self, t: float, foot_z: float | None = None) -> SwingSample:
        """The swing at time t [s] since lift-off; beyond the duration, the late descent, from the
        measured sole height ``foot_z`` [m] (None: the foot on its command)."""
        p, T = self.params, self.duration
        s0, s1 = self.start, self.target
        # horizontal + yaw transfer
        ta = p.transfer_delay * T
        tt = T - 2 * ta
        u, du, ddu = min_jerk((t - ta) / tt)
        dx, dy = s1.x - s0.x, s1.y - s0.y  # floats, not 2-vectors: this runs on every tick of a swing
        dyaw = math.remainder(s1.yaw - s0.yaw, 2 * math.pi)
        xy = (s0.x + u * dx, s0.y + u * dy)
        rate, curvature = du / tt, ddu / tt**2
        vxy, axy = (rate * dx, rate * dy), (curvature * dx, curvature * dy)
        yaw = s0.yaw + u * dyaw
        wz, az = du / tt * dyaw, ddu / tt**2 * dyaw
        # vertical
        top = self.apex
        t_up, t_dn = p.rise_fraction * T, p.descent_fraction * T
        if t <= T - t_dn:
            w, dw, ddw = min_jerk(t / t_up)
            z, vz, accz = s0.z + w * (top - s0.z), dw / t_up * (top - s0.z), ddw / t_up**2 * (top - s0.z)
        elif t <= T:
            w, dw, ddw = min_jerk((t - (T - t_dn)) / t_dn)
            z, vz, accz = top + w * (s1.z - top), dw / t_dn * (s1.z - top), ddw / t_dn**2 * (s1.z - top)
        else:
            z, vz, accz = LATE_DESCENTS[p.late_descent](t - T, s1.z, p, foot_z)
        velocity = np.array([vxy[0], vxy[1], vz, 0.0, 0.0, wz])
        acceleration = np.array([axy[0], axy[1], accz, 0.0, 0.0, az])
        return SwingSample(np.array([xy[0], xy[1], z]), yaw, velocity, acceleration)


class _Quintic:
    """The quintic from (p, v, a) at t0 to (p1, v1, a1) at t1 in each of ``dim`` coordinates, held
    at its ends outside [t0, t1]. In float arithmetic: a few coordinates, built on the tick that
    retargets a swing and evaluated on every tick after it."""

    def __init__(self, t0: float, t1: float, start, end):
        self.t0, self.t1 = t0, t1
        T = t1 - t0  # the closed form of hermite_coefficients(T, start, end), without a linear solve
        T2, T3, T4, T5 = T * T, T ** 3, T ** 4, T ** 5
        D3, D4, D5 = 2 * T3, 2 * T4, 2 * T5
        self._coefficients = [(  # per coordinate (c0 .. c5)
            p0, v0, 0.5 * a0,
            (20 * (p1 - p0) - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T2) / D3,
            (-30 * (p1 - p0) + (14 * v1 + 16 * v0) * T + (3 * a0 - 2 * a1) * T2) / D4,
            (12 * (p1 - p0) - 6 * (v1 + v0) * T - (a0 - a1) * T2) / D5)
            for p0, v0, a0, p1, v1, a1 in zip(*start, *end)]
        self._end = tuple([tuple([float(v) for v in row]) for row in end])

    @property
    def c(self) -> np.ndarray:
        """Coefficients (6, dim), lowest power first."""
        return np.array(self._coefficients).T

    def values(self, t: float) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """(positions, velocities, accelerations) at t [s], one float per coordinate."""
        if t >= self.t1:
            return self._end
        h = max(t - self.t0, 0.0)
        p, v, a = [], [], []
        for c0, c1, c2, c3, c4, c5 in self._coefficients:  # Horner
            p.append(c0 + h * (c1 + h * (c2 + h * (c3 + h * (c4 + h * c5)))))
            v.append(c1 + h * (2 * c2 + h * (3 * c3 + h * (4 * c4 + h * 5 * c5))))
            a.append(2 * c2 + h * (6 * c3 + h * (12 * c4 + h * 20 * c5)))
        return tuple(p), tuple(v), tuple(a)

    def __call__(self, t: float) -> np.ndarray:
        """(3, dim): position, velocity, acceleration at t [s]."""
        return np.array(self.values(t))


@dataclass(frozen=True)
class RetargetedSwing:
    """A swing sent to a new ``target`` mid-way, to land at ``duration`` [s after lift-off].

    From the commanded sample ``now`` at ``t0`` [s after lift-off] (position, velocity and
    acceleration match there: C2), x, y and yaw follow quintics to the target, reached
    ``min(transfer_delay T, R / 4)`` before touch-down (R = duration - t0) so that the foot comes
    down vertically; z rises or sinks to the apex above the higher of the target and the swept
    terrain, then descends over the last ``min(descent_fraction T, 0.6 R)``; with too little time
    left for that, z goes straight to the target. A late touch-down descends as
    :class:`SwingTrajectory`'s does.
    """

    now: SwingSample
    t0: float
    target: FootPose
    duration: float
    params: SwingParams = SwingParams()
    floor: float = -math.inf

    def __post_init__(self):
        p, T, t0 = self.params, self.duration, self.t0
        if not math.isfinite(T) or T <= t0:
            raise ConfigError("swing.duration", f"must end after the retarget at {t0:.3f} s, got {T}")
        rest = T - t0
        now, target = self.now, self.target
        t_h = T - min(p.transfer_delay * T, 0.25 * rest)
        yaw1 = now.yaw + math.remainder(target.yaw - now.yaw, 2 * math.pi)
        pos, vel, acc = now.position.tolist(), now.velocity.tolist(), now.acceleration.tolist()
        start = ((pos[0], pos[1], now.yaw), (vel[0], vel[1], vel[5]), (acc[0], acc[1], acc[5]))
        end = ((target.x, target.y, yaw1), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        object.__setattr__(self, "_horizontal", _Quintic(t0, t_h, start, end))
        top = max(target.z, self.floor) + p.clearance
        t_d = T - min(p.descent_fraction * T, 0.6 * rest)
        z_now, rest_at = ((pos[2],), (vel[2],), (acc[2],)), lambda z: ((z,), (0.0,), (0.0,))  # noqa: E731
        if t_d - t0 >= 0.04:  # time to reach the apex, then come down as a nominal swing does
            pieces = (_Quintic(t0, t_d, z_now, rest_at(top)), _Quintic(t_d, T, rest_at(top), rest_at(target.z)))
        else:
            pieces = (_Quintic(t0, T, z_now, rest_at(target.z)),)
        object.__setattr__(self, "_vertical", pieces)

    @property
    def apex(self) -> float:
        return max(self.target.z, self.floor) + self.params.clearance

    def __call__(self, t: float, foot_z: float | None = None) -> SwingSample:
        """The swing at time t [s] since lift-off (t >= t0); beyond the duration, the late descent
        from the measured sole height ``foot_z`` [m] (None: on its command)."""
        (x, y, yaw), (vx, vy, wz), (ax, ay, az_yaw) = self._horizontal.values(t)
        if t > self.duration:
            z, vz, az = LATE_DESCENTS[self.params.late_descent](t - self.duration, self.target.z, self.params, foot_z)
        else:
            first = self._vertical[0]
            (z,), (vz,), (az,) = (first if t < first.t1 else self._vertical[-1]).values(t)
        return SwingSample(np.array([x, y, z]), yaw, np.array([vx, vy, vz, 0.0, 0.0, wz]),
                           np.array([ax, ay, az, 0.0, 0.0, az_yaw]))


def swept_height(terrain: Terrain, start: FootPose, target: FootPose, sole: SoleGeometry, margin: float = 0.02,
                 samples: int = 24) -> float:
    """Highest terrain [m] under the sole (enlarged by ``margin`` [m]) moved in a straight line, yaw
    interpolated, from ``start`` to ``target``: what the swing foot must clear on its way."""
    if not terrain.boxes:
        return 0.0
    half_l, half_w = 0.5 * (sole.heel + sole.toe) + margin, 0.5 * sole.width + margin
    local = np.array([(a * half_l, b * half_w) for a in (-1.0, 0.0, 1.0) for b in (-1.0, 0.0, 1.0)])
    local[:, 0] += 0.5 * (sole.toe - sole.heel)
    dyaw = math.remainder(target.yaw - start.yaw, 2 * math.pi)
    top = -math.inf
    for u in np.linspace(0.0, 1.0, samples + 1):
        yaw = start.yaw + u * dyaw
        c, s_ = math.cos(yaw), math.sin(yaw)
        x, y = start.x + u * (target.x - start.x), start.y + u * (target.y - start.y)
        for px, py in local:
            top = max(top, terrain.height_at(x + c * px - s_ * py, y + s_ * px + c * py))
    return top
