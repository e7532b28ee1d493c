"""Every number a config holds is bounded before it reaches a plan, a simulation or a log: stated
bounds first, then the physical range of its kind (friction, gains, weights, the step adjustment's
trigger), then +-1e9 for any other quantity; integers at most 2^53; a 5000-digit number is one line."""

from __future__ import annotations

import pytest

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.config_file import parse_yaml
from tvdcm_ocp.experiments.schema import MAGNITUDE, Section, check_number


@pytest.mark.parametrize("field, inside, outside", [
    ("terrain.friction", 0.8, 1e308), ("wbc.friction", 5.0, 5.01), ("model_error.friction", 0.01, 0.0099),
    ("dcm.k_xi", 100.0, 100.5), ("dcm.k_Xi", 0.0, -0.1), ("dcm.integral_limit", 1.0, 1e308),
    ("walking.step_adjustment.trigger", 0.5, 1e308), ("walking.step_adjustment.dcm_weight", 1e6, 1e308),
    ("variants[1].walking.step_adjustment.time_weight", 0.0, -1.0), ("wbc.kp_posture", 1e4, 1e4 + 1),
    ("wbc.w_pelvis", MAGNITUDE, 2 * MAGNITUDE), ("mpc.terminal_dcm_weight", 1e6, 1e308),
    ("footsteps.steps[2].position[0]", -MAGNITUDE, -1e308), ("planner.zmp.ss_end", 0.04, 1e10),
])
def test_a_number_is_refused_outside_its_physical_range_naming_the_field(field, inside, outside):
    assert check_number(inside, field) == inside
    with pytest.raises(ConfigError, match=rf"^{field.replace('[', '.').replace(']', '.')}: must be ") as raised:
        check_number(outside, field)
    assert "\n" not in str(raised.value) and "inf" not in str(raised.value).split("got")[-1]


def test_bounds_the_reading_code_states_take_precedence_over_the_kind_of_quantity():
    assert check_number(20.0, "wbc.friction", maximum=50.0) == 20.0  # stated maximum: the table's is not used
    with pytest.raises(ConfigError, match=r"must be >= 0\.5"):
        check_number(0.2, "terrain.friction", minimum=0.5)
    assert check_number(5e9, "mpc.horizon_weight", maximum=1e10) == 5e9


def test_an_integer_beyond_2_to_the_53_is_refused_in_one_line():
    with pytest.raises(ConfigError, match=r"^sweep\.random\.seed: must be at most 2\^53 .* 71 bits$"):
        Section({"seed": 2 ** 70}, "sweep.random").integer("seed", minimum=0)
    assert Section({"seed": 2 ** 53}, "s").integer("seed") == 2 ** 53


@pytest.mark.parametrize("number", ["9" * 5000, "-" + "1" * 41, "1." + "0" * 60, "1" * 40 + "e5"])
def test_a_number_written_with_thousands_of_digits_is_refused_naming_the_field_before_python_reads_it(number):
    with pytest.raises(ConfigError, match=r"^footsteps\.generator\.n_steps: line 2: a number written with \d+ "
                                          r"characters; numbers in a config have at most 40$"):
        parse_yaml(f"footsteps:\n  generator: {{n_steps: {number}}}\n", "c.yaml")
    assert parse_yaml("a: 123456789012345678901234567890\n", "c.yaml").data["a"] == 123456789012345678901234567890
