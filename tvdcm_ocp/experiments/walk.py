"""Runner ``kind: walk``: the robot walks a footstep plan over the terrain in MuJoCo, in closed loop.

Writes to ``<out_dir>/``: ``metrics.json``, ``fig7_dcm_vrp.png`` (the paper's Fig. 7 traces),
``footholds.png`` (planned vs landed, top and side views with the blocks), ``walk.mp4`` (where MuJoCo
can render offscreen: MUJOCO_GL=egl or osmesa), and ``log.npz`` (not committed). ``variants:``
runs the same walk again with sections overridden (e.g. ``walking: {replan: every_tick}`` or
``planner: {omega_mode: constant}``), each into ``<out_dir>/<variant>/``, and compares them in
``comparison.json`` / ``comparison.png``.
"""

from __future__ import annotations

import copy
import os
import sys
import time
from pathlib import Path

import numpy as np

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.figure_jobs import FigureJob, InlineFigures, figure_renderer
from tvdcm_ocp.experiments.io import drop_non_finite, write_json, write_npz
from tvdcm_ocp.experiments.registry import RunOptions, read_header
from tvdcm_ocp.experiments.report import rounded, split_timings, write_report
from tvdcm_ocp.experiments.result_keys import MetricKeys
from tvdcm_ocp.experiments.robot_config import check_ticks
from tvdcm_ocp.experiments.schema import Section, check_name
from tvdcm_ocp.experiments.timing import PhaseClock
from tvdcm_ocp.experiments.video import VideoConfig
from tvdcm_ocp.experiments.walk_config import walk_setup
from tvdcm_ocp.robot.models import RobotModels
from tvdcm_ocp.sim.walking import WalkSetup

_RESERVED = ("name", "kind", "description", "variants", "video")
PLOTS = "tvdcm_ocp.experiments.walk_plots"
MAX_VIDEO_SIZE = 4096  # [pixels] width and height of the video frames
MAX_FPS = 240


def _merge(base: dict, override: dict) -> dict:
    out = copy.deepcopy(base)
    fs, base_fs = override.get("footsteps"), out.get("footsteps")
    if isinstance(fs, dict) and isinstance(base_fs, dict):  # a variant may switch generator <-> listed steps
        for given, replaced in (({"generator"}, ("steps", "initial")), ({"steps", "initial"}, ("generator",))):
            if given & set(fs):
                for k in replaced:
                    base_fs.pop(k, None)
    for k, v in override.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else copy.deepcopy(v)
    return out


def _at_most(sec: Section, key: str, default: int, minimum: int, maximum: int) -> int:
    value = sec.integer(key, default, minimum=minimum)
    if value > maximum:
        raise ConfigError(sec._field(key), f"must be at most {maximum}, got {value}")
    return value


def _video_config(sec: Section) -> VideoConfig:
    d = VideoConfig()
    v = VideoConfig(enabled=sec.boolean("enabled", d.enabled), fps=_at_most(sec, "fps", d.fps, 1, MAX_FPS),
                    width=_at_most(sec, "width", d.width, 16, MAX_VIDEO_SIZE),
                    height=_at_most(sec, "height", d.height, 16, MAX_VIDEO_SIZE),
                    variants=sec.boolean("variants", d.variants), replay=sec.boolean("replay", d.replay))
    sec.done()
    return v


def parse(config: Section, robots: RobotModels | None = None) -> tuple[WalkSetup, list[tuple[str, WalkSetup]],
                                                                       VideoConfig]:
    """The base walk, the (name, walk) variants and the video settings; everything validated.
    ``robots``: the robot models of the caller's runs (None: built here, once for the variants too)."""
    read_header(config, "walk")
    robots = robots or RobotModels()
    base_data = {k: v for k, v in config.data.items() if k not in _RESERVED}
    setup = walk_setup(config, robots)
    check_ticks(setup.duration, setup.sim, setup.control_decimation, "footsteps")
    video = _video_config(config.section("video"))
    variants = []
    for v in config.sections("variants", []):
        name = check_name(v.raw("name"), v._field("name"))
        overrides = {k: val for k, val in v.data.items() if k != "name"}
        bad = [k for k in overrides if k in _RESERVED]
        if bad:
            raise ConfigError(v._field(bad[0]), "cannot be overridden in a variant")
        sec = Section(_merge(base_data, overrides), v.path)
        try:
            variants.append((name, walk_setup(sec, robots)))
        except ConfigError as exc:  # the field of the merged config, told as the variant's
            field = exc.field if exc.field.startswith(v.path) else f"{v.path}.{exc.field}"
            raise ConfigError(field, f"(variant {name!r}) {exc.reason}") from None
        check_ticks(variants[-1][1].duration, variants[-1][1].sim, variants[-1][1].control_decimation, "footsteps")
        sec.done()
    config.done()
    return setup, variants, video


# what run() returns (a sweep's table has them too, from case.json)
RETURNED_KEYS = ("completed", "footholds_reached", "dcm_error_horizontal_rms_m", "landing_error_max_m",
                 "variants_completed")

# wall times: timing.json (not committed); the nested solve times of the variants too
TIMING_KEYS = ("planner_ms", "mpc_every_tick_ms", "tick_ms_median", "real_time_factor", "physics_ms_per_step")
NESTED_TIMING = (("constrained_mpc", "solve_ms"), ("omega_bounds", "nlp_ms"), ("step_adjustment", "tick_ms"))


# the keys of every walk's metrics.json (wall times taken out): checked before writing, and against
# the committed results by tests/test_results_keys.py
METRIC_KEYS = MetricKeys("kind: walk", always=(
    "completed", "steps_planned", "steps_completed", "footholds_reached", "fell", "fall_time", "fall_reason",
    "simulated_time", "final_foot_error_m", "replan", "omega_mode", "variant", "sensing", "model_error",
    "dcm_error_m", "dcm_error_vs_tracked_reference_m", "dcm_error_vs_reverse_time_plan_m", "vrp_command_error_m",
    "vrp_measured_error_m", "landing_error_m", "landings", "touchdown_timing", "stance_slip_m",
    "cop_outside_polygon_m", "mpc_zmp_outside_polygon_m", "constrained_mpc", "omega_bounds", "step_adjustment",
    "peak_vertical_force_mg", "qp_failures", "fallbacks", "fallback_statuses", "replan_dcm_offset_m", "outcome",
    "longest_fallback_ticks", "notes", "video"), sometimes=("outcome_reason", "outcome_time", "estimation"))


def _split(metrics: dict) -> tuple[dict, dict]:
    """(metrics that repeat from run to run, wall times)."""
    stable, timing = split_timings(metrics, TIMING_KEYS)
    for outer, inner in NESTED_TIMING:
        if isinstance(stable.get(outer), dict) and inner in stable[outer]:
            stable[outer] = {k: v for k, v in stable[outer].items() if k != inner}
            timing[f"{outer}.{inner}"] = metrics[outer][inner]
    return stable, timing


def _summary(m: dict) -> dict:
    """The comparison row of a walk: repeatable numbers only (no wall times)."""
    m = _split(m)[0]
    return {k: m[k] for k in ("outcome", "completed", "steps_completed", "footholds_reached", "fell", "fall_time",
                              "fall_reason", "dcm_error_m", "dcm_error_vs_tracked_reference_m", "vrp_command_error_m",
                              "landing_error_m", "stance_slip_m", "peak_vertical_force_mg", "qp_failures",
                              "fallbacks", "step_adjustment") if k in m}


def _honest(metrics: dict, loop) -> dict:
    """A walk completes only if the loop's outcome is ok (upright, controller working, simulation
    sound); the outcome is reported, and every quantity that is not a finite number is left out
    with a note."""
    metrics = {**metrics, "completed": bool(metrics["completed"] and loop.survived), "outcome": loop.outcome}
    if not loop.survived:
        metrics.update(outcome_reason=loop.outcome_reason, outcome_time=loop.outcome_time)
    metrics["longest_fallback_ticks"] = loop.longest_fallback_ticks
    reasons = {"replan_dcm_offset_m": "no replan ran", "planner_ms": "no replan ran"}
    if not metrics.get("steps_completed"):
        reasons["landing_error_m"] = "no footstep landed"
    if not metrics.get("stance_slip_m", {}).get("per_stance"):
        reasons["stance_slip_m"] = "no sole carried weight long enough to measure a slip"
    if not loop.survived:
        reasons.setdefault("*", f"the run ended early ({loop.outcome})")
    metrics, notes = drop_non_finite(metrics, reasons)
    metrics["notes"] = metrics.get("notes", []) + notes
    return metrics


def _phases(clock: PhaseClock, result) -> dict:
    """The run's phase split, with what of the walking reference's time went to planning."""
    out = clock.report(result.loop.sim_time)
    out["loop_wall_s"], out["loop_cpu_s"] = result.loop.wall_time, result.loop.cpu_time  # CPU < wall: waiting
    out["within_control_reference_s"] = {"replans": float(sum(r.wall_time for r in result.controller.replans)),
                                         "mpc_every_tick": float(sum(result.controller.mpc_wall_time))}
    return out


# the log's traces the walk figures draw (sent to the figure process, kept for the push traces)
FIGURE_LOG_KEYS = ("t", "dcm", "ref_dcm_plan", "ref_dcm_rk2", "vrp_cmd", "ref_vrp", "ref_phase", "foot_pos", "com",
                   "ref_swing_target")


def _figure_jobs(setup: WalkSetup, result, landings: list, label: str, out_dir: Path) -> list[FigureJob]:
    """Fig. 7, the footholds and (with step adjustment) the capture figure of one walk."""
    log = {k: result.loop.log[k] for k in FIGURE_LOG_KEYS if k in result.loop.log}
    ctrl = result.controller
    adjusted = ctrl.footsteps if ctrl.adjuster is not None else None
    jobs = [FigureJob(PLOTS, "fig7_dcm_vrp", out_dir / "fig7_dcm_vrp.png", (log, f"{label}: DCM and VRP (Fig. 7)",
                                                                           result.loop.fall_time,
                                                                           tuple(p.time for p in setup.pushes)),
                      tight=False),
            FigureJob(PLOTS, "footholds_figure", out_dir / "footholds.png",
                      (setup.footsteps, setup.terrain, landings, log, f"{label}: footholds", adjusted), tight=False)]
    if ctrl.adjuster is not None and ctrl.capture_log:
        jobs.append(FigureJob(PLOTS, "capture_figure", out_dir / "capture.png",
                              (np.array(ctrl.capture_log), setup.walking.step_adjustment.trigger,
                               [a.time for a in ctrl.adjustments if a.status == "adjusted"],
                               f"{label}: step adjustment, predicted DCM offset")))
    return jobs


def run_one(setup: WalkSetup, out_dir: Path, label: str, video: VideoConfig, options: RunOptions,
            logs: dict | None = None, film: dict | None = None, figures=None,
            robots: RobotModels | None = None) -> dict:
    """One walk into out_dir; its robot from ``robots`` (None: built here). ``film``: where its video goes, {"path": mp4 or None (keep the states
    for a video beside a later run), "beside": a Panel of an earlier run, "caption": its title,
    "films": a dict receiving the recorder under ``label``}; None: out_dir/walk.mp4. ``figures``: what
    draws the figures (figure_jobs.FigureProcess or InlineFigures; None: inline); they are drawn
    while the log and the replay are written, and on disk when this returns."""
    figures = figures if figures is not None else InlineFigures()
    clock = PhaseClock()  # the run's phases into timing.json (wall and CPU)
    with clock.phase("imports"):  # matplotlib's is the figure process's, or the first inline figure's
        from tvdcm_ocp.experiments.progress import WalkProgress
        from tvdcm_ocp.experiments.video import PushMark, VideoRecorder
        from tvdcm_ocp.sim.walk_metrics import loop_time_split, walk_metrics
        from tvdcm_ocp.sim.walking import simulate_walk

    def progress(msg: str) -> None:
        if not options.quiet:
            print(f"  [{label}] {msg}", file=sys.stderr, flush=True)

    with clock.phase("robot"):
        robot = (robots or RobotModels()).get(setup.robot)
    film = {"path": out_dir / "walk.mp4", **(film or {})}
    recorder = None
    replay = options.video and video.replay  # --no-video: neither (sweep cases run without either)
    if video.enabled and options.video:
        recorder = VideoRecorder(film["path"], video, pushes=tuple(PushMark(p.time, p.delta_velocity) for p in
                                                                   setup.pushes),
                                 beside=film.get("beside"), caption=film.get("caption", ""), keep=replay)
        film.get("films", {})[label] = recorder
    elif replay:  # the states alone, for the replay
        recorder = VideoRecorder(None, video, keep=True)
    bar = WalkProgress(label, setup.duration, len(setup.footsteps.steps), options.quiet)
    frames = [0.0]  # [s] in the recorder, per tick

    def record(t: float, data) -> None:
        start = time.perf_counter()
        recorder(t, data)
        frames[0] += time.perf_counter() - start

    try:
        with clock.phase("simulate"):
            result = simulate_walk(setup, None, record if recorder is not None else None, robot,
                                   bar if bar.shown else None)
    finally:
        bar.close()
        with clock.phase("video_close"):
            path = recorder.close() if recorder is not None else None
    clock.split("simulate", loop_time_split(result.loop, frames[0]), rest="setup",  # setup: models, first plan
                parts_cpu=result.loop.cpu_time)
    if recorder is not None and path is None and film["path"] is not None and video.enabled:
        progress(recorder.note)
    with clock.phase("metrics"):
        metrics = _honest(walk_metrics(setup, result), result.loop)
    metrics["video"] = (os.path.relpath(path, out_dir) if path else "disabled" if not (video.enabled and options.video)
                        else film.get("later", recorder.note))
    stable, timing = _split(metrics)
    log = result.loop.log
    ctrl = result.controller
    if options.figures:
        with clock.phase("figures"):  # handed over (drawn here when inline); waited for below
            for job in _figure_jobs(setup, result, metrics["landings"], label, out_dir):
                figures.submit(job)
    if options.log:
        with clock.phase("write_log"):
            write_npz(out_dir / "log.npz", log)
    if replay and recorder is not None and recorder.states:
        from tvdcm_ocp.experiments.replay import write_replay

        with clock.phase("replay"):
            write_replay(out_dir / "replay.html", result.model, recorder.states, video.fps, log, ctrl.footsteps,
                         setup.terrain, label)
    with clock.phase("figures"):
        drawn = figures.wait()
    if logs is not None:
        logs[label] = ({k: log[k] for k in FIGURE_LOG_KEYS if k in log}, result.loop.fall_time)
    timing["phases"] = _phases(clock, result)
    timing["phases"]["figures_drawn"] = {"files": [Path(d["path"]).name for d in drawn],
                                         "wall_s": sum(d["wall_s"] for d in drawn),
                                         "cpu_s": sum(d["cpu_s"] for d in drawn),
                                         "where": type(figures).__name__}
    write_report(out_dir, METRIC_KEYS.checked(stable), timing)  # metrics.json rounded, wall times in timing.json
    if not options.quiet:
        loop = result.loop
        state = "completed" if metrics["completed"] else (
            f"{loop.outcome.upper()} at {loop.outcome_time:.2f} s ({loop.outcome_reason})" if not loop.survived
            else "incomplete")
        e = metrics.get("dcm_error_m", {})
        print(f"  [{label}] {state}: {metrics['footholds_reached']}/{metrics['steps_planned']} footholds, "
              f"DCM error RMS {e.get('horizontal_rms', float('nan')) * 100:.2f} cm, landing max "
              f"{metrics.get('landing_error_m', {}).get('max', float('nan')) * 1e3:.1f} mm, tick "
              f"{metrics.get('tick_ms_median', {}).get('time_tick', float('nan')):.3f} ms, "
              f"RTF {metrics.get('real_time_factor', float('nan')):.2f}", file=sys.stderr, flush=True)
    return metrics


def run(config: Section, out_dir: Path, options: RunOptions) -> dict:
    robots = RobotModels()  # the base walk's and its variants' robots, each built once
    setup, variants, video = parse(config, robots)
    figures = figure_renderer(options.figures)  # started now: matplotlib loads while the first walk runs
    try:
        return _run(setup, variants, video, config.data.get("name", "walk"), Path(out_dir), options, figures, robots)
    finally:
        figures.close()


def _run(setup: WalkSetup, variants: list, video: VideoConfig, name: str, out_dir: Path, options: RunOptions,
         figures, robots: RobotModels) -> dict:
    from tvdcm_ocp.experiments.video import Panel

    logs: dict = {}
    # a push with variants and no video of each: one video of the base beside the first variant
    side_by_side = bool(setup.pushes) and bool(variants) and not video.variants
    films: dict = {}
    first = {"path": None, "later": f"../walk.mp4 shows it beside {variants[0][0]}" if variants else "",
             "films": films} if side_by_side else None
    main = run_one(setup, out_dir, name, video, options, logs, first, figures, robots)
    rows = {"base": _summary(main)}
    for k, (vname, vsetup) in enumerate(variants):
        label = f"{name}/{vname}"
        film, where = (video if video.variants else VideoConfig(enabled=False)), None
        if side_by_side and k == 0 and name in films and films[name].model is not None:
            base = films[name]
            film, where = video, {"path": out_dir / "walk.mp4", "caption": vname,
                                  "beside": Panel(base.model, base.states, name)}
        rows[vname] = _summary(run_one(vsetup, out_dir / vname, label, film, options, logs, where, figures, robots))
    if variants:
        write_json(out_dir / "comparison.json", rounded(rows))
        if options.figures:
            figures.submit(FigureJob(PLOTS, "comparison_figure", out_dir / "comparison.png",
                                     (rows, f"{name}: the walk and its variants", {"base": name})))
        if setup.pushes and options.figures:  # the same push, each variant's response side by side
            labels = {name: "base", **{f"{name}/{v}": v for v, _ in variants}}
            figures.submit(FigureJob(PLOTS, "push_traces_figure", out_dir / "push_traces.png",
                                     ({labels[k]: v[0] for k, v in logs.items()}, [p.time for p in setup.pushes],
                                      {labels[k]: v[1] for k, v in logs.items()}), tight=False))
        figures.wait()
    e = main.get("dcm_error_m", {})
    return {"completed": main["completed"], "footholds_reached": main["footholds_reached"],  # RETURNED_KEYS
            "dcm_error_horizontal_rms_m": e.get("horizontal_rms"),
            "landing_error_max_m": main.get("landing_error_m", {}).get("max"),
            "variants_completed": sum(r["completed"] for r in rows.values()) - 1 if variants else 0}
