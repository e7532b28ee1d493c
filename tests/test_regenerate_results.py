"""scripts/regenerate_results.py covers every committed result: each committed folder has the config
that writes it, each committed benchmark JSON its script; a planning result it regenerates into another
root equals the committed file byte for byte (the metrics are rounded to repeat)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "regenerate_results.py"


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], cwd=ROOT, capture_output=True, text=True, timeout=600)


def _tracked_folders() -> set[str]:
    out = subprocess.run(["git", "ls-files", "results"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return {line.split("/")[1] for line in out.splitlines() if line.count("/") >= 2}


def test_every_committed_folder_and_benchmark_has_a_job_and_nothing_is_orphaned():
    out = _run("--list")
    assert out.returncode == 0 and "is committed but no config or benchmark script writes it" not in out.stderr
    jobs = {line.split()[0]: line for line in out.stdout.splitlines()}
    for folder in _tracked_folders() - {"bench"}:
        assert folder in jobs and f"configs/" in jobs[folder], folder
    assert "bench/planner.json" in jobs and "scripts/bench_planner.py" in jobs["bench/planner.json"]
    sweeps = [j for j in jobs.values() if "walk_random_blocks" in j]
    assert sweeps and "--quiet" in sweeps[0]


def test_a_planning_result_regenerated_into_another_root_equals_the_committed_one(tmp_path):
    out = _run("--only", "fig4_stairs_turn", "--results", str(tmp_path))
    assert out.returncode == 0, out.stderr
    assert "1/1 regenerated" in out.stdout
    fresh = (tmp_path / "fig4_stairs_turn" / "metrics.json").read_bytes()
    assert fresh == (ROOT / "results" / "fig4_stairs_turn" / "metrics.json").read_bytes()
    assert not (tmp_path / "bench").exists()  # benchmarks write into results/bench/ only, never elsewhere


def test_an_unknown_name_is_refused_before_anything_runs(tmp_path):
    out = _run("--only", "no_such_result", "--results", str(tmp_path))
    assert out.returncode == 2 and "no_such_result" in out.stderr and list(tmp_path.iterdir()) == []
