"""Sweep axes: grid, zip and seeded random expansion, field paths, and stable case ids."""

import pytest

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.experiments.sweep_axes import MAX_CASES, case_id, expand, parse_path

BASE = {"kind": "balance", "duration": 2.0, "pushes": [{"time": 1.0, "delta_velocity": [0.0, 0.0, 0.0]}],
        "dcm": {"k_xi": 2.0}}


def cases(sweep: dict, base=BASE):
    return expand(base, Section(sweep, "sweep"))


def test_field_paths_are_read_as_keys_and_list_indices():
    assert parse_path("pushes[0].delta_velocity[2]", "f") == ("pushes", 0, "delta_velocity", 2)
    assert parse_path("walking.mpc.variant", "f") == ("walking", "mpc", "variant")
    for bad in ("", "a..b", "[0].a", "a[x]", "a.b[", "1a", "a b"):
        with pytest.raises(ConfigError, match="field path"):
            parse_path(bad, "sweep.grid.x")


def test_a_grid_is_the_cartesian_product_in_axis_order():
    out = cases({"grid": {"pushes[0].delta_velocity[0]": [0.1, 0.2, 0.3], "dcm.k_xi": [1.0, 3.0]}})
    assert [dict(c.values) for c in out] == [
        {"pushes[0].delta_velocity[0]": v, "dcm.k_xi": k} for v in (0.1, 0.2, 0.3) for k in (1.0, 3.0)]
    assert out[3].config["pushes"][0]["delta_velocity"] == [0.2, 0.0, 0.0]
    assert out[3].config["dcm"]["k_xi"] == 3.0
    assert BASE["pushes"][0]["delta_velocity"] == [0.0, 0.0, 0.0], "the base config is never modified"


def test_zipped_lists_are_walked_together_and_crossed_with_the_grid():
    out = cases({"grid": {"duration": [2.0, 3.0]},
                 "zip": {"pushes[0].delta_velocity[0]": [0.1, 0.0], "pushes[0].delta_velocity[1]": [0.0, 0.2]}})
    assert len(out) == 4
    assert [c.config["pushes"][0]["delta_velocity"][:2] for c in out[:2]] == [[0.1, 0.0], [0.0, 0.2]]
    with pytest.raises(ConfigError, match="equal lengths"):
        cases({"zip": {"duration": [1.0, 2.0], "dcm.k_xi": [1.0]}})


def test_random_samples_are_reproducible_from_their_seed_and_change_with_it():
    spec = {"n": 5, "seed": 7, "axes": {"dcm.k_xi": {"uniform": [1.0, 3.0]},
                                        "footsteps.seed": {"integers": [0, 1000]},
                                        "scenario": {"choice": ["stand", "weight_shift"]}}}
    a, b = cases({"random": spec}), cases({"random": dict(spec)})
    assert [c.values for c in a] == [c.values for c in b]
    assert all(1.0 <= c.config["dcm"]["k_xi"] <= 3.0 for c in a)
    assert all(isinstance(c.config["footsteps"]["seed"], int) for c in a)
    other = cases({"random": {**spec, "seed": 8}})
    assert [c.values for c in other] != [c.values for c in a]


def test_case_ids_are_stable_and_differ_when_any_value_differs():
    one = cases({"grid": {"dcm.k_xi": [1.0, 2.0]}})
    again = cases({"grid": {"dcm.k_xi": [1.0, 2.0]}})
    assert [c.case_id for c in one] == [c.case_id for c in again]
    assert one[0].case_id != one[1].case_id
    assert case_id({"a": 1, "b": [1, 2]}) == case_id({"b": [1, 2], "a": 1}), "key order does not matter"
    assert case_id({"a": 1.0}) != case_id({"a": 1.0000001})
    assert len(one[0].case_id) == 12 and int(one[0].case_id, 16) >= 0


@pytest.mark.parametrize("sweep, field", [
    ({}, "sweep"),
    ({"grid": {"dcm.k_xi": []}}, "sweep.grid.dcm.k_xi"),
    ({"grid": {"pushes[3].time": [1.0]}}, "sweep.pushes[3].time"),
    ({"grid": {"duration[0]": [1.0]}}, "sweep.duration[0]"),
    ({"grid": {"a.b": [1]}, "zip": {"a.b": [2]}}, "sweep"),
    ({"grid": {"dcm.k_xi": [1.0, 1.0]}}, "sweep"),
    ({"random": {"n": 2, "seed": 1, "axes": {"dcm.k_xi": {"uniform": [3.0, 1.0]}}}}, "sweep.random.axes.dcm.k_xi.uniform"),
    ({"random": {"n": 2, "seed": 1, "axes": {"dcm.k_xi": {"normal": [0, 1]}}}}, "sweep.random.axes.dcm.k_xi"),
    ({"random": {"n": MAX_CASES + 1, "seed": 1, "axes": {"dcm.k_xi": {"uniform": [1, 2]}}}}, "sweep.random.n"),
    ({"grid": {"duration": list(range(400)), "dcm.k_xi": list(range(400))}}, "sweep"),
])
def test_a_bad_axis_is_a_config_error_naming_it(sweep, field):
    with pytest.raises(ConfigError) as exc:
        cases(sweep)
    assert exc.value.field == field, exc.value
