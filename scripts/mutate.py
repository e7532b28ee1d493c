"""Mutation pass: apply plausible one-line bugs to a copy of the tree, one at a time, run the test
files that cover each, and record which survive (results/mutation.json).

    nice -n 10 python scripts/mutate.py                # every mutant, fast tier of the covering files
    python scripts/mutate.py --list                    # the mutants, nothing run
    python scripts/mutate.py --only gait-lift-off-at-tick swing-apex-floor

Each mutant names its file, a piece of one line that must occur exactly once there, its
replacement and the test files that cover it. A mutant whose line is no longer in the file is
reported as ``stale`` (the code moved on), not run. The copy lives in a temporary folder: the
working tree is never touched, and pytest run from the copy imports the copy's package (the
pytest config puts "." first on sys.path). Killed = the tests fail (or error, or time out);
survived = they pass. The JSON is rewritten after every mutant, atomically.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PKG = "tvdcm_ocp"


@dataclass(frozen=True)
class Mutant:
    id: str
    file: str  # relative to tvdcm_ocp/
    old: str  # occurs exactly once in the file
    new: str
    tests: tuple[str, ...]  # test files (tests/...) that cover the line
    kind: str  # off-by-one, sign, swapped, boundary, index, dropped term, wrong constant


GAIT = ("test_walking_gait.py", "test_truth_gait_swing.py")
SWING = ("test_walking_swing.py", "test_truth_gait_swing.py", "test_step_adjustment.py")
METRICS = ("test_truth_walk_metrics.py",)
CAPTURE = ("test_capture.py", "test_truth_capture.py")
STEP = ("test_step_adjustment.py", "test_walking_touchdown.py", "test_truth_step_decision.py",
        "test_truth_walking_controller.py")
CTRL = ("test_walking_replan.py", "test_truth_walking_controller.py")
SWEEP = ("test_sweep_axes.py", "test_truth_config_and_start.py")
CONFIG = ("test_config_validation.py", "test_bad_input.py", "test_truth_config_and_start.py")
START = ("test_truth_config_and_start.py", "test_walking_config.py")

M = Mutant
MUTANTS: tuple[Mutant, ...] = (
    # -- gait (control/walking/gait.py)
    M("gait-lift-off-tolerance-dropped", "control/walking/gait.py", "self.planned_duration() - 1e-9:",
      "self.planned_duration() + 1e-9:", GAIT, "boundary"),
    M("gait-lift-off-at-tick", "control/walking/gait.py", "self.phase_start += self.planned_duration()",
      "self.phase_start = t", GAIT, "off-by-one"),
    M("gait-proximity-strict", "control/walking/gait.py", "step.pose.position)) <= p.touchdown_distance",
      "step.pose.position)) < p.touchdown_distance", GAIT, "boundary"),
    M("gait-proximity-horizontal-only", "control/walking/gait.py",
      "np.asarray(sole_position[i]) - step.pose.position", "np.asarray(sole_position[i])[:2] - step.pose.position[:2]",
      GAIT, "dropped term"),
    M("gait-force-strict", "control/walking/gait.py", "float(normal_force[i]) >= p.touchdown_force",
      "float(normal_force[i]) > p.touchdown_force", GAIT, "boundary"),
    M("gait-swing-foot-index", "control/walking/gait.py", "i = 0 if step.side is Side.LEFT else 1",
      "i = 1 if step.side is Side.LEFT else 0", GAIT, "index"),
    M("gait-early-fraction-strict", "control/walking/gait.py", "elapsed >= p.early_fraction * planned",
      "elapsed > p.early_fraction * planned", GAIT, "boundary"),
    M("gait-forced-strict", "control/walking/gait.py", "elif elapsed >= planned + p.max_late:",
      "elif elapsed > planned + p.max_late:", GAIT, "boundary"),
    M("gait-plan-clock-not-held", "control/walking/gait.py", "return min(self.phase_time(t), self.planned_duration())",
      "return self.phase_time(t)", GAIT, "dropped term"),
    M("gait-landed-is-planned", "control/walking/gait.py",
      "self.landed[i] = FootPose(*np.asarray(sole_position[i], dtype=float), float(sole_yaw[i]))",
      "self.landed[i] = step.pose", GAIT, "wrong value"),
    # -- swing (control/walking/swing.py)
    M("swing-fractions-swapped", "control/walking/swing.py",
      "t_up, t_dn = p.rise_fraction * T, p.descent_fraction * T",
      "t_up, t_dn = p.descent_fraction * T, p.rise_fraction * T", SWING, "swapped"),
    M("swing-hold-ends-at-rise", "control/walking/swing.py", "if t <= T - t_dn:", "if t <= T - t_up:", SWING,
      "swapped"),
    M("swing-apex-floor-dropped", "control/walking/swing.py",
      "return max(self.start.z, self.target.z, self.floor) + self.params.clearance",
      "return max(self.start.z, self.target.z) + self.params.clearance", SWING, "dropped term"),
    M("swing-retarget-floor-dropped", "control/walking/swing.py", "top = max(target.z, self.floor) + p.clearance",
      "top = target.z + p.clearance", SWING, "dropped term"),
    M("swing-retarget-descent-share", "control/walking/swing.py", "min(p.descent_fraction * T, 0.6 * rest)",
      "min(p.descent_fraction * T, 0.4 * rest)", SWING, "wrong constant"),
    M("swing-retarget-apex-branch", "control/walking/swing.py", "if t_d - t0 >= 0.04:", "if t_d - t0 <= 0.04:",
      SWING, "sign"),
    M("swing-retarget-transfer-max", "control/walking/swing.py", "t_h = T - min(p.transfer_delay * T, 0.25 * rest)",
      "t_h = T - max(p.transfer_delay * T, 0.25 * rest)", SWING, "swapped"),
    M("swing-peak-speed-fraction", "control/walking/swing.py",
      "(self.apex - self.target.z) / (p.descent_fraction * T))",
      "(self.apex - self.target.z) / (p.rise_fraction * T))", SWING, "swapped"),
    M("swing-transfer-delay-unscaled", "control/walking/swing.py", "ta = p.transfer_delay * T",
      "ta = p.transfer_delay", SWING, "dropped term"),
    M("swing-swept-sole-centre-sign", "control/walking/swing.py", "local[:, 0] += 0.5 * (sole.toe - sole.heel)",
      "local[:, 0] -= 0.5 * (sole.toe - sole.heel)", SWING, "sign"),
    # -- walk metrics (sim/walk_metrics.py)
    M("metrics-horizontal-includes-z", "sim/walk_metrics.py", "horiz = np.linalg.norm(err[:, :2], axis=1)",
      "horiz = np.linalg.norm(err[:, :3], axis=1)", METRICS, "index"),
    M("metrics-completed-ignores-fall", "sim/walk_metrics.py",
      "completed = not loop.fell and len(reached) == n_steps", "completed = len(reached) == n_steps",
      METRICS, "dropped term"),
    M("metrics-reached-threshold", "sim/walk_metrics.py", 'd["error"] <= 0.02 and', 'd["error"] <= 0.2 and',
      METRICS, "wrong constant"),
    M("metrics-reached-forced", "sim/walk_metrics.py", 'and d["timing"] != "forced"]', "]", METRICS,
      "dropped term"),
    M("metrics-slip-includes-z", "sim/walk_metrics.py", "drift = np.linalg.norm(feet[keep, i, :2] - feet[keep[0], i, :2]",
      "drift = np.linalg.norm(feet[keep, i, :3] - feet[keep[0], i, :3]", METRICS, "index"),
    M("metrics-slip-no-settle", "sim/walk_metrics.py", "k0 = int(np.searchsorted(t, t[a] + settle))",
      "k0 = int(np.searchsorted(t, t[a]))", METRICS, "dropped term"),
    M("metrics-slip-other-foot-load", "sim/walk_metrics.py", "keep = np.flatnonzero(fz[k0:b, i] >= loaded * weight)",
      "keep = np.flatnonzero(fz[k0:b, 1 - i] >= loaded * weight)", METRICS, "index"),
    M("metrics-vrp-lambda-sign", "sim/walk_metrics.py", 'lam = log["ref_omega"] ** 2 - log["ref_omega_dot"]',
      'lam = log["ref_omega"] ** 2 + log["ref_omega_dot"]', METRICS, "sign"),
    # -- capture (planning/capture.py)
    M("capture-rate-sign", "planning/capture.py", "return np.asarray(omega) - np.asarray(omega_dot) / np.asarray(omega)",
      "return np.asarray(omega) + np.asarray(omega_dot) / np.asarray(omega)", CAPTURE, "sign"),
    M("capture-transition-rectangle", "planning/capture.py",
      "return math.exp(float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(grid))))",
      "return math.exp(float(np.sum(v[:-1] * np.diff(grid))))", CAPTURE, "dropped term"),
    M("capture-rate-integral-slope", "planning/capture.py", "+ 0.5 * self._slope[k] * h * h",
      "+ self._slope[k] * h * h", CAPTURE, "wrong constant"),
    M("capture-gain", "planning/capture.py", "gain = phi / (phi - 1.0)", "gain = phi", CAPTURE, "dropped term"),
    M("capture-heel-is-toe", "planning/capture.py", "low = (min(share * (-heel - u), 0.0)",
      "low = (min(share * (-toe - u), 0.0)", CAPTURE, "swapped"),
    M("capture-foot-frame-sign", "planning/capture.py", "u, v = c * dx + s * dy, -s * dx + c * dy",
      "u, v = c * dx + s * dy, s * dx + c * dy", CAPTURE, "sign"),
    M("capture-rotate-back-sign", "planning/capture.py", "phi * ey - (phi - 1.0) * (s * u + c * v)",
      "phi * ey - (phi - 1.0) * (s * u - c * v)", CAPTURE, "sign"),
    # -- step adjustment (control/walking/step_adjustment.py)
    M("step-across-outer-side", "control/walking/step_adjustment.py", "outer = 1.0 if swing is Side.RIGHT else -1.0",
      "outer = -1.0 if swing is Side.RIGHT else 1.0", STEP, "sign"),
    M("step-across-lateral-sign", "control/walking/step_adjustment.py",
      "lateral = -math.sin(stance.yaw) * offset[0] + math.cos(stance.yaw) * offset[1]",
      "lateral = math.sin(stance.yaw) * offset[0] + math.cos(stance.yaw) * offset[1]", STEP, "sign"),
    M("step-durations-current-dropped", "control/walking/touchdown.py",
      "shortest = max(params.min_swing, min(current, elapsed + params.min_remaining))",
      "shortest = max(params.min_swing, elapsed + params.min_remaining)", STEP, "dropped term"),
    M("step-predict-dcm-times-omega", "control/walking/touchdown.py",
      "q.com[1] + q.com_velocity[1] / q.omega)", "q.com[1] + q.com_velocity[1] * q.omega)", STEP, "wrong operator"),
    M("step-predict-touchdown-without-ds", "control/walking/touchdown.py",
      "touchdown = q.ds + q.ss_now", "touchdown = q.ss_now", STEP, "dropped term"),
    # -- walking controller (control/walking/controller.py)
    M("ctrl-dcm-velocity-omega-dot-dropped", "control/walking/replanner.py",
      "return xi, (omega - omega_dot / omega) * (xi - m.vrp_command)", "return xi, omega * (xi - m.vrp_command)",
      CTRL, "dropped term"),
    M("ctrl-unload-wrong-foot", "control/walking/controller.py",
      "leaving = 0 if footsteps.steps[gait.step].side is Side.LEFT else 1",
      "leaving = 1 if footsteps.steps[gait.step].side is Side.LEFT else 0", CTRL, "swapped"),
    M("ctrl-load-wrong-step", "control/walking/controller.py",
      "landed = 0 if footsteps.steps[gait.step - 1].side is Side.LEFT else 1",
      "landed = 0 if footsteps.steps[gait.step].side is Side.LEFT else 1", CTRL, "off-by-one"),
    M("ctrl-load-ramp-whole-ds", "control/walking/controller.py", "ramp = self.load_fraction * ds",
      "ramp = ds", CTRL, "dropped term"),
    M("ctrl-unload-ramp-inverted", "control/walking/controller.py",
      "self.full_load * (1.0 - min_jerk(phase_t / ds)[0])", "self.full_load * min_jerk(phase_t / ds)[0]", CTRL,
      "sign"),
    M("ctrl-trigger-on-error", "control/walking/adjusting.py",
      "if self._adjusting != j and math.hypot(*now) <= p.trigger:",
      "if self._adjusting != j and math.hypot(*prediction.error) <= p.trigger:", CTRL, "wrong value"),
    # -- footstep update (control/walking/footstep_update.py)
    M("update-sideways-sign", "control/walking/footstep_update.py", "side = -sn * lateral[0] + c * lateral[1]",
      "side = sn * lateral[0] + c * lateral[1]", STEP, "sign"),
    M("update-along-sign", "control/walking/footstep_update.py", "along = c * d[0] + sn * d[1]",
      "along = c * d[0] - sn * d[1]", STEP, "sign"),
    M("update-lateral-not-mean", "control/walking/footstep_update.py",
      "lateral = (sum(float(d[0]) for d in shift.values()) / len(shift),",
      "lateral = (sum(float(d[0]) for d in shift.values()),", STEP, "dropped term"),
    # -- sweeps (experiments/sweep_axes.py)
    M("sweep-id-key-order", "experiments/sweep_axes.py", "json.dumps(config, sort_keys=True,",
      "json.dumps(config, sort_keys=False,", SWEEP, "dropped term"),
    M("sweep-id-of-values", "experiments/sweep_axes.py", "cases.append(Case(case_id(config), index",
      "cases.append(Case(case_id(dict(values)), index", SWEEP, "wrong value"),
    M("sweep-index-bound", "experiments/sweep_axes.py", "if key >= len(node):", "if key > len(node):", SWEEP,
      "off-by-one"),
    # -- config size (experiments/config_file.py)
    M("config-read-limit", "experiments/config_file.py", "raw = f.read(MAX_BYTES + 1)", "raw = f.read(MAX_BYTES)",
      CONFIG, "off-by-one"),
    M("config-file-limit-inclusive", "experiments/config_file.py", "if len(raw) > MAX_BYTES:",
      "if len(raw) >= MAX_BYTES:", CONFIG, "boundary"),
    M("config-text-limit-inclusive", "experiments/config_file.py", "if len(text) > MAX_BYTES:",
      "if len(text) >= MAX_BYTES:", CONFIG, "boundary"),
    # -- a second batch, written after the first pass (boundaries of validation, clamps, counts)
    M("swing-late-descent-acceleration", "control/walking/swing.py", "return z_target - depth, -v * w, -v * dw / ramp",
      "return z_target - depth, -v * w, -v * dw * ramp", SWING, "wrong operator"),
    M("swing-fraction-lower-bound-strict", "control/walking/swing.py", "if not 0.05 <= v <= 0.5:",
      "if not 0.05 < v <= 0.5:", SWING, "boundary"),
    M("swing-transfer-delay-bound-inclusive", "control/walking/swing.py",
      "if not 0.0 <= self.transfer_delay < min(self.rise_fraction, self.descent_fraction):",
      "if not 0.0 <= self.transfer_delay <= min(self.rise_fraction, self.descent_fraction):", SWING, "boundary"),
    M("gait-early-fraction-zero-allowed", "control/walking/gait.py", "if not 0.0 < self.early_fraction < 1.0:",
      "if not 0.0 <= self.early_fraction < 1.0:", GAIT, "boundary"),
    M("gait-stop-one-late", "control/walking/gait.py", "if self.step >= len(self.footsteps.steps):",
      "if self.step > len(self.footsteps.steps):", GAIT, "off-by-one"),
    M("step-hull-unclamped", "control/walking/step_adjustment.py",
      "u = min(max(((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey), 0.0), 1.0)",
      "u = ((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey)", STEP, "dropped term"),
    M("metrics-ticks-over-inclusive", "sim/walk_metrics.py", '"ticks_over_5mm": int(np.sum(v > 0.005))}',
      '"ticks_over_5mm": int(np.sum(v >= 0.005))}', METRICS, "boundary"),
    M("ctrl-touchdown-sample-floor", "control/walking/adjusting.py",
      "k = min(int(round((self.replanner.preview.steps[0].ds_duration + tick.ss_now) / plan.dt)), plan.n - 1)",
      "k = min(int((self.replanner.preview.steps[0].ds_duration + tick.ss_now) / plan.dt), plan.n - 1)",
      CTRL, "off-by-one"),
    # -- a third batch, written after the second pass (not aimed at by a test when written)
    M("metrics-cop-ahead-axes-swapped", "sim/walk_metrics.py",
      "ahead * np.stack([np.cos(yaw), np.sin(yaw)], axis=-1)", "ahead * np.stack([np.sin(yaw), np.cos(yaw)], axis=-1)",
      METRICS, "swapped"),
    M("polygon-segment-unclamped", "planning/support_polygon.py",
      'u = np.clip(np.einsum("ksi,ksi->ks", ap, ab) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)',
      'u = np.einsum("ksi,ksi->ks", ap, ab) / np.where(length2 > 0, length2, 1.0)',
      METRICS + ("test_support_polygon.py",), "dropped term"),
    M("config-nodes-inclusive", "experiments/config_file.py", "if nodes > MAX_NODES:", "if nodes >= MAX_NODES:",
      CONFIG, "boundary"),
    M("config-depth-inclusive", "experiments/config_file.py", "if depth > MAX_DEPTH:", "if depth >= MAX_DEPTH:",
      CONFIG, "boundary"),
    M("sweep-seed-offset", "experiments/sweep_axes.py", "rng = np.random.default_rng(seed)",
      "rng = np.random.default_rng(seed + 1)", SWEEP, "off-by-one"),
    M("sweep-integers-exclusive", "experiments/sweep_axes.py", "endpoint=True", "endpoint=False", SWEEP,
      "boundary"),
    M("gait-stance-swapped", "control/walking/gait.py", "return (side is not Side.LEFT, side is not Side.RIGHT)",
      "return (side is not Side.RIGHT, side is not Side.LEFT)", GAIT, "swapped"),
    M("gait-double-support-from-plan", "control/walking/gait.py", "        self.phase_start = t\n        if self.step",
      "        self.phase_start += step.ss_duration\n        if self.step", GAIT, "wrong value"),
    M("touchdown-no-interpolation", "control/walking/touchdown.py", "w = min(max(t / dt - i, 0.0), 1.0)", "w = 0.0",
      STEP, "dropped term"),
    # -- start pose (sim/walking.py)
    M("start-height-dropped", "sim/walking.py", "if d > tolerance or abs(planned.z - height) > 1e-9:",
      "if d > tolerance:", START, "dropped term"),
    M("start-distance-x-only", "sim/walking.py", "d = math.hypot(planned.x - actual.x, planned.y - actual.y)",
      "d = abs(planned.x - actual.x)", START, "dropped term"),
)


def _copy_tree(dest: Path) -> None:
    ignore = shutil.ignore_patterns(".git", "__pycache__", ".pytest_cache", ".venv*", "*.egg-info", "build")
    shutil.copytree(ROOT, dest, ignore=ignore, dirs_exist_ok=True)


def _write_json(path: Path, data: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, indent=1) + "\n")
    os.replace(tmp, path)


def _run(tree: Path, m: Mutant, timeout: float, fast: bool) -> tuple[str, float, str]:
    target = tree / PKG / m.file
    original = target.read_text()
    if original.count(m.old) != 1:
        return "stale", 0.0, f"the line occurs {original.count(m.old)} times in {m.file}"
    target.write_text(original.replace(m.old, m.new))
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *(["-m", "not slow"] if fast else []),
           *[f"tests/{t}" for t in m.tests]]
    start = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=tree, capture_output=True, text=True, timeout=timeout)
        code, out = proc.returncode, proc.stdout
    except subprocess.TimeoutExpired:
        code, out = -1, "timeout"
    finally:
        target.write_text(original)
    wall = time.perf_counter() - start
    lines = [ln for ln in out.splitlines() if ln.startswith(("FAILED", "ERROR"))] or out.splitlines()[-1:]
    if code == 0:
        return "survived", wall, ""
    if code == 5:
        return "no tests", wall, "no test collected"
    return ("killed" if code in (1, -1) else "error"), wall, (lines[0] if lines else "")[:300]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="*", help="mutant ids to run (default: all)")
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--timeout", type=float, default=600.0, help="per mutant [s]; a timeout counts as killed")
    ap.add_argument("--all-tiers", action="store_true", help="run the slow tests of the covering files too")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "mutation.json")
    args = ap.parse_args(argv)
    mutants = [m for m in MUTANTS if not args.only or m.id in args.only]
    if args.only and len(mutants) != len(set(args.only)):
        unknown = sorted(set(args.only) - {m.id for m in MUTANTS})
        ap.error(f"unknown mutant ids: {', '.join(unknown)}")
    if args.list:
        for m in mutants:
            print(f"{m.id:42s} {m.file}: {m.old.strip()!r} -> {m.new.strip()!r}")
        return 0
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    dirty = bool(subprocess.run(["git", "status", "--porcelain", "--", PKG, "tests"], cwd=ROOT, capture_output=True,
                                text=True).stdout.strip())
    records = []
    summary = {"command": "nice -n 10 python scripts/mutate.py" + (" --all-tiers" if args.all_tiers else ""),
               "commit": commit + ("+dirty" if dirty else ""), "tier": "all" if args.all_tiers else "not slow",
               "load_average_start": os.getloadavg(), "mutants": records}
    with tempfile.TemporaryDirectory(prefix="tvdcm-mutate-") as tmp:
        tree = Path(tmp) / "tree"
        _copy_tree(tree)
        # the unmutated tree must pass the covering files, else no mutant's result means anything
        files = sorted({t for m in mutants for t in m.tests})
        base = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                               *([] if args.all_tiers else ["-m", "not slow"]), *[f"tests/{t}" for t in files]],
                              cwd=tree, capture_output=True, text=True)
        if base.returncode != 0:
            print(base.stdout[-3000:], file=sys.stderr)
            print("the unmutated tree fails its covering tests: fix that first", file=sys.stderr)
            return 1
        for n, m in enumerate(mutants, 1):
            outcome, wall, detail = _run(tree, m, args.timeout, not args.all_tiers)
            records.append({"id": m.id, "kind": m.kind, "file": f"{PKG}/{m.file}", "old": m.old.strip(),
                            "new": m.new.strip(), "tests": list(m.tests), "outcome": outcome,
                            "seconds": round(wall, 1), "detail": detail})
            run = [r for r in records if r["outcome"] in ("killed", "survived", "error")]
            survived = [r["id"] for r in run if r["outcome"] == "survived"]
            summary.update(run=len(run), survived=len(survived), survivors=survived,
                           stale=[r["id"] for r in records if r["outcome"] == "stale"],
                           survival_rate=round(len(survived) / len(run), 4) if run else None,
                           load_average_end=os.getloadavg())
            _write_json(args.out, summary)
            print(f"[{n}/{len(mutants)}] {outcome:8s} {wall:6.1f} s  {m.id}", flush=True)
    print(f"{summary.get('survived', 0)} of {summary.get('run', 0)} mutants survived "
          f"({100 * (summary.get('survival_rate') or 0):.1f} %); written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
