"""Runner ``kind: balance``: the robot standing, shifting its weight, or being pushed, in MuJoCo.

Config keys (all strict): duration, scenario (stand | weight_shift), weight_shift, pushes, robot,
terrain, sim, wbc, dcm, fall, frames. Many runs (a push map) are a sweep over this config:
``kind: sweep`` (configs/push_sweep.yaml).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from tvdcm_ocp.control.balance_reference import CoMWaypointReference, FootLiftReference, natural_frequency
from tvdcm_ocp.control.dcm_controller import DcmController, DcmGains
from tvdcm_ocp.control.wbc.controller import WbcConfig, WholeBodyController
from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import ConfigError, SimulationError
from tvdcm_ocp.experiments import robot_config as rc
from tvdcm_ocp.experiments.io import drop_non_finite, save_figure, write_npz
from tvdcm_ocp.experiments.registry import RunOptions, read_header
from tvdcm_ocp.experiments.report import split_timings, write_report
from tvdcm_ocp.experiments.result_keys import MetricKeys
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.references.terrain import Terrain
from tvdcm_ocp.robot.mjcf import SimConfig, build_mujoco_model
from tvdcm_ocp.robot.description import RobotDescription
from tvdcm_ocp.robot.model import Robot, load_robot
from tvdcm_ocp.robot.models import RobotModels
from tvdcm_ocp.sim.fall import FallDetector
from tvdcm_ocp.sim.loop import LoopResult, Push, run_closed_loop
from tvdcm_ocp.sim.mujoco_sim import Simulator
from tvdcm_ocp.sim.render import CameraView

SCENARIOS = ("stand", "weight_shift")
SETTLE_TIME = 0.5  # [s] standing in closed loop before t = 0 (the contacts take the weight in 50 ms)
FRAME_SIZE = (640, 480)  # [px] of each frame in frames.png
# from the front (the robot faces +x), fixed where the pelvis starts: the CoM shift and a lifted foot show
BALANCE_VIEW = CameraView(distance=2.6, azimuth=180.0, elevation=-3.0, height=-0.3, follow=False, ahead=0.0)
TIMING_KEYS = ("tick_ms_median", "physics_ms_per_step", "real_time_factor")  # wall times: timing.json
# the keys of every balance run's metrics.json (wall times taken out), see experiments/result_keys.py
METRIC_KEYS = MetricKeys("kind: balance", always=(
    "scenario", "pushes", "survived", "outcome", "fell", "fall_time", "fall_reason", "simulated_time",
    "com_drift_end_m", "com_max_excursion_m", "dcm_error_max_m", "dcm_error_rms_m", "force_tracking_rms_N",
    "qp_failures", "fallbacks", "fallback_statuses", "longest_fallback_ticks", "physics_hz", "control_hz",
    "backend", "notes", "start_transient", "video"), sometimes=("outcome_reason", "outcome_time"))
MAX_CYCLES = 1000  # weight-shift cycles (each adds four waypoints)


@dataclass(frozen=True)
class WeightShift:
    """CoM from the centre to ``fraction`` of the way over each sole in turn, ``cycles`` times.
    move_time, hold_time [s]."""

    move_time: float = 1.5
    hold_time: float = 1.0
    fraction: float = 1.0
    cycles: int = 1
    lift_height: float = 0.0  # [m] > 0: lift the unloaded foot during each hold over a sole


@dataclass(frozen=True)
class BalanceSpec:
    duration: float
    scenario: str
    weight_shift: WeightShift
    pushes: tuple[Push, ...]
    robot: RobotDescription
    terrain: Terrain
    sim: SimConfig
    control_decimation: int
    wbc: WbcConfig
    dcm: DcmGains
    fall: FallDetector
    frames: bool


def _cycles(sec: Section, default: int) -> int:
    cycles = sec.integer("cycles", default, minimum=1)
    if cycles > MAX_CYCLES:
        raise ConfigError(sec._field("cycles"), f"must be at most {MAX_CYCLES}, got {cycles}")
    return cycles


def _weight_shift(sec: Section) -> WeightShift:
    d = WeightShift()
    w = WeightShift(move_time=sec.number("move_time", d.move_time, positive=True),
                    hold_time=sec.number("hold_time", d.hold_time, nonnegative=True),
                    fraction=sec.number("fraction", d.fraction, minimum=0.0, maximum=1.0),
                    cycles=_cycles(sec, d.cycles),
                    lift_height=sec.number("lift_height", d.lift_height, minimum=0.0, maximum=0.2))
    sec.done()
    return w


def parse(config: Section, robots: RobotModels | None = None) -> BalanceSpec:
    """The balance run of a config, everything validated (raises ConfigError). Push maps and other
    studies over many runs are sweeps (``kind: sweep``) over this config; ``robots``: the robot
    models of the caller's runs (None: built here)."""
    read_header(config, "balance")
    terrain = rc.terrain_config(config.section("terrain"))
    sim, decimation = rc.sim_config(config.section("sim"))
    duration = config.number("duration", 10.0, positive=True, maximum=600.0)
    rc.check_ticks(duration, sim, decimation)  # at least one control tick, at most MAX_TICKS
    description = rc.robot_description(config)
    defaults = rc.robot_defaults((robots or RobotModels()).get(description))  # also checks the description against its URDF
    base = BalanceSpec(
        duration=duration,
        scenario=config.string("scenario", "stand", choices=SCENARIOS),
        weight_shift=_weight_shift(config.section("weight_shift")),
        pushes=rc.pushes(config.sections("pushes", []), duration),
        robot=description,
        terrain=terrain, sim=sim, control_decimation=decimation,
        wbc=rc.wbc_config(config.section("wbc"), terrain.friction, defaults.wbc),
        dcm=rc.dcm_gains(config.section("dcm"), defaults.dcm),
        fall=rc.fall_detector(config.section("fall"), defaults.fall),
        frames=config.boolean("frames", True))
    config.done()
    return base


def _standing_state(robot: Robot, terrain: Terrain) -> np.ndarray:
    q = robot.q_standing.copy()
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    heights = []
    for f in robot.foot_frames:  # sole centre and corners
        pose = data.oMf[robot.model.getFrameId(f)]
        for p in np.vstack([np.zeros(3), robot.foot_corners()]):
            heights.append(terrain.height_at(*(pose.act(p))[:2]))
    if max(heights) - min(heights) > 1e-9:
        raise ConfigError("terrain.boxes", f"the robot starts at the origin and needs level ground under both "
                                           f"soles, got heights from {min(heights):.3f} to {max(heights):.3f} m")
    q[2] += heights[0]
    return q


def reference_for(spec: BalanceSpec, robot: Robot, q0: np.ndarray):
    """The DCM reference of the scenario (constant omega = sqrt(g / dz))."""
    model, data = robot.model, robot.model.createData()
    com0 = pin.centerOfMass(model, data, q0).copy()
    pin.framesForwardKinematics(model, data, q0)
    feet = [data.oMf[model.getFrameId(f)].translation.copy() for f in robot.foot_frames]
    omega = natural_frequency(com0[2] - feet[0][2])
    if spec.scenario == "stand":
        return CoMWaypointReference(com0[None, :], 1.0, 0.0, omega)
    w = spec.weight_shift
    points = [com0]
    over = [-1]
    for _ in range(w.cycles):
        for i, foot in enumerate(feet):
            target = com0.copy()
            target[:2] += w.fraction * (foot[:2] - com0[:2])
            points += [target, com0]
            over += [i, -1]
    com_ref = CoMWaypointReference(np.array(points), w.move_time, w.hold_time, omega)
    if w.lift_height <= 0:
        return com_ref
    poses = tuple(data.oMf[model.getFrameId(f)].copy() for f in robot.foot_frames)
    # the unloaded foot still carries 10-20 % of the weight: ramp its bound down from a quarter
    return FootLiftReference(com_ref, tuple(over), poses, w.lift_height, full_load=0.25 * robot.mass * GRAVITY)


def _settle(sim: Simulator, wbc: WholeBodyController, dcm: DcmController, spec: BalanceSpec, robot: Robot,
            q0: np.ndarray) -> dict:
    """Stand in closed loop for SETTLE_TIME [s] before t = 0 and return that start-up transient.

    The robot starts with its soles just touching the ground: MuJoCo's soft contacts carry nothing
    until they are pressed in, so the first 50 ms load the soles from a quarter of the weight to
    the whole of it (an overshoot of ~3 % of m g, a 1-2 mm CoM dip, a DCM error of a few mm). That
    is the start of the simulation, not the controller's response to the scenario: every run
    starts its clock, its logs and its reference after it, on the settled state; the transient is
    reported apart (``start_transient`` in metrics.json)."""
    stand = BalanceSpec(**{**spec.__dict__, "scenario": "stand"})
    result = run_closed_loop(sim, wbc, dcm, reference_for(stand, robot, q0), SETTLE_TIME, spec.control_decimation,
                             (), spec.fall)
    if not result.survived:  # fell, or the controller or MuJoCo failed: no settled state to start from
        raise SimulationError(f"the robot did not settle on the ground before t = 0 ({result.outcome_reason})")
    wbc.n_fallbacks = 0  # the run counts its own fallbacks; the settling's are reported here
    L = result.log
    fz = L["force_meas"][:, :, 2].sum(axis=1)
    err = np.linalg.norm(L["dcm"] - L["dcm_ref"], axis=1)
    settled = L["t"] >= SETTLE_TIME - 0.1
    return {"duration_s": SETTLE_TIME, "weight_N": float(robot.mass * GRAVITY),
            "vertical_force_first_tick_N": float(fz[0]), "vertical_force_max_N": float(fz.max()),
            "vertical_force_end_N": float(fz[-1]),
            "com_height_change_m": float(L["com"][-1, 2] - L["com"][0, 2]),
            "dcm_error_max_m": float(err.max()), "dcm_error_last_100ms_max_m": float(err[settled].max()),
            "fallbacks": int(np.sum(L["fallback"] > 0))}


def simulate(spec: BalanceSpec, progress=None, frame_times=(), view: bool = False,
             recorder=None, on_time=None) -> tuple[LoopResult, dict]:
    """Build robot, world and controllers from the spec, let the robot settle on the ground
    (:func:`_settle`) and run the closed loop from that state; t = 0 is the end of the settling.

    ``recorder(t, data)`` (a :class:`~tvdcm_ocp.experiments.video.VideoRecorder`) and
    ``on_time(t)`` (a progress bar) are called every control tick. Returns the loop result and extras: frames [(t, image)], notes [str], reference,
    robot, settle (the start-up transient)."""
    robot = load_robot(spec.robot)
    model = build_mujoco_model(robot, spec.terrain, spec.sim)
    sim = Simulator(robot, model)
    q0 = _standing_state(robot, spec.terrain)
    sim.reset(q0)
    wbc = WholeBodyController(robot, spec.wbc)
    dcm = DcmController(robot.mass, spec.dcm)
    settle = _settle(sim, wbc, dcm, spec, robot, q0)
    reference = reference_for(spec, robot, sim.state()[0])
    notes, frames = [], []
    grabber = None
    if frame_times:
        from tvdcm_ocp.sim.render import offscreen_renderer

        grabber, note = offscreen_renderer(model, *FRAME_SIZE, view=BALANCE_VIEW)
        notes.append(note)
    viewer = None
    if view:
        from tvdcm_ocp.sim.render import open_viewer

        viewer, note = open_viewer(model, sim.data)
        notes.append(note)
    pending = sorted(frame_times)
    wall0 = time.perf_counter()

    def on_tick(t: float) -> None:
        if grabber is not None and pending and t >= pending[0] - 1e-9:
            pending.pop(0)
            frames.append((t, grabber.grab(sim.data)))
        if recorder is not None:
            recorder(t, sim.data)
        if on_time is not None:
            on_time(t)
        if viewer is not None:
            viewer.sync()
            ahead = t - (time.perf_counter() - wall0)
            if ahead > 0:  # the loop is faster than real time: pace it for the viewer
                time.sleep(ahead)

    t_start = sim.time
    try:
        if recorder is not None:
            recorder(0.0, sim.data)
        result = run_closed_loop(sim, wbc, dcm, reference, spec.duration, spec.control_decimation, spec.pushes,
                                 spec.fall, progress, on_tick if (grabber or viewer or recorder or on_time) else None)
        if grabber is not None and pending:
            frames.append((sim.time - t_start, grabber.grab(sim.data)))
    finally:
        if grabber is not None:
            grabber.close()
        if viewer is not None:
            viewer.close()
    return result, {"frames": frames, "notes": notes, "reference": reference, "robot": robot, "settle": settle}


def metrics_of(spec: BalanceSpec, result: LoopResult) -> dict:
    L = result.log
    com = L["com"]
    err = np.linalg.norm(L["dcm"] - L["dcm_ref"], axis=1)
    fmeas, fcmd = L["force_meas"], L["force_cmd"]
    stand_drift = float(np.linalg.norm(com[-1] - com[0])) if len(com) else float("nan")
    med = {k: float(np.median(L[k]) * 1e3) for k in ("time_terms", "time_build", "time_qp", "time_tick")}
    med["control_tick"] = float(np.median(L["time_terms"] + L["time_build"] + L["time_qp"]) * 1e3)
    outcome = {"outcome": result.outcome}
    if not result.survived:
        outcome.update(outcome_reason=result.outcome_reason, outcome_time=result.outcome_time)
    return {
        "scenario": spec.scenario,
        "pushes": [{"time": p.time, "delta_velocity": list(p.delta_velocity)} for p in spec.pushes],
        "survived": result.survived, **outcome,
        "fell": result.fell, "fall_time": result.fall_time, "fall_reason": result.fall_reason,
        "simulated_time": result.sim_time,
        "com_drift_end_m": stand_drift,
        "com_max_excursion_m": float(np.max(np.linalg.norm(com - com[0], axis=1))) if len(com) else float("nan"),
        "dcm_error_max_m": float(err.max()) if len(err) else float("nan"),
        "dcm_error_rms_m": float(np.sqrt(np.mean(err**2))) if len(err) else float("nan"),
        "force_tracking_rms_N": float(np.sqrt(np.mean(np.sum((fmeas - fcmd) ** 2, axis=2)))) if len(err) else float("nan"),
        "qp_failures": int(np.sum(L["qp_success"] == 0)),
        "fallbacks": result.n_fallbacks, "fallback_statuses": result.fallback_statuses,
        "longest_fallback_ticks": result.longest_fallback_ticks,
        "tick_ms_median": med,
        "physics_ms_per_step": result.physics_time / max(1, round(result.sim_time / spec.sim.timestep)) * 1e3,
        "real_time_factor": result.sim_time / result.wall_time if result.wall_time > 0 else float("nan"),
        "physics_hz": 1.0 / spec.sim.timestep, "control_hz": 1.0 / (spec.sim.timestep * spec.control_decimation),
        "backend": spec.wbc.backend,
    }


def _frame_times(spec: BalanceSpec) -> list[float]:
    if spec.pushes:
        t = spec.pushes[0].time
        return [max(0.0, t - 0.01), t + 0.25, t + 0.6, min(spec.duration, t + 1.5)]
    if spec.scenario == "weight_shift":  # middle of the holds: centre, over the left sole, over the right
        w = spec.weight_shift
        period = w.move_time + w.hold_time
        return [t for t in (w.hold_time / 2, period + w.hold_time / 2, 3 * period + w.hold_time / 2)
                if t < spec.duration]
    return list(np.linspace(0.0, spec.duration, 4)[:-1]) + [spec.duration - 0.05]


def _run_one(spec: BalanceSpec, out_dir: Path, options: RunOptions, label: str) -> dict:

    def progress(msg: str) -> None:
        if not options.quiet:
            print(f"  [{label}] {msg}", file=sys.stderr, flush=True)

    from tvdcm_ocp.experiments.video import VideoConfig, VideoRecorder

    # frames: false (sweep cases) also means no video; --no-video drops the video only
    recorder = VideoRecorder(out_dir / "balance.mp4", VideoConfig(), BALANCE_VIEW) \
        if spec.frames and options.video else None
    from tqdm import tqdm

    # a progress bar on a terminal; nothing (not even the loop's progress lines) in a log or a pipe
    bar = tqdm(total=spec.duration, desc=f"  [{label}]", unit="s", leave=False, file=sys.stderr,
               disable=options.quiet or not sys.stderr.isatty(),
               bar_format="{desc} {bar} {n:.1f}/{total:.1f} s simulated [{elapsed}<{remaining}]")

    def on_time(t: float) -> None:
        bar.update(t - bar.n)

    try:
        result, extras = simulate(spec, None, _frame_times(spec) if spec.frames else (), options.view, recorder,
                                  on_time if not bar.disable else None)
    finally:
        bar.close()
        video = recorder.close() if recorder is not None else None
    finite = bool(len(result.log["com"])) and bool(np.isfinite(result.log["com"]).all())
    why = {k: "the simulated state became non-finite" if len(result.log["com"]) else "no control tick ran"
           for k in ("com_drift_end_m", "com_max_excursion_m", "dcm_error_max_m", "dcm_error_rms_m",
                     "force_tracking_rms_N")} if not finite else {}
    metrics, dropped = drop_non_finite(metrics_of(spec, result), why)  # absent with a note, never NaN
    metrics["notes"] = extras["notes"] + dropped
    for note in extras["notes"]:
        progress(note)
    metrics["start_transient"] = extras["settle"]
    metrics["video"] = video.name if video else (recorder.note if recorder is not None else "disabled")
    if options.log:
        write_npz(out_dir / "log.npz", result.log)
    if options.figures:  # a sweep's cases draw none unless sweep.case_outputs asks
        from tvdcm_ocp.experiments import balance_plots  # matplotlib: only where a figure is drawn

        save_figure(balance_plots.balance_figure(result.log, metrics, label), out_dir / "balance.png", dpi=80)
        if extras["frames"]:
            save_figure(balance_plots.frames_figure(extras["frames"], label), out_dir / "frames.png", dpi=80)
    stable, timing = split_timings(metrics, TIMING_KEYS)
    write_report(out_dir, METRIC_KEYS.checked(stable), timing)  # wall times in timing.json (not committed), the rest rounded
    if not options.quiet:
        state = "survived" if metrics["survived"] else \
            f"{result.outcome.upper()} at {result.outcome_time:.2f} s ({result.outcome_reason})"
        print(f"  [{label}] {state}; CoM drift {metrics.get('com_drift_end_m', float('nan')) * 1e3:.2f} mm, "
              f"control tick {metrics['tick_ms_median'].get('control_tick', float('nan')):.3f} ms, "
              f"RTF {metrics.get('real_time_factor', float('nan')):.2f}", file=sys.stderr, flush=True)
    return metrics


def run(config: Section, out_dir: Path, options: RunOptions) -> dict:
    return _run_one(parse(config), Path(out_dir), options, config.data.get("name", "balance"))
