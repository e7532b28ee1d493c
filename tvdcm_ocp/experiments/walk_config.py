"""YAML -> :class:`~tvdcm_ocp.sim.walking.WalkSetup` (the config edge of ``kind: walk``).

Sections: footsteps (as for planning; the initial feet, step width and sole default to where and
how the robot stands, generated footholds take their heights from the terrain), terrain, planner
(dt, com_height, omega_mode, zmp, backend, codegen; the mass is the robot's), mpc (with
variant: unconstrained | zmp_polygon (margin, backend, step_change_gap) | omega_bounds (bounds, nlp)), walking
(replan, preview_steps, load_fraction, full_load, step_adjustment), swing, contact, dcm, wbc, sim, robot, fall,
pushes (by time, or placed in the gait: see walk_pushes), settle, model_error (the simulated robot and
floor differ from the controller's model: mass_scale, com_offset, friction), sensing (joint encoder
noise and the Kalman filter on the joints: q_std, v_std, accel_std, filter, seed), estimation (calibrate:
stand still before the walk and correct the controller's mass and CoM by the measured contact forces;
stand_time, window; observer: feed back the vertical force the model gets wrong, observed while walking;
observer_gain).
"""

from __future__ import annotations

import copy
import difflib
import math
from dataclasses import fields

import numpy as np

from tvdcm_ocp.control.estimation import ObserverSettings, StandCalibration
from tvdcm_ocp.control.walking.controller import REPLAN_MODES, VARIANTS, OmegaLimit, WalkingParams, ZmpLimit
from tvdcm_ocp.control.walking.feasibility import LegGeometry, check_reach, check_swings
from tvdcm_ocp.control.walking.gait import ContactParams
from tvdcm_ocp.control.walking.step_adjustment import StepAdjustmentParams
from tvdcm_ocp.control.walking.swing import SwingParams
from tvdcm_ocp.control.wbc.qp import BACKENDS as DENSE_BACKENDS
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments import robot_config as rc
from tvdcm_ocp.experiments.codegen_config import backend_from_config
from tvdcm_ocp.experiments.course_config import course_from_config, is_random_course
from tvdcm_ocp.experiments.mpc_config import mpc_from_config
from tvdcm_ocp.experiments.mpc_omega_nlp import omega_bounds_from_config, omega_nlp_from_config
from tvdcm_ocp.experiments.planning_config import (check_planning, footsteps_from_config, planner_method_from_config,
                                                   planner_params_from_config)
from tvdcm_ocp.experiments.schema import Section, build
from tvdcm_ocp.experiments.walk_pushes import walk_pushes
from tvdcm_ocp.planning.planner import PlannerParams
from tvdcm_ocp.planning.zmp_qp import BACKENDS, ZmpQpParams
from tvdcm_ocp.references.com_height import NO_DESCENT, ComHeightDescent
from tvdcm_ocp.references.footsteps import FootstepPlan, mean_yaw, yaw_matrix
from tvdcm_ocp.references.terrain import Terrain
from tvdcm_ocp.references.generators import check_on_terrain, on_terrain, stair_terrain, terrain_for, translated
from tvdcm_ocp.robot.mjcf import body_name
from tvdcm_ocp.robot.model_error import ModelError
from tvdcm_ocp.sim.sensing import SensorNoise
from tvdcm_ocp.robot.model import Robot
from tvdcm_ocp.robot.models import RobotModels
from tvdcm_ocp.sim.walking import WalkSetup, standing_feet


def _dataclass_from(sec: Section, cls, d=None):
    """Every float (or string) field of a frozen dataclass may be given; others keep their defaults (``d``'s,
    the robot's)."""
    d = cls() if d is None else d
    kwargs = {f.name: (sec.string if isinstance(getattr(d, f.name), str) else sec.number)(f.name, getattr(d, f.name))
              for f in fields(cls)}
    sec.done()
    return build(sec, cls, **kwargs)


def _step_adjustment(sec: Section, d: StepAdjustmentParams) -> StepAdjustmentParams:
    """``walking.step_adjustment``: enabled, steps, timings, backend, and every number of
    :class:`~tvdcm_ocp.control.walking.step_adjustment.StepAdjustmentParams` (default: ``d``, the robot's)."""

    kwargs = {"enabled": sec.boolean("enabled", d.enabled), "steps": sec.integer("steps", d.steps, minimum=1),
              "timings": sec.integer("timings", d.timings, minimum=1),
              "backend": sec.string("backend", d.backend, choices=DENSE_BACKENDS)}
    kwargs.update({f.name: sec.number(f.name, getattr(d, f.name)) for f in fields(StepAdjustmentParams)
                   if f.name not in kwargs})
    sec.done()
    return build(sec, StepAdjustmentParams, **kwargs)


def _robot_defaults(data: dict, robot: Robot) -> dict:
    """Fill the footsteps section with the robot's stance: sole box, step width, initial feet."""
    data = copy.deepcopy(data)
    fs = data.setdefault("footsteps", {})
    if not isinstance(fs, dict):
        return data
    sole = robot.sole
    fs.setdefault("sole", {"heel": sole.heel, "toe": sole.toe, "width": sole.width})
    gen = fs.get("generator")
    if isinstance(gen, dict):
        left, right = standing_feet(robot)
        gen.setdefault("step_width", round(left.y - right.y, 6))
    return data


def _place(plan: FootstepPlan, robot: Robot, generated: bool) -> FootstepPlan:
    """A generated plan is moved so that its initial feet are the robot's (generators start at the origin)."""
    if not generated:
        return plan
    left, right = standing_feet(robot)
    dx = 0.5 * (left.x + right.x - plan.initial_left.x - plan.initial_right.x)
    dy = 0.5 * (left.y + right.y - plan.initial_left.y - plan.initial_right.y)
    return translated(plan, dx, dy)


def _check_step_width(gen: dict | None, robot: Robot) -> None:
    """A generated walk starts from the robot's standing feet: its step_width is the robot's stance."""
    if not isinstance(gen, dict) or not isinstance(gen.get("step_width"), (int, float)):
        return
    left, right = standing_feet(robot)
    stance = left.y - right.y
    if abs(gen["step_width"] - stance) > 0.005:
        raise ConfigError("footsteps.generator.step_width", f"{gen['step_width']:g} m, but the robot stands with "
                                                            f"its soles {stance:.4f} m apart and a walk starts from "
                                                            "that stance; leave step_width out (the robot's stance) "
                                                            f"or set it to {stance:.4f}")


def _generated_terrain(gen: dict, footsteps: FootstepPlan, friction: float) -> Terrain:
    """The terrain of a generator that gives heights (stairs: treads; cinder_blocks: a block under
    each raised foothold), used when the config lists no terrain boxes."""
    if gen.get("type") == "stairs":
        width = footsteps.initial_left.y - footsteps.initial_right.y
        return stair_terrain(footsteps, abs(float(gen["stride"])), width, friction=friction)
    return terrain_for(footsteps, friction=friction)


def _check_sole(plan: FootstepPlan, robot: Robot) -> None:
    r, s = robot.sole, plan.sole
    if s.heel > r.heel + 1e-9 or s.toe > r.toe + 1e-9 or s.width > r.width + 1e-9:
        raise ConfigError("footsteps.sole", f"heel {s.heel:g}, toe {s.toe:g}, width {s.width:g} m exceed the "
                                            f"robot's sole ({r.heel:g}, {r.toe:g}, {r.width:g} m)")


_ZMP_KEYS = ("margin", "backend", "step_change_gap")
_OMEGA_KEYS = ("bounds", "nlp")


def _variant(sec: Section) -> tuple[str, ZmpLimit, OmegaLimit]:
    """``mpc.variant`` (unconstrained | zmp_polygon | omega_bounds); for zmp_polygon ``mpc.margin`` [m],
    ``mpc.backend`` (the QP backend) and ``mpc.step_change_gap`` [m]; for omega_bounds ``mpc.bounds``
    (rho, beta, dz_min, dz_max) and ``mpc.nlp`` (as in kind: mpc_omega_nlp). The keys are taken out
    of the section so that the rest reads as any MPC section."""
    keys = ("variant", *_ZMP_KEYS, *_OMEGA_KEYS)
    own = Section({k: sec.data[k] for k in keys if k in sec.data}, sec.path)
    sec.data = {k: v for k, v in sec.data.items() if k not in keys}
    variant = own.string("variant", "unconstrained", choices=VARIANTS)
    for key in own.data:
        needs = "zmp_polygon" if key in _ZMP_KEYS else "omega_bounds" if key in _OMEGA_KEYS else None
        if needs is not None and variant != needs:
            raise ConfigError(f"{sec.path}.{key}", f"belongs to variant: {needs}, not {variant}")
    d = ZmpLimit()
    backend = own.string("backend", d.options.backend, choices=BACKENDS)
    zmp = build(sec, ZmpLimit, margin=own.number("margin", d.margin), options=ZmpQpParams(backend=backend),
                step_change_gap=own.number("step_change_gap", d.step_change_gap))
    o = OmegaLimit()
    bounds_sec = own.section("bounds")
    bounds_sec.data = {**{k: getattr(o.bounds, k) for k in ("rho", "beta", "dz_min", "dz_max")}, **bounds_sec.data}
    omega = OmegaLimit(omega_bounds_from_config(bounds_sec), omega_nlp_from_config(own.section("nlp")))
    own.done()
    return variant, zmp, omega


def _check_legs(footsteps: FootstepPlan, robot: Robot, swing: SwingParams, com_height: float,
                generated: bool, terrain: Terrain | None = None, descent: ComHeightDescent = NO_DESCENT,
                gen_data: dict | None = None) -> None:
    """The robot can stand at com_height on its initial feet (else planner.com_height is named), reach
    every foothold and swing in time; for a generated plan the generator's field is named."""
    legs = LegGeometry.of(robot)
    left, right = footsteps.initial_left, footsteps.initial_right
    com = 0.5 * (left.position + right.position)
    com[2] = max(left.z, right.z) + com_height
    R = yaw_matrix(mean_yaw(left.yaw, right.yaw))
    highest = math.inf
    for k, foot in enumerate((left, right)):
        hip_to_ankle = com + R @ legs.hip_from_com[k] - (foot.position + np.array([0.0, 0.0, legs.ankle_height]))
        across = float(np.linalg.norm(hip_to_ankle[:2]))
        up = math.sqrt(max(legs.length**2 - across**2, 0.0))
        highest = min(highest, com_height - (hip_to_ankle[2] - up))
    if com_height > highest + 1e-9:
        raise ConfigError("planner.com_height", f"{com_height:g} m: standing on its initial feet the robot's legs "
                                                f"({legs.length:.3f} m) hold the CoM at most {highest:.3f} m high")
    try:
        check_swings(footsteps, swing, terrain)
        check_reach(footsteps, legs, com_height, descent=descent)
    except ConfigError as exc:
        swing = exc.field.endswith("ss_duration")
        hint = (" (or swing.rise_fraction / swing.descent_fraction nearer 0.5, or a lower swing.clearance)"
                if swing else "")
        if not generated or not exc.field.startswith("footsteps.steps"):
            raise ConfigError(exc.field, exc.reason + hint) from None
        field = "footsteps.generator.ss_duration" if swing else _reach_field(footsteps, exc.field, gen_data or {},
                                                                               descent)
        raise ConfigError(field, f"generated {exc.field}: {exc.reason}{hint}") from None


def _reach_field(footsteps: FootstepPlan, field: str, gen: dict, descent: ComHeightDescent) -> str:
    """The field behind an out-of-reach foothold. On a step down the drop stretches the stance leg:
    the CoM lowered in the swing (planner.com_height_descent) fixes it where it is off, else the
    height change does (rise, heights, or the terrain's boxes); otherwise the stride."""
    i = int(field.split("[")[1].split("]")[0])
    step = footsteps.steps[i]
    stance = footsteps.initial_right if step.side.value == "left" else footsteps.initial_left
    for s in footsteps.steps[:i]:
        if s.side is not step.side:
            stance = s.pose
    if step.pose.z < stance.z - 0.02:
        if descent.fraction == 0.0:
            return "planner.com_height_descent"
        return next((f"footsteps.generator.{k}" for k in ("rise", "heights") if k in gen), "terrain.boxes")
    return "footsteps.generator.stride"


def _check_tail(footsteps: FootstepPlan, params: PlannerParams, horizon: int) -> None:
    """The last replan, at the last touch-down, plans the final double support and the hold: that
    plan must hold the MPC window (eqs. 18-19), else the walk would stop there, mid-run."""
    tail = footsteps.final_ds_duration + footsteps.final_hold
    samples = math.floor(tail / params.dt + 1e-9) + 1
    if samples < horizon + 1:
        need = horizon * params.dt - footsteps.final_ds_duration
        raise ConfigError("footsteps.final_hold", f"{footsteps.final_hold:g} s: after the last touch-down the plan "
                                                  f"lasts {tail:g} s ({samples} samples), shorter than the MPC window "
                                                  f"(mpc.horizon {horizon} samples = {horizon * params.dt:g} s); at "
                                                  f"least {need:.3g} s, or a shorter mpc.horizon")


def _sensing(sec: Section) -> SensorNoise:
    """``sensing:`` q_std [rad], v_std [rad/s] joint encoder noise; accel_std [rad/s^2] the Kalman
    filter's process noise; filter (true: estimate, false: raw); seed."""
    d = SensorNoise()
    noise = build(sec, SensorNoise, q_std=sec.number("q_std", d.q_std), v_std=sec.number("v_std", d.v_std),
                  accel_std=sec.number("accel_std", d.accel_std), filter=sec.boolean("filter", d.filter),
                  seed=sec.integer("seed", d.seed, minimum=0))
    sec.done()
    return noise


def _model_error(sec: Section, robot: Robot) -> ModelError:
    """``model_error:`` mass_scale, com_offset [m] (3,), friction, payload {mass [kg], body, position [m]
    (3,) in the body's frame}: MuJoCo only, not the controller."""
    d = ModelError()
    payload = sec.section("payload")
    mass = payload.number("mass", d.payload_mass)
    body = payload.string("body", d.payload_body)
    position = payload.vector("position", 3, list(d.payload_position))
    payload.done()
    kwargs = dict(mass_scale=sec.number("mass_scale", d.mass_scale),
                  com_offset=sec.vector("com_offset", 3, list(d.com_offset)), friction=sec.optional_number("friction"),
                  payload_mass=mass, payload_body=body, payload_position=position)
    sec.done()
    try:
        error = ModelError(**kwargs)
    except ConfigError as exc:  # named under this config's path (the payload's in its own section)
        where = payload.path if exc.field.startswith("model_error.payload.") else sec.path
        raise ConfigError(f"{where}.{exc.field.split('.')[-1]}", exc.reason) from None
    links = [body_name(robot.model, j) for j in range(1, robot.model.njoints)]  # MuJoCo's bodies
    if error.payload_mass != 0.0 and body not in links:
        near = difflib.get_close_matches(body, links, n=3, cutoff=0.3)
        raise ConfigError(f"{payload.path}.body", f"no link {body!r} in {robot.name}; closest: {', '.join(near) or 'none'}")
    return error


def _estimation(sec: Section, control_period: float) -> tuple[StandCalibration, ObserverSettings]:
    """``estimation:`` calibrate (a still stand before the walk measures the mass and the horizontal
    CoM; the controller walks with its model corrected by them), stand_time [s], window [s]; observer
    (the vertical force the model gets wrong, observed from the contact forces while walking and fed
    back), observer_gain [1/s]."""
    d, o = StandCalibration(), ObserverSettings()
    calibration = build(sec, StandCalibration, enabled=sec.boolean("calibrate", d.enabled),
                        duration=sec.number("stand_time", d.duration), window=sec.number("window", d.window))
    observer = build(sec, ObserverSettings, enabled=sec.boolean("observer", o.enabled),
                     gain=sec.number("observer_gain", o.gain))
    sec.done()
    if observer.gain * control_period >= 1.0:
        raise ConfigError(f"{sec.path}.observer_gain", f"must be below 1 / control period = {1.0 / control_period:g} "
                                                       f"1/s, got {observer.gain:g}; lower it")
    return calibration, observer


def walk_setup(config: Section, robots: RobotModels | None = None) -> WalkSetup:
    """Parse every walk section (the header is read by the caller); ConfigError names the field.
    The robot of the ``robot:`` section gives the stance, the sole and the leg geometry; its model
    comes from ``robots`` (the caller's, shared by its runs; None: built for this call)."""
    description = rc.robot_description(config)
    robot = (robots or RobotModels()).get(description)
    defaults = rc.robot_defaults(robot)
    config.data = _robot_defaults(config.data, robot)
    terrain = rc.terrain_config(config.section("terrain"))
    fs_sec = config.section("footsteps", required=True)
    gen = fs_sec.data.get("generator") if isinstance(fs_sec.data, dict) else None
    heights_given = isinstance(gen, dict) and any(k in gen for k in ("heights", "rise"))
    if is_random_course(fs_sec.data):  # the footsteps and the blocks come from one seeded draw
        footsteps, terrain = course_from_config(fs_sec, terrain, *standing_feet(robot), defaults.similarity.length)
    else:
        _check_step_width(gen, robot)
        footsteps = _place(footsteps_from_config(fs_sec), robot, gen is not None)
        if gen is not None and not heights_given:
            footsteps = on_terrain(footsteps, terrain)
        elif isinstance(gen, dict) and gen.get("type") in ("stairs", "cinder_blocks") and not terrain.boxes:
            # the generator's own treads or blocks, where the robot stands
            terrain = _generated_terrain(gen, footsteps, terrain.friction)
    _check_sole(footsteps, robot)
    check_on_terrain(footsteps, terrain)

    planner = config.section("planner")
    if not planner.has("com_height"):  # the posture's, not a number tuned on another robot
        planner.data = {**planner.data, "com_height": defaults.com_height}
    if planner.has("mass"):
        raise ConfigError(f"{planner.path}.mass", f"is the robot's ({robot.mass:.2f} kg) in a walk; remove it")
    params = planner_params_from_config(planner)
    method, params = planner_method_from_config(planner, params)
    params = PlannerParams(**{**params.__dict__, "mass": robot.mass})
    backend, codegen = backend_from_config(planner, default="compiled")
    if backend == "numpy":
        raise ConfigError(f"{planner.path}.backend", "a walk replans in the loop: use compiled (or vm)")
    planner.done()
    mpc_sec = config.section("mpc")
    variant, zmp, omega = _variant(mpc_sec)
    mpc = mpc_from_config(mpc_sec).params

    w = config.section("walking")
    d = WalkingParams(params)
    swing = _dataclass_from(config.section("swing"), SwingParams, defaults.swing)
    contact = _dataclass_from(config.section("contact"), ContactParams, defaults.contact)
    walking = WalkingParams(params, mpc, replan=w.string("replan", d.replan, choices=REPLAN_MODES),
                            variant=variant, zmp=zmp, omega=omega,
                            preview_steps=w.integer("preview_steps", d.preview_steps, minimum=1),
                            swing=swing, contact=contact,
                            load_fraction=w.number("load_fraction", d.load_fraction, positive=True),
                            full_load=w.number("full_load", d.full_load, positive=True), codegen=codegen,
                            step_adjustment=_step_adjustment(w.section("step_adjustment"), defaults.step_adjustment),
                            method=method)
    w.done()
    _check_legs(footsteps, robot, swing, params.com_height, gen is not None, terrain, params.com_height_descent,
                gen if isinstance(gen, dict) else {})
    check_planning(footsteps, params, config)  # after the robot's own leg checks, which know its legs
    _check_tail(footsteps, params, mpc.horizon)

    sim, decimation = rc.sim_config(config.section("sim"))
    settle = config.number("settle", 0.5, nonnegative=True, maximum=60.0)
    duration = footsteps.duration + settle
    if not math.isfinite(duration) or duration > 600.0:
        raise ConfigError("footsteps", f"the walk lasts {duration:.1f} s; at most 600 s are simulated")
    calibration, observer = _estimation(config.section("estimation"), sim.timestep * decimation)
    setup = WalkSetup(footsteps=footsteps, terrain=terrain, walking=walking, robot=description, sim=sim,
                      control_decimation=decimation,
                      wbc=rc.wbc_config(config.section("wbc"), terrain.friction, defaults.wbc),
                      dcm=rc.dcm_gains(config.section("dcm"), defaults.dcm),
                      fall=rc.fall_detector(config.section("fall"), defaults.fall),
                      pushes=walk_pushes(config.sections("pushes", []), footsteps, duration), settle=settle,
                      model_error=_model_error(config.section("model_error"), robot),
                      sensing=_sensing(config.section("sensing")),
                      estimation=calibration, observer=observer)
    return setup
