"""YAML -> FootstepPlan and PlannerParams (the config edge of the planner), and the plausibility
checks of a humanoid plan that refuse a config before anything is planned.

Limits (each refusal names the field and the admissible range):

=============================  ==============================================================
planner.dt                     1e-4 .. 0.05 s, and every double / single support at least
                               MIN_PHASE_SAMPLES = 10 samples long
planner.com_height             0.2 .. 2.0 m above the stance foot
planner.com_height_descent     fraction 0 .. 1 of a step down taken in the swing onto it
planner.mass                   1 .. 1000 kg
planner.method                 tvdcm | constant_dcm | preview | lmpc (see below)
phase durations                ds, ss, final_ds_duration at most 10 s; final_hold at most 600 s
sole                           heel, toe, width at most 0.5 m; listed yaws at most 1000 rad
steps                          at most MAX_STEPS = 500
samples                        at most MAX_PLAN_SAMPLES = 200 000 (1000 s at dt = 5 ms)
foothold vs. stance foot       horizontally at most com_height (a leg's reach), up or down at
                               most com_height / 2, on the swing foot's own side (legs not
                               crossed), yaw within 90 degrees
generators                     |turn_radius| >= step_width; a turn in place at most 45 degrees
                               per pair of steps; a side step at most 0.5 m
=============================  ==============================================================

``planner.method`` chooses the planner (:mod:`tvdcm_ocp.planning.baselines`): ``tvdcm`` (default, the
paper's), ``constant_dcm`` (Englsberger et al. 2015: planner.omega_mode constant), ``preview`` (Kajita
et al. 2003; options in ``planner.preview``: preview_time, zmp_weight, jerk_weight, state_weight) or
``lmpc`` (Wieber 2006; options in ``planner.lmpc``: horizon_time, period, zmp_weight, jerk_weight,
terminal_dcm_weight, margin, backend).

Where the config was generated, a refusal names the generator's field (stride, step_width,
turn_radius, heights), not the generated footstep; between two fields that only conflict
(sole width and step width, dt and a phase duration) it names the one changed from its default.
"""

from __future__ import annotations

import math

import numpy as np

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section, build
from tvdcm_ocp.planning.baselines import METHODS, LmpcParams, PlannerMethod, PreviewParams
from tvdcm_ocp.planning.baselines.lmpc_planner import samples_per_period
from tvdcm_ocp.planning.zmp_qp import ZmpQpParams
from tvdcm_ocp.planning.planner import OMEGA_MODES, PlannerParams
from tvdcm_ocp.references.com_height import ComHeightDescent
from tvdcm_ocp.references.footsteps import FootPose, Footstep, FootstepPlan, Side, SoleGeometry
from tvdcm_ocp.references.generators import side_steps, stairs, turn_in_place, walk_footsteps
from tvdcm_ocp.references.polynomials import piecewise_hermite
from tvdcm_ocp.references.zmp import ZmpParams

GENERATORS = ("walk", "flat", "stairs", "cinder_blocks", "turning", "side_steps", "turn_in_place")
MAX_TURN_PER_PAIR = 45.0  # [deg] a turn in place, per pair of footsteps (hip yaw)
MAX_SIDE_STEP = 0.5  # [m] one side step

DT_RANGE = (1e-4, 0.05)  # [s]
COM_HEIGHT_RANGE = (0.2, 2.0)  # [m] a humanoid's CoM above its stance foot
MASS_RANGE = (1.0, 1000.0)  # [kg]
MIN_PHASE_SAMPLES = 10  # a shorter support phase is sampled too coarsely for eqs. 7 and 10
MAX_PHASE_DURATION = 10.0  # [s] one double or single support
MAX_HOLD = 600.0  # [s] standing at the end
MAX_STEPS = 500
MAX_PLAN_SAMPLES = 200_000  # about 100 MB of plan arrays
REACH = 1.0  # horizontal foothold distance from the stance foot, in com_heights
MAX_RISE = 0.5  # foothold height change, in com_heights
MAX_YAW_CHANGE = math.pi / 2  # [rad] between the stance foot and the foothold
MAX_YAW = 1000.0  # [rad] a listed yaw (beyond, the angle is lost to rounding)
MAX_SOLE = 0.5  # [m] heel, toe and width of the sole
_DEFAULT_DT = PlannerParams().dt
_DEFAULT_GEN = {"step_width": 0.2, "ds_duration": 0.33, "ss_duration": 0.67}


def _side(sec: Section, key: str, default=None) -> Side:
    value = sec.string(key, default, choices=("left", "right"))
    return Side(value)


def _pose(sec: Section, key: str) -> FootPose:
    x, y, z, yaw = sec.vector(key, 4)
    if abs(yaw) > MAX_YAW:
        raise ConfigError(sec._field(key), f"yaw {yaw:g} rad; at most {MAX_YAW:g} rad in magnitude")
    return FootPose(x, y, z, yaw)


def _paired(kind: str, gen: Section, n: int, timing: dict) -> FootstepPlan:
    """``side_steps`` (n_steps side steps of ``lateral`` m, > 0 left) and ``turn_in_place`` (``angle_deg``
    in n_steps pairs, > 0 left): two footsteps per pair, the foot on the side of the motion first."""
    if not 1 <= n <= MAX_STEPS // 2:
        raise ConfigError(gen._field("n_steps"), f"must be in [1, {MAX_STEPS // 2}] pairs of steps for {kind}, got {n}")
    if kind == "side_steps":
        lateral = gen.number("lateral", minimum=-MAX_SIDE_STEP, maximum=MAX_SIDE_STEP)
        gen.done()
        return side_steps(n, lateral, **timing)
    angle = gen.number("angle_deg", minimum=-360.0, maximum=360.0)
    if abs(angle) > MAX_TURN_PER_PAIR * n:
        raise ConfigError(gen._field("angle_deg"), f"{angle:g} degrees in {n} pairs of steps turns "
                                                   f"{abs(angle) / n:.1f} degrees per pair; at most "
                                                   f"{MAX_TURN_PER_PAIR:g} (raise n_steps to at least "
                                                   f"{math.ceil(abs(angle) / MAX_TURN_PER_PAIR)})")
    gen.done()
    try:
        return turn_in_place(n, math.radians(angle), **timing)
    except ConfigError as exc:  # the opening foot's heel swings into the other sole
        if not exc.field.startswith("footsteps.steps"):
            raise
        raise ConfigError(gen._field("n_steps"), f"generated {exc.field}: {exc.reason} turning {abs(angle) / n:.1f} "
                                                 f"degrees per pair of steps; more pairs (n_steps) turn less per "
                                                 "pair") from None


def _generated(gen: Section, sole: SoleGeometry, final_ds: float, final_hold: float) -> FootstepPlan:
    """The ``footsteps.generator`` section (type: walk | flat | stairs | cinder_blocks | turning |
    side_steps | turn_in_place) -> its plan, starting at the origin heading +x."""
    kind = gen.string("type", choices=GENERATORS)
    n = None if kind == "cinder_blocks" else gen.integer("n_steps", minimum=0)
    if n is not None and n > MAX_STEPS:
        raise ConfigError(gen._field("n_steps"), f"must be at most {MAX_STEPS}, got {n}")
    timing = dict(
        step_width=gen.number("step_width", _DEFAULT_GEN["step_width"], positive=True),
        ds_duration=gen.number("ds_duration", _DEFAULT_GEN["ds_duration"], positive=True, maximum=MAX_PHASE_DURATION),
        ss_duration=gen.number("ss_duration", _DEFAULT_GEN["ss_duration"], positive=True, maximum=MAX_PHASE_DURATION),
        sole=sole, final_ds_duration=final_ds, final_hold=final_hold,
    )
    if kind in ("side_steps", "turn_in_place"):
        return _paired(kind, gen, n, timing)
    common = dict(timing, first_side=_side(gen, "first_side", "right"), close_feet=gen.boolean("close_feet", False))
    # a negative stride walks backwards; the reach check bounds its magnitude
    stride = gen.number("stride", minimum=-REACH * COM_HEIGHT_RANGE[1], maximum=REACH * COM_HEIGHT_RANGE[1])
    if kind in ("stairs", "cinder_blocks") and stride <= 0:
        raise ConfigError(gen._field("stride"), f"must be positive for {kind} (the tread depth), got {stride:g}")
    heights = None
    radius = None
    if kind == "stairs":
        radius = gen.optional_number("turn_radius")
        rise = gen.number("rise", minimum=-MAX_RISE * COM_HEIGHT_RANGE[1], maximum=MAX_RISE * COM_HEIGHT_RANGE[1])
        down = gen.integer("down_steps", 0, minimum=0)
        if n + down > MAX_STEPS:
            raise ConfigError(gen._field("down_steps"), f"gives {n + down} steps, at most {MAX_STEPS}")
        _check_radius(gen, radius, common["step_width"])
        gen.done()
        return stairs(n, rise, stride, down_steps=down, turn_radius=radius, **common)
    if kind in ("walk", "turning"):
        radius = gen.optional_number("turn_radius") if kind == "walk" else gen.number("turn_radius")
        if radius == 0:
            raise ConfigError(f"{gen.path}.turn_radius", "must be non-zero (omit it to walk straight)")
        if gen.has("heights"):
            heights = gen.vector("heights", n)
    elif kind == "cinder_blocks":
        heights = list(gen.vector("heights"))
        n = len(heights)
        if n > MAX_STEPS:
            raise ConfigError(gen._field("heights"), f"gives {n} steps, at most {MAX_STEPS}")
        radius = gen.optional_number("turn_radius")
    _check_radius(gen, radius, common["step_width"])
    if radius is not None and stride == 0 and n:
        raise ConfigError(gen._field("stride"), "0 with a turn_radius steps in place without turning; give a "
                                                "stride, or use type: turn_in_place to turn on the spot")
    gen.done()
    try:
        return walk_footsteps(n, stride, heights=heights, turn_radius=radius, **common)
    except ConfigError as exc:  # an overlap of generated soles: blame the generator's field
        if not exc.field.startswith(("footsteps.steps", "footsteps.initial")):
            raise
        raise ConfigError(_width_field(gen.data, sole, radius), f"generated {exc.field}: {exc.reason} "
                          f"(step_width {common['step_width']:g} m, sole width {sole.width:g} m)") from None


def _check_radius(gen: Section, radius: float | None, step_width: float) -> None:
    if radius is not None and abs(radius) < step_width:
        raise ConfigError(gen._field("turn_radius"), f"|{radius:g}| m is tighter than the step width "
                                                     f"({step_width:g} m): the inner foot would walk "
                                                     "backwards; at least the step width")


def _width_field(gen: dict, sole: SoleGeometry, radius: float | None) -> str:
    """Of the fields that make generated soles overlap, the one changed from its default."""
    if radius is not None and abs(radius) < 2 * gen.get("step_width", _DEFAULT_GEN["step_width"]):
        return "footsteps.generator.turn_radius"
    default = SoleGeometry()
    if sole.width != default.width and gen.get("step_width", _DEFAULT_GEN["step_width"]) == _DEFAULT_GEN["step_width"]:
        return "footsteps.sole.width"
    if (sole.heel, sole.toe) != (default.heel, default.toe) and "step_width" not in gen:
        return "footsteps.sole"
    return "footsteps.generator.step_width"


def _explicit(sec: Section, sole: SoleGeometry, final_ds: float, final_hold: float) -> FootstepPlan:
    init = sec.section("initial", required=True)
    left, right = _pose(init, "left"), _pose(init, "right")
    init.done()
    steps = []
    listed = sec.sections("steps")
    if len(listed) > MAX_STEPS:
        raise ConfigError(sec._field("steps"), f"lists {len(listed)} steps, at most {MAX_STEPS}")
    for st in listed:
        x, y, z = st.vector("position", 3)
        steps.append(Footstep(_side(st, "side"), FootPose(x, y, z, st.number("yaw", 0.0, minimum=-MAX_YAW,
                                                                              maximum=MAX_YAW)),
                              st.number("ds_duration", positive=True, maximum=MAX_PHASE_DURATION),
                              st.number("ss_duration", positive=True, maximum=MAX_PHASE_DURATION)))
        st.done()
    return FootstepPlan(left, right, tuple(steps), sole, final_ds, final_hold)


def sole_from_config(s: Section) -> SoleGeometry:
    """``footsteps.sole``: heel, toe, width [m]."""
    sole = SoleGeometry(s.number("heel", 0.10, positive=True, maximum=MAX_SOLE),
                        s.number("toe", 0.10, positive=True, maximum=MAX_SOLE),
                        s.number("width", 0.13, positive=True, maximum=MAX_SOLE))
    s.done()
    return sole


def footsteps_from_config(sec: Section) -> FootstepPlan:
    """The ``footsteps:`` section: a ``generator`` or explicit ``initial`` + ``steps``."""
    sole = sole_from_config(sec.section("sole"))
    final_ds = sec.number("final_ds_duration", 0.33, positive=True, maximum=MAX_PHASE_DURATION)
    final_hold = sec.number("final_hold", 0.0, nonnegative=True, maximum=MAX_HOLD)
    if sec.has("generator") == sec.has("steps"):
        raise ConfigError(sec.path, "give exactly one of 'generator' or 'steps'")
    plan = (_generated(sec.section("generator"), sole, final_ds, final_hold) if sec.has("generator")
            else _explicit(sec, sole, final_ds, final_hold))
    sec.done()
    return plan


def planner_params_from_config(sec: Section) -> PlannerParams:
    """The planner's keys of the ``planner:`` section. Later stages (MPC, backend) read their own
    keys from the same section, so the caller calls ``sec.done()`` once all have read theirs."""
    z = sec.section("zmp")
    zmp = ZmpParams(z.number("ds_end", 0.0), z.number("ss_end", 0.04))
    z.done()
    moments = None
    if sec.has("moments"):
        knots = sec.sections("moments")
        times, taus = [], []
        for k in knots:
            times.append(k.number("t", nonnegative=True))
            taus.append(k.vector("tau", 2))
            k.done()
        if len(times) < 2 or np.any(np.diff(times) <= 0):
            raise ConfigError(f"{sec.path}.moments", "needs >= 2 knots with strictly increasing t")
        moments = piecewise_hermite(np.array(times), np.array(taus), order=3)
    params = PlannerParams(
        dt=sec.number("dt", 0.005, positive=True, minimum=DT_RANGE[0], maximum=DT_RANGE[1]),
        com_height=sec.number("com_height", 0.85, positive=True, minimum=COM_HEIGHT_RANGE[0],
                              maximum=COM_HEIGHT_RANGE[1]),
        mass=sec.number("mass", 90.0, positive=True, minimum=MASS_RANGE[0], maximum=MASS_RANGE[1]),
        omega_mode=sec.string("omega_mode", "time_varying", choices=OMEGA_MODES),
        zmp=zmp, moments=moments, com_height_descent=_descent(sec.section("com_height_descent")),
    )
    return params


def preview_from_config(sec: Section) -> PreviewParams:
    """Options of Kajita's preview control (the caller closes the section)."""
    d = PreviewParams()
    return build(sec, PreviewParams, **{k: sec.number(k, getattr(d, k)) for k in
                                        ("preview_time", "zmp_weight", "jerk_weight", "state_weight")})


def lmpc_from_config(sec: Section) -> LmpcParams:
    """Options of Wieber's linear MPC, with the QP backend (the caller closes the section)."""
    d = LmpcParams()
    values = {k: sec.number(k, getattr(d, k)) for k in ("horizon_time", "period", "zmp_weight", "jerk_weight",
                                                       "terminal_dcm_weight", "margin")}
    qp = build(sec, ZmpQpParams, backend=sec.string("backend", d.qp.backend))
    return build(sec, LmpcParams, **values, qp=qp)


def planner_method_from_config(sec: Section, params: PlannerParams) -> tuple[PlannerMethod, PlannerParams]:
    """``planner.method`` and its ``preview`` / ``lmpc`` options (read from the planner section, which
    the caller closes). Every method but tvdcm has a constant omega: the params come back with
    omega_mode constant, and a config asking for such a method with omega_mode time_varying is refused."""
    method = sec.string("method", "tvdcm", choices=METHODS)
    if method != "tvdcm":  # the classics all plan with omega = sqrt(g / com_height)
        if sec.data.get("omega_mode", "constant") != "constant":
            raise ConfigError(f"{sec.path}.omega_mode", f"is time_varying but planner.method is {method} "
                                                        "(omega = sqrt(g / com_height)); remove omega_mode")
        params = PlannerParams(**{**params.__dict__, "omega_mode": "constant"})
    for key in ("preview", "lmpc"):
        if sec.has(key) and method != key:
            raise ConfigError(f"{sec.path}.{key}", f"options of planner.method {key}, but the method is {method}; "
                                                   "remove them or set the method")
    pre, lm = sec.section("preview"), sec.section("lmpc")
    preview, lmpc = preview_from_config(pre), lmpc_from_config(lm)
    if method == "lmpc":
        samples_per_period(lmpc, params.dt)
    pre.done()
    lm.done()
    return PlannerMethod(method, preview, lmpc), params


def _descent(sec: Section) -> ComHeightDescent:
    """``planner.com_height_descent``: fraction (0..1) of a step down taken during the swing onto it."""
    d = ComHeightDescent()
    descent = build(sec, ComHeightDescent, fraction=sec.number("fraction", d.fraction, nonnegative=True, maximum=1.0))
    sec.done()
    return descent


# -- plausibility of a footstep plan for a planner -------------------------------------------------


def _step_field(fs: dict, i: int, key: str) -> str:
    return f"footsteps.generator.{key}" if "generator" in fs else f"footsteps.steps[{i}].{key}"


def _check_sampling(footsteps: FootstepPlan, params: PlannerParams, fs: dict) -> None:
    """Sample count bounded up front; every support phase at least MIN_PHASE_SAMPLES samples."""
    dt = params.dt
    n = math.floor(footsteps.duration / dt + 1e-9) + 1
    if n > MAX_PLAN_SAMPLES:
        if dt < _DEFAULT_DT:
            field = "planner.dt"
        elif footsteps.final_hold > 0.5 * footsteps.duration:
            field = "footsteps.final_hold"
        else:
            field = "footsteps.generator.n_steps" if "generator" in fs else "footsteps.steps"
        raise ConfigError(field, f"the plan lasts {footsteps.duration:g} s, {n} samples at dt = {dt:g} s; at most "
                                 f"{MAX_PLAN_SAMPLES} samples (dt >= {footsteps.duration / (MAX_PLAN_SAMPLES - 1):.3g} s "
                                 "or a shorter plan)")
    least = MIN_PHASE_SAMPLES * dt
    phases = [(s.ds_duration, _step_field(fs, i, "ds_duration")) for i, s in enumerate(footsteps.steps)]
    phases += [(s.ss_duration, _step_field(fs, i, "ss_duration")) for i, s in enumerate(footsteps.steps)]
    phases.append((footsteps.final_ds_duration, "footsteps.final_ds_duration"))
    for duration, field in phases:
        if duration < least - 1e-12:
            if dt > _DEFAULT_DT:
                raise ConfigError("planner.dt", f"{dt:g} s samples the {duration:g} s phase {field} only "
                                                f"{duration / dt:.1f} times; at most {duration / MIN_PHASE_SAMPLES:.3g} s "
                                                f"({MIN_PHASE_SAMPLES} samples per support phase)")
            raise ConfigError(field, f"{duration:g} s is shorter than {MIN_PHASE_SAMPLES} samples of dt = {dt:g} s; "
                                     f"at least {least:.3g} s")


def _relative(stance: FootPose, pose: FootPose) -> tuple[float, float, float, float]:
    """(forward, left, up, yaw) of pose in the stance foot's frame [m, m, m, rad]."""
    dx, dy = pose.x - stance.x, pose.y - stance.y
    c, s = math.cos(stance.yaw), math.sin(stance.yaw)
    yaw = math.atan2(math.sin(pose.yaw - stance.yaw), math.cos(pose.yaw - stance.yaw))
    return c * dx + s * dy, -s * dx + c * dy, pose.z - stance.z, yaw


def _check_geometry(footsteps: FootstepPlan, com_height: float, fs: dict) -> None:
    """Each foothold within a leg's reach of the stance foot, on its own side, yawed within 90 degrees."""
    generated = "generator" in fs
    gen = fs.get("generator") if isinstance(fs.get("generator"), dict) else {}
    reach, rise = REACH * com_height, MAX_RISE * com_height
    left0, right0 = footsteps.initial_left, footsteps.initial_right
    fwd, lat, up, yaw = _relative(right0, left0)
    if lat <= 0 or math.hypot(fwd, lat) > reach or abs(up) > rise or abs(yaw) > MAX_YAW_CHANGE:
        field = "footsteps.generator.step_width" if generated else "footsteps.initial"
        raise ConfigError(field, f"the initial left foot is ({fwd:.3f}, {lat:.3f}, {up:.3f}) m, yaw {yaw:.2f} rad from "
                                 f"the right one; it must be to its left, within {reach:.3g} m (com_height) "
                                 f"horizontally, {rise:.3g} m vertically and 90 degrees")
    feet = {Side.LEFT: left0, Side.RIGHT: right0}
    for i, step in enumerate(footsteps.steps):
        stance = feet[step.side.other]
        fwd, lat, up, yaw = _relative(stance, step.pose)
        side = 1.0 if step.side is Side.LEFT else -1.0
        here = (f"{f'generated footsteps.steps[{i}]' if generated else 'the foothold'} is {fwd:.3f} m ahead, "
                f"{side * lat:.3f} m to the {step.side.value} and {up:.3f} m above the stance foot")
        distance = math.hypot(fwd, lat)
        if distance > reach:
            field = ("footsteps.generator.stride" if abs(fwd) >= abs(lat) else "footsteps.generator.step_width") \
                if generated else f"footsteps.steps[{i}].position"
            raise ConfigError(field, f"{here}: {distance:.3f} m is beyond a leg's reach; at most {reach:.3g} m "
                                     f"(planner.com_height)")
        if side * lat <= 0:
            field = ("footsteps.generator.turn_radius" if "turn_radius" in gen else "footsteps.generator.step_width") \
                if generated else f"footsteps.steps[{i}].position"
            raise ConfigError(field, f"{here}: the legs cross; the {step.side.value} foot must land to the "
                                     f"{step.side.value} of the stance foot")
        if abs(up) > rise:
            field = ((f"footsteps.generator.heights[{i}]" if "heights" in gen else "footsteps.generator.rise"
                      if "rise" in gen else "terrain.boxes") if generated else f"footsteps.steps[{i}].position")
            raise ConfigError(field, f"{here}: a height change of {abs(up):.3f} m is more than {rise:.3g} m "
                                     "(half of planner.com_height)")
        if abs(yaw) > MAX_YAW_CHANGE:
            field = "footsteps.generator.turn_radius" if generated else f"footsteps.steps[{i}].yaw"
            raise ConfigError(field, f"{here}: it turns {yaw:.2f} rad from the stance foot; at most "
                                     f"{MAX_YAW_CHANGE:.2f} rad")
        feet[step.side] = step.pose


def check_planning(footsteps: FootstepPlan, params: PlannerParams, config: Section) -> None:
    """Refuse a footstep plan no humanoid planner should be asked for (limits in the module doc).
    ``config`` (the root section) tells generated plans from listed steps, for the field names."""
    fs = config.data.get("footsteps") if isinstance(config.data.get("footsteps"), dict) else {}
    _check_sampling(footsteps, params, fs)
    _check_geometry(footsteps, params.com_height, fs)
