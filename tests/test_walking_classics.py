"""Walks planned by the classics (``planner.method``): the same walking controller re-plans every
preview with the cart-table planner and Talos walks in MuJoCo; bad combinations are refused."""

import copy
import dataclasses
import math

import numpy as np
import pytest

from tests.walking_fixtures import TINY_WALK, walk_setup as small_walk
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.experiments.walk_config import walk_setup
from tvdcm_ocp.planning.baselines import LmpcPlanner, PlannerMethod, PreviewPlanner
from tvdcm_ocp.sim.walk_metrics import walk_metrics
from tvdcm_ocp.sim.walking import simulate_walk

BASE = {**TINY_WALK}


def _setup(planner=None, mpc=None):
    cfg = copy.deepcopy(BASE)
    cfg["planner"].update(planner or {})
    if mpc is not None:
        cfg["mpc"] = mpc
    return walk_setup(Section(cfg, ""))


@pytest.mark.parametrize("method, omega_mode", [("preview", "constant"), ("lmpc", "constant"),
                                                ("constant_dcm", "constant"), ("tvdcm", "time_varying")])
def test_a_walk_config_takes_the_planner_method(method, omega_mode):
    setup = _setup({"method": method})
    assert setup.walking.method.name == method
    assert setup.walking.planner.omega_mode == omega_mode


@pytest.mark.parametrize("planner, mpc, field", [
    ({"method": "lmpc"}, {"variant": "zmp_polygon"}, "mpc.variant"),
    ({"method": "preview"}, {"variant": "omega_bounds"}, "mpc.variant"),
    ({"method": "lmpc", "lmpc": {"period": 0.0125}}, None, "planner.lmpc.period"),
    ({"method": "constant_dcm", "omega_mode": "time_varying"}, None, "planner.omega_mode"),
])
def test_a_walk_with_a_classic_planner_refuses_what_it_cannot_do(planner, mpc, field):
    with pytest.raises(ConfigError) as err:
        _setup(planner, mpc)
    assert err.value.field == field


@pytest.mark.slow
@pytest.mark.parametrize("method, planner_type", [("preview", PreviewPlanner), ("lmpc", LmpcPlanner)])
def test_talos_walks_three_steps_planned_by_a_classic_and_every_preview_is_the_classics(method, planner_type):
    setup = small_walk(n_steps=3, stride=0.25)
    walking = dataclasses.replace(setup.walking, method=PlannerMethod(method),
                                  planner=dataclasses.replace(setup.walking.planner, omega_mode="constant"))
    setup = dataclasses.replace(setup, walking=walking)
    result = simulate_walk(setup)
    m = walk_metrics(setup, result)
    assert not result.loop.fell, result.loop.fall_reason
    assert m["steps_completed"] == len(setup.footsteps.steps)
    assert max(m["final_foot_error_m"]) < 0.02
    assert m["dcm_error_m"]["horizontal_rms"] < 0.015
    controller = result.controller
    assert isinstance(controller.replanner.planner_for(setup.footsteps), planner_type)
    plan = controller.replanner.plan  # the last preview: the cart-table plan, omega constant
    assert str(plan.extra["method"]) == method
    np.testing.assert_array_equal(plan.omega, math.sqrt(9.81 / setup.walking.planner.com_height))
