"""Footstep plans: foot poses, sole geometry, step timing, and the phase sequence they imply.

Convention: a :class:`FootPose` is the ankle point projected on the sole, in the world frame, with
yaw about world z. The sole is a rectangle from ``-heel`` to ``+toe`` along the foot x-axis and
``±width/2`` along its y-axis. Each :class:`Footstep` is a double-support phase (the ZMP moves onto
the stance foot) followed by a single-support phase (the swing foot travels to ``pose``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from tvdcm_ocp.errors import ConfigError


class Side(str, Enum):
    LEFT = "left"
    RIGHT = "right"

    @property
    def other(self) -> "Side":
        return Side.RIGHT if self is Side.LEFT else Side.LEFT


class PhaseKind(int, Enum):
    DOUBLE = 0
    SINGLE = 1


def _check_finite(field: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(field, f"must be finite, got {value}")
    return value


def _is_positive(value) -> bool:
    """True for a finite number > 0 (the check of _check_positive, without its message)."""
    try:
        return 0.0 < value < math.inf
    except TypeError:
        return False


def _check_positive(field: str, value: float) -> float:
    value = _check_finite(field, value)
    if value <= 0:
        raise ConfigError(field, f"must be positive, got {value:g}")
    return value


@dataclass(frozen=True)
class SoleGeometry:
    """heel, toe: ankle-to-heel and ankle-to-toe lengths along the sole [m]; width [m]."""

    heel: float = 0.10
    toe: float = 0.10
    width: float = 0.13

    def __post_init__(self):
        for name in ("heel", "toe", "width"):
            _check_positive(f"footsteps.sole.{name}", getattr(self, name))

    @property
    def center_offset(self) -> float:
        """Sole centre along the foot x-axis, from the ankle [m]."""
        return 0.5 * (self.toe - self.heel)

    @property
    def half_length(self) -> float:
        return 0.5 * (self.toe + self.heel)


@dataclass(frozen=True)
class FootPose:
    """Ankle point on the sole in the world [m] and yaw [rad]."""

    x: float
    y: float
    z: float
    yaw: float = 0.0

    def validated(self, field: str) -> "FootPose":
        if self.is_finite():
            return self
        for name in ("x", "y", "z", "yaw"):
            _check_finite(f"{field}.{name}", getattr(self, name))
        return self

    def is_finite(self) -> bool:
        """True when x, y, z and yaw are finite numbers (the check of :meth:`validated`, without
        building its error message: it runs on every footstep an adjustment tick re-validates)."""
        try:
            return (math.isfinite(self.x) and math.isfinite(self.y) and math.isfinite(self.z)
                    and math.isfinite(self.yaw))
        except TypeError:  # not a number: validated() names the field
            return False

    @property
    def position(self) -> np.ndarray:  # (3,)
        return np.array([self.x, self.y, self.z])

    def point(self, forward: float, lateral: float = 0.0) -> np.ndarray:
        """World point at (forward, lateral) in the foot frame, on the sole plane. (3,)"""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([self.x + c * forward - s * lateral, self.y + s * forward + c * lateral, self.z])

    def sole_corners(self, sole: SoleGeometry) -> np.ndarray:
        """Sole rectangle corners, counter-clockwise, in the world (4, 3)."""
        return np.array([(x, y, self.z) for x, y in self.sole_xy(sole)])

    def sole_xy(self, sole: SoleGeometry) -> tuple[tuple[float, float], ...]:
        """The corners of :meth:`sole_corners` in the ground plane, counter-clockwise from the back
        right, as floats (4 × (x, y)) [m]: footstep validation and the step adjustment's checks
        run on control ticks, where small numpy arrays cost more than the arithmetic."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        w = 0.5 * sole.width
        return tuple((self.x + c * f - s * lat, self.y + s * f + c * lat)
                     for f, lat in ((-sole.heel, -w), (sole.toe, -w), (sole.toe, w), (-sole.heel, w)))

    def sole_center(self, sole: SoleGeometry) -> np.ndarray:
        return self.point(sole.center_offset)


@dataclass(frozen=True)
class Footstep:
    """side: the swing foot; pose: where it lands; ds/ss durations [s] of this step's phases."""

    side: Side
    pose: FootPose
    ds_duration: float
    ss_duration: float


@dataclass(frozen=True)
class Phase:
    """One contact phase. ``left``/``right`` are the foot poses at the start of the phase; in single
    support the swing foot leaves ``left``/``right`` and lands on ``swing_target`` at t1."""

    kind: PhaseKind
    t0: float
    t1: float
    step_index: int  # index into FootstepPlan.steps, -1 for the final double support and hold
    left: FootPose
    right: FootPose
    stance: Side | None  # None in double support
    swing_target: FootPose | None

    def foot(self, side: Side) -> FootPose:
        return self.left if side is Side.LEFT else self.right


def yaw_matrix(yaw: float) -> np.ndarray:
    """Rotation (3, 3) about world z by yaw [rad]."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def mean_yaw(a: float, b: float) -> float:
    """Circular mean of two headings [rad] (the heading half-way between two feet)."""
    return math.atan2(math.sin(a) + math.sin(b), math.cos(a) + math.cos(b))


def _overlap(a, b) -> bool:
    """Separating-axis test for two parallelograms (sole rectangles) given as corner sequences
    ((x, y, ...), ...) in order: the normals of their first two edges are every axis to try."""
    for p, q in ((a[0], a[1]), (a[1], a[2]), (b[0], b[1]), (b[1], b[2])):
        ex, ey = q[0] - p[0], q[1] - p[1]  # an edge; its normal is (-ey, ex)
        pa = [ex * c[1] - ey * c[0] for c in a]
        pb = [ex * c[1] - ey * c[0] for c in b]
        if max(pa) < min(pb) or max(pb) < min(pa):
            return False
    return True


def _landing(i: int, step: Footstep, sole: SoleGeometry, corners: dict):
    """Footstep i's sole corners, refused where they overlap the other foot's (``corners`` by side)."""
    landing = step.pose.sole_xy(sole)
    other = step.side.other
    if _overlap(landing, corners[other]):
        raise ConfigError(f"footsteps.steps[{i}]", f"{step.side.value} sole overlaps the {other.value} (stance) sole")
    return landing


@dataclass(frozen=True)
class FootstepPlan:
    """The footstep plan the planner turns into references.

    initial_left, initial_right: where the robot stands at t = 0 (double support);
    steps: the footsteps, in order; final_ds_duration: the last double support, during which the
    ZMP moves to the middle of the feet [s]; final_hold: time standing still at the end [s].
    """

    initial_left: FootPose
    initial_right: FootPose
    steps: tuple[Footstep, ...]
    sole: SoleGeometry = SoleGeometry()
    final_ds_duration: float = 0.33
    final_hold: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "steps", tuple(self.steps))
        self.initial_left.validated("footsteps.initial.left")
        self.initial_right.validated("footsteps.initial.right")
        _check_positive("footsteps.final_ds_duration", self.final_ds_duration)
        hold = _check_finite("footsteps.final_hold", self.final_hold)
        if hold < 0:
            raise ConfigError("footsteps.final_hold", f"must be non-negative, got {hold:g}")
        corners = {Side.LEFT: self.initial_left.sole_xy(self.sole), Side.RIGHT: self.initial_right.sole_xy(self.sole)}
        if _overlap(corners[Side.LEFT], corners[Side.RIGHT]):
            raise ConfigError("footsteps.initial", "left and right soles overlap")
        self._check_steps(corners)

    def _check_steps(self, corners: dict) -> None:
        """Validate the footsteps; ``corners``: both soles' corners at the start."""
        for i in range(len(self.steps)):
            step = self.steps[i]
            if not isinstance(step.side, Side):
                raise ConfigError(f"footsteps.steps[{i}].side", f"must be 'left' or 'right', got {step.side!r}")
            if not (step.pose.is_finite() and _is_positive(step.ds_duration) and _is_positive(step.ss_duration)):
                field = f"footsteps.steps[{i}]"
                step.pose.validated(field)
                _check_positive(f"{field}.ds_duration", step.ds_duration)
                _check_positive(f"{field}.ss_duration", step.ss_duration)
            corners[step.side] = _landing(i, step, self.sole, corners)

    def ahead(self, first: int, left: FootPose, right: FootPose, count: int, final_hold: float) -> "FootstepPlan":
        """The plan seen from footstep ``first`` with the feet at ``left``, ``right``: footsteps
        ``first`` .. ``first + count - 1``, this plan's final double support, then ``final_hold``
        [s] (validated by the constructor)."""
        if not 0 <= first <= len(self.steps):
            raise ValueError(f"first footstep {first} outside 0 .. {len(self.steps)}")
        return FootstepPlan(left, right, self.steps[first:first + count], self.sole, self.final_ds_duration,
                            final_hold)

    def replaced_from(self, first: int, steps) -> "FootstepPlan":
        """This plan with its footsteps from index ``first`` on replaced by ``steps`` (validated by
        the constructor)."""
        if not 0 <= first <= len(self.steps):
            raise ValueError(f"first footstep {first} outside 0 .. {len(self.steps)}")
        return FootstepPlan(self.initial_left, self.initial_right, self.steps[:first] + tuple(steps), self.sole,
                            self.final_ds_duration, self.final_hold)

    @property
    def duration(self) -> float:
        """Total duration [s]."""
        return sum(s.ds_duration + s.ss_duration for s in self.steps) + self.final_ds_duration + self.final_hold

    def final_feet(self) -> tuple[FootPose, FootPose]:
        feet = {Side.LEFT: self.initial_left, Side.RIGHT: self.initial_right}
        for step in self.steps:
            feet[step.side] = step.pose
        return feet[Side.LEFT], feet[Side.RIGHT]

    def phases(self) -> tuple[Phase, ...]:
        """The contact phases covering [0, duration]; the hold (if any) is a last double support."""
        feet = {Side.LEFT: self.initial_left, Side.RIGHT: self.initial_right}
        out: list[Phase] = []
        t = 0.0
        for i, step in enumerate(self.steps):
            left, right = feet[Side.LEFT], feet[Side.RIGHT]
            out.append(Phase(PhaseKind.DOUBLE, t, t + step.ds_duration, i, left, right, None, None))
            t += step.ds_duration
            out.append(Phase(PhaseKind.SINGLE, t, t + step.ss_duration, i, left, right, step.side.other, step.pose))
            t += step.ss_duration
            feet[step.side] = step.pose
        left, right = feet[Side.LEFT], feet[Side.RIGHT]
        out.append(Phase(PhaseKind.DOUBLE, t, t + self.final_ds_duration, -1, left, right, None, None))
        t += self.final_ds_duration
        if self.final_hold > 0:
            out.append(Phase(PhaseKind.DOUBLE, t, t + self.final_hold, -1, left, right, None, None))
        return tuple(out)
