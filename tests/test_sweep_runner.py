"""``kind: sweep``: cases run serially or on a Dask LocalCluster, resume, and record failures."""

import json
import os
from pathlib import Path

import pytest

from tvdcm_ocp.errors import ConfigError, SolverError
from tvdcm_ocp.experiments.cli import main
from tvdcm_ocp.experiments.registry import RunOptions
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.experiments.sweep import code_digest, run
from tvdcm_ocp.experiments.sweep_engine import CaseOutcome, SweepRun

# The omega/height NLP of a step down: fast, and with max_iter = 1 IPOPT fails at run time, which
# no validation can foresee: a real failing case.
BASE = {
    "kind": "mpc_omega_nlp",
    "footsteps": {"generator": {"type": "walk", "n_steps": 2, "stride": 0.25, "heights": [-0.3, -0.3],
                                "ss_duration": 0.4}},
    "planner": {"dt": 0.01, "com_height": 0.85, "mass": 90.0},
    "bounds": {"rho": 2.5, "beta": 2.0, "dz_min": 0.55, "dz_max": 1.2},
    "nlp": {"acceleration_weight": 1.0e-4, "jerk_weight": 1.0e-3},
}
COLUMNS = ["status", "omega_min", "solve_time_s"]


def sweep_config(values, **extra):
    return {"name": "s", "kind": "sweep", "base": BASE, "sweep": {"grid": {"nlp.max_iter": values}, **extra}}


def table(out: Path):
    return json.loads((out / "table.json").read_text())


def stable(rows):
    """The table without what legitimately differs between runs: wall times."""
    return [{k: v for k, v in r.items() if "time" not in k and not k.endswith("_ms")} for r in rows]


def test_a_failing_case_is_recorded_with_its_error_and_the_others_finish(tmp_path):
    out = tmp_path / "s"
    result = run(Section(sweep_config([1, 200, 300]), ""), out, RunOptions(serial=True, quiet=True))
    assert result == {**result, "cases": 3, "finished": 2, "failed": 1, "ran": 2}
    rows = table(out)
    assert [r["status"] for r in rows] == ["failed", "done", "done"]
    assert rows[0]["error"].startswith("SolverError: ipopt failed")
    summary = json.loads((out / "summary.json").read_text())
    failure = summary["failures"][rows[0]["case_id"]]
    assert failure["values"] == {"nlp.max_iter": 1} and failure["attempts"] == 1, "a TvdcmError is not retried"
    assert not (out / "cases" / rows[0]["case_id"]).exists(), "a failed case leaves no folder"
    case = json.loads((out / "cases" / rows[1]["case_id"] / "case.json").read_text())
    assert case["config"]["nlp"]["max_iter"] == 200 and case["values"] == {"nlp.max_iter": 200}
    assert (out / "cases" / rows[1]["case_id"] / "metrics.json").is_file()
    assert not list((out / "cases").glob(".staging-*"))


def test_a_rerun_skips_finished_cases_and_retries_failed_ones(tmp_path):
    out = tmp_path / "s"
    run(Section(sweep_config([200]), ""), out, RunOptions(serial=True, quiet=True))  # a partial run
    first = (out / "cases").iterdir().__next__()
    stamp = (first / "case.json").stat().st_mtime_ns
    result = run(Section(sweep_config([1, 200, 300]), ""), out, RunOptions(serial=True, quiet=True))
    assert (result["skipped"], result["ran"], result["failed"]) == (1, 1, 1)
    assert (first / "case.json").stat().st_mtime_ns == stamp, "the finished case was not recomputed"
    again = run(Section(sweep_config([1, 200, 300]), ""), out, RunOptions(serial=True, quiet=True))
    assert (again["skipped"], again["ran"], again["failed"]) == (2, 0, 1)
    timing = json.loads((out / "timing.json").read_text())
    assert timing["cases_skipped"] == 2 and timing["attempts"] == 1


def test_a_rerun_recomputes_a_case_that_other_code_finished(tmp_path):
    out = tmp_path / "s"
    run(Section(sweep_config([200, 300]), ""), out, RunOptions(serial=True, quiet=True))
    stale = sorted((out / "cases").iterdir())[0] / "case.json"
    data = json.loads(stale.read_text())
    assert data["code"] == code_digest()
    stale.write_text(json.dumps({**data, "code": "0" * 16}))  # as an older toolbox left it
    result = run(Section(sweep_config([200, 300]), ""), out, RunOptions(serial=True, quiet=True))
    assert (result["skipped"], result["ran"]) == (1, 1)
    assert json.loads(stale.read_text())["code"] == code_digest()


def test_the_code_digest_changes_with_any_source_file_and_only_with_them(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "sub" / "k.c").write_text("int k;\n")
    first = code_digest(pkg)
    (pkg / "notes.txt").write_text("not code")
    assert code_digest(pkg) == first
    (pkg / "sub" / "k.c").write_text("int k = 2;\n")
    changed = code_digest(pkg)
    assert changed != first
    (pkg / "sub" / "k.c").rename(pkg / "k.c")  # the same bytes elsewhere is other code too
    assert code_digest(pkg) not in (first, changed)


@pytest.mark.slow
def test_serial_and_dask_runs_give_the_same_table(tmp_path):
    config = sweep_config([1, 150, 200, 250])
    run(Section(config, ""), tmp_path / "serial", RunOptions(serial=True, quiet=True))
    run(Section(sweep_config([1, 150, 200, 250]), ""), tmp_path / "dask", RunOptions(workers=2, quiet=True))
    timing = json.loads((tmp_path / "dask" / "timing.json").read_text())
    assert timing["engine"] == "dask LocalCluster" and timing["workers"] == 2
    serial, dask = table(tmp_path / "serial"), table(tmp_path / "dask")
    assert [r["status"] for r in serial] == ["failed", "done", "done", "done"]
    assert stable(serial) == stable(dask)


def test_cases_are_validated_before_anything_runs(tmp_path):
    config = {"name": "s", "kind": "sweep", "base": BASE, "sweep": {"grid": {"bounds.rho": [2.5, -1.0]}}}
    with pytest.raises(ConfigError) as exc:
        run(Section(config, ""), tmp_path / "s", RunOptions(serial=True, quiet=True))
    assert "case 1 (bounds.rho=-1.0)" in exc.value.field and "rho" in exc.value.field
    assert not (tmp_path / "s").exists()
    bad_axis = {"name": "s", "kind": "sweep", "base": BASE, "sweep": {"grid": {"nlp[0]": [1]}}}
    with pytest.raises(ConfigError, match="no list here"):
        run(Section(bad_axis, ""), tmp_path / "s", RunOptions(serial=True, quiet=True))
    nested = {"name": "s", "kind": "sweep", "base": {**config, "base": BASE}, "sweep": {"grid": {"x": [1]}}}
    with pytest.raises(ConfigError, match="cannot sweep another sweep"):
        run(Section(nested, ""), tmp_path / "s", RunOptions(serial=True, quiet=True))


def test_an_unexpected_error_or_a_dead_worker_is_retried_once_then_reported(tmp_path):
    seen = []
    sweep_run = SweepRun(tmp_path, retries=1, on_outcome=lambda o, n: seen.append((o.case_id, o.ok, n)))
    crash = CaseOutcome("abc", False, error="KilledWorker: worker died", retryable=True)
    assert sweep_run.accept(crash) is True, "first crash: run it again"
    assert sweep_run.accept(crash) is False and seen == [("abc", False, 2)]
    deliberate = CaseOutcome("def", False, error=str(SolverError("ipopt", "infeasible")), retryable=False)
    assert sweep_run.accept(deliberate) is False and seen[-1] == ("def", False, 1)
    ok = CaseOutcome("ghi", True, files={"metrics.json": b"{}"})
    assert sweep_run.accept(ok) is False
    assert (tmp_path / "ghi" / "metrics.json").read_bytes() == b"{}"
    assert oct((tmp_path / "ghi" / "metrics.json").stat().st_mode & 0o777) == "0o644"


def test_the_cli_runs_a_sweep_from_a_config_file_with_a_relative_base(tmp_path):
    import yaml

    (tmp_path / "base.yaml").write_text(yaml.safe_dump(BASE))
    config = {"name": "cli_sweep", "kind": "sweep", "base": "base.yaml", "sweep": {"grid": {"nlp.max_iter": [200]}},
              "summary": {"columns": COLUMNS}}
    (tmp_path / "sweep.yaml").write_text(yaml.safe_dump(config))
    cwd = os.getcwd()
    os.chdir(tmp_path / "..")  # the base path is relative to the sweep file, not to the working directory
    try:
        code = main(["run", str(tmp_path / "sweep.yaml"), "--results", str(tmp_path / "results"), "--serial",
                     "--quiet"])
    finally:
        os.chdir(cwd)
    assert code == 0
    rows = table(tmp_path / "results" / "cli_sweep")
    assert list(rows[0])[:5] == ["case_id", "index", "status", "error", "nlp.max_iter"]
    assert rows[0]["status"] == "done" and rows[0]["metrics.status"] == "Solve_Succeeded"
