"""Regenerate every committed result with today's code: one command for all of ``results/``.

Each committed folder ``results/<name>/`` is rewritten by the shipped config whose ``name:`` is
``<name>`` (``tvdcm run configs/<file>``, configs/robots/ included, with MUJOCO_GL=egl for frames and videos unless set), each
committed ``results/bench/<bench>.json`` by ``scripts/bench_<bench>.py``. Runs go one after another
(the machine's cores go to the sweeps' workers and the benchmarks' own processes); a sweep's cached
``cases/`` are deleted first, since a case id hashes its config and not the code. A failure is
reported and the rest still run; the exit status is 1 if any failed.

Usage:
  python scripts/regenerate_results.py                 # everything (CPU-heavy: about an hour on 2 cores)
  python scripts/regenerate_results.py --list          # what would run, in order, with its command
  python scripts/regenerate_results.py --only fig6_cinder_blocks walk_flat --workers 1
  python scripts/regenerate_results.py --no-bench --results /tmp/r   # configs only, into another root
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Job:
    name: str  # results/<name>/ or bench/<bench>.json
    command: tuple[str, ...]
    sweep: bool = False


def committed(root: Path = ROOT) -> list[str]:
    """The paths under results/ that git tracks (relative to results/)."""
    out = subprocess.run(["git", "ls-files", "results"], cwd=root, capture_output=True, text=True, check=True).stdout
    return [line[len("results/"):] for line in out.splitlines() if line.count("/") >= 2]


def config_names(root: Path = ROOT) -> dict[str, Path]:
    """{results folder name: config file} of the shipped configs."""
    names = {}
    for path in sorted((root / "configs").rglob("*.yaml")):  # configs/robots/ too
        data = yaml.safe_load(path.read_text()) or {}
        names[str(data.get("name", path.stem))] = path
    return names


def jobs(results: Path, workers: int | None, bench: bool = True, root: Path = ROOT) -> tuple[list[Job], list[str]]:
    """(the jobs regenerating every committed result, committed folders or files nothing regenerates)."""
    tracked = committed(root)
    folders = sorted({p.split("/")[0] for p in tracked} - {"bench"})
    configs = config_names(root)
    out, orphans = [], []
    for name in folders:
        config = configs.get(name)
        if config is None:
            orphans.append(f"results/{name}/")
            continue
        sweep = (yaml.safe_load(config.read_text()) or {}).get("kind") == "sweep"
        command = [sys.executable, "-m", "tvdcm_ocp.experiments.cli", "run", str(config.relative_to(root)),
                   "--results", str(results), "--quiet"]
        if sweep and workers is not None:
            command += ["--workers", str(workers)] if workers > 1 else ["--serial"]
        out.append(Job(name, tuple(command), sweep))
    if bench:
        for bench_file in sorted({p for p in tracked if p.startswith("bench/") and p.endswith(".json")}):
            stem = Path(bench_file).stem
            script = root / "scripts" / f"bench_{stem}.py"
            if script.is_file():
                out.append(Job(bench_file, (sys.executable, str(script.relative_to(root)))))
            else:
                orphans.append(f"results/{bench_file}")
    return out, orphans


def run(job: Job, results: Path) -> tuple[bool, float, str]:
    if job.sweep:
        shutil.rmtree(results / job.name / "cases", ignore_errors=True)  # cached cases hash the config, not the code
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    start = time.perf_counter()
    proc = subprocess.run(job.command, cwd=ROOT, env=env, capture_output=True, text=True)
    tail = (proc.stderr.strip().splitlines() or [""])[-1]
    return proc.returncode == 0, time.perf_counter() - start, tail


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="+", metavar="NAME", help="results folder names (or bench/<name>.json) to redo")
    ap.add_argument("--results", type=Path, default=ROOT / "results", help="results root (default: results/)")
    ap.add_argument("--workers", type=int, help="sweeps: Dask workers (1: in this process; default: one per core)")
    ap.add_argument("--no-bench", action="store_true", help="skip the benchmark scripts")
    ap.add_argument("--list", action="store_true", help="print the jobs and exit")
    args = ap.parse_args(argv)
    results = args.results.resolve()
    bench = not args.no_bench and results == (ROOT / "results").resolve()  # benchmarks write into results/bench/
    todo, orphans = jobs(results, args.workers, bench)
    if args.only:
        unknown = sorted(set(args.only) - {j.name for j in todo})
        if unknown:
            print(f"regenerate_results: error: --only: nothing regenerates {', '.join(unknown)}", file=sys.stderr)
            return 2
        todo = [j for j in todo if j.name in args.only]
    for orphan in orphans:
        print(f"warning: {orphan} is committed but no config or benchmark script writes it", file=sys.stderr)
    if args.list:
        for job in todo:
            print(f"{job.name:28s} {' '.join(Path(c).name if i == 0 else c for i, c in enumerate(job.command))}")
        return 0
    failed = []
    for k, job in enumerate(todo, 1):
        print(f"[{k}/{len(todo)}] {job.name} ...", end=" ", flush=True)
        ok, wall, tail = run(job, results)
        print(f"{'done' if ok else 'FAILED'} in {wall:.0f} s" + ("" if ok else f": {tail}"), flush=True)
        if not ok:
            failed.append(job.name)
    print(f"{len(todo) - len(failed)}/{len(todo)} regenerated" + (f"; failed: {', '.join(failed)}" if failed else "")
          + "; review with git status / git diff results/")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
