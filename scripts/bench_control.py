"""Benchmark of the balance control loop: tick time split, physics time, real-time factor (medians).

Runs the closed loop (stand with a 0.2 m/s push at 1 s, so the QP's active set changes) once per
QP backend, plus two baselines measured in the same run: MuJoCo physics alone (constant torques)
and the same QP called through CasADi's ordinary numpy -> DM interface instead of the zero-copy
buffer.  Writes results/bench/control.json.

    PYTHONPATH=$PWD python scripts/bench_control.py [--duration 3] [--backends daqp qpoases proxqp osqp]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import casadi as ca
import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tvdcm_ocp.control.wbc.controller import WbcCommand, WbcConfig, WholeBodyController  # noqa: E402
from tvdcm_ocp.experiments.balance import metrics_of, parse, simulate  # noqa: E402
from tvdcm_ocp.experiments.io import write_json  # noqa: E402
from tvdcm_ocp.experiments.schema import Section  # noqa: E402
from tvdcm_ocp.references.terrain import Terrain  # noqa: E402
from tvdcm_ocp.robot.mjcf import SimConfig, build_mujoco_model  # noqa: E402
from tvdcm_ocp.robot.talos import load_talos  # noqa: E402

TARGETS = {"control_tick_ms": 0.5, "physics_hz": 1000.0, "control_hz": 500.0, "real_time_factor": 1.0}


def closed_loop(backend: str, duration: float) -> dict:
    spec = parse(Section({"name": "bench", "kind": "balance", "duration": duration, "frames": False,
                          "sim": {"visual_meshes": False}, "wbc": {"backend": backend},
                          "pushes": [{"time": 1.0, "delta_velocity": [0.2, 0.0, 0.0]}]}, ""))
    result, _ = simulate(spec)
    m = metrics_of(spec, result)
    L = result.log
    control = L["time_terms"] + L["time_build"] + L["time_qp"]
    return {
        "survived": m["survived"],
        "median_ms": {"pinocchio_terms": m["tick_ms_median"]["time_terms"],
                      "qp_assembly": m["tick_ms_median"]["time_build"],
                      "qp_solve": m["tick_ms_median"]["time_qp"],
                      "control_tick": float(np.median(control) * 1e3),
                      "full_tick_incl_dcm_and_state": m["tick_ms_median"]["time_tick"]},
        "p95_control_tick_ms": float(np.percentile(control, 95) * 1e3),
        "physics_ms_per_step": m["physics_ms_per_step"],
        "real_time_factor": m["real_time_factor"],
        "physics_hz": m["physics_hz"], "control_hz": m["control_hz"],
        "qp_failures": m["qp_failures"], "fallbacks": m["fallbacks"],
    }


def physics_only(n_steps: int = 3000) -> float:
    """Median wall time of one mj_step [ms] with constant torques (baseline)."""
    robot = load_talos()
    model = build_mujoco_model(robot, Terrain(), SimConfig(visual_meshes=False))
    data = mujoco.MjData(model)
    from tvdcm_ocp.robot.state_map import pinocchio_to_mujoco

    data.qpos[:], _ = pinocchio_to_mujoco(robot.q_standing, np.zeros(model.nv))
    mujoco.mj_forward(model, data)
    times = []
    for _ in range(n_steps):
        t = time.perf_counter()
        mujoco.mj_step(model, data)
        times.append(time.perf_counter() - t)
    return float(np.median(times) * 1e3)


def qp_call_paths(n: int = 300) -> dict:
    """The same standing QP through the zero-copy buffer vs CasADi's ordinary call (baseline)."""
    robot = load_talos()
    wbc = WholeBodyController(robot, WbcConfig(backend="daqp"))
    wbc.update(robot.q_standing, np.zeros(robot.model.nv))
    H, g, A, lba, uba = wbc.build(WbcCommand(np.zeros(3)))
    buf = []
    for _ in range(n):
        buf.append(wbc.qp.solve(H, g, A, lba, uba).solve_time)
    solver = ca.conic("plain", "daqp", {"h": ca.Sparsity.dense(*H.shape), "a": ca.Sparsity.dense(*A.shape)},
                      {"error_on_fail": False})
    plain = []
    for _ in range(n):
        t = time.perf_counter()
        solver(h=H, g=g, a=A, lba=lba, uba=uba)
        plain.append(time.perf_counter() - t)
    return {"buffer_ms": float(np.median(buf) * 1e3), "plain_call_ms": float(np.median(plain) * 1e3),
            "n_variables": int(H.shape[0]), "n_constraints": int(A.shape[0])}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--backends", nargs="+", default=["daqp", "qpoases", "proxqp", "osqp"])
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "bench" / "control.json")
    args = ap.parse_args()
    print("baseline: physics only ...", flush=True)
    phys = physics_only()
    print(f"  mj_step median {phys:.4f} ms", flush=True)
    print("baseline: QP call paths ...", flush=True)
    paths = qp_call_paths()
    print(f"  buffer {paths['buffer_ms']:.3f} ms vs plain call {paths['plain_call_ms']:.3f} ms", flush=True)
    loops = {}
    for backend in args.backends:
        print(f"closed loop with {backend} ({args.duration} s) ...", flush=True)
        loops[backend] = closed_loop(backend, args.duration)
        r = loops[backend]
        print(f"  control tick {r['median_ms']['control_tick']:.3f} ms (terms {r['median_ms']['pinocchio_terms']:.3f}, "
              f"assembly {r['median_ms']['qp_assembly']:.3f}, solve {r['median_ms']['qp_solve']:.3f}); "
              f"RTF {r['real_time_factor']:.2f}", flush=True)
    best = loops.get("daqp") or next(iter(loops.values()))
    out = {
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "cpu_count": os.cpu_count(), "mujoco": mujoco.__version__, "casadi": ca.__version__},
        "scenario": f"stand, 0.2 m/s push at 1 s, {args.duration} s, physics 1 kHz, control 500 Hz",
        "targets": TARGETS,
        "default_backend": "daqp",
        "meets_targets": {
            "control_tick_ms": best["median_ms"]["control_tick"] <= TARGETS["control_tick_ms"],
            "physics_hz": best["physics_hz"] >= TARGETS["physics_hz"],
            "control_hz": best["control_hz"] >= TARGETS["control_hz"],
            "real_time_factor": best["real_time_factor"] >= TARGETS["real_time_factor"],
        },
        "baseline_physics_only_ms_per_step": phys,
        "baseline_qp_call_paths": paths,
        "closed_loop": loops,
    }
    write_json(args.out, out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
