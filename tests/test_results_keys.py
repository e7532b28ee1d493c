"""Every committed ``results/**/metrics.json`` has the keys its runner writes today, checked without
simulating: simulation runners (walk, balance) against the keys they declare and check before every
write (``METRIC_KEYS``); planning runners (seconds, no simulation) by running them into a temporary
folder and comparing the nested key sets."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest
import yaml

from tvdcm_ocp.errors import TvdcmError
from tvdcm_ocp.experiments import balance, walk
from tvdcm_ocp.experiments.cli import main
from tvdcm_ocp.experiments.result_keys import MetricKeys

ROOT = Path(__file__).resolve().parents[1]
DECLARED = {"walk": walk.METRIC_KEYS, "balance": balance.METRIC_KEYS}
RERUN = ("plan", "mpc_fig3", "mpc_omega_nlp")  # no simulation: rerun in seconds


def _committed() -> list[Path]:
    out = subprocess.run(["git", "ls-files", "results"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return [ROOT / line for line in out.splitlines() if line.endswith("/metrics.json")]


def _kind(metrics: Path) -> str:
    folder = metrics.relative_to(ROOT / "results").parts[0]
    return yaml.safe_load((ROOT / "results" / folder / "config.yaml").read_text()).get("kind", "plan")


def _keys(data, prefix: str = "") -> set[str]:
    if not isinstance(data, dict):
        return set()
    return {f"{prefix}{k}" for k in data} | {x for k, v in data.items() for x in _keys(v, f"{prefix}{k}.")}


COMMITTED = _committed()


def test_there_are_committed_metrics_of_walks_balance_and_plans():
    kinds = {_kind(p) for p in COMMITTED}
    assert {"walk", "balance", "plan"} <= kinds


@pytest.mark.parametrize("path", [p for p in COMMITTED if _kind(p) in DECLARED],
                         ids=lambda p: str(p.relative_to(ROOT / "results")))
def test_committed_simulation_metrics_have_the_keys_the_runner_declares(path):
    keys = DECLARED[_kind(path)]
    metrics = json.loads(path.read_text())
    assert keys.missing(metrics) == [], f"{path}: regenerate it (scripts/regenerate_results.py)"
    assert keys.undeclared(metrics) == [], f"{path}: regenerate it (scripts/regenerate_results.py)"


@pytest.mark.parametrize("path", [p for p in COMMITTED if _kind(p) in RERUN],
                         ids=lambda p: str(p.relative_to(ROOT / "results")))
def test_committed_planning_metrics_have_the_keys_a_rerun_writes(path, tmp_path):
    folder = path.relative_to(ROOT / "results").parts[0]
    config = ROOT / "results" / folder / "config.yaml"
    assert main(["run", str(config), "--results", str(tmp_path), "--quiet", "--no-video"]) == 0
    fresh = json.loads((tmp_path / folder / path.relative_to(ROOT / "results" / folder)).read_text())
    committed = json.loads(path.read_text())
    assert _keys(fresh) - _keys(committed) == set(), "today's runner writes keys the committed file lacks"
    assert _keys(committed) - _keys(fresh) == set(), "the committed file has keys today's runner no longer writes"


def test_a_key_dropped_as_not_finite_counts_when_the_notes_name_it_and_nothing_else_passes():
    keys = MetricKeys("kind: test", always=("a", "b", "notes"), sometimes=("why",))
    assert keys.checked({"a": 1, "b": 2, "notes": []})
    assert keys.missing({"a": 1, "notes": ["b.max: not computed: no footstep landed"]}) == []
    assert keys.missing({"a": 1, "notes": ["bb: not computed"]}) == ["b"]
    assert keys.undeclared({"a": 1, "b": 2, "notes": [], "why": "fell", "c": 3}) == ["c"]
    with pytest.raises(TvdcmError, match=r"missing \['b'\], undeclared \['c'\]"):
        keys.checked({"a": 1, "c": 3, "notes": []})
