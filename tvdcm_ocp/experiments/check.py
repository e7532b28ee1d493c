"""``tvdcm check CONFIG``: everything about a config that can be known without simulating.

Each kind is parsed by its own runner's ``parse`` (the same code ``tvdcm run`` uses, so the two
never disagree), then checked further where a run would fail later: a walk's start pose against
where the robot stands (step width, initial feet, the surface under them), the MuJoCo model of its
terrain, and the plan of its whole footstep sequence (eqs. 15-17, with the residuals of eqs. 10 and
7); a sweep checks every case. :func:`check_config` returns the one-screen summary as lines;
a bad config raises ConfigError (or InadmissiblePlanError) naming the field, as a run would.
"""

from __future__ import annotations

import importlib
import json
from pathlib import Path

from tvdcm_ocp.errors import ConfigError, InadmissiblePlanError
from tvdcm_ocp.experiments.registry import EXPERIMENTS, RunOptions, read_header
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.references.footsteps import FootstepPlan, Side
from tvdcm_ocp.references.terrain import Terrain

MAX_CASES_SHOWN = 3  # sweep cases whose first lines the summary shows


def _steps_line(footsteps: FootstepPlan, simulated: float | None = None) -> str:
    n = len(footsteps.steps)
    left = sum(s.side is Side.LEFT for s in footsteps.steps)
    heights = [s.pose.z for s in footsteps.steps] or [footsteps.initial_left.z]
    line = (f"{n} steps ({left} left, {n - left} right), footholds at {min(heights):.3f} to {max(heights):.3f} m, "
            f"plan {footsteps.duration:.2f} s")
    return line + (f", {simulated:.2f} s simulated" if simulated is not None else "")


def _terrain_line(terrain: Terrain) -> str:
    if not terrain.boxes:
        return f"flat ground, friction {terrain.friction:g}"
    shown = ", ".join(f"{b.name} {b.height:.3f} m" for b in terrain.boxes[:4])
    more = f" and {len(terrain.boxes) - 4} more" if len(terrain.boxes) > 4 else ""
    return f"{len(terrain.boxes)} boxes ({shown}{more}), friction {terrain.friction:g}"


def _plan_line(footsteps: FootstepPlan, params, field: str = "footsteps") -> str:
    """Plan the whole footstep sequence (numpy reverse-time RK2) and refuse a plan that is not finite
    or breaks eqs. 10 / 7 beyond the tolerances ``tvdcm plan`` uses."""
    import numpy as np

    from tvdcm_ocp.experiments.planning import RESIDUAL_TOLERANCE
    from tvdcm_ocp.planning.planner import plan_walk
    from tvdcm_ocp.planning.residuals import plan_residuals

    plan = plan_walk(footsteps, params)
    for name in ("omega", "dcm", "vrp", "com"):
        values = getattr(plan, name)
        if not np.all(np.isfinite(values)):
            k = int(np.argmax(~np.isfinite(values).reshape(len(plan.t), -1).all(axis=1)))
            raise InadmissiblePlanError(field, f"the plan's {name} is not finite from t = {plan.t[k]:.3f} s", plan.t[k])
    res = plan_residuals(plan)
    for key, eq in (("dcm_dynamics", "eq. 10 (DCM)"), ("com_dynamics", "eq. 7 (CoM)")):
        if not res[key] <= RESIDUAL_TOLERANCE[key]:
            raise InadmissiblePlanError("planner.dt", f"the plan's {eq} residual is {res[key]:.3g} m/s "
                                                      f"(tolerance {RESIDUAL_TOLERANCE[key]:g} m/s); lower dt")
    return (f"{plan.n} samples at {params.dt * 1e3:g} ms, omega {plan.omega.min():.2f}-{plan.omega.max():.2f} 1/s "
            f"({params.omega_mode}), CoM height {params.com_height:g} m, normal force "
            f"{plan.force[:, 2].min():.0f}-{plan.force[:, 2].max():.0f} N")


def _walk_start(setup, robot, label: str, generated: bool) -> None:
    """The checks ``simulate_walk`` makes before its first tick, and the MuJoCo model it builds. A
    generated plan placed on the robot's stance fails them only by its step width: name that."""
    from tvdcm_ocp.robot.mjcf import build_mujoco_model
    from tvdcm_ocp.sim.walking import check_start, standing_feet, start_height

    prefix = f"variants[{label}]." if label else ""
    try:
        check_start(setup.footsteps, robot, height=start_height(setup.footsteps, setup.terrain))
    except ConfigError as exc:
        left, right = standing_feet(robot)
        width = setup.footsteps.initial_left.y - setup.footsteps.initial_right.y
        if generated and exc.field.startswith("footsteps.initial.") and abs(width - (left.y - right.y)) > 1e-6:
            raise ConfigError(f"{prefix}footsteps.generator.step_width",
                              f"{width:g} m, but the robot stands with its soles {left.y - right.y:.4f} m apart "
                              "and a walk starts from that stance; leave step_width out (the robot's stance) "
                              f"or set it to {left.y - right.y:.4f}") from None
        raise ConfigError(f"{prefix}{exc.field}", exc.reason) from None
    build_mujoco_model(robot, setup.terrain, setup.sim)


def _check_walk(config: Section, options: RunOptions) -> list[str]:
    from tvdcm_ocp.experiments import walk
    from tvdcm_ocp.robot.model import load_robot

    fs = config.data.get("footsteps")
    generated = isinstance(fs, dict) and isinstance(fs.get("generator"), dict)
    setup, variants, video = walk.parse(config)
    robot = load_robot(setup.robot)
    w = setup.walking
    lines = [f"robot      {robot.name}, {robot.mass:.1f} kg, control every {setup.sim.timestep * setup.control_decimation * 1e3:g} ms",
             f"footsteps  {_steps_line(setup.footsteps, setup.duration)}",
             f"terrain    {_terrain_line(setup.terrain)}",
             f"walking    replan {w.replan}, preview {w.preview_steps} steps, MPC variant {w.variant}, "
             f"step adjustment {'on' if w.step_adjustment.enabled else 'off'}",
             f"pushes     " + (", ".join(f"{list(p.delta_velocity)} m/s at {p.time:.2f} s" for p in setup.pushes)
                               or "none")]
    _walk_start(setup, robot, "", generated)
    lines.append(f"plan       {_plan_line(setup.footsteps, w.planner)}")
    for name, v in variants:
        vrobot = robot if v.robot == setup.robot else load_robot(v.robot)
        _walk_start(v, vrobot, name, generated)
        _plan_line(v.footsteps, v.walking.planner, f"variants[{name}]")
    changed = []
    for name, v in variants:
        diff = [f"{k} {getattr(v.walking, k)}" for k in ("replan", "variant", "preview_steps")
                if getattr(v.walking, k) != getattr(w, k)]
        if v.walking.planner.omega_mode != w.planner.omega_mode:
            diff.append(f"omega {v.walking.planner.omega_mode}")
        if v.walking.step_adjustment.enabled != w.step_adjustment.enabled:
            diff.append(f"step adjustment {'on' if v.walking.step_adjustment.enabled else 'off'}")
        changed.append(f"{name} ({', '.join(diff) or 'other sections'})")
    lines.append(f"variants   {', '.join(changed) if changed else 'none'}")
    film = "off" if not (video.enabled and options.video) else f"{video.width}x{video.height} at {video.fps} fps"
    lines.append(f"video      {film} (frames need MUJOCO_GL=egl or osmesa)")
    total = setup.duration + sum(v.duration for _, v in variants)
    lines.append(f"runs       {1 + len(variants)} walk(s), {total:.1f} s simulated in all")
    return lines


def _check_plan(config: Section, options: RunOptions) -> list[str]:
    from tvdcm_ocp.experiments import planning

    setup, figures = planning.parse(config)
    plan = planning.checked_plan(setup)
    mpc = "none" if setup.mpc is None else f"horizon {setup.mpc.params.horizon} samples"
    return [f"footsteps  {_steps_line(setup.footsteps)}",
            f"plan       {plan.n} samples, omega {plan.omega.min():.2f}-{plan.omega.max():.2f} 1/s "
            f"({setup.params.omega_mode}), MPC {mpc}",
            f"figures    {', '.join(figures) or 'none'}"]


def _check_balance(config: Section, options: RunOptions) -> list[str]:
    from tvdcm_ocp.experiments import balance

    spec = balance.parse(config)
    return [f"scenario   {spec.scenario}, {spec.duration:g} s simulated",
            f"terrain    {_terrain_line(spec.terrain)}",
            f"pushes     " + (", ".join(f"{list(p.delta_velocity)} m/s at {p.time:.2f} s" for p in spec.pushes)
                               or "none")]


def _check_planning_kind(config: Section, options: RunOptions) -> list[str]:
    """mpc_push, mpc_omega_nlp and any other kind with a ``parse``: the runner's parse (which plans
    where the kind needs a plan; the ω NLP's step downs are meant to fail the nominal plan);
    mpc_fig3 (no parse): its footsteps and plan."""
    from tvdcm_ocp.experiments.planning import read_planning

    from tvdcm_ocp.planning.planner import PlannerParams

    kind = read_header(config).kind
    parse = getattr(importlib.import_module(EXPERIMENTS[kind]), "parse", None)
    if parse is not None:
        parsed = parse(config)
        if isinstance(parsed, tuple) and len(parsed) > 1 and isinstance(parsed[0], FootstepPlan) \
                and isinstance(parsed[1], PlannerParams):
            footsteps, params = parsed[:2]
            return [f"footsteps  {_steps_line(footsteps)}",
                    f"planner    dt {params.dt * 1e3:g} ms, CoM height {params.com_height:g} m, omega {params.omega_mode}"]
        return [f"sections   all read by the {kind} runner's own parse"]  # a kind of its own shape (e.g. ccc)
    footsteps, params = read_planning(config)
    return [f"footsteps  {_steps_line(footsteps)}", f"plan       {_plan_line(footsteps, params)}",
            "note       the other sections of this kind are read when it runs (it takes seconds)"]


def _check_sweep(config: Section, options: RunOptions) -> list[str]:
    from tvdcm_ocp.experiments import sweep

    spec = sweep.parse(config, options)  # expands and parses every case
    axes = [p for p, _ in spec.cases[0].values]
    lines = [f"sweep      {len(spec.cases)} cases of kind {spec.kind} over {', '.join(axes) or 'no axis'}"]
    for case in spec.cases:
        sec = Section(json.loads(json.dumps(case.config)), "")
        try:
            read_header(sec)
            inner = CHECKS.get(spec.kind, _check_planning_kind)(sec, RunOptions(video=False))
        except (ConfigError, InadmissiblePlanError) as exc:
            values = ", ".join(f"{p}={v!r}" for p, v in case.values)[:300]
            raise type(exc)(f"case {case.index} ({values}): {exc.field}", exc.reason) from None
        if case.index < MAX_CASES_SHOWN:
            lines.append(f"case {case.index:<5} " + "; ".join(line.split(None, 1)[-1] for line in inner if not line.startswith("robot"))[:150])
    if len(spec.cases) > MAX_CASES_SHOWN:
        lines.append(f"...        {len(spec.cases) - MAX_CASES_SHOWN} more cases, all checked")
    return lines


CHECKS = {"walk": _check_walk, "plan": _check_plan, "balance": _check_balance, "sweep": _check_sweep}


def check_config(config: Section, config_path: Path) -> list[str]:
    """The summary lines of a config that passes every check that needs no simulation."""
    header = read_header(config, Path(config_path).stem)  # as `tvdcm run` reads it first
    kind = header.kind
    if kind not in EXPERIMENTS:
        raise ConfigError("kind", f"unknown experiment kind {kind!r}; known: {', '.join(sorted(EXPERIMENTS))}")
    options = RunOptions(config_dir=Path(config_path).parent)
    lines = CHECKS.get(kind, _check_planning_kind)(config, options)
    title = f"{header.name} (kind: {kind})" + (f": {header.description}" if header.description else "")
    return [title, *lines]
