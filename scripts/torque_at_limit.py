"""Which joints sit at their torque limit before a walk ends: for each walk (a results folder with
log.npz, or a sweep's folder with cases/*/log.npz), the share of control ticks in the last WINDOW
seconds at which |tau_j| >= SHARE_OF_LIMIT * tau_max_j, per joint; for a sweep, how many of its
falls have each joint at its limit for more than MIN_SHARE of that window, and the largest step up
(foothold above the stance sole it leaves from, the one it fell on included) each walk met.

  PYTHONPATH=. python scripts/torque_at_limit.py results/romeo_blocks results/romeo_random_blocks --robot romeo

log.npz is not committed: run the config first (tvdcm run configs/robots/romeo_blocks.yaml).
"""

from __future__ import annotations

import argparse
import collections
import json
from pathlib import Path

import numpy as np
import yaml

from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.experiments.walk_config import walk_setup
from tvdcm_ocp.robot.model import load_robot
from tvdcm_ocp.robot.named import named_robot


def at_limit_share(t: np.ndarray, tau: np.ndarray, limit: np.ndarray, window: float = 1.0,
                   share_of_limit: float = 0.99) -> np.ndarray:
    """(nu,) share of the ticks with t >= t[-1] - window at which |tau| >= share_of_limit * limit.
    t (n,) [s], tau (n, nu) [N m], limit (nu,) [N m]."""
    last = t >= t[-1] - window
    return (np.abs(tau[last]) >= share_of_limit * limit).mean(axis=0)


def step_ups(footsteps) -> list[float]:
    """Rise of each footstep's foothold above the stance sole it leaves from [m] (a drop is negative)."""
    feet = {"left": footsteps.initial_left.z, "right": footsteps.initial_right.z}
    rises = []
    for step in footsteps.steps:
        rises.append(step.pose.z - feet[step.side.other.value])
        feet[step.side.value] = step.pose.z
    return rises


def _planned_footsteps(config: dict):
    return walk_setup(Section(config, "")).footsteps


def walk(folder: Path, names, limit, window, min_share, config: dict) -> dict:
    """Outcome, the largest step up before the walk ended (the one it fell on included) and the joints
    at their limit for more than ``min_share`` of the last ``window`` seconds."""
    log = np.load(folder / "log.npz")
    m = json.loads((folder / "metrics.json").read_text())
    rises = step_ups(_planned_footsteps(config))
    met = rises[:min(len(rises), m["footholds_reached"] + 1)]
    share = at_limit_share(log["t"], log["tau"], limit, window)
    at = {names[j]: round(float(share[j]), 3) for j in np.argsort(-share) if share[j] > min_share}
    return {"completed": m["completed"], "fell": m["fell"], "fall_time": m.get("fall_time"),
            "step_up_m": round(max(met, default=0.0), 4), "at_limit": at}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("folders", type=Path, nargs="+")
    p.add_argument("--robot", default="romeo")
    p.add_argument("--window", type=float, default=1.0, help="last seconds of each walk [s]")
    p.add_argument("--min-share", type=float, default=0.1, help="share of the window that counts as 'at the limit'")
    a = p.parse_args(argv)
    robot = load_robot(named_robot(a.robot))
    names, limit = robot.joint_names, robot.effort_limit
    for folder in a.folders:
        cases = sorted(folder.glob("cases/*/log.npz"))
        if not cases:
            # a variant's folder (e.g. no_adjustment/) has no config.yaml: its parent's footsteps
            config_file = next(f / "config.yaml" for f in (folder, folder.parent) if (f / "config.yaml").is_file())
            config = yaml.safe_load(config_file.read_text())
            print(folder.name, json.dumps(walk(folder, names, limit, a.window, a.min_share, config)))
            continue
        rows = [walk(c.parent, names, limit, a.window, a.min_share,
                     json.loads((c.parent / "case.json").read_text())["config"]) for c in cases]
        falls = [r for r in rows if r["fell"]]
        joints = collections.Counter(j for r in falls for j in r["at_limit"])
        done = [r["step_up_m"] for r in rows if r["completed"]]
        print(f"{folder.name}: {len(rows)} walks, {sum(r['completed'] for r in rows)} completed, {len(falls)} fell")
        print(f"  falls with a joint at its limit for > {a.min_share:.0%} of the last {a.window:g} s: "
              f"{sum(bool(r['at_limit']) for r in falls)}; by joint: {dict(joints.most_common())}")
        knees = sum(any("knee" in j.lower() for j in r["at_limit"]) for r in falls)
        print(f"  of which a knee: {knees}")
        print(f"  largest step up met: completed walks {max(done, default=0.0):.3f} m; "
              f"falls: median {np.median([r['step_up_m'] for r in falls]) if falls else 0.0:.3f} m, "
              f"min {min((r['step_up_m'] for r in falls), default=0.0):.3f} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
