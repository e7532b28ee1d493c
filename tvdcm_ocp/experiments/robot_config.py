"""YAML sections of the robot experiments -> frozen dataclasses of the inner layers."""

from __future__ import annotations

import math
from dataclasses import fields

from tvdcm_ocp.control.dcm_controller import DcmGains
from tvdcm_ocp.control.wbc.controller import WbcConfig
from tvdcm_ocp.control.wbc.qp import BACKENDS
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.references.terrain import Box, Terrain
from tvdcm_ocp.robot.mjcf import SimConfig
from tvdcm_ocp.robot.talos import RobotConfig
from tvdcm_ocp.sim.fall import FallDetector
from tvdcm_ocp.sim.loop import MAX_TICKS, Push

_GROUPS = ("leg", "torso", "arm", "gripper", "head")
MAX_PUSH = 10.0  # [m/s] a base velocity change beyond this is a crash, not a push
MAX_BOXES = 1000
MAX_BOX_HEIGHT = 2.0  # [m]
MAX_BOX_SIZE = 100.0  # [m]


def _group_table(sec: Section, default: dict) -> dict:
    out = {}
    for g in _GROUPS:
        out[g] = sec.number(g, default[g], nonnegative=True)
    sec.done()
    return out


def robot_config(sec: Section) -> RobotConfig:
    d = RobotConfig()
    cfg = RobotConfig(armature=_group_table(sec.section("armature"), d.armature),
                      damping=_group_table(sec.section("damping"), d.damping),
                      sole_length=sec.number("sole_length", d.sole_length, minimum=0.02, maximum=0.5),
                      sole_width=sec.number("sole_width", d.sole_width, minimum=0.02, maximum=0.5))
    sec.done()
    return cfg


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


def wbc_config(sec: Section, friction: float) -> WbcConfig:
    """Every WbcConfig field may be given; ``friction`` defaults to the terrain's."""
    kwargs = {"backend": sec.string("backend", "daqp", choices=BACKENDS), "friction": friction}
    for f in fields(WbcConfig):
        if f.name in ("backend",):
            continue
        if f.name == "friction":
            kwargs["friction"] = sec.number("friction", friction, positive=True)
        elif f.name == "fallback_hold_ticks":
            kwargs[f.name] = sec.integer(f.name, f.default, minimum=0)
        else:
            kwargs[f.name] = sec.number(f.name, f.default, nonnegative=True)
    sec.done()
    return WbcConfig(**kwargs)


def dcm_gains(sec: Section) -> DcmGains:
    d = DcmGains()
    g = DcmGains(k_xi=sec.number("k_xi", d.k_xi, nonnegative=True), k_Xi=sec.number("k_Xi", d.k_Xi, nonnegative=True),
                 integral_limit=sec.number("integral_limit", d.integral_limit, nonnegative=True))
    sec.done()
    return g


def fall_detector(sec: Section) -> FallDetector:
    d = FallDetector()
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
