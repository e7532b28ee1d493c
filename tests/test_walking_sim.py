"""Closed-loop walks in MuJoCo (real physics, torque actuators, free-floating base, real QP)."""

import numpy as np
import pytest

from tests.walking_fixtures import walk_setup
from tvdcm_ocp.sim.walk_metrics import walk_metrics
from tvdcm_ocp.sim.walking import simulate_walk

pytestmark = pytest.mark.slow


def _walk(**kw):
    setup = walk_setup(**kw)
    result = simulate_walk(setup)
    return setup, result, walk_metrics(setup, result)


def _assert_walked(setup, result, m):
    assert not result.loop.fell, result.loop.fall_reason
    assert m["steps_completed"] == len(setup.footsteps.steps)
    assert max(m["final_foot_error_m"]) < 0.02  # final footholds within 2 cm
    assert m["qp_failures"] == 0 and m["fallbacks"] == 0
    assert all(d["timing"] != "forced" for d in m["landings"])


def test_talos_walks_three_steps_on_flat_ground_and_stops_on_its_final_footholds():
    setup, result, m = _walk(n_steps=3, stride=0.25)
    _assert_walked(setup, result, m)
    assert m["landing_error_m"]["max"] < 0.01
    assert m["stance_slip_m"]["max"] < 0.002
    assert m["dcm_error_m"]["horizontal_rms"] < 0.015
    assert len(result.controller.replans) == len(setup.footsteps.steps) + 1  # t = 0 and every touch-down
    assert m["peak_vertical_force_mg"]["total"] < 2.0


def test_talos_steps_up_a_0075_m_block():
    setup, result, m = _walk(n_steps=1, stride=0.25, block_height=0.075)
    _assert_walked(setup, result, m)
    end = result.loop.log["foot_pos"][-1]
    np.testing.assert_allclose(end[:, 2], 0.075, atol=0.003)  # both soles on the block
    assert m["dcm_error_m"]["horizontal_rms"] < 0.03


def test_talos_walks_with_the_mpc_resolved_every_tick():
    setup, result, m = _walk(n_steps=2, stride=0.25, replan="every_tick")
    _assert_walked(setup, result, m)
    assert len(result.controller.mpc_wall_time) == len(result.loop.log["t"])
