"""Config edges against values computed here: the config size limit exactly at and one past it,
sweep case identity across different base configs, and the start-pose check at its tolerance."""

import copy
import hashlib
import json
import math
from dataclasses import replace

import pytest

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.config_file import MAX_BYTES, MAX_NODES, load_yaml, parse_yaml
from tvdcm_ocp.experiments.schema import Section
import numpy as np

from tvdcm_ocp.experiments.sweep_axes import expand
from tvdcm_ocp.references.footsteps import FootPose
from tvdcm_ocp.robot.talos import load_talos
from tvdcm_ocp.sim.walking import check_start, standing_feet
from tests.walking_fixtures import straight_steps


def _config_of_size(n: int, bom: bool = False) -> bytes:
    head = ("\ufeff" if bom else "").encode() + b"kind: balance\n#"
    return head + b"x" * (n - len(head))


# -- the size limit ------------------------------------------------------------------------------

def test_a_config_file_of_exactly_the_size_limit_is_read(tmp_path):
    path = tmp_path / "big.yaml"
    path.write_bytes(_config_of_size(MAX_BYTES))
    assert path.stat().st_size == 1 << 20
    assert load_yaml(path).data == {"kind": "balance"}


def test_a_config_file_one_byte_past_the_size_limit_is_refused_naming_the_limit(tmp_path):
    path = tmp_path / "big.yaml"
    path.write_bytes(_config_of_size(MAX_BYTES + 1))
    with pytest.raises(ConfigError, match=f"larger than {1 << 20} bytes"):
        load_yaml(path)


def test_a_bom_counts_toward_the_size_limit(tmp_path):
    path = tmp_path / "bom.yaml"
    path.write_bytes(_config_of_size(MAX_BYTES, bom=True))
    assert load_yaml(path).data == {"kind": "balance"}
    path.write_bytes(_config_of_size(MAX_BYTES + 1, bom=True))
    with pytest.raises(ConfigError, match="larger than"):
        load_yaml(path)


def test_config_text_of_exactly_the_size_limit_parses_and_one_character_more_is_refused():
    text = _config_of_size(MAX_BYTES).decode()
    assert parse_yaml(text, "inline").data == {"kind": "balance"}
    with pytest.raises(ConfigError, match="at most"):
        parse_yaml(text + "x", "inline")


def test_a_config_of_exactly_the_node_limit_parses_and_one_value_more_is_refused():
    # a mapping, its key, a list: 3 nodes, then the list's values
    exact = "a: [" + ",".join("0" * (MAX_NODES - 3)) + "]"
    assert len(parse_yaml(exact, "inline").data["a"]) == MAX_NODES - 3
    with pytest.raises(ConfigError, match=f"more than {MAX_NODES} values"):
        parse_yaml(exact[:-1] + ",0]", "inline")


# -- sweep case identity -------------------------------------------------------------------------

def _sha(config) -> str:
    return hashlib.sha256(json.dumps(config, sort_keys=True, separators=(",", ":")).encode()).hexdigest()[:12]


BASE = {"kind": "balance", "duration": 2.0, "dcm": {"k_xi": 2.0, "k_i": 0.5}}


def test_the_same_axes_on_different_base_configs_give_different_case_ids():
    sweep = {"grid": {"dcm.k_xi": [1.0, 3.0]}}
    other = copy.deepcopy(BASE)
    other["duration"] = 2.5  # a field no axis touches
    a = expand(BASE, Section(copy.deepcopy(sweep), "sweep"))
    b = expand(other, Section(copy.deepcopy(sweep), "sweep"))
    assert [c.values for c in a] == [c.values for c in b]
    assert not {c.case_id for c in a} & {c.case_id for c in b}
    for c in a + b:  # 12 hex digits of the SHA-256 of the canonical JSON of the whole case config
        assert c.case_id == _sha(c.config)
    assert a[0].config == {"kind": "balance", "duration": 2.0, "dcm": {"k_xi": 1.0, "k_i": 0.5}}
    assert BASE["dcm"]["k_xi"] == 2.0  # the base is not changed by expanding it


def test_the_same_config_reached_from_two_bases_is_the_same_case():
    other = {"dcm": {"k_i": 0.5, "k_xi": 1.0}, "duration": 3.0, "kind": "balance"}  # other key order
    a = expand(BASE, Section({"grid": {"dcm.k_xi": [1.0], "duration": [3.0, 4.0]}}, "sweep"))
    b = expand(other, Section({"zip": {"duration": [3.0]}}, "sweep"))
    assert a[0].config == b[0].config and a[0].case_id == b[0].case_id
    assert a[1].case_id != b[0].case_id


def test_an_axis_one_past_the_end_of_a_base_list_is_refused_and_the_last_entry_is_swept():
    base = {"kind": "balance", "pushes": [{"time": 1.0, "delta_velocity": [0.0, 0.0, 0.0]}]}
    with pytest.raises(ConfigError, match=r"pushes\[1\]: index out of range \(the base list has 1 entries\)") as exc:
        expand(base, Section({"grid": {"pushes[1].time": [2.0]}}, "sweep"))
    assert exc.value.field == "sweep.pushes[1].time"
    (case,) = expand(base, Section({"grid": {"pushes[0].delta_velocity[2]": [0.3]}}, "sweep"))
    assert case.config["pushes"] == [{"time": 1.0, "delta_velocity": [0.0, 0.0, 0.3]}]


def test_random_axes_draw_from_the_seeded_generator_in_axis_order_sample_after_sample():
    spec = {"n": 6, "seed": 11, "axes": {"dcm.k_xi": {"uniform": [1.0, 3.0]}, "duration": {"integers": [1, 2]}}}
    cases = expand(BASE, Section({"random": spec}, "sweep"))
    rng = np.random.default_rng(11)  # the documented generator, drawn here
    expected = []
    for _ in range(6):
        expected.append((float(rng.uniform(1.0, 3.0)), int(rng.integers(1, 2, endpoint=True))))
    assert [(c.config["dcm"]["k_xi"], c.config["duration"]) for c in cases] == expected
    # the integer bounds are inclusive: 1 and 2 both appear in 40 draws (chance of missing one: 2e-12)
    axes = {"duration": {"integers": [1, 2]}, "dcm.k_i": {"uniform": [0.0, 1.0]}}  # distinct cases
    many = expand(BASE, Section({"random": {"n": 40, "seed": 3, "axes": axes}}, "sweep"))
    assert {c.config["duration"] for c in many} == {1, 2}


# -- the start pose ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def robot():
    return load_talos()


def _plan_from(left: FootPose, right: FootPose):
    """A plan whose initial feet are exactly ``left`` and ``right``."""
    return replace(straight_steps(left, right, 1, 0.2), initial_left=left, initial_right=right)


@pytest.mark.parametrize("side", ["left", "right"])
def test_a_plan_starting_within_the_tolerance_of_the_standing_soles_is_accepted_and_past_it_refused(robot, side):
    left, right = standing_feet(robot)
    d = {"left": 0, "right": 1}[side]
    for dist, ok in ((0.0049, True), (0.0051, False)):
        c, s = math.cos(0.7), math.sin(0.7)  # diagonally: the distance is horizontal, not per axis
        feet = [left, right]
        feet[d] = replace(feet[d], x=feet[d].x + dist * c, y=feet[d].y + dist * s)
        plan = _plan_from(*feet)
        if ok:
            check_start(plan, robot, tolerance=0.005)
        else:
            with pytest.raises(ConfigError) as exc:
                check_start(plan, robot, tolerance=0.005)
            assert exc.value.field == f"footsteps.initial.{side}"


def test_a_plan_off_the_surface_height_is_refused_and_on_a_platform_accepted(robot):
    left, right = standing_feet(robot)
    with pytest.raises(ConfigError, match="footsteps.initial.left"):
        check_start(_plan_from(replace(left, z=0.001), right), robot)
    raised = _plan_from(replace(left, z=0.1), replace(right, z=0.1))
    check_start(raised, robot, height=0.1)
    with pytest.raises(ConfigError):
        check_start(raised, robot, height=0.0)
