"""What step adjustment costs in the control tick, measured in closed loop: writes
results/bench/step_adjustment.json.

The walk of configs/walk_push_recovery.yaml (a 0.6 m/s forward push mid-swing, flat ground) runs
with step adjustment, then the same walk without it. Per control tick: the walking controller's
share (the adjuster's prediction on every single-support tick; on the ticks where footholds
change, the QP search and the re-plan through the compiled planner) and the whole tick (state
read, Pinocchio terms, reference, DCM law, QP, torques), medians and 90th percentiles. The
baseline is the same tick of the walk without adjustment, in the same run.

    OPENBLAS_NUM_THREADS=1 python scripts/bench_step_adjustment.py
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from tvdcm_ocp._atomic import atomic_write
from tvdcm_ocp.control.walking import controller as walking_controller
from tvdcm_ocp.experiments.config_file import load_yaml
from tvdcm_ocp.experiments.walk import parse
from tvdcm_ocp.sim.walk_metrics import walk_metrics
from tvdcm_ocp.sim.walking import simulate_walk

ROOT = Path(__file__).resolve().parents[1]


def stats(values_ms) -> dict:
    v = np.asarray(values_ms, dtype=float)
    if not v.size:
        return {"n": 0}
    return {"n": int(v.size), "median_ms": float(np.median(v)), "p90_ms": float(np.percentile(v, 90)),
            "max_ms": float(v.max())}


def timed_walk(setup):
    """The walk, with the wall time of every call of the controller's adjustment step [s]."""
    calls = []
    original = walking_controller.WalkingController._adjust

    def wrapped(self, t, m, tau):
        start = time.perf_counter()
        original(self, t, m, tau)
        calls.append((t, time.perf_counter() - start))

    walking_controller.WalkingController._adjust = wrapped
    try:
        result = simulate_walk(setup)
    finally:
        walking_controller.WalkingController._adjust = original
    return result, calls


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs/walk_push_recovery.yaml"))
    ap.add_argument("--out", default=str(ROOT / "results/bench/step_adjustment.json"))
    args = ap.parse_args()
    setup, variants, _ = parse(load_yaml(Path(args.config)))
    plain = dict(variants)["no_adjustment"]
    result, calls = timed_walk(setup)
    baseline, _ = timed_walk(plain)
    ctrl = result.controller
    adjusted = [a for a in ctrl.adjustments if a.status == "adjusted"]
    adjusted_times = {a.time for a in adjusted}
    log, base_log = result.loop.log, baseline.loop.log
    tick = log["time_tick"] * 1e3
    ticks_at = {round(t, 9): i for i, t in enumerate(log["t"])}
    adjusted_ticks = [tick[ticks_at[round(t, 9)]] for t in adjusted_times if round(t, 9) in ticks_at]
    metrics = walk_metrics(setup, result)
    out = {
        "machine": {"platform": platform.platform(), "python": platform.python_version()},
        "scenario": "configs/walk_push_recovery.yaml: 0.6 m/s forward push mid-swing, flat ground, MPC every tick",
        "completed": {"with_adjustment": metrics["completed"],
                      "without_adjustment": walk_metrics(plain, baseline)["completed"]},
        "adjustments": len(adjusted), "qps_solved": int(sum(a.candidates for a in adjusted)),
        "target_extra_ms": 0.5,
        "prediction_only_ms": stats([dt * 1e3 for t, dt in calls if t not in adjusted_times]),
        "adjusted_tick_extra_ms": stats([a.solve_time * 1e3 for a in adjusted]),
        "adjusted_tick_split_ms": {"qp_search": stats([a.qp_time * 1e3 for a in adjusted]),
                                   "replan": stats([a.replan_time * 1e3 for a in adjusted])},
        "whole_tick_ms": {"with_adjustment": stats(tick), "on_adjusted_ticks": stats(adjusted_ticks),
                          "without_adjustment": stats(base_log["time_tick"] * 1e3)},
        "note": "tick = the loop's controller time per control tick (state read to torques); "
                "the machine has 2 cores shared with other jobs",
    }
    atomic_write(Path(args.out), lambda p: p.write_text(json.dumps(out, indent=2) + "\n"), ".json")
    print(json.dumps({k: out[k] for k in ("completed", "adjustments", "prediction_only_ms", "adjusted_tick_extra_ms",
                                          "adjusted_tick_split_ms")}, indent=1))


if __name__ == "__main__":
    main()
