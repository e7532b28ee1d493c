"""A sweep's cases write their metrics only: no figures or log.npz unless ``sweep.case_outputs`` asks,
and the table is the same either way; a bad output name is refused naming the field."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.walking_fixtures import TINY_WALK
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.registry import RunOptions
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.experiments.sweep import parse, run

BASE = {**TINY_WALK, "kind": "walk", "video": {"enabled": False}}


def _sweep(**extra) -> dict:
    return {"name": "s", "kind": "sweep", "base": BASE, "sweep": {"grid": {"dcm.k_xi": [2.0]}, **extra}}


def _files(out: Path) -> set[str]:
    (case,) = list((out / "cases").iterdir())
    return {p.name for p in case.iterdir()}


def _stable(out: Path) -> list[dict]:
    rows = json.loads((out / "table.json").read_text())
    return [{k: v for k, v in r.items() if "time" not in k and not k.endswith("_ms") and "real_time" not in k}
            for r in rows]


def test_cases_write_figures_and_a_log_only_when_asked_and_the_table_is_the_same(tmp_path):
    options = RunOptions(quiet=True, serial=True, video=False)
    run(Section(_sweep(), ""), tmp_path / "plain", options)
    run(Section(_sweep(case_outputs=["figures", "log"]), ""), tmp_path / "full", options)
    plain, full = _files(tmp_path / "plain"), _files(tmp_path / "full")
    assert {"metrics.json", "case.json"} <= plain
    assert not {n for n in plain if n.endswith((".png", ".npz"))}
    assert {"fig7_dcm_vrp.png", "footholds.png", "log.npz"} <= full
    assert full - plain == {"fig7_dcm_vrp.png", "footholds.png", "log.npz"}
    assert _stable(tmp_path / "plain") == _stable(tmp_path / "full")
    assert (json.loads((tmp_path / "plain" / "summary.json").read_text())
            == json.loads((tmp_path / "full" / "summary.json").read_text()))
    (case,) = list((tmp_path / "full" / "cases").iterdir())
    drawn = json.loads((case / "timing.json").read_text())["phases"]["figures_drawn"]
    assert drawn["files"] == ["fig7_dcm_vrp.png", "footholds.png"] and drawn["cpu_s"] > 0


@pytest.mark.parametrize("value, message", [("figures", "must be a list"), (["figures", "video"], "unknown output 'video'")])
def test_a_bad_case_output_is_refused_naming_the_field(value, message):
    with pytest.raises(ConfigError, match=message) as exc:
        parse(Section(_sweep(case_outputs=value), ""))
    assert exc.value.field == "sweep.case_outputs"


def test_a_list_metric_the_config_names_is_a_json_cell_and_a_missing_one_is_empty(tmp_path):
    from tvdcm_ocp.experiments.sweep_axes import Case
    from tvdcm_ocp.experiments.sweep_summary import case_row

    case = Case("abc", 0, (("dcm.k_xi", 2.0),), {})
    folder = tmp_path / "abc"
    folder.mkdir()
    (folder / "case.json").write_text(json.dumps({"returned": {"completed": True}}))
    (folder / "metrics.json").write_text(json.dumps({"step_adjustment": {"refusal_reasons": ["no crossing"],
                                                                         "steps_changed": [{"step": 1}], "refusals": 1}}))
    row = case_row(case, tmp_path, None, ("completed", "step_adjustment.refusal_reasons",
                                          "step_adjustment.steps_changed", "step_adjustment.refusals", "nope.x"))
    assert row["step_adjustment.refusal_reasons"] == '["no crossing"]'
    assert json.loads(row["step_adjustment.steps_changed"]) == [{"step": 1}]
    assert row["step_adjustment.refusals"] == 1 and row["completed"] is True and row["nope.x"] is None
    every = case_row(case, tmp_path, None, None)  # every scalar: lists stay out
    assert "step_adjustment.refusal_reasons" not in every and every["step_adjustment.refusals"] == 1
