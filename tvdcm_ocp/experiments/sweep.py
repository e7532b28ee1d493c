"""Runner ``kind: sweep``: one experiment config run over grid, zipped and random axes, on Dask.

Config::

    name: push_sweep
    kind: sweep
    base: push_base.yaml          # a config path (relative to this file) or an inline mapping
    sweep:
      grid: {pushes[0].delta_velocity[0]: [0.1, 0.2, 0.3]}
      zip: {a.b: [1, 2], c: [3, 4]}                 # walked together
      random: {n: 100, seed: 7, axes: {terrain.friction: {uniform: [0.4, 1.0]}}}
      workers: 2                  # LocalCluster processes (default: one per core; --workers)
      scheduler: tcp://host:8786  # an existing cluster instead (--scheduler)
      retries: 1                  # runs of a case that raised or whose worker died
      case_outputs: [figures, log]  # also each case's figures and log.npz (default: metrics only)
    summary:
      columns: [survived, dcm_error_max_m]          # metrics in the table (default: every scalar)
      plots:
        - {type: map, x: <axis>, y: <axis>, value: survived, facet: <axis>}
        - {type: line, x: <axis>, y: <metric>, hue: <axis>}
        - {type: rate, group: <axis>, value: survived}

Writes ``cases/<case-id>/`` (each case's own outputs plus ``case.json``), ``table.csv`` and
``table.json`` (one row per case: id, status, axis values, metrics), ``summary.json`` (counts,
failures with their errors), ``timing.json`` (wall times, engine) and the summary figures.
Rerunning skips every case finished by the same code (``case.json`` records the digest of the
toolbox's sources, :func:`code_digest`); failed cases, and cases another code finished, are run again.
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from tvdcm_ocp.errors import ConfigError, TvdcmError
from tvdcm_ocp.experiments.registry import EXPERIMENTS, RunOptions, read_header
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.experiments.scheduler import check_workers, parse_scheduler
from tvdcm_ocp.experiments.sweep_axes import Case, expand
from tvdcm_ocp.experiments.sweep_engine import (CASE_OUTPUTS, CaseOutcome, CaseTask, EngineConfig, SweepRun,
                                                clean_staging, run_dask, run_serial)
from tvdcm_ocp.experiments.sweep_summary import PlotSpec, case_row, plot_specs, write_summary
from tvdcm_ocp.experiments.sweep_validation import validate_cases

WRITES_IN_PLACE = True  # finished cases are kept and skipped on rerun: never stage the whole folder
_HEADER = ("name", "kind", "description")
MAX_RETRIES = 10
# the keys of summary.json, and the columns of table.json before the axes and metrics (case_row):
# tests/test_results_keys.py checks every committed sweep against them without running a case
SUMMARY_KEYS = ("kind", "cases", "finished", "failed", "not_run", "axes", "failures")


class SweepInterrupted(TvdcmError):
    """Ctrl-C during a sweep: the finished cases are kept; rerun to resume."""

    def __init__(self, done: int, total: int):
        self.done, self.total = done, total
        super().__init__(f"interrupted with {done} of {total} cases finished (kept); rerun to resume")


@dataclass(frozen=True)
class SweepSpec:
    kind: str  # experiment kind of the base config
    cases: tuple[Case, ...]
    engine: EngineConfig
    case_outputs: tuple[str, ...]  # beside each case's metrics (sweep_engine.CASE_OUTPUTS)
    columns: tuple[str, ...] | None
    plots: tuple[PlotSpec, ...]


def _base_config(config: Section, options: RunOptions) -> dict:
    raw = config.raw("base")
    if isinstance(raw, dict):
        return dict(raw)
    if not isinstance(raw, str):
        raise ConfigError("base", f"must be a config path or a mapping, got {type(raw).__name__}")
    from tvdcm_ocp.experiments.config_file import load_yaml

    path = Path(raw)
    if not path.is_absolute():
        path = (options.config_dir or Path(".")) / path
    try:
        return load_yaml(path).data
    except ConfigError as exc:
        raise ConfigError("base", f"{exc}") from None


def parse(config: Section, options: RunOptions = RunOptions()) -> SweepSpec:
    """Read the sweep and expand and validate every case before anything runs. Raises ConfigError."""
    read_header(config, "sweep")
    base = _base_config(config, options)
    kind = base.get("kind", "plan")
    if kind == "sweep":
        raise ConfigError("base.kind", "a sweep cannot sweep another sweep")
    if kind not in EXPERIMENTS:
        raise ConfigError("base.kind", f"unknown experiment kind {kind!r}; known: {', '.join(sorted(EXPERIMENTS))}")
    sec = config.section("sweep", required=True)
    cases = expand(base, sec)
    scheduler = sec.raw("scheduler", None)
    parse_scheduler(scheduler, "sweep.scheduler")
    parse_scheduler(options.scheduler, "--scheduler")
    scheduler = options.scheduler or scheduler
    workers = check_workers(sec.raw("workers", None), "sweep.workers", scheduler)
    retries = sec.integer("retries", 1, minimum=0)
    if retries > MAX_RETRIES:
        raise ConfigError("sweep.retries", f"must be <= {MAX_RETRIES}, got {retries}")
    outputs = _case_outputs(sec.raw("case_outputs", []))
    sec.done()
    workers = check_workers(options.workers, "--workers", scheduler) or workers
    engine = EngineConfig(serial=options.serial, workers=workers, scheduler=scheduler, retries=retries)
    summary = config.section("summary")
    columns = summary.raw("columns", None)
    if columns is not None and (not isinstance(columns, list) or not all(isinstance(c, str) for c in columns)):
        raise ConfigError("summary.columns", "must be a list of metric names")
    axes = [p for p, _ in cases[0].values]
    plots = plot_specs(summary.sections("plots", []), axes)
    summary.done()
    config.done()
    validate_cases(kind, cases, options.quiet)
    return SweepSpec(kind, tuple(cases), engine, outputs, tuple(columns) if columns else None, tuple(plots))


def _case_outputs(raw) -> tuple[str, ...]:
    if not isinstance(raw, list) or not all(isinstance(v, str) for v in raw):
        raise ConfigError("sweep.case_outputs", f"must be a list drawn from {list(CASE_OUTPUTS)}, got {raw!r}")
    bad = [v for v in raw if v not in CASE_OUTPUTS]
    if bad:
        raise ConfigError("sweep.case_outputs", f"unknown output {bad[0]!r}; choose from {list(CASE_OUTPUTS)} "
                                                "(each case writes its metrics in any case)")
    return tuple(dict.fromkeys(raw))


def _progress(total: int, quiet: bool):
    from tqdm import tqdm

    return tqdm(total=total, unit="case", disable=quiet or not sys.stderr.isatty(), file=sys.stderr,
                dynamic_ncols=True, smoothing=0.1)


def code_digest(root: Path | None = None) -> str:
    """SHA-256 (16 hex digits) of the toolbox's sources under ``root`` (default: the installed
    package): its Python and C files, by relative path. A case id names the case's config, not the
    code that ran it, so a rerun after an edit would otherwise keep results the new code never made."""
    root = Path(root) if root is not None else Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.suffix in (".py", ".c", ".h") and p.is_file()):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(b"\x00")
        h.update(path.read_bytes())
        h.update(b"\x00\x01")
    return h.hexdigest()[:16]


def _finished_by(case_file: Path, code: str) -> bool:
    """Whether ``case_file`` records a case finished by this ``code`` (another code's is rerun)."""
    try:
        return json.loads(case_file.read_text()).get("code") == code
    except (OSError, ValueError, AttributeError):
        return False


def run(config: Section, out_dir: Path, options: RunOptions) -> dict:
    from tvdcm_ocp.experiments.io import write_json

    spec = parse(config, options)
    out_dir = Path(out_dir)
    cases_dir = out_dir / "cases"
    clean_staging(cases_dir)
    code = code_digest()
    done_before = {c.case_id for c in spec.cases if _finished_by(cases_dir / c.case_id / "case.json", code)}
    todo = [c for c in spec.cases if c.case_id not in done_before]
    by_id = {c.case_id: c for c in spec.cases}
    failures: dict[str, dict] = {}
    walls: list[float] = []
    bar = _progress(len(todo), options.quiet)
    bar.set_postfix_str(f"skipped {len(done_before)} finished")

    def on_outcome(outcome: CaseOutcome, attempts: int) -> None:
        case = by_id[outcome.case_id]
        if outcome.ok:
            walls.append(outcome.wall_s)
            failures.pop(case.case_id, None)
        else:
            failures[case.case_id] = {"index": case.index, "values": dict(case.values), "error": outcome.error,
                                      "attempts": attempts, "traceback": outcome.detail}
            if not options.quiet:
                bar.write(f"  case {case.index} ({case.case_id}) failed after {attempts} attempt(s): {outcome.error}")
        bar.update(1)
        bar.set_postfix_str(f"failed {len(failures)}")

    def record(outcome: CaseOutcome, attempts: int) -> dict[str, bytes]:
        case = by_id[outcome.case_id]
        data = {"case_id": case.case_id, "index": case.index, "kind": spec.kind, "values": dict(case.values),
                "returned": outcome.returned, "attempts": attempts, "wall_s": outcome.wall_s,
                "worker": outcome.worker, "config": case.config, "code": code}
        return {"case.json": (json.dumps(data, indent=2, default=str) + "\n").encode()}

    sweep_run = SweepRun(cases_dir, spec.engine.retries, on_outcome, record)
    tasks = [CaseTask(c.case_id, spec.kind, c.config, spec.case_outputs) for c in todo]
    start = time.perf_counter()
    interrupted = False
    try:
        if spec.engine.serial:
            info = run_serial(tasks, sweep_run)
        else:
            info = run_dask(tasks, sweep_run, spec.engine)
    except KeyboardInterrupt:
        interrupted, info = True, {"engine": "interrupted"}
    finally:
        bar.close()
    wall = time.perf_counter() - start
    rows = [case_row(c, cases_dir, failures.get(c.case_id), spec.columns) for c in spec.cases]
    finished = sum(r["status"] == "done" for r in rows)
    summary = {"kind": spec.kind, "cases": len(rows), "finished": finished, "failed": len(failures),
               "not_run": len(rows) - finished - len(failures),
               "axes": [p for p, _ in spec.cases[0].values],
               "failures": {cid: {k: v for k, v in f.items() if k != "traceback"} for cid, f in failures.items()}}
    if tuple(summary) != SUMMARY_KEYS:  # a key added here without the declaration fails the first sweep test
        raise TvdcmError(f"summary.json keys {list(summary)} differ from SUMMARY_KEYS; update the declaration")
    write_summary(out_dir, rows, summary, spec.plots, config.data.get("description", ""))
    write_json(out_dir / "failures.json", failures)
    write_json(out_dir / "timing.json", {
        **info, "wall_s": wall, "cases_run": len(walls), "cases_skipped": len(done_before),
        "case_wall_s_sum": sum(walls), "retried": sum(n > 1 for n in sweep_run.attempts.values()),
        "attempts": sum(sweep_run.attempts.values())})
    if interrupted:
        raise SweepInterrupted(finished, len(rows))
    return {"cases": len(rows), "finished": finished, "failed": len(failures), "skipped": len(done_before),
            "ran": len(walls), "wall_s": round(wall, 2)}
