"""Every committed ``results/**/metrics.json`` has the keys its runner writes today, checked without
simulating: simulation runners (walk, balance) against the keys they declare and check before every
write (``METRIC_KEYS``); planning runners (seconds, no simulation) by running them into a temporary
folder and comparing the nested key sets. Every committed sweep likewise: ``summary.json`` has the
keys the sweep runner declares (``SUMMARY_KEYS``) and today's expansion of its config (axes, cases);
``table.json`` has today's case ids, the fixed columns, the axes and the metric columns the config
names, each a key its runner declares (a nested one held by some finished case); a sweep of every
metric of a planning runner reruns its first case (seconds) and compares the columns."""

from __future__ import annotations

import csv
import io
import json
import subprocess
from pathlib import Path

import pytest
import yaml

from tvdcm_ocp.errors import TvdcmError
from tvdcm_ocp.experiments import balance, walk
from tvdcm_ocp.experiments import sweep as sweep_runner
from tvdcm_ocp.experiments.cli import main
from tvdcm_ocp.experiments.registry import RunOptions
from tvdcm_ocp.experiments.result_keys import MetricKeys
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.experiments.sweep_axes import expand
from tvdcm_ocp.experiments.sweep_engine import CaseTask, execute_case
from tvdcm_ocp.experiments.sweep_summary import FIXED_COLUMNS, case_row, label

ROOT = Path(__file__).resolve().parents[1]
DECLARED = {"walk": walk.METRIC_KEYS, "balance": balance.METRIC_KEYS}
RERUN = ("plan", "mpc_fig3", "mpc_omega_nlp")  # no simulation: rerun in seconds
RERUN_CASE = ("plan", "mpc_fig3", "mpc_omega_nlp", "mpc_push")  # a sweep case of these: seconds
RETURNED = {"walk": walk.RETURNED_KEYS}  # what a runner returns, also in a sweep's table (case.json)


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


# --- sweeps: summary.json and table.json of every committed sweep, against today's code -------------

def _committed_sweeps() -> list[Path]:
    out = subprocess.run(["git", "ls-files", "results"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    folders = {ROOT / Path(line).parent for line in out.splitlines() if line.endswith("/summary.json")}
    return sorted(f for f in folders if yaml.safe_load((f / "config.yaml").read_text()).get("kind") == "sweep")


SWEEPS = _committed_sweeps()


def _expanded(folder: Path):
    """(base kind, today's cases of the committed config, its summary.columns or None)."""
    data = yaml.safe_load((folder / "config.yaml").read_text())
    config = Section(data, "")
    base = sweep_runner._base_config(config, RunOptions(config_dir=ROOT / "configs"))
    columns = (data.get("summary") or {}).get("columns")
    return base.get("kind", "plan"), expand(base, config.section("sweep", required=True)), columns


def _metric_columns(row: dict, axes: list[str]) -> list[str]:
    return [k for k in row if k not in FIXED_COLUMNS and k not in axes]


def test_there_are_committed_sweeps_of_walks_balance_and_plans():
    kinds = {_expanded(f)[0] for f in SWEEPS}
    assert {"walk", "balance", "mpc_push"} <= kinds


@pytest.mark.parametrize("folder", SWEEPS, ids=lambda f: f.name)
def test_a_committed_sweep_summary_has_the_keys_and_cases_todays_sweep_writes(folder):
    kind, cases, _ = _expanded(folder)
    summary = json.loads((folder / "summary.json").read_text())
    assert tuple(summary) == sweep_runner.SUMMARY_KEYS, f"{folder.name}: regenerate it (scripts/regenerate_results.py)"
    assert summary["kind"] == kind
    assert summary["axes"] == [p for p, _ in cases[0].values]
    assert summary["cases"] == len(cases) == summary["finished"] + summary["failed"] + summary["not_run"]


@pytest.mark.parametrize("folder", SWEEPS, ids=lambda f: f.name)
def test_a_committed_sweep_table_has_todays_cases_and_columns(folder):
    kind, cases, columns = _expanded(folder)
    rows = json.loads((folder / "table.json").read_text())
    axes = [p for p, _ in cases[0].values]
    assert [r["case_id"] for r in rows] == [c.case_id for c in cases], "the cases of today's expansion"
    for row, case in zip(rows, cases):
        assert list(row)[:len(FIXED_COLUMNS) + len(axes)] == [*FIXED_COLUMNS, *axes]
        assert [row[p] for p in axes] == [label(v) for _, v in case.values]
    header = next(csv.reader(io.StringIO((folder / "table.csv").read_text())))
    assert header == list(dict.fromkeys(k for r in rows for k in r)), "table.csv and table.json disagree"
    if columns is not None:  # the config names them: each row has exactly those
        named = [f"metrics.{c}" if c in (*FIXED_COLUMNS, *axes) else c for c in columns]
        assert all(_metric_columns(r, axes) == named for r in rows)
    if kind in DECLARED:  # each column is a key today's runner writes (nested: some case has it)
        declared = set(DECLARED[kind].always) | set(DECLARED[kind].sometimes) | set(RETURNED.get(kind, ()))
        metrics = _metric_columns(rows[0], axes)
        assert [c for c in metrics if c.split(".")[0] not in declared] == [], f"{folder.name}: stale columns"
        done = [r for r in rows if r["status"] == "done"]
        assert [c for c in metrics if "." in c and all(r.get(c) in (None, "") for r in done)] == [], \
            f"{folder.name}: a nested column no finished case has"


@pytest.mark.parametrize("folder", [f for f in SWEEPS if _expanded(f)[2] is None and _expanded(f)[0] in RERUN_CASE],
                         ids=lambda f: f.name)
def test_a_committed_sweep_of_every_metric_has_the_columns_a_rerun_case_writes(folder, tmp_path):
    """No summary.columns: the table has every scalar a case writes; one case (a plan, seconds) rerun."""
    kind, cases, _ = _expanded(folder)
    rows = json.loads((folder / "table.json").read_text())
    case = cases[0]
    outcome = execute_case(CaseTask(case.case_id, kind, case.config))
    assert outcome.ok, outcome.error
    folder_out = tmp_path / "cases" / case.case_id
    folder_out.mkdir(parents=True)
    for rel, data in outcome.files.items():
        (folder_out / rel).write_bytes(data)
    (folder_out / "case.json").write_text(json.dumps({"returned": outcome.returned}))
    fresh = case_row(case, tmp_path / "cases", None, None)
    axes = [p for p, _ in case.values]
    assert set(_metric_columns(fresh, axes)) == set(_metric_columns(rows[0], axes)), \
        f"{folder.name}: regenerate it (scripts/regenerate_results.py)"
