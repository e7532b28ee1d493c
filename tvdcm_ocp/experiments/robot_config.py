"""YAML sections of the robot experiments -> frozen dataclasses of the inner layers."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from functools import lru_cache
from pathlib import Path

from tvdcm_ocp.control.dcm_controller import DcmGains
from tvdcm_ocp.control.walking.gait import ContactParams
from tvdcm_ocp.control.walking.step_adjustment import StepAdjustmentParams
from tvdcm_ocp.control.walking.swing import SwingParams
from tvdcm_ocp.control.wbc.controller import WbcConfig
from tvdcm_ocp.control.wbc.qp import BACKENDS
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.references.terrain import Box, Terrain
from tvdcm_ocp.robot.mjcf import SimConfig
from tvdcm_ocp.robot.description import AddedFrame, Foot, JointGroup, RobotDescription
from tvdcm_ocp.robot.model import Robot, load_robot
from tvdcm_ocp.robot.named import DEFAULT_ROBOT, REFERENCE_ROBOT, named_robot
from tvdcm_ocp.robot.scaling import Similarity, natural_frequency
from tvdcm_ocp.sim.fall import FallDetector
from tvdcm_ocp.sim.loop import MAX_TICKS, Push

MAX_PUSH = 10.0  # [m/s] a base velocity change beyond this is a crash, not a push
MAX_BOXES = 1000
MAX_BOX_HEIGHT = 2.0  # [m]
MAX_BOX_SIZE = 100.0  # [m]
MAX_JOINT_GROUPS = 100
# a user's robot without joint groups: every joint one group, with these actuator constants
DEFAULT_ARMATURE = 0.01  # [kg m^2]
DEFAULT_DAMPING = 0.1  # [N m s/rad]
_OWN_KEYS = ("urdf", "package", "srdf", "srdf_state", "posture", "pelvis", "torso", "joints", "frames",
             "min_inertia", "level_soles")


def robot_description(config: Section) -> RobotDescription:
    """The ``robot:`` entry: a name (one of NAMED_ROBOTS), a named robot with overrides
    ``{name, armature: {group: v}, damping: {group: v}, feet: {heel, toe, width}}``, or a user's own
    robot ``{urdf, feet: {left, right, heel, toe, width}, posture, ...}`` (see :func:`own_robot`).
    The model is not built here: :func:`load_robot` checks the names against the URDF."""
    value = config.raw("robot", None)
    if value is None:
        return DEFAULT_ROBOT
    if isinstance(value, str):
        return named_robot(value, config._field("robot"))
    sec = Section(value, config._field("robot"))
    if sec.has("urdf"):
        return own_robot(sec)
    own = sorted(k for k in _OWN_KEYS if sec.has(k))
    if own:
        raise ConfigError(f"{sec.path}.{own[0]}", "belongs to a robot described by its URDF: give robot.urdf too "
                                                  "(or use a named robot without it)")
    base = named_robot(sec.string("name", DEFAULT_ROBOT.name), sec._field("name"))
    armature = _group_numbers(sec.section("armature"), base, 10.0)
    damping = _group_numbers(sec.section("damping"), base, 100.0)
    d = base.with_groups(armature, damping)
    if sec.has("feet"):
        feet = sec.section("feet")
        d = d.with_feet(feet.optional_number("heel", minimum=0.0, maximum=0.5),
                        feet.optional_number("toe", minimum=0.0, maximum=0.5),
                        feet.optional_number("width", minimum=0.01, maximum=0.5))
        feet.done()
    sec.done()
    return d


def _group_numbers(sec: Section, base: RobotDescription, maximum: float) -> dict:
    names = [g.name for g in base.groups]
    for key in sec.data:
        if key not in names:
            raise ConfigError(sec._field(str(key)), f"unknown joint group of {base.name} (groups: {', '.join(names)})")
    return {k: sec.number(k, nonnegative=True, maximum=maximum) for k in list(sec.data)}


def _optional_string(sec: Section, key: str) -> str | None:
    value = sec.raw(key, None)
    if value is not None and not isinstance(value, str):
        raise ConfigError(sec._field(key), f"must be a frame name, got {value!r}")
    return value


def own_robot(sec: Section) -> RobotDescription:
    """A user's robot. Keys: urdf (a path; with ``package`` the end of a path inside that installed
    distribution), feet {left, right: sole frames; heel, toe, width [m]}, posture ({joint: angle
    [rad]}; with ``srdf`` on top of its ``srdf_state``), pelvis and torso frames (default: the root
    link), joints [{name, match: [patterns], armature, damping, effort}] (default: one group of all
    joints), frames [{name, parent, xyz, rpy}], min_inertia [kg m^2], level_soles, name."""
    urdf = sec.string("urdf")
    package = sec.raw("package", None)
    if package is not None and not isinstance(package, str):
        raise ConfigError(sec._field("package"), f"must be the name of an installed pip package, got {package!r}")
    srdf = sec.raw("srdf", None)
    if srdf is not None and not isinstance(srdf, str):
        raise ConfigError(sec._field("srdf"), f"must be a file name, got {srdf!r}")
    feet = sec.section("feet", required=True)
    heel = feet.number("heel", minimum=0.0, maximum=0.5)
    toe = feet.number("toe", minimum=0.0, maximum=0.5)
    width = feet.number("width", minimum=0.01, maximum=0.5)
    soles = tuple(Foot(feet.string(side), heel, toe, width) for side in ("left", "right"))
    feet.done()
    posture_sec = sec.section("posture")
    posture = tuple((str(k), posture_sec.number(k, minimum=-7.0, maximum=7.0)) for k in list(posture_sec.data))
    posture_sec.done()
    groups = []
    listed = sec.sections("joints", [])
    if len(listed) > MAX_JOINT_GROUPS:
        raise ConfigError(sec._field("joints"), f"lists {len(listed)} groups, at most {MAX_JOINT_GROUPS}")
    for g in listed:
        match = g.raw("match")
        if isinstance(match, str):
            match = [match]
        if not isinstance(match, list) or not all(isinstance(m, str) for m in match):
            raise ConfigError(g._field("match"), f"must be a list of joint name patterns, got {match!r}")
        groups.append(JointGroup(g.string("name"), tuple(match), g.number("armature", DEFAULT_ARMATURE, nonnegative=True),
                                 g.number("damping", DEFAULT_DAMPING, nonnegative=True),
                                 g.optional_number("effort", positive=True)))
        g.done()
    if not groups:
        groups = [JointGroup("all", ("*",), DEFAULT_ARMATURE, DEFAULT_DAMPING)]
    frames = []
    for f in sec.sections("frames", []):
        frames.append(AddedFrame(f.string("name"), f.string("parent"), f.vector("xyz", 3, [0.0, 0.0, 0.0]),
                                 f.vector("rpy", 3, [0.0, 0.0, 0.0])))
        f.done()
    d = dict(name=sec.string("name", Path(urdf).stem), urdf=urdf, package=package, srdf=srdf,
             srdf_state=sec.string("srdf_state", "half_sitting"), feet=soles,
             pelvis=_optional_string(sec, "pelvis"), torso=_optional_string(sec, "torso"), groups=tuple(groups),
             posture=posture, frames=tuple(frames), min_inertia=sec.number("min_inertia", 0.0, minimum=0.0, maximum=1.0),
             level_soles=sec.boolean("level_soles", False))
    sec.done()
    return RobotDescription(**d)


def terrain_config(sec: Section) -> Terrain:
    friction = sec.number("friction", 0.8, positive=True)
    boxes = []
    listed = sec.sections("boxes", [])
    if len(listed) > MAX_BOXES:
        raise ConfigError(sec._field("boxes"), f"lists {len(listed)} boxes, at most {MAX_BOXES}")
    for b in listed:
        name = b.string("name", b.path)
        if len(name) > 100:
            raise ConfigError(b._field("name"), f"is {len(name)} characters long, at most 100")
        size = b.vector("size", 2)
        if any(not 0 < v <= MAX_BOX_SIZE for v in size):
            raise ConfigError(b._field("size"), f"must be 2 lengths in (0, {MAX_BOX_SIZE:g}] m, got {size}")
        boxes.append(Box(center=b.vector("center", 2), size=size,
                         height=b.number("height", positive=True, maximum=MAX_BOX_HEIGHT), yaw=b.number("yaw", 0.0),
                         name=name))
        b.done()
    sec.done()
    return Terrain(tuple(boxes), friction)


def sim_config(sec: Section) -> tuple[SimConfig, int]:
    """(physics settings, control decimation)."""
    d = SimConfig()
    cfg = SimConfig(timestep=sec.number("timestep", d.timestep, positive=True),
                    integrator=sec.string("integrator", d.integrator,
                                          choices=("Euler", "RK4", "implicit", "implicitfast")),
                    contact_timeconst=sec.number("contact_timeconst", d.contact_timeconst, positive=True),
                    contact_dampratio=sec.number("contact_dampratio", d.contact_dampratio, positive=True),
                    visual_meshes=sec.boolean("visual_meshes", d.visual_meshes),
                    cone=sec.string("cone", d.cone, choices=("pyramidal", "elliptic")),
                    impratio=sec.number("impratio", d.impratio, minimum=1.0, maximum=100.0))
    decimation = sec.integer("control_decimation", 2, minimum=1)
    if cfg.timestep * decimation > 0.002 + 1e-12:
        raise ConfigError(sec._field("control_decimation"),
                          f"control period {cfg.timestep * decimation:g} s is slower than 500 Hz")
    sec.done()
    return cfg, decimation


@dataclass(frozen=True)
class RobotDefaults:
    """The defaults of every robot-dependent parameter, for one robot: the toolbox's defaults (tuned
    on the reference robot) carried over by dynamic similarity (:mod:`tvdcm_ocp.robot.scaling`):
    com_height: the standing CoM height of the posture [m]; omega = sqrt(g / com_height) [1/s];
    swing clearance, step limits and touch-down distance scale with the leg, the fall height with the
    standing base height; times with 1/omega; PD, DCM and contact gains with omega; force thresholds
    are fractions of m g; the QP's weights on force and moment residuals by 1 / m^2 (and 1 / L^2)."""

    similarity: Similarity
    com_height: float
    omega: float
    swing: SwingParams
    contact: ContactParams
    step_adjustment: StepAdjustmentParams
    fall: FallDetector
    wbc: WbcConfig
    dcm: DcmGains


@lru_cache(maxsize=1)
def _reference() -> Robot:
    return load_robot(REFERENCE_ROBOT)


def robot_defaults(robot: Robot) -> RobotDefaults:
    """:class:`RobotDefaults` of ``robot`` (the reference robot gets the dataclasses' own defaults)."""
    s = Similarity.between(robot, _reference())
    sw, c, a, f, w, d = SwingParams(), ContactParams(), StepAdjustmentParams(), FallDetector(), WbcConfig(), DcmGains()
    swing = replace(sw, clearance=s.distance(sw.clearance), late_descent_speed=s.speed(sw.late_descent_speed),
                    touchdown_speed=s.speed(sw.touchdown_speed), sink_speed=s.speed(sw.sink_speed),
                    approach_time=s.duration(sw.approach_time),
                    late_ramp=s.duration(sw.late_ramp), max_late_depth=s.distance(sw.max_late_depth),
                    max_speed=s.speed(sw.max_speed), max_acceleration=s.acceleration(sw.max_acceleration))
    contact = replace(c, touchdown_force=s.force(c.touchdown_force),
                      touchdown_distance=s.distance(c.touchdown_distance), max_late=s.duration(c.max_late))
    adjust = replace(a, **{k: s.distance(getattr(a, k)) for k in (
        "trigger", "max_forward", "max_backward", "min_width", "max_width", "surface_margin", "reach", "min_change",
        "capture_margin")}, **{k: s.duration(getattr(a, k)) for k in ("min_swing", "min_remaining", "freeze")})
    # the fall height is a share of the standing base height, not a length scaled by the leg: where the
    # base frame sits above the hips differs between robots (G1's is 0.10 m above, Talos's 0.27 m), and
    # leg scaling put G1's fall line 0.09 m under its walking base, inside the range of a step down
    fall_share = f.min_base_height / _reference().geometry.base_height
    fall = replace(f, min_base_height=fall_share * robot.geometry.base_height, max_flight=s.duration(f.max_flight))
    wbc = replace(w, **{k: s.stiffness(getattr(w, k)) for k in ("kp_swing_foot", "kp_orientation", "kp_posture")},
                  **{k: s.damping(getattr(w, k)) for k in ("kd_swing_foot", "kd_orientation", "kd_posture",
                                                           "k_angular_momentum", "contact_kd")},
                  joint_limit_horizon=s.duration(w.joint_limit_horizon),
                  joint_limit_deceleration=s.stiffness(w.joint_limit_deceleration),
                  min_normal_force=s.force(w.min_normal_force), w_linear_momentum=s.force_weight(w.w_linear_momentum),
                  w_force=s.force_weight(w.w_force), w_angular_momentum=s.moment_weight(w.w_angular_momentum))
    dcm = replace(d, k_xi=s.damping(d.k_xi), k_Xi=s.stiffness(d.k_Xi),
                  integral_limit=d.integral_limit * s.length / s.rate)
    z = robot.geometry.com_height
    return RobotDefaults(similarity=s, com_height=z, omega=natural_frequency(z), swing=swing, contact=contact,
                         step_adjustment=adjust, fall=fall, wbc=wbc, dcm=dcm)


def check_ticks(duration: float, sim: SimConfig, decimation: int, field: str = "duration") -> int:
    """The number of control ticks of a run of ``duration`` [s]: at least one, at most MAX_TICKS.
    ``field`` names the duration in errors (the sim fields are named when they are finer than default)."""
    period = sim.timestep * decimation
    ticks = int(round(duration / period))
    if ticks < 1:
        raise ConfigError(field, f"{duration:g} s is shorter than one control period ({period:g} s); "
                                 f"at least {period:g} s")
    if ticks > MAX_TICKS:
        culprit = "sim.timestep" if sim.timestep < SimConfig().timestep else field
        raise ConfigError(culprit, f"the run has {ticks} control ticks of {period:g} s; at most {MAX_TICKS} "
                                   f"({MAX_TICKS * period:g} s at this rate)")
    return ticks


# the share of the terrain's friction coefficient the whole-body QP plans with when wbc.friction is not
# given: 0.7 on the 0.8 floors of the configs, the QP's own default coefficient. A cone at the full
# coefficient lets the QP ask for forces at the edge of sliding, and the MuJoCo soft contact slides a
# little before it: G1's stance slip on its block course is 2.20 mm at 0.8, 1.45 mm at 0.7
FRICTION_MARGIN = 0.875


def wbc_config(sec: Section, friction: float, defaults: WbcConfig | None = None) -> WbcConfig:
    """Every WbcConfig field may be given (default: ``defaults``, the robot's); ``friction`` [-] defaults
    to ``friction_margin`` (default :data:`FRICTION_MARGIN`, in (0, 1]) times the terrain's; give one of
    the two."""
    defaults = defaults or WbcConfig()
    if sec.has("friction") and sec.has("friction_margin"):
        raise ConfigError("wbc.friction_margin", "give wbc.friction (the QP's coefficient) or wbc.friction_margin "
                                                 "(its share of terrain.friction), not both")
    margin = sec.number("friction_margin", FRICTION_MARGIN, positive=True, maximum=1.0)
    kwargs = {"backend": sec.string("backend", "daqp", choices=BACKENDS), "friction": margin * friction}
    for f in fields(WbcConfig):
        if f.name in ("backend",):
            continue
        if f.name == "friction":
            kwargs["friction"] = sec.number("friction", margin * friction, positive=True)
        elif f.name == "joint_limits":
            kwargs[f.name] = sec.boolean(f.name, defaults.joint_limits)
        elif f.name == "fallback_hold_ticks":
            kwargs[f.name] = sec.integer(f.name, getattr(defaults, f.name), minimum=0)
        else:
            kwargs[f.name] = sec.number(f.name, getattr(defaults, f.name), nonnegative=True)
    sec.done()
    return WbcConfig(**kwargs)


def dcm_gains(sec: Section, defaults: DcmGains | None = None) -> DcmGains:
    d = defaults or DcmGains()
    g = DcmGains(k_xi=sec.number("k_xi", d.k_xi, nonnegative=True), k_Xi=sec.number("k_Xi", d.k_Xi, nonnegative=True),
                 integral_limit=sec.number("integral_limit", d.integral_limit, nonnegative=True))
    sec.done()
    return g


def fall_detector(sec: Section, defaults: FallDetector | None = None) -> FallDetector:
    d = defaults or FallDetector()
    f = FallDetector(min_base_height=sec.number("min_base_height", d.min_base_height, positive=True),
                     max_tilt=sec.number("max_tilt", d.max_tilt, positive=True),
                     max_flight=sec.number("max_flight", d.max_flight, positive=True),
                     max_fallback_share=sec.number("max_fallback_share", d.max_fallback_share, minimum=0.0,
                                                   maximum=1.0),
                     max_fallback_time=sec.number("max_fallback_time", d.max_fallback_time, positive=True))
    sec.done()
    return f


def pushes(secs: list[Section], duration: float) -> tuple[Push, ...]:
    """Pushes within [0, duration) [s]."""
    out = []
    for s in secs:
        t = s.number("time", nonnegative=True)
        if t >= duration:
            raise ConfigError(s._field("time"), f"push at {t:g} s is not before the end ({duration:g} s)")
        dv = s.vector("delta_velocity", 3)
        if math.hypot(*dv) > MAX_PUSH:
            raise ConfigError(s._field("delta_velocity"), f"{math.hypot(*dv):.3g} m/s; at most {MAX_PUSH:g} m/s")
        out.append(Push(time=t, delta_velocity=dv))
        s.done()
    return tuple(out)
