"""What a humanoid is to the toolbox: a URDF, a reference posture, two soles, two trunk frames and
the actuators of its joint groups. Everything else (mass, CoM height, stance width, leg length,
reach) is computed from these by :mod:`tvdcm_ocp.robot.model`, never typed in.

A description is plain data (frozen, hashable); checks that need the URDF (frame and joint names)
happen when the model is built, each as a one-line :class:`~tvdcm_ocp.errors.ConfigError` naming
the field. Field paths in errors start at ``robot.``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from tvdcm_ocp.errors import ConfigError


def _finite(field: str, value, minimum: float = -math.inf, maximum: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not minimum <= value <= maximum:
        raise ConfigError(field, f"must be a number in [{minimum:g}, {maximum:g}], got {value!r}")
    return float(value)


def _name(field: str, value) -> str:
    if not isinstance(value, str) or not value or len(value) > 200:
        raise ConfigError(field, f"must be a non-empty name of at most 200 characters, got {value!r}")
    return value


@dataclass(frozen=True)
class Foot:
    """A sole: ``frame`` lies on the sole surface, x forward, z up (out of the foot) when standing;
    the contact rectangle reaches ``heel`` behind and ``toe`` ahead of the frame's origin along x,
    ``width`` across, centred [m]."""

    frame: str
    heel: float
    toe: float
    width: float

    def check(self, field: str) -> None:
        _name(f"{field}.frame", self.frame)
        for key in ("heel", "toe"):
            _finite(f"{field}.{key}", getattr(self, key), 0.0, 0.5)
        _finite(f"{field}.width", self.width, 0.01, 0.5)
        if self.heel + self.toe < 0.02:
            raise ConfigError(f"{field}.toe", f"heel + toe = {self.heel + self.toe:g} m; a sole is at least 0.02 m long")


@dataclass(frozen=True)
class AddedFrame:
    """A frame the URDF lacks (e.g. a sole frame): ``parent`` frame name, placement xyz [m], rpy [rad]."""

    name: str
    parent: str
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def check(self, field: str) -> None:
        _name(f"{field}.name", self.name)
        _name(f"{field}.parent", self.parent)
        for key in ("xyz", "rpy"):
            v = getattr(self, key)
            if not isinstance(v, tuple) or len(v) != 3:
                raise ConfigError(f"{field}.{key}", f"must be 3 numbers, got {v!r}")
            for i, x in enumerate(v):
                _finite(f"{field}.{key}[{i}]", x, -10.0, 10.0)


@dataclass(frozen=True)
class JointGroup:
    """Actuated joints whose names match one of the ``match`` patterns (shell style, ``*`` and ``?``):
    rotor inertia ``armature`` [kg m^2] and viscous ``damping`` [N m s/rad], both in both engines;
    ``effort``: torque limit [N m], None for the URDF's (which must then give one). A joint belongs
    to the first group that matches it."""

    name: str
    match: tuple[str, ...]
    armature: float
    damping: float
    effort: float | None = None

    def check(self, field: str) -> None:
        _name(f"{field}.name", self.name)
        if not isinstance(self.match, tuple) or not self.match:
            raise ConfigError(f"{field}.match", f"must list at least one joint name pattern, got {self.match!r}")
        for i, p in enumerate(self.match):
            _name(f"{field}.match[{i}]", p)
        _finite(f"{field}.armature", self.armature, 0.0, 10.0)
        _finite(f"{field}.damping", self.damping, 0.0, 100.0)
        if self.effort is not None:
            _finite(f"{field}.effort", self.effort, 1e-3, 1e5)


@dataclass(frozen=True)
class RobotDescription:
    """A humanoid.

    name: label (results, errors); urdf: a URDF file path, or with ``package`` the end of a file's path
        inside that installed Python distribution (e.g. example-robot-data); srdf: likewise (None: no
        SRDF), whose ``srdf_state`` is the reference posture; posture: (joint, angle [rad]) pairs set
        on top (without an SRDF, the joints not listed are at 0); feet: (left, right) soles;
        pelvis, torso: frames whose orientation the whole-body QP holds level, facing the walking
        direction (x forward, z up when standing; None: the root link, and the torso the pelvis); groups: the joint groups (every actuated joint in
        one); frames: frames to add to the URDF's; min_inertia: floor of every body's principal
        moments of inertia [kg m^2] (0: the URDF's as they are), for URDFs whose inertias MuJoCo
        rejects or integrates badly; level_soles: turn the base so that the posture's soles are level
        (for a posture that has them tilted with the base upright); notes: what this URDF lacks and how the description makes up
        for it (shown to users, kept in results).
    """

    name: str
    urdf: str
    feet: tuple[Foot, Foot]
    groups: tuple[JointGroup, ...]
    pelvis: str | None = None
    torso: str | None = None
    package: str | None = None
    srdf: str | None = None
    srdf_state: str = "half_sitting"
    posture: tuple[tuple[str, float], ...] = ()
    frames: tuple[AddedFrame, ...] = ()
    min_inertia: float = 0.0
    level_soles: bool = False
    notes: tuple[str, ...] = ()

    def __post_init__(self):
        _name("robot.name", self.name)
        _name("robot.urdf", self.urdf)
        if self.package is not None:
            _name("robot.package", self.package)
        if self.srdf is not None:
            _name("robot.srdf", self.srdf)
        _name("robot.srdf_state", self.srdf_state)
        if not isinstance(self.feet, tuple) or len(self.feet) != 2 or not all(isinstance(f, Foot) for f in self.feet):
            raise ConfigError("robot.feet", "must be a (left, right) pair of feet")
        for side, foot in zip(("left", "right"), self.feet):
            foot.check(f"robot.feet.{side}")
        if self.feet[0].frame == self.feet[1].frame:
            raise ConfigError("robot.feet.right", f"is the left foot's frame too ({self.feet[0].frame!r})")
        for key in ("pelvis", "torso"):
            if getattr(self, key) is not None:
                _name(f"robot.{key}", getattr(self, key))
        if not isinstance(self.groups, tuple) or not self.groups:
            raise ConfigError("robot.joints", "must list at least one joint group")
        for i, g in enumerate(self.groups):
            g.check(f"robot.joints[{i}]")
        names = [g.name for g in self.groups]
        if len(set(names)) != len(names):
            raise ConfigError("robot.joints", f"group names must differ, got {names}")
        for i, (joint, angle) in enumerate(self.posture):
            _name(f"robot.posture.joints[{i}]", joint)
            _finite(f"robot.posture.{joint}", angle, -2 * math.pi, 2 * math.pi)
        for i, f in enumerate(self.frames):
            f.check(f"robot.frames[{i}]")
        _finite("robot.min_inertia", self.min_inertia, 0.0, 1.0)
        if not isinstance(self.level_soles, bool):
            raise ConfigError("robot.level_soles", f"must be true or false, got {self.level_soles!r}")

    def group(self, name: str) -> JointGroup:
        for g in self.groups:
            if g.name == name:
                return g
        raise ConfigError(f"robot.joints.{name}", f"no such joint group (groups: {', '.join(g.name for g in self.groups)})")

    def with_groups(self, armature: dict, damping: dict) -> "RobotDescription":
        """The same robot with some groups' armature and damping replaced ({group: value})."""
        known = [g.name for g in self.groups]
        for table, key in ((armature, "armature"), (damping, "damping")):
            for name in table:
                if name not in known:
                    raise ConfigError(f"robot.{key}.{name}", f"unknown joint group of {self.name} "
                                                             f"(groups: {', '.join(known)})")
        groups = tuple(JointGroup(g.name, g.match, armature.get(g.name, g.armature), damping.get(g.name, g.damping),
                                  g.effort) for g in self.groups)
        return replace(self, groups=groups)

    def with_feet(self, heel: float | None, toe: float | None, width: float | None) -> "RobotDescription":
        """The same robot with both soles' rectangle changed where a value is given [m]."""
        feet = tuple(Foot(f.frame, f.heel if heel is None else heel, f.toe if toe is None else toe,
                          f.width if width is None else width) for f in self.feet)
        return replace(self, feet=feet)

