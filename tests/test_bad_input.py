"""Bad input and faults (issue 13), one behaviour per test: config files are read without trusting
them, a run replaces its results as a whole or not at all, plans that fail their own checks are
refused naming the field, and a simulation only survives if its controller and MuJoCo worked."""

from __future__ import annotations

import os
import stat
import sys
import types

import numpy as np
import pytest
import yaml

from tvdcm_ocp.errors import ConfigError, InadmissiblePlanError, SimulationUnstable
from tvdcm_ocp.experiments import registry
from tvdcm_ocp.experiments.cli import main
from tvdcm_ocp.experiments.config_file import MAX_DEPTH, parse_yaml
from tvdcm_ocp.experiments.io import drop_non_finite
from tvdcm_ocp.experiments.planning import plan_from_config
from tvdcm_ocp.experiments.schema import Section, excerpt

PLAN = """
name: t
kind: plan
figures: []
footsteps: {generator: {type: flat, n_steps: 2, stride: 0.2}}
planner: {dt: 0.005%s}
%s
"""


def _write(tmp_path, text, name="c.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


# -- reading config files -------------------------------------------------------------------------


def test_a_key_given_twice_is_refused_naming_the_key_and_both_lines():
    with pytest.raises(ConfigError, match=r"^planner\.dt: is given twice \(line 2 and line 3\)"):
        parse_yaml("planner:\n  dt: 0.005\n  dt: 0.01\n", "c.yaml")


def test_aliases_are_refused_before_anything_expands():
    bomb = "a: &a [1, 1, 1, 1, 1, 1, 1, 1]\nb: [*a, *a, *a, *a, *a, *a, *a, *a]\n"
    with pytest.raises(ConfigError, match=r"^c\.yaml: line 1: YAML anchor &a is not supported"):
        parse_yaml(bomb, "c.yaml")


def test_nesting_beyond_the_limit_is_a_config_error_not_a_recursion_error():
    parse_yaml("a: " + "[" * (MAX_DEPTH - 1) + "]" * (MAX_DEPTH - 1), "c.yaml")  # the mapping is a level
    with pytest.raises(ConfigError, match=f"nested deeper than {MAX_DEPTH} levels"):
        parse_yaml("a: " + "[" * 10_000 + "]" * 10_000, "c.yaml")


def test_keys_that_yaml_reads_as_numbers_or_booleans_are_refused_naming_the_mapping():
    with pytest.raises(ConfigError, match=r"^planner: line 2: key 'on' is read as a boolean"):
        parse_yaml("planner:\n  on: 1\n", "c.yaml")


def test_exponent_numbers_without_a_dot_are_read_as_floats():
    assert parse_yaml("dt: 1e-3\nmass: 9E1\nname: 1e5x\n", "c.yaml").data == {"dt": 1e-3, "mass": 90.0,
                                                                              "name": "1e5x"}


def test_a_file_that_is_not_utf8_is_refused_with_the_offset_of_the_bad_byte(tmp_path, capsys):
    path = tmp_path / "c.yaml"
    path.write_bytes("name: caf\xe9\n".encode("latin-1"))
    assert main(["plan", str(path), "--out", str(tmp_path / "p.npz")]) == 2
    assert "is not UTF-8 text (byte 0xe9 at offset 9)" in capsys.readouterr().err


def test_values_quoted_in_messages_are_cut_to_an_excerpt():
    assert len(excerpt("x" * 100_000)) < 80
    with pytest.raises(ConfigError) as info:
        Section({"dt": "y" * 100_000}, "planner").number("dt")
    assert len(str(info.value)) < 200 and "100002 characters" in str(info.value)


# -- where a run writes ---------------------------------------------------------------------------


def test_a_name_that_is_not_a_plain_folder_name_is_refused_before_anything_is_written(tmp_path, capsys):
    for name in ("../x", "/tmp/x", "..", ".", "", "a\nb", "x" * 101):
        cfg = _write(tmp_path, yaml.safe_dump({"name": name, "kind": "plan"}))
        assert main(["run", str(cfg), "--results", str(tmp_path / "results")]) == 2, name
        assert capsys.readouterr().err.startswith("tvdcm: error: name: "), name
    assert not (tmp_path / "results").exists() and not (tmp_path.parent / "x").exists()


def test_a_failed_run_leaves_the_previous_results_and_no_staging_folder(tmp_path, monkeypatch):
    from tvdcm_ocp.experiments import planning

    cfg = _write(tmp_path, PLAN % ("", ""))
    assert main(["run", str(cfg), "--results", str(tmp_path), "--quiet"]) == 0
    before = sorted((p.name, p.stat().st_mtime_ns) for p in (tmp_path / "t").iterdir())

    def interrupted(*args):
        raise KeyboardInterrupt  # Ctrl-C after plan.npz was written into the staging folder

    monkeypatch.setattr(planning, "plan_metrics", interrupted)
    with pytest.raises(KeyboardInterrupt):
        main(["run", str(cfg), "--results", str(tmp_path), "--quiet"])
    assert sorted((p.name, p.stat().st_mtime_ns) for p in (tmp_path / "t").iterdir()) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.yaml", "t"]


def test_a_successful_run_replaces_the_previous_results_as_a_whole(tmp_path):
    old = tmp_path / "t"
    old.mkdir()
    (old / "from_an_older_run.png").write_text("stale")
    (old / "config.yaml").write_text("name: t\n")  # an older run's results hold its config
    cfg = _write(tmp_path, PLAN % ("", ""))
    assert main(["run", str(cfg), "--results", str(tmp_path), "--quiet"]) == 0
    assert sorted(p.name for p in old.iterdir()) == ["config.yaml", "metrics.json", "plan.npz"]


def test_results_are_readable_by_others_under_the_usual_umask(tmp_path):
    mask = os.umask(0o022)
    try:
        cfg = _write(tmp_path, PLAN % ("", ""))
        assert main(["run", str(cfg), "--results", str(tmp_path / "r"), "--quiet"]) == 0
        assert main(["plan", str(cfg), "--out", str(tmp_path / "p.npz")]) == 0
    finally:
        os.umask(mask)
    for path in [tmp_path / "p.npz", *(tmp_path / "r" / "t").iterdir()]:
        assert stat.S_IMODE(path.stat().st_mode) == 0o644, path
    assert stat.S_IMODE((tmp_path / "r" / "t").stat().st_mode) == 0o755


def test_a_runner_that_writes_in_place_keeps_what_it_wrote_before(tmp_path, monkeypatch):
    module = types.ModuleType("tvdcm_fake_resumable")
    module.WRITES_IN_PLACE = True

    def run(config, out_dir, options):
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / f"case{len(list(out_dir.glob('case*')))}").write_text("done")
        return {}

    module.run = run
    monkeypatch.setitem(sys.modules, module.__name__, module)
    monkeypatch.setitem(registry.EXPERIMENTS, "fake_resumable", module.__name__)
    cfg = _write(tmp_path, "name: r\nkind: fake_resumable\n")
    for _ in range(2):
        assert main(["run", str(cfg), "--results", str(tmp_path / "results"), "--quiet"]) == 0
    assert sorted(p.name for p in (tmp_path / "results" / "r").iterdir()) == ["case0", "case1", "config.yaml"]


@pytest.mark.parametrize("argv,field", [
    (["plan", "{cfg}", "--out", "{tmp}"], "--out"),
    (["plan", "{cfg}", "--out", "{cfg}/p.npz"], "--out"),
    (["run", "{cfg}", "--results", "{cfg}"], "--results"),
    (["export-c", "--out", "{cfg}"], "--out"),
])
def test_output_paths_that_cannot_be_written_are_refused_naming_the_option(tmp_path, capsys, argv, field):
    cfg = _write(tmp_path, PLAN % ("", ""))
    argv = [a.replace("{cfg}", str(cfg)).replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(argv) == 2
    assert capsys.readouterr().err.startswith(f"tvdcm: error: {field}: ")


# -- plausibility and the plan's own checks -------------------------------------------------------


def _plan(tmp_path, planner="", rest=""):
    return plan_from_config(parse_yaml(PLAN % (planner, rest), "c.yaml"))


def test_the_sample_count_is_bounded_before_anything_is_allocated(tmp_path):
    cfg = {"footsteps": {"generator": {"type": "flat", "n_steps": 2, "stride": 0.2}, "final_hold": 600.0},
           "planner": {"dt": 0.001}}
    with pytest.raises(ConfigError, match=r"^planner\.dt: the plan lasts 602\.33 s, 602331 samples at dt = 0\.001 s; "
                                          r"at most 200000 samples"):
        plan_from_config(Section(cfg, ""))


@pytest.mark.parametrize("mpc,field", [("{horizon: 5}", "mpc.horizon"), ("{terminal_dcm_weight: 0}",
                                                                       "mpc.terminal_dcm_weight"),
                                       ("{vrp_weight: 1.0e+9}", "mpc.vrp_weight")])
def test_mpc_settings_that_break_the_join_to_the_plan_are_refused_naming_the_setting(tmp_path, mpc, field):
    with pytest.raises(InadmissiblePlanError, match=f"^{field}: "):
        _plan(tmp_path, "", f"mpc: {mpc}")


def test_checks_warn_keeps_a_plan_the_checks_would_refuse(tmp_path, capsys):
    plan = _plan(tmp_path, ", checks: warn", "mpc: {terminal_dcm_weight: 0}")
    assert plan.n > 0
    assert capsys.readouterr().err.startswith("tvdcm: warning: mpc.terminal_dcm_weight: the DCM jumps by")


def test_generated_soles_that_overlap_name_the_field_changed_from_its_default():
    base = {"footsteps": {"generator": {"type": "flat", "n_steps": 2, "stride": 0.2}}}
    wide = {"footsteps": {**base["footsteps"], "sole": {"width": 0.3}}}
    narrow = {"footsteps": {"generator": {**base["footsteps"]["generator"], "step_width": 0.05}}}
    for cfg, field in ((wide, "footsteps.sole.width"), (narrow, "footsteps.generator.step_width")):
        with pytest.raises(ConfigError, match=f"^{field}: generated footsteps.initial: left and right soles overlap"):
            plan_from_config(Section(cfg, ""))


# -- honest outcomes -------------------------------------------------------------------------------


def test_metrics_never_hold_nan_a_missing_quantity_is_absent_with_a_note():
    metrics, notes = drop_non_finite({"a": 1.0, "b": float("nan"), "c": {"d": [1.0, float("inf")], "e": 2},
                                      "f": np.float64("nan"), "g": None})
    assert metrics == {"a": 1.0, "c": {"e": 2}, "g": None}
    assert [n.split(":")[0] for n in notes] == ["b", "c.d", "f"]


def test_a_mujoco_warning_ends_the_step_with_its_name_and_time_and_writes_no_log_file(tmp_path, monkeypatch):
    from tvdcm_ocp.references.terrain import Terrain
    from tvdcm_ocp.robot.mjcf import build_mujoco_model
    from tvdcm_ocp.robot.talos import load_talos
    from tvdcm_ocp.sim.mujoco_sim import Simulator

    monkeypatch.chdir(tmp_path)
    robot = load_talos()
    sim = Simulator(robot, build_mujoco_model(robot, Terrain((), 0.8)))
    sim.reset(robot.q_standing)
    sim.step(np.zeros(sim.model.nu), 5)
    sim.data.qvel[0] = 1e12  # MuJoCo resets a state this fast (BADQVEL), its clock included
    with pytest.raises(SimulationUnstable) as info:
        sim.step(np.zeros(sim.model.nu), 1)
    assert info.value.warning == "BADQVEL" and info.value.time == pytest.approx(0.006)
    assert list(tmp_path.iterdir()) == []  # no MUJOCO_LOG.TXT in the working directory


@pytest.mark.slow
def test_a_closed_loop_whose_qp_never_solves_stops_as_a_controller_failure():
    from tvdcm_ocp.control.balance_reference import CoMWaypointReference
    from tvdcm_ocp.control.dcm_controller import DcmController
    from tvdcm_ocp.control.wbc.controller import WbcConfig, WholeBodyController
    from tvdcm_ocp.references.terrain import Terrain
    from tvdcm_ocp.robot.mjcf import build_mujoco_model
    from tvdcm_ocp.robot.talos import load_talos
    from tvdcm_ocp.sim.loop import run_closed_loop
    from tvdcm_ocp.sim.mujoco_sim import Simulator

    robot = load_talos()
    sim = Simulator(robot, build_mujoco_model(robot, Terrain((), 0.8)))
    sim.reset(robot.q_standing)
    com = sim.com()
    reference = CoMWaypointReference(com[None, :], 1.0, 0.0, float(np.sqrt(9.81 / (com[2] - 0.0))))
    wbc = WholeBodyController(robot, WbcConfig(min_normal_force=1e7))  # no torque can press this hard
    result = run_closed_loop(sim, wbc, DcmController(robot.mass), reference, 0.3)
    assert not result.survived and result.outcome == "controller_failed"
    assert "fell back on 51 ticks in a row" in result.outcome_reason
    assert result.sim_time == pytest.approx(0.1) and len(result.log["t"]) == 51
