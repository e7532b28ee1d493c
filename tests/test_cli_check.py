"""``tvdcm check CONFIG`` through the real command line: a valid config prints its summary and exits 0;
a config that would fail only once simulated (bad step width, a variant's start, one sweep case) exits 2
with one line naming the field, before any simulation."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
MAIN_JOB = ROOT / "configs" / "fig6_cinder_blocks.yaml"


def _check(path: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tvdcm_ocp.experiments.cli", "check", str(path)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


def _write(tmp_path: Path, name: str, data: dict) -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _fig6() -> dict:
    return yaml.safe_load(MAIN_JOB.read_text())


def test_the_main_job_passes_and_its_summary_counts_three_walks_over_three_blocks():
    out = _check(MAIN_JOB)
    assert out.returncode == 0, out.stderr
    text = out.stdout
    lines = text.splitlines()
    assert len(lines) <= 24  # one screen
    assert lines[0].startswith("fig6_cinder_blocks (kind: walk)")
    # 10 generated steps and the closing step; 18.92 s of plan + 0.5 s settle, three walks of it
    assert "11 steps (5 left, 6 right)" in text and "19.42 s simulated" in text
    assert "3 boxes (up_0.075 0.075 m, top_0.15 0.150 m, down_0.075 0.075 m)" in text
    assert "every_tick (replan every_tick)" in text and "constant_omega (omega constant)" in text
    assert f"3 walk(s), {3 * 19.42:.1f} s simulated in all" in text
    assert text.rstrip().endswith("passes every check that needs no simulation")
    assert out.stderr == ""


def test_a_step_width_off_the_robots_stance_is_named_before_any_simulation(tmp_path):
    data = _fig6()
    data["footsteps"]["generator"]["step_width"] = 0.30
    out = _check(_write(tmp_path, "wide", data))
    assert out.returncode == 2 and out.stdout == ""
    (line,) = out.stderr.splitlines()
    assert line.startswith("tvdcm: error: footsteps.generator.step_width: 0.3 m, but the robot stands")
    assert "0.1700" in line  # Talos's stance, the value to use


def test_a_swing_too_short_for_the_block_rise_names_the_generators_ss_duration(tmp_path):
    data = _fig6()
    data["footsteps"]["generator"]["ss_duration"] = 0.2
    out = _check(_write(tmp_path, "short", data))
    assert out.returncode == 2
    assert out.stderr.startswith("tvdcm: error: footsteps.generator.ss_duration:") and "swing" in out.stderr


def test_a_variant_that_moves_the_start_is_named_with_its_variant(tmp_path):
    data = _fig6()
    data["variants"] = [{"name": "every_tick", "walking": {"replan": "every_tick"}},
                        {"name": "wide", "footsteps": {"generator": {"step_width": 0.24}}}]
    out = _check(_write(tmp_path, "variant", data))
    assert out.returncode == 2
    assert out.stderr.startswith("tvdcm: error: variants[1].footsteps.generator.step_width: (variant 'wide') 0.24 m")


def test_every_case_of_a_sweep_is_checked_down_to_its_start_pose(tmp_path):
    base = yaml.safe_load((ROOT / "configs" / "walk_flat.yaml").read_text())
    base["footsteps"]["generator"]["n_steps"] = 2
    base.pop("variants")
    sweep = {"name": "widths", "kind": "sweep", "base": base,
             "sweep": {"grid": {"footsteps.generator.step_width": [0.17, 0.171, 0.26]}}}
    out = _check(_write(tmp_path, "sweep", sweep))
    assert out.returncode == 2, out.stdout
    assert out.stderr.startswith("tvdcm: error: case 2 (footsteps.generator.step_width=0.26): "
                                 "footsteps.generator.step_width: 0.26 m")
    sweep["sweep"]["grid"]["footsteps.generator.step_width"] = [0.17, 0.171]
    ok = _check(_write(tmp_path, "sweep_ok", sweep))
    assert ok.returncode == 0, ok.stderr
    assert "2 cases of kind walk over footsteps.generator.step_width" in ok.stdout


def test_an_unknown_key_and_a_planning_config_go_through_the_same_parsers_as_run(tmp_path):
    data = _fig6()
    data["walking"]["preview_stepz"] = 3
    out = _check(_write(tmp_path, "typo", data))
    assert out.returncode == 2 and "walking.preview_stepz" in out.stderr
    plan = _check(ROOT / "configs" / "fig4_stairs_turn.yaml")
    assert plan.returncode == 0, plan.stderr
    assert "4 steps (2 left, 2 right), footholds at 0.070 to 0.280 m" in plan.stdout


SHIPPED = sorted((ROOT / "configs").glob("*.yaml"))


@pytest.mark.slow
@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_config_passes_the_check_in_one_screen(path, capsys):
    from tvdcm_ocp.experiments.cli import main

    assert main(["check", str(path)]) == 0, capsys.readouterr().err
    out = capsys.readouterr().out.splitlines()
    assert len(out) <= 24 and out[-1].endswith("passes every check that needs no simulation")
