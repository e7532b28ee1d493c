"""Walk configs: bad footholds, unreachable steps and hurried swings are refused naming the step;
the CLI exits 2 with one line and writes nothing; a small walk writes its results."""

import copy
import json

import pytest
import yaml

from tests.walking_fixtures import TINY_WALK
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.cli import main
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.experiments.walk_config import walk_setup

BASE = {**TINY_WALK, "name": "tiny_walk", "kind": "walk", "video": {"enabled": False}}


def _with(**changes):
    cfg = copy.deepcopy(BASE)
    for path, value in changes.items():
        node = cfg
        keys = path.split("__")
        for k in keys[:-1]:
            node = node.setdefault(k, {})
        node[keys[-1]] = value
    return cfg


def _setup(cfg):
    sec = Section({k: v for k, v in cfg.items() if k not in ("name", "kind", "video")}, "")
    return walk_setup(sec)


def test_generated_footholds_take_their_heights_from_the_terrain():
    box = {"center": [0.25, 0.0], "size": [0.3, 0.8], "height": 0.075}
    setup = _setup(_with(terrain__boxes=[box]))
    assert [s.pose.z for s in setup.footsteps.steps] == [0.075, 0.075]
    assert setup.footsteps.initial_left.z == 0.0


def test_a_foothold_half_on_a_block_edge_is_refused_naming_the_step():
    box = {"center": [0.40, 0.0], "size": [0.3, 0.8], "height": 0.075}  # edge at x = 0.25, under step 0
    with pytest.raises(ConfigError, match=r"footsteps.steps\[0\]: sole at .* straddles a block edge"):
        _setup(_with(terrain__boxes=[box]))


def test_a_foothold_in_the_air_is_refused_naming_the_step():
    cfg = _with(footsteps__generator__heights=[0.1])
    with pytest.raises(ConfigError, match=r"footsteps.steps\[0\].z: foothold at z = 0.100 m is in the air"):
        _setup(cfg)


def test_a_step_longer_than_the_legs_reach_is_refused():
    with pytest.raises(ConfigError, match=r"footsteps.steps\[0\]: out of reach"):
        _setup(_with(footsteps__generator__stride=0.9))


def test_a_swing_too_short_for_its_clearance_is_refused():
    with pytest.raises(ConfigError, match=r"footsteps.steps\[0\].ss_duration: swing of 0.150 s is too short"):
        _setup(_with(footsteps__generator__ss_duration=0.15))


def test_unknown_walking_keys_and_bad_modes_are_refused():
    with pytest.raises(ConfigError, match="walking.replan: must be one of"):
        _setup(_with(walking={"replan": "sometimes"}))
    with pytest.raises(ConfigError, match="swing.clearence: unknown key"):
        _setup(_with(swing={"clearence": 0.05}))
    with pytest.raises(ConfigError, match="planner.mass: is the robot's"):
        _setup(_with(planner__mass=80.0))


def test_the_late_descent_law_is_read_from_the_swing_section_and_a_number_or_unknown_law_is_refused():
    assert _setup(BASE).walking.swing.late_descent == "approach"
    swing = _setup(_with(swing={"late_descent": "constant", "late_descent_speed": 0.12})).walking.swing
    assert (swing.late_descent, swing.late_descent_speed) == ("constant", 0.12)
    with pytest.raises(ConfigError, match="swing.late_descent: must be a string"):
        _setup(_with(swing={"late_descent": 0.1}))
    with pytest.raises(ConfigError, match="swing.late_descent: must be one of approach, constant"):
        _setup(_with(swing={"late_descent": "soft"}))


def test_the_cli_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(yaml.safe_dump(_with(footsteps__generator__stride=0.9)))
    out = tmp_path / "results"
    assert main(["run", str(cfg), "--results", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "footsteps.steps[0]" in err[0]
    assert not out.exists()


def test_a_small_walk_writes_metrics_and_figures(tmp_path):
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(yaml.safe_dump(_with(variants=[{"name": "every_tick", "walking": {"replan": "every_tick"}}])))
    assert main(["run", str(cfg), "--results", str(tmp_path), "--quiet"]) == 0
    out = tmp_path / "tiny_walk"
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["completed"] and metrics["footholds_reached"] == 2 and not metrics["fell"]
    for f in ("fig7_dcm_vrp.png", "footholds.png", "comparison.png", "every_tick/metrics.json"):
        assert (out / f).is_file(), f
    assert json.loads((out / "comparison.json").read_text())["every_tick"]["completed"]
