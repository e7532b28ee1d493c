"""Benchmark of the control loop, balance and walking: the full control tick end to end, its stages, physics, real-time factor.

The closed loop (stand, a 0.2 m/s push at 1 s so the QP's active set changes, 3 s) runs in worker
processes, one run per variant per round, the variants' order rotated from round to round so that
load from other processes spreads over all of them:

- ``compiled``: this tree (compiled QP assembly, DAQP on the least-distance form, BLAS on 1 thread);
- ``compiled_blas_default``: the same with OpenBLAS's own thread count;
- ``baseline``: the control tick of commit ``--baseline`` (numpy assembly, DAQP on the dense QP),
  unpacked by ``git archive`` and imported instead of this tree;
- ``qpoases``, ``proxqp``, ``osqp``: the compiled assembly with the other backends;
- ``walking``: the walking tick of this tree in the same rounds (the Fig. 6 walk's every_tick
  variant over its first footsteps: gait, preview re-plans, the MPC re-solved every tick, swing and
  contact schedule), reported as its ratio to ``compiled``'s tick (target: 1.2), its stages also by
  gait phase (double support, single support, the final stand: the balance loop's task on the walk's
  controller).

Medians and 90th percentiles are over every tick of every round; the real-time factor (simulated
time / wall time of the loop) is the median over rounds, with the CPU-time one beside it (simulated
time / CPU time of the process: what the loop needs of a core when other processes share it).
In-process baselines: MuJoCo physics alone, and the dense QP through CasADi's zero-copy buffer vs
its ordinary numpy -> DM call. Writes results/bench/control.json.

    python scripts/bench_control.py [--duration 3] [--rounds 3] [--baseline ddd414e]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BASELINE = "ddd414e"  # the last commit before the compiled control tick
TARGETS = {"full_tick_ms_median": 0.4, "real_time_factor": 3.0, "physics_hz": 1000.0, "control_hz": 500.0,
           "walking_over_balance_tick": 1.2}
STAGES = ("time_state", "time_terms", "time_reference", "time_build", "time_qp", "time_tick")
STAGE_NAMES = {"time_state": "state_read", "time_terms": "pinocchio_terms",
               "time_reference": "contacts_reference_dcm", "time_build": "qp_assembly", "time_qp": "qp_solve",
               "time_tick": "full_tick"}
VARIANTS = {
    "compiled": {"backend": "daqp", "blas": "1", "tree": None,
                 "what": "this tree: compiled assembly, DAQP on the least-distance form, BLAS pinned to 1 thread"},
    "compiled_blas_default": {"backend": "daqp", "blas": "default", "tree": None,
                              "what": "this tree with OpenBLAS's default thread count in the loop"},
    "baseline": {"backend": "daqp", "blas": "default", "tree": "baseline",
                 "what": "the control tick of the baseline commit: numpy assembly, DAQP on the dense QP"},
    "qpoases": {"backend": "qpoases", "blas": "1", "tree": None, "what": "this tree, qpOASES"},
    "proxqp": {"backend": "proxqp", "blas": "1", "tree": None, "what": "this tree, proxqp"},
    "osqp": {"backend": "osqp", "blas": "1", "tree": None, "what": "this tree, OSQP"},
    "walking": {"backend": "daqp", "blas": "1", "tree": None, "scenario": "walk",
                "what": "this tree walking: the Fig. 6 walk's every_tick variant (gait, preview re-plans, the MPC "
                        "re-solved every tick, swing and contact schedule) over its first footsteps"},
}
BEHAVIOUR = ("survived", "com_drift_end_m", "com_max_excursion_m", "dcm_error_max_m", "dcm_error_rms_m",
             "force_tracking_rms_N", "qp_failures", "fallbacks")


def _openblas_threads() -> list[int]:
    """Threads of each OpenBLAS mapped into this process (ctypes; works for any tree)."""
    import ctypes

    counts = []
    with open("/proc/self/maps") as maps:
        paths = sorted({line.split()[-1] for line in maps if "openblas" in line.lower() and "/" in line})
    for path in paths:
        lib = ctypes.CDLL(path)
        for name in ("openblas_get_num_threads", "scipy_openblas_get_num_threads64_", "openblas_get_num_threads64_"):
            if hasattr(lib, name):
                counts.append(int(getattr(lib, name)()))
                break
    return counts


# -- worker: one closed-loop run ------------------------------------------------------------------
def worker(args) -> None:
    if args.tree:
        sys.path.insert(0, args.tree)
    else:
        sys.path.insert(0, str(ROOT))
    import tvdcm_ocp
    from tvdcm_ocp.experiments import balance
    from tvdcm_ocp.experiments.schema import Section
    from tvdcm_ocp.sim import loop, mujoco_sim

    if args.blas != "default" and hasattr(loop, "BLAS_THREADS"):
        loop.BLAS_THREADS = int(args.blas)
    elif hasattr(loop, "BLAS_THREADS"):
        loop.BLAS_THREADS = None
    runs, threads = [], []
    real_loop = balance.run_closed_loop

    def timed_loop(*a, **k):
        wall, cpu = time.perf_counter(), time.process_time()
        result = real_loop(*a, **k)
        runs.append((time.perf_counter() - wall, time.process_time() - cpu))
        return result

    real_state = mujoco_sim.Simulator.state

    def state(self):
        if len(threads) < 1:
            threads.append(_openblas_threads())  # inside the loop, where the pinning applies
        return real_state(self)

    balance.run_closed_loop = timed_loop
    mujoco_sim.Simulator.state = state
    if args.scenario == "walk":
        return walk_worker(args)
    spec = balance.parse(Section({"name": "bench", "kind": "balance", "duration": args.duration, "frames": False,
                                  "sim": {"visual_meshes": False}, "wbc": {"backend": args.backend},
                                  "pushes": [{"time": 1.0, "delta_velocity": [0.2, 0.0, 0.0]}]}, ""))
    threads.clear()
    result, _ = balance.simulate(spec)
    m = balance.metrics_of(spec, result)
    wall, cpu = runs[-1]  # the run after the settling
    out = {"module": str(Path(tvdcm_ocp.__file__).parent),
           "stages": {k: result.log[k].tolist() for k in STAGES if k in result.log},
           "sim_time": result.sim_time, "loop_wall_s": wall, "loop_cpu_s": cpu,
           "physics_ms_per_step": m["physics_ms_per_step"], "blas_threads_in_loop": threads[0] if threads else [],
           "behaviour": {k: m[k] for k in BEHAVIOUR}}
    print("RESULT " + json.dumps(out))


WALK_PHASES = {0: "double_support", 1: "single_support", 2: "final_stand"}  # the walk log's ref_phase codes
WALK_STEPS = 3  # footsteps of the walking variant's Fig. 6 walk (up the first block and onto the second)


def walk_worker(args) -> None:
    """The walking variant: configs/fig6_cinder_blocks.yaml's every_tick walk (the MPC re-solved
    from the measured DCM on every tick) cut to WALK_STEPS footsteps, BLAS on 1 thread."""
    import tvdcm_ocp
    from tvdcm_ocp.experiments.config_file import load_yaml
    from tvdcm_ocp.experiments.schema import Section
    from tvdcm_ocp.experiments.walk import parse
    from tvdcm_ocp.sim import loop
    from tvdcm_ocp.sim.walking import simulate_walk

    loop.BLAS_THREADS = 1
    data = load_yaml(ROOT / "configs/fig6_cinder_blocks.yaml").data
    data["footsteps"]["generator"]["n_steps"] = WALK_STEPS
    data["video"] = {"enabled": False}
    data["sim"]["visual_meshes"] = False
    _, variants, _ = parse(Section(data, ""))
    setup = dict(variants)["every_tick"]
    result = simulate_walk(setup)  # the kernels are built before the loop starts: its times are the loop's
    run = result.loop
    log, steps = run.log, max(1, round(run.sim_time / setup.sim.timestep))
    print("RESULT " + json.dumps({
        "module": str(Path(tvdcm_ocp.__file__).parent), "stages": {k: log[k].tolist() for k in STAGES if k in log},
        "sim_time": run.sim_time, "loop_wall_s": run.wall_time, "loop_cpu_s": run.cpu_time,
        "physics_ms_per_step": run.physics_time / steps * 1e3, "blas_threads_in_loop": [],
        "mpc_ms": float(np.median(result.controller.mpc_wall_time) * 1e3), "phase": log["ref_phase"].tolist(),
        "behaviour": {"survived": run.survived, "outcome": run.outcome}}))


def run_worker(name: str, duration: float, trees: dict) -> dict:
    v = VARIANTS[name]
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--backend", v["backend"], "--blas", v["blas"],
           "--duration", str(duration), "--scenario", v.get("scenario", "balance")]
    if v["tree"]:
        cmd += ["--tree", trees[v["tree"]]]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    line = next((s for s in proc.stdout.splitlines() if s.startswith("RESULT ")), None)
    if proc.returncode != 0 or line is None:
        raise RuntimeError(f"worker {name} failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}")
    return json.loads(line[len("RESULT "):])


def baseline_tree(commit: str, where: Path) -> str:
    """tvdcm_ocp/ of ``commit`` unpacked into ``where`` (git archive: the repository is not touched)."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "tvdcm_ocp"], capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", str(where)], input=archive.stdout, check=True)
    return str(where)


# -- in-process baselines -------------------------------------------------------------------------
def physics_only(n_steps: int = 3000) -> float:
    """Median wall time of one mj_step [ms] with constant torques."""
    import mujoco

    from tvdcm_ocp.references.terrain import Terrain
    from tvdcm_ocp.robot.mjcf import SimConfig, build_mujoco_model
    from tvdcm_ocp.robot.state_map import pinocchio_to_mujoco
    from tvdcm_ocp.robot.talos import load_talos

    robot = load_talos()
    model = build_mujoco_model(robot, Terrain(), SimConfig(visual_meshes=False))
    data = mujoco.MjData(model)
    data.qpos[:], _ = pinocchio_to_mujoco(robot.q_standing, np.zeros(model.nv))
    mujoco.mj_forward(model, data)
    times = []
    for _ in range(n_steps):
        t = time.perf_counter()
        mujoco.mj_step(model, data)
        times.append(time.perf_counter() - t)
    return float(np.median(times) * 1e3)


def qp_call_paths(n: int = 300) -> dict:
    """The dense standing QP through the zero-copy buffer vs CasADi's ordinary call."""
    import casadi as ca

    from tvdcm_ocp.control.wbc.controller import WbcCommand, WbcConfig, WholeBodyController
    from tvdcm_ocp.robot.talos import load_talos

    robot = load_talos()
    wbc = WholeBodyController(robot, WbcConfig(backend="daqp"), assembly="numpy")
    wbc.update(robot.q_standing, np.zeros(robot.model.nv))
    H, g, A, lba, uba = wbc.build(WbcCommand(np.zeros(3)))
    buf = [wbc.qp.solve(H, g, A, lba, uba).solve_time for _ in range(n)]
    solver = ca.conic("plain", "daqp", {"h": ca.Sparsity.dense(*H.shape), "a": ca.Sparsity.dense(*A.shape)},
                      {"error_on_fail": False})
    plain = []
    for _ in range(n):
        t = time.perf_counter()
        solver(h=H, g=g, a=A, lba=lba, uba=uba)
        plain.append(time.perf_counter() - t)
    return {"buffer_ms": float(np.median(buf) * 1e3), "plain_call_ms": float(np.median(plain) * 1e3),
            "n_variables": int(H.shape[0]), "n_constraints": int(A.shape[0])}


# -- summary --------------------------------------------------------------------------------------
def summarize(name: str, runs: list[dict], duration: float) -> dict:
    stages = {}
    for key in STAGES:
        if all(key in r["stages"] for r in runs):
            stages[key] = np.concatenate([np.asarray(r["stages"][key]) for r in runs]) * 1e3
    out = {"what": VARIANTS[name]["what"], "rounds": len(runs), "ticks": int(len(stages["time_tick"])),
           "median_ms": {STAGE_NAMES[k]: float(np.median(v)) for k, v in stages.items()},
           "p90_ms": {STAGE_NAMES[k]: float(np.percentile(v, 90)) for k, v in stages.items()}}
    if "time_state" not in stages:
        out["note"] = ("this tree logs no state-read or reference stage; its full tick stops at the solver's "
                       "torques, before they are written to MuJoCo")
    rtf = [r["sim_time"] / r["loop_wall_s"] for r in runs]
    rtf_cpu = [r["sim_time"] / r["loop_cpu_s"] for r in runs]
    out["real_time_factor"] = {"median": float(np.median(rtf)), "min": float(min(rtf)), "max": float(max(rtf))}
    out["real_time_factor_cpu"] = {"median": float(np.median(rtf_cpu)), "min": float(min(rtf_cpu)),
                                   "max": float(max(rtf_cpu))}
    out["physics_ms_per_step"] = float(np.median([r["physics_ms_per_step"] for r in runs]))
    out["blas_threads_in_loop"] = runs[0]["blas_threads_in_loop"]
    out["behaviour"] = runs[0]["behaviour"]
    out["behaviour_same_every_round"] = all(r["behaviour"] == runs[0]["behaviour"] for r in runs)
    if "mpc_ms" in runs[0]:
        out["mpc_ms"] = float(np.median([r["mpc_ms"] for r in runs]))
    if "phase" in runs[0]:  # the walk's ticks by gait phase: the final stand is the balance loop's task
        phase = np.concatenate([np.asarray(r["phase"]) for r in runs])
        out["median_ms_by_phase"] = {
            name: {"ticks": int((phase == code).sum()),
                   **{STAGE_NAMES[k]: float(np.median(v[phase == code])) for k, v in stages.items()}}
            for code, name in WALK_PHASES.items() if (phase == code).any()}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--baseline", default=BASELINE, help="commit whose control tick is the baseline")
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "bench" / "control.json")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--backend", default="daqp", help=argparse.SUPPRESS)
    ap.add_argument("--blas", default="1", help=argparse.SUPPRESS)
    ap.add_argument("--tree", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--scenario", default="balance", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args)
        return 0
    sys.path.insert(0, str(ROOT))
    import casadi as ca
    import mujoco

    from tvdcm_ocp.experiments.io import write_json

    load_start = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"baseline": baseline_tree(args.baseline, Path(tmp))} if "baseline" in args.variants else {}
        collected: dict[str, list[dict]] = {v: [] for v in args.variants}
        for r in range(args.rounds):
            order = args.variants[r % len(args.variants):] + args.variants[:r % len(args.variants)]
            for name in order:
                res = run_worker(name, args.duration, trees)
                collected[name].append(res)
                tick = np.asarray(res["stages"]["time_tick"]) * 1e3
                print(f"round {r + 1}/{args.rounds} {name:22s} full tick {np.median(tick):.3f} ms "
                      f"(p90 {np.percentile(tick, 90):.3f}); RTF {res['sim_time'] / res['loop_wall_s']:.2f} "
                      f"(CPU {res['sim_time'] / res['loop_cpu_s']:.2f})", flush=True)
        if "baseline" in collected:
            where = collected["baseline"][0]["module"]
            assert where.startswith(tmp), f"the baseline imported {where}, not the archived tree"
    load_end = os.getloadavg()
    print("in-process baselines: physics only, QP call paths ...", flush=True)
    phys = physics_only()
    paths = qp_call_paths()
    variants = {name: summarize(name, runs, args.duration) for name, runs in collected.items()}
    best = variants.get("compiled")
    out = {
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "cpu_count": os.cpu_count(), "mujoco": mujoco.__version__, "casadi": ca.__version__},
        "load_average_1_5_15min": {"start": list(load_start), "end": list(load_end)},
        "noise": ("2 cores shared with other processes: variants interleaved in rounds; medians and 90th "
                  "percentiles over all ticks; wall-clock RTF drops when the loop waits for a core, the CPU RTF "
                  "does not"),
        "scenario": f"stand, 0.2 m/s push at 1 s, {args.duration} s, physics 1 kHz, control 500 Hz",
        "full_tick": "from reading MuJoCo's state to writing the torques into it: state read, Pinocchio terms, "
                     "contact forces, reference, DCM law, QP assembly and solve, torques",
        "baseline_commit": args.baseline,
        "targets": TARGETS,
    }
    if best is not None:
        out["meets_targets"] = {
            "full_tick_ms_median": best["median_ms"]["full_tick"] <= TARGETS["full_tick_ms_median"],
            "real_time_factor": best["real_time_factor"]["median"] >= TARGETS["real_time_factor"],
            "real_time_factor_cpu": best["real_time_factor_cpu"]["median"] >= TARGETS["real_time_factor"]}
        if "walking" in variants:
            walk = variants["walking"]
            ratio = walk["median_ms"]["full_tick"] / best["median_ms"]["full_tick"]
            out["walking_over_balance_tick"] = {
                "full_tick": ratio, "p90": walk["p90_ms"]["full_tick"] / best["p90_ms"]["full_tick"],
                "by_stage": {k: walk["median_ms"][k] / best["median_ms"][k] for k in walk["median_ms"]
                             if k in best["median_ms"] and best["median_ms"][k] > 0},
                "every_tick_mpc_ms_median": walk.get("mpc_ms"),
                "final_stand_full_tick": (walk["median_ms_by_phase"]["final_stand"]["full_tick"]
                                          / best["median_ms"]["full_tick"]
                                          if "final_stand" in walk.get("median_ms_by_phase", {}) else None)}
            out["meets_targets"]["walking_over_balance_tick"] = ratio <= TARGETS["walking_over_balance_tick"]
        if "baseline" in variants:
            base = variants["baseline"]
            out["full_tick_speedup_vs_baseline"] = base["median_ms"]["full_tick"] / best["median_ms"]["full_tick"]
            out["behaviour_vs_baseline"] = {
                k: {"compiled": best["behaviour"][k], "baseline": base["behaviour"][k],
                    "difference": (best["behaviour"][k] - base["behaviour"][k])
                    if isinstance(best["behaviour"][k], float) else None} for k in BEHAVIOUR}
    out["variants"] = variants
    out["baseline_physics_only_ms_per_step"] = phys
    out["baseline_qp_call_paths"] = paths
    write_json(args.out, out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
