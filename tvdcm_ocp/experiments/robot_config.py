"""YAML sections of the robot experiments -> frozen dataclasses of the inner layers."""

from __future__ import annotations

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
from tvdcm_ocp.sim.loop import Push

_GROUPS = ("leg", "torso", "arm", "gripper", "head")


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
    for b in sec.sections("boxes", []):
        name = b.string("name", b.path)
        boxes.append(Box(center=b.vector("center", 2), size=b.vector("size", 2),
                         height=b.number("height", positive=True), yaw=b.number("yaw", 0.0), name=name))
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
                     max_flight=sec.number("max_flight", d.max_flight, positive=True))
    sec.done()
    return f


def pushes(secs: list[Section], duration: float) -> tuple[Push, ...]:
    """Pushes within [0, duration) [s]."""
    out = []
    for s in secs:
        t = s.number("time", nonnegative=True)
        if t >= duration:
            raise ConfigError(s._field("time"), f"push at {t:g} s is not before the end ({duration:g} s)")
        out.append(Push(time=t, delta_velocity=s.vector("delta_velocity", 3)))
        s.done()
    return tuple(out)
