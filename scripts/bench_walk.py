"""Benchmark of what a user waits for: a walk as a whole process, split by phase, beside MuJoCo.

Each case is a temporary config run as a user runs it, ``python -m tvdcm_ocp.experiments.cli run
<config> --results <tmp> --quiet``, without video (``--no-video``) and with it (``MUJOCO_GL=egl``):

- ``fig6_walk``: the Fig. 6 walk alone (configs/fig6_cinder_blocks.yaml without its variants);
- ``random_course``: one random cinder-block course (configs/walk_random_blocks.yaml's base walk,
  case 0 of its sweep: seed 851852, unconstrained MPC re-solved every tick);
- ``main_job``: configs/fig6_cinder_blocks.yaml as shipped (three walks, the base walk filmed).

Per run: the process's wall time, its CPU time and its children's (ffmpeg), the simulated time and
the split by phase that each walk writes into its ``timing.json`` (setup, control by part, physics,
video frames, metrics, figures, log); the rest of the process (interpreter, imports, config,
comparison figure, staging) is ``outside_walks``. Beside them, in the same run and on the same
MuJoCo model: a bare ``mj_step`` loop with zero torques from the standing posture for the same
simulated time (the floor any walk pays), and the walk's own ``mj_step`` time. Runs are interleaved
(every case once, then again) so that a change of the machine's load hits all cases alike; the
load average is recorded before and after each run. Medians and p90 over the repeats.

Each process runs as a user's Python does, byte-code cached (``PYTHONDONTWRITEBYTECODE`` is dropped
from its environment: a sandbox that sets it recompiles the package at every start). The figures
are drawn in a child process where a core is spare (``figure_jobs``), else inline: ``figures`` is
the time the walk waited for them (``figures_drawn``: the drawing's own wall and CPU, and where).

Writes results/bench/walk.json. Usage: python scripts/bench_walk.py [--repeats 3] [--video-repeats 1]
(5 min with the defaults on the shared 2-core machine at load 7-8).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tvdcm_ocp.experiments.io import write_json  # noqa: E402

RANDOM_SEED = 851852  # case 0 of configs/walk_random_blocks.yaml (results/walk_random_blocks/table.csv)
# the targets of issue 28 (ratios in one run)
TARGETS = {"metrics_and_figures_share_max": 0.05, "walk_real_time_factor_min": 2.5,
           "walk_real_time_factor_with_video_min": 1.5, "main_job_wall_over_simulated_max": 1.5}


def configs() -> dict[str, dict]:
    """The three cases' configs (plain data, as YAML would give them)."""
    fig6 = yaml.safe_load((ROOT / "configs" / "fig6_cinder_blocks.yaml").read_text())
    walk = {k: v for k, v in fig6.items() if k != "variants"}
    walk["name"] = "fig6_walk"
    sweep = yaml.safe_load((ROOT / "configs" / "walk_random_blocks.yaml").read_text())
    course = json.loads(json.dumps(sweep["base"]))
    course["footsteps"]["generator"]["seed"] = RANDOM_SEED
    course["mpc"]["variant"] = "unconstrained"
    course["video"] = {"fps": 20, "width": 512, "height": 384}  # the sweep films nothing; a user's walk does
    course.update(name="random_course", description=f"random cinder-block course, seed {RANDOM_SEED}")
    return {"fig6_walk": walk, "random_course": course, "main_job": fig6}


def _summary(values) -> dict:
    v = np.asarray([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return {"median": None, "p90": None, "n": 0}
    return {"median": float(np.median(v)), "p90": float(np.percentile(v, 90)), "n": int(v.size)}


def _walk_phases(results: Path) -> dict:
    """The phases of every walk the process ran (their timing.json), summed [s]."""
    wall: dict[str, float] = {}
    planning: dict[str, float] = {}
    cpu: dict[str, float] = {}
    drawn = {"wall_s": 0.0, "cpu_s": 0.0, "where": []}
    total, simulated, walks = 0.0, 0.0, 0
    for path in sorted(results.rglob("timing.json")):
        phases = json.loads(path.read_text()).get("phases")
        if phases is None:
            continue
        walks += 1
        total += phases["total_wall_s"]
        simulated += phases["simulated_s"]
        for k, v in phases["wall_s"].items():
            wall[k] = wall.get(k, 0.0) + v
        for k, v in [*phases["cpu_s"].items(), ("loop", phases.get("loop_cpu_s", 0.0))]:
            cpu[k] = cpu.get(k, 0.0) + v
        for k, v in phases.get("within_control_reference_s", {}).items():
            planning[k] = planning.get(k, 0.0) + v
        d = phases.get("figures_drawn", {})
        drawn["wall_s"] += d.get("wall_s", 0.0)
        drawn["cpu_s"] += d.get("cpu_s", 0.0)
        drawn["where"].append(d.get("where", "inline"))
    return {"walks": walks, "walks_wall_s": total, "simulated_s": simulated, "phases_s": wall, "phases_cpu_s": cpu,
            "planning_within_control_reference_s": planning, "figures_drawn": drawn}


def run_process(config: Path, results: Path, video: bool) -> dict:
    """One ``tvdcm run`` as a process: wall, CPU (its own and its children's), load, phases."""
    cmd = [sys.executable, "-m", "tvdcm_ocp.experiments.cli", "run", str(config), "--results", str(results),
           "--quiet"] + ([] if video else ["--no-video"])
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}  # as a user's Python runs
    if video:
        env.setdefault("MUJOCO_GL", "egl")
    load_before = os.getloadavg()
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    phases = _walk_phases(results)
    videos = sorted(p.name for p in results.rglob("*.mp4"))
    out = {"process_wall_s": wall, "cpu_s": (after.ru_utime - usage.ru_utime) + (after.ru_stime - usage.ru_stime),
           "load_before": load_before[0], "load_after": os.getloadavg()[0], "videos": videos, **phases}
    out["outside_walks_s"] = wall - phases["walks_wall_s"]
    out["real_time_factor"] = phases["simulated_s"] / wall
    out["real_time_factor_cpu"] = phases["simulated_s"] / out["cpu_s"]  # what a core of its own would give
    return out


def mj_step_floor(config: dict, simulated: float) -> float:
    """Wall time [s] of a bare mj_step loop with zero torques, from the standing posture on the
    case's own MuJoCo model, for ``simulated`` seconds."""
    import mujoco

    from tvdcm_ocp.experiments.schema import Section
    from tvdcm_ocp.experiments.walk import parse
    from tvdcm_ocp.robot.mjcf import build_mujoco_model
    from tvdcm_ocp.robot.model_error import apply_model_error
    from tvdcm_ocp.robot.state_map import pinocchio_to_mujoco
    from tvdcm_ocp.robot.talos import load_talos
    from tvdcm_ocp.sim.walking import start_height

    data = {k: v for k, v in config.items() if k != "variants"}
    setup = parse(Section(json.loads(json.dumps(data)), ""))[0]
    robot = load_talos(setup.robot)
    model = build_mujoco_model(robot, setup.terrain, setup.sim)
    q0 = robot.q_standing.copy()
    q0[2] += start_height(setup.footsteps, setup.terrain)
    qpos, _ = pinocchio_to_mujoco(q0, np.zeros(robot.model.nv))
    apply_model_error(model, setup.model_error, qpos)
    d = mujoco.MjData(model)
    d.qpos[:] = qpos
    d.ctrl[:] = 0.0
    mujoco.mj_forward(model, d)
    n = int(round(simulated / model.opt.timestep))
    start = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(model, d)
    return time.perf_counter() - start


def summarise(runs: list[dict], floors: list[float]) -> dict:
    """Medians and p90 of a case's runs, its phases as shares of the process's wall time."""
    keys = list(dict.fromkeys(k for r in runs for k in r["phases_s"]))  # in the order they ran
    phases = {k: _summary([r["phases_s"].get(k, 0.0) for r in runs]) for k in keys}
    share = {k: _summary([r["phases_s"].get(k, 0.0) / r["process_wall_s"] for r in runs]) for k in keys}
    post = [(r["phases_s"].get("metrics", 0.0) + r["phases_s"].get("figures", 0.0)) for r in runs]
    out = {"process_wall_s": _summary([r["process_wall_s"] for r in runs]),
           "cpu_s": _summary([r["cpu_s"] for r in runs]),
           "simulated_s": runs[0]["simulated_s"], "walks": runs[0]["walks"],
           "real_time_factor": _summary([r["real_time_factor"] for r in runs]),
           "real_time_factor_cpu": _summary([r["real_time_factor_cpu"] for r in runs]),
           "wall_over_simulated": _summary([r["process_wall_s"] / r["simulated_s"] for r in runs]),
           "outside_walks_s": _summary([r["outside_walks_s"] for r in runs]),
           "metrics_and_figures_s": _summary(post),
           "metrics_and_figures_share_of_walks": _summary([p / r["walks_wall_s"] for p, r in zip(post, runs)]),
           "metrics_and_figures_share_of_process": _summary([p / r["process_wall_s"] for p, r in zip(post, runs)]),
           "post_run_s": _summary([sum(r["phases_s"].get(k, 0.0) for k in ("metrics", "figures", "write_log", "replay"))
                                   for r in runs]),
           "figures_drawn_wall_s": _summary([r["figures_drawn"]["wall_s"] for r in runs]),
           "figures_drawn_cpu_s": _summary([r["figures_drawn"]["cpu_s"] for r in runs]),
           "figures_drawn_where": sorted({w for r in runs for w in r["figures_drawn"]["where"]}),
           "phases_s": phases, "phases_share_of_process": share,
           "phases_cpu_s": {k: _summary([r["phases_cpu_s"].get(k, 0.0) for r in runs])
                            for k in dict.fromkeys(k for r in runs for k in r["phases_cpu_s"])},
           "planning_within_control_reference_s": {
               k: _summary([r["planning_within_control_reference_s"].get(k, 0.0) for r in runs])
               for k in runs[0]["planning_within_control_reference_s"]},
           "load": {"before": _summary([r["load_before"] for r in runs]),
                    "after": _summary([r["load_after"] for r in runs])}}
    if floors:
        out["mj_step_zero_torque_s"] = _summary(floors)
        f = float(np.median(floors))
        out["process_over_mj_step_floor"] = _summary([r["process_wall_s"] / f for r in runs])
        out["walk_physics_over_mj_step_floor"] = _summary([r["phases_s"].get("physics", 0.0) / f for r in runs])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="runs of each case without video")
    ap.add_argument("--video-repeats", type=int, default=1, help="runs of each case with video")
    ap.add_argument("--cases", nargs="+", default=["fig6_walk", "random_course", "main_job"])
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "bench" / "walk.json")
    args = ap.parse_args()
    cases = {k: v for k, v in configs().items() if k in args.cases}
    runs: dict[str, list[dict]] = {f"{c}/{m}": [] for c in cases for m in ("no_video", "video")}
    floors: dict[str, list[float]] = {c: [] for c in cases}
    started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    with tempfile.TemporaryDirectory(prefix="bench_walk_") as tmp:
        tmp = Path(tmp)
        paths = {}
        for name, data in cases.items():
            paths[name] = tmp / f"{name}.yaml"
            paths[name].write_text(yaml.safe_dump(data, sort_keys=False))
        plan = [(c, False) for _ in range(args.repeats) for c in cases]
        plan += [(c, True) for _ in range(args.video_repeats) for c in cases]
        for i, (name, video) in enumerate(plan):
            mode = "video" if video else "no_video"
            r = run_process(paths[name], tmp / f"run{i}", video)
            runs[f"{name}/{mode}"].append(r)
            if not video and name != "main_job":  # the floor beside each no-video walk, same model
                floors[name].append(mj_step_floor(cases[name], r["simulated_s"]))
            print(f"[{i + 1}/{len(plan)}] {name} {mode}: {r['process_wall_s']:.1f} s wall for "
                  f"{r['simulated_s']:.1f} s simulated (x{r['real_time_factor']:.2f} real time, "
                  f"x{r['real_time_factor_cpu']:.2f} by CPU time), load "
                  f"{r['load_before']:.2f} -> {r['load_after']:.2f}", file=sys.stderr, flush=True)
    summary = {k: summarise(v, floors.get(k.split("/")[0], []) if k.endswith("no_video") else [])
               for k, v in runs.items() if v}
    report = {"targets": TARGETS, "summary": summary, "checks": checks(summary), "runs": runs,
              "machine": machine(), "started_utc": started,
              "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
              "commit": subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                                       text=True).stdout.strip(),
              "command": "python scripts/bench_walk.py " + " ".join(sys.argv[1:])}
    write_json(args.out, report)
    print(json.dumps(report["checks"], indent=1))


def checks(summary: dict) -> dict:
    """Each target of issue 28 against the medians of this run."""
    out = {}
    for key, s in summary.items():
        case, mode = key.split("/")
        rtf = s["real_time_factor"]["median"]
        if case != "main_job":
            limit = TARGETS["walk_real_time_factor_with_video_min" if mode == "video" else "walk_real_time_factor_min"]
            out[f"{key}: real time factor >= {limit}"] = {"value": rtf, "met": rtf >= limit}
            share = s["metrics_and_figures_share_of_walks"]["median"]
            out[f"{key}: metrics + figures <= 5 % of the walk"] = {
                "value": share, "met": share <= TARGETS["metrics_and_figures_share_max"]}
        elif mode == "video":
            ratio = s["wall_over_simulated"]["median"]
            out[f"{key}: wall <= 1.5 x simulated"] = {"value": ratio,
                                                      "met": ratio <= TARGETS["main_job_wall_over_simulated_max"]}
    return out


def machine() -> dict:
    model = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                  if line.startswith("model name")), platform.processor())
    return {"cpus": os.cpu_count(), "cpu": model, "python": platform.python_version(),
            "uptime": subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()}


if __name__ == "__main__":
    main()
