"""YAML -> FootstepPlan and PlannerParams (the config edge of the planner)."""

from __future__ import annotations

import numpy as np

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.planning.planner import OMEGA_MODES, PlannerParams
from tvdcm_ocp.references.footsteps import FootPose, Footstep, FootstepPlan, Side, SoleGeometry
from tvdcm_ocp.references.generators import walk_footsteps
from tvdcm_ocp.references.polynomials import piecewise_hermite
from tvdcm_ocp.references.zmp import ZmpParams

GENERATORS = ("walk", "flat", "stairs", "cinder_blocks", "turning")


def _side(sec: Section, key: str, default=None) -> Side:
    value = sec.string(key, default, choices=("left", "right"))
    return Side(value)


def _pose(sec: Section, key: str) -> FootPose:
    x, y, z, yaw = sec.vector(key, 4)
    return FootPose(x, y, z, yaw)


def _generated(gen: Section, sole: SoleGeometry, final_ds: float, final_hold: float) -> FootstepPlan:
    kind = gen.string("type", choices=GENERATORS)
    n = None if kind == "cinder_blocks" else gen.integer("n_steps", minimum=0)
    common = dict(
        step_width=gen.number("step_width", 0.2, positive=True),
        ds_duration=gen.number("ds_duration", 0.33, positive=True),
        ss_duration=gen.number("ss_duration", 0.67, positive=True),
        first_side=_side(gen, "first_side", "right"),
        close_feet=gen.boolean("close_feet", False),
        sole=sole, final_ds_duration=final_ds, final_hold=final_hold,
    )
    stride = gen.number("stride")
    heights = None
    radius = None
    if kind in ("walk", "turning"):
        radius = gen.optional_number("turn_radius") if kind == "walk" else gen.number("turn_radius")
        if radius == 0:
            raise ConfigError(f"{gen.path}.turn_radius", "must be non-zero (omit it to walk straight)")
        if gen.has("heights"):
            heights = gen.vector("heights", n)
    elif kind == "stairs":
        rise = gen.number("rise")
        radius = gen.optional_number("turn_radius")
        heights = [(i + 1) * rise for i in range(n)]
    elif kind == "cinder_blocks":
        heights = list(gen.vector("heights"))
        n = len(heights)
        radius = gen.optional_number("turn_radius")
    gen.done()
    return walk_footsteps(n, stride, heights=heights, turn_radius=radius, **common)


def _explicit(sec: Section, sole: SoleGeometry, final_ds: float, final_hold: float) -> FootstepPlan:
    init = sec.section("initial", required=True)
    left, right = _pose(init, "left"), _pose(init, "right")
    init.done()
    steps = []
    for st in sec.sections("steps"):
        x, y, z = st.vector("position", 3)
        steps.append(Footstep(_side(st, "side"), FootPose(x, y, z, st.number("yaw", 0.0)),
                              st.number("ds_duration", positive=True), st.number("ss_duration", positive=True)))
        st.done()
    return FootstepPlan(left, right, tuple(steps), sole, final_ds, final_hold)


def footsteps_from_config(sec: Section) -> FootstepPlan:
    """The ``footsteps:`` section: a ``generator`` or explicit ``initial`` + ``steps``."""
    s = sec.section("sole")
    sole = SoleGeometry(s.number("heel", 0.10, positive=True), s.number("toe", 0.10, positive=True),
                        s.number("width", 0.13, positive=True))
    s.done()
    final_ds = sec.number("final_ds_duration", 0.33, positive=True)
    final_hold = sec.number("final_hold", 0.0, nonnegative=True)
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
        dt=sec.number("dt", 0.005, positive=True),
        com_height=sec.number("com_height", 0.85, positive=True),
        mass=sec.number("mass", 90.0, positive=True),
        omega_mode=sec.string("omega_mode", "time_varying", choices=OMEGA_MODES),
        zmp=zmp, moments=moments,
    )
    return params
