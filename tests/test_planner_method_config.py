"""``planner.method`` in a plan config: each method plans, bad combinations are refused in one line."""

import copy
import math

import numpy as np
import pytest

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.planning import plan_from_config
from tvdcm_ocp.experiments.schema import Section

BASE = {"name": "m", "kind": "plan",
        "footsteps": {"generator": {"type": "walk", "n_steps": 3, "stride": 0.2, "turn_radius": 2.0},
                      "final_hold": 1.0},
        "planner": {"dt": 0.005, "com_height": 0.8, "mass": 70.0}}


def _config(**planner):
    cfg = copy.deepcopy(BASE)
    cfg["planner"].update(planner)
    return cfg


@pytest.mark.parametrize("method", ["constant_dcm", "preview", "lmpc"])
def test_each_method_named_in_the_config_plans_with_omega_sqrt_g_over_the_com_height(method):
    extra = {"lmpc": {"period": 0.025, "margin": 0.015}} if method == "lmpc" else {}
    cfg = _config(method=method, **extra)
    if method != "constant_dcm":
        cfg["mpc"] = False
    plan = plan_from_config(Section(cfg, ""))
    assert plan.omega_mode == "constant"
    np.testing.assert_array_equal(plan.omega, math.sqrt(9.81 / 0.8))
    assert (str(plan.extra["method"]) == method) if method != "constant_dcm" else "method" not in plan.extra


def test_the_default_method_is_the_time_varying_dcm():
    plan = plan_from_config(Section(_config(), ""))
    assert plan.omega_mode == "time_varying"


@pytest.mark.parametrize("planner, extra, field", [
    ({"method": "kajita"}, {}, "planner.method"),
    ({"method": "constant_dcm", "omega_mode": "time_varying"}, {}, "planner.omega_mode"),
    ({"method": "tvdcm", "preview": {"preview_time": 1.0}}, {}, "planner.preview"),
    ({"method": "preview", "preview": {"preview_time": -1.0}}, {}, "planner.preview.preview_time"),
    ({"method": "lmpc", "lmpc": {"period": 0.012}}, {}, "planner.lmpc.period"),
    ({"method": "lmpc", "lmpc": {"backend": "hpipm"}}, {}, "planner.lmpc.backend"),
    ({"method": "lmpc", "lmpc": {"horizonn": 1.0}}, {}, "planner.lmpc.horizonn"),
    ({"method": "preview"}, {"mpc": {"horizon": 50}}, "mpc"),
    ({"method": "preview", "backend": "compiled"}, {}, "planner.backend"),
])
def test_a_bad_method_or_option_is_refused_naming_its_field(planner, extra, field):
    cfg = _config(**planner)
    cfg.update(extra)
    with pytest.raises(ConfigError) as err:
        plan_from_config(Section(cfg, ""))
    assert err.value.field == field
    assert "\n" not in str(err.value)
