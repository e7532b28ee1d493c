"""The examples in scripts/ run as documented."""

import runpy
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_example_plan_runs_and_prints_the_dcm(capsys):
    runpy.run_path(str(ROOT / "scripts" / "example_plan.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "samples over 5.33 s" in out and "DCM from" in out
