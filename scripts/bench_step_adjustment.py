"""What step adjustment costs in the control tick, measured in closed loop: writes
results/bench/step_adjustment.json.

The walk of configs/walk_push_recovery.yaml (flat ground, the unconstrained MPC re-solved every
tick) with four pushes in single support, one walk each: 0.6 m/s forward at 50 % (the recovery
of the video) and 25 %, backward and inward at 50 %; then the same walks without adjustment, in
the same run. Every single-support tick of the walking controller's adjustment step is one of:

* prediction only: the touch-down DCM offset predicted, below the trigger;
* search: the step QP solved for every candidate step time, the footholds left as they are
  (the change is below ``min_change``, or no candidate is admissible); the foot sensitivity is
  computed again only where a re-plan changed omega(t);
* adjusted: the search, then the footholds and swing time changed, the preview re-planned by
  the compiled planner and installed, the swing retargeted.

Reported: the adjustment step's wall time per tick class (median, p90, max), the split of an
adjusting tick (QP search; re-plan), and the whole control tick (state read to torques) on those
ticks against the median tick of the walks without adjustment, and against the prediction-only
ticks around each of them in the same walk. "Extra" is what the adjustment step itself takes on
its tick. Apart, from a walk of its own: each adjusting tick's step replayed from its state with
the caches warm (``adjusted_hot_replay_ms``), what the step costs when the simulator's physics does
not run between two ticks.

    OPENBLAS_NUM_THREADS=1 python scripts/bench_step_adjustment.py
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from tvdcm_ocp._atomic import atomic_write
from tvdcm_ocp.control.walking.adjusting import StepAdjusting
from tvdcm_ocp.experiments.config_file import load_yaml
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.experiments.walk import parse
from tvdcm_ocp.sim.walk_metrics import walk_metrics
from tvdcm_ocp.sim.walking import simulate_walk

ROOT = Path(__file__).resolve().parents[1]
PUSHES = (("forward", 0.6, 0.5), ("forward", 0.6, 0.25), ("backward", 0.6, 0.5), ("inward", 0.6, 0.5))


def stats(values_ms) -> dict:
    v = np.asarray(values_ms, dtype=float)
    if not v.size:
        return {"n": 0}
    return {"n": int(v.size), "median_ms": round(float(np.median(v)), 4),
            "p90_ms": round(float(np.percentile(v, 90)), 4), "max_ms": round(float(v.max()), 4)}


def timed_walk(setup):
    """The walk, with (walk time, wall time [s], searched) of every call of the controller's
    adjustment step; searched: the step QP ran in it (the adjuster's search count moved)."""
    calls = []
    adjust = StepAdjusting.__call__

    def wrapped_adjust(self, *args):
        before = self.adjuster.searches
        start = time.perf_counter()
        out = adjust(self, *args)
        calls.append((args[0], time.perf_counter() - start, self.adjuster.searches > before))
        return out

    StepAdjusting.__call__ = wrapped_adjust
    try:
        result = simulate_walk(setup)
    finally:
        StepAdjusting.__call__ = adjust
    return result, calls


REPLAYS = 20  # hot replays of each adjusting tick


def hot_replays(setup) -> list[float]:
    """The walk again, each adjusting tick's adjustment step replayed REPLAYS times from the state
    it started in (the step adjustment's, the re-planner's and the log's attributes restored, the
    walk's footsteps and swing passed in again; then the state the first call left): the median wall
    time [ms] per adjusting tick with the caches warm. In the walk, the simulator's physics runs on
    the same core between two ticks and evicts them; a robot's control thread shares its core with
    no physics (but does with the whole-body QP, which these replays leave out), so the truth for a
    robot lies in between."""
    adjust = StepAdjusting.__call__
    hot: list[float] = []

    def snapshot(step):
        log = step.log
        return (dict(step.__dict__), dict(step.replanner.__dict__), dict(log.__dict__), list(log.adjustments),
                list(log.capture_log), set(log.refused_steps))

    def restore(step, saved):
        own, replanner, log, adjustments, capture_log, refused = saved
        step.__dict__.update(own)
        step.replanner.__dict__.update(replanner)
        step.log.__dict__.update(log)
        step.log.adjustments, step.log.capture_log, step.log.refused_steps = (list(adjustments), list(capture_log),
                                                                            set(refused))

    def replayed(self, *args):
        before, n = snapshot(self), len(self.log.adjustments)
        out = adjust(self, *args)
        if len(self.log.adjustments) > n and self.log.adjustments[-1].status == "adjusted":
            after, walls = snapshot(self), []
            for _ in range(REPLAYS):
                restore(self, before)
                start = time.perf_counter()
                adjust(self, *args)
                walls.append(time.perf_counter() - start)
            restore(self, after)
            hot.append(float(np.median(walls)) * 1e3)
        return out

    StepAdjusting.__call__ = replayed
    try:
        simulate_walk(setup)
    finally:
        StepAdjusting.__call__ = adjust
    return hot


NEIGHBOURS = 10


def neighbour_extra(times, ticks_ms, kinds: dict) -> dict[str, list[float]]:
    """Per search or adjusted tick, its whole tick [ms] minus the median of the prediction-only ticks
    within NEIGHBOURS ticks of it: what the adjustment adds to the tick, against ticks of the same
    walk in the same pushed state (not a quiet walk's)."""
    keys = [round(float(t), 9) for t in times]
    out = {"adjusted": [], "search": []}
    for i, key in enumerate(keys):
        kind = kinds.get(key)
        if kind not in out:
            continue
        around = [ticks_ms[j] for j in range(max(i - NEIGHBOURS, 0), min(i + NEIGHBOURS + 1, len(keys)))
                  if kinds.get(keys[j]) == "prediction_only"]
        if around:
            out[kind].append(float(ticks_ms[i] - np.median(around)))
    return out


def pushed(raw: Section, direction: str, speed: float, fraction: float) -> Section:
    data = copy.deepcopy(raw.data)
    data["pushes"] = [{"at": {"step": 1, "phase": "single", "fraction": fraction}, "direction": direction,
                       "speed": speed}]
    data.setdefault("video", {})["enabled"] = False
    return Section(data, "")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs/walk_push_recovery.yaml"))
    ap.add_argument("--out", default=str(ROOT / "results/bench/step_adjustment.json"))
    args = ap.parse_args()
    raw = load_yaml(Path(args.config))
    load_before = os.getloadavg()
    classes = {"prediction_only": [], "search": [], "adjusted": []}
    split = {"qp_search": [], "replan": []}
    whole = {"adjusted": [], "search": [], "without_adjustment": []}
    extra = {"adjusted": [], "search": []}  # whole tick minus the median of its prediction-only neighbours
    hot = []  # per adjusting tick: the median of its hot replays [ms]
    walks = []
    for direction, speed, fraction in PUSHES:
        setup, variants, _ = parse(pushed(raw, direction, speed, fraction))
        plain = dict(variants)["no_adjustment"]
        result, calls = timed_walk(setup)
        baseline, _ = timed_walk(plain)
        ctrl = result.controller
        adjusted = [a for a in ctrl.adjustments if a.status == "adjusted"]
        adjusted_at = {round(a.time, 9) for a in adjusted}
        tick = dict(zip((round(t, 9) for t in result.loop.log["t"]), result.loop.log["time_tick"] * 1e3))
        kinds = {}
        for t, wall, searched in calls:
            kind = "adjusted" if round(t, 9) in adjusted_at else "search" if searched else "prediction_only"
            classes[kind].append(wall * 1e3)
            kinds[round(t, 9)] = kind
            if kind != "prediction_only" and round(t, 9) in tick:
                whole[kind].append(tick[round(t, 9)])
        for kind, values in neighbour_extra(result.loop.log["t"], result.loop.log["time_tick"] * 1e3, kinds).items():
            extra[kind] += values
        hot += hot_replays(setup)  # a walk of its own: the replays would add to the timed walk's ticks
        split["qp_search"] += [a.qp_time * 1e3 for a in adjusted]
        split["replan"] += [a.replan_time * 1e3 for a in adjusted]
        whole["without_adjustment"] += list(baseline.loop.log["time_tick"] * 1e3)
        walks.append({"push": {"direction": direction, "speed_m_s": speed, "single_support_fraction": fraction},
                      "completed": {"with_adjustment": walk_metrics(setup, result)["completed"],
                                    "without_adjustment": walk_metrics(plain, baseline)["completed"]},
                      "adjustments": len(adjusted)})
        print(walks[-1], flush=True)
    out = {
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "load_average_before": [round(v, 2) for v in load_before]},
        "scenario": f"{Path(args.config).name} with the pushes below: flat ground, unconstrained MPC every tick",
        "walks": walks,
        "target_extra_ms": 0.5,
        "adjustment_step_ms": {k: stats(v) for k, v in classes.items()},
        "adjusted_tick_split_ms": {k: stats(v) for k, v in split.items()},
        "adjusted_hot_replay_ms": dict(stats(hot), replays_per_tick=REPLAYS,
                                       note="the adjustment step of each adjusting tick replayed from its state, "
                                            "caches warm (no physics between): not the target's measure"),
        "whole_tick_ms": {"on_adjusted_ticks": stats(whole["adjusted"]), "on_search_ticks": stats(whole["search"]),
                          "without_adjustment": stats(whole["without_adjustment"])},
        "whole_tick_extra_over_neighbours_ms": {"on_adjusted_ticks": stats(extra["adjusted"]),
                                                "on_search_ticks": stats(extra["search"]),
                                                "neighbours": f"the prediction-only ticks within {NEIGHBOURS} ticks"},
        "note": "extra = the adjustment step's own wall time on its tick; tick = the loop's controller time per "
                "control tick (state read to torques); the whole tick's extra = that tick minus the median tick of "
                "the prediction-only ticks around it (the same walk, the same pushed state); 2 cores shared with "
                "other jobs: medians move by up to ~1.6x between runs",
    }
    atomic_write(Path(args.out), lambda p: p.write_text(json.dumps(out, indent=2) + "\n"), ".json")
    print(json.dumps({k: out[k] for k in ("adjustment_step_ms", "adjusted_tick_split_ms", "adjusted_hot_replay_ms",
                                          "whole_tick_ms",
                                          "whole_tick_extra_over_neighbours_ms")}, indent=1))


if __name__ == "__main__":
    main()
