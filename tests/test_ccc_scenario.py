"""CentroidalControlCollection's shared scenario (kind: ccc): its reference ZMP and limits computed by
hand from CCC's FootstepManager rules, the exact point mass, CCC's checks and its column file."""

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import yaml

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.ccc import COLUMNS, DcmZmp, LmpcZmp, PreviewZmp, parse, run, run_method
from tvdcm_ocp.experiments.ccc_scenario import PointMass, scenario_from_config
from tvdcm_ocp.experiments.registry import RunOptions
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.planning.baselines import LmpcParams, PreviewParams

CONFIG = yaml.safe_load((Path(__file__).parents[1] / "configs" / "ccc_scenario.yaml").read_text())


def _scenario(**changes):
    sec = copy.deepcopy(CONFIG["scenario"])
    sec.update(changes)
    return scenario_from_config(Section(sec, "scenario"))


def test_the_reference_zmp_joins_cccs_knots_linearly():
    sc = _scenario()
    t = np.array([0.0, 1.0, 2.0, 2.05, 2.1, 2.5, 2.9, 2.95, 3.0, 3.05, 3.1, 5.5, 8.0, 9.5])
    truth = np.array([[0, 0], [0, 0], [0, 0], [0, -0.05], [0, -0.1], [0, -0.1], [0, -0.1],
                      [0.05, -0.05],  # halfway from the right foot (0, -0.1) to the new middle (0.1, 0)
                      [0.1, 0.0], [0.15, 0.05], [0.2, 0.1],  # on to the left foot at (0.2, 0.1)
                      [0.6, 0.1],  # swing of footstep 3: stance on the left foot at (0.6, 0.1)
                      [0.6, 0.0], [0.6, 0.0]])  # the final middle of (0.6, 0.1) and (0.6, -0.1)
    np.testing.assert_allclose(sc.reference_zmp(t), truth, atol=1e-12)


def test_the_zmp_limits_are_the_box_of_the_feet_in_contact_widened_by_half_the_foot():
    sc = _scenario()
    lo, hi = sc.zmp_limits(np.array([1.0, 2.5, 3.05]))
    np.testing.assert_allclose(lo, [[-0.05, -0.125], [-0.05, -0.125], [-0.05, -0.125]], atol=1e-12)
    np.testing.assert_allclose(hi, [[0.05, 0.125], [0.05, -0.075], [0.25, 0.125]], atol=1e-12)


def test_the_point_mass_tick_is_the_exact_zero_order_hold_solution_of_the_lipm():
    omega, dt = math.sqrt(9.81 / 1.0), 0.005
    m = np.zeros((3, 3))  # d/dt (x, v, p) = (v, omega^2 (x - p), 0)
    m[0, 1], m[1, 0], m[1, 2] = 1.0, omega**2, -omega**2
    phi = scipy.linalg.expm(m * dt)
    sim = PointMass(omega, dt)
    sim.position, sim.velocity = np.array([0.03, -0.2]), np.array([0.4, 0.1])
    zmp = np.array([0.1, -0.15])
    truth = [phi @ np.array([sim.position[a], sim.velocity[a], zmp[a]]) for a in range(2)]
    sim.step(zmp)
    np.testing.assert_allclose(sim.position, [truth[0][0], truth[1][0]], rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(sim.velocity, [truth[0][1], truth[1][1]], rtol=1e-13, atol=1e-15)


SHORT = dict(end_time=6.0, footsteps=CONFIG["scenario"]["footsteps"][:2], disturbances={})


@pytest.mark.parametrize("make", [
    lambda sc: PreviewZmp(sc, PreviewParams(preview_time=2.0, jerk_weight=1e-6)),
    lambda sc: LmpcZmp(sc, LmpcParams(horizon_time=1.2, period=0.02)),
    lambda sc: DcmZmp(sc, "constant", 2.0),
    lambda sc: DcmZmp(sc, "time_varying", 2.0)], ids=["preview", "lmpc", "constant_dcm", "tvdcm"])
def test_every_method_passes_cccs_checks_on_two_undisturbed_steps(make):
    sc = _scenario(**SHORT)
    rows, final = run_method(sc, make(sc))
    assert np.linalg.norm(rows[:, 3:5] - rows[:, 5:7], axis=1).max() < 0.1  # every tick
    end = sc.final_zmp()
    np.testing.assert_allclose(end, [0.3, 0.0], atol=1e-12)  # middle of (0.2, 0.1) and (0.4, -0.1)
    assert np.linalg.norm(final["zmp"] - end) < 1e-2
    assert np.linalg.norm(final["position"] - end) < 1e-2
    assert np.linalg.norm(final["velocity"]) < 1e-2


def test_on_flat_ground_at_constant_height_the_time_varying_dcm_is_the_constant_one():
    sc = _scenario(**SHORT)
    tv, const = DcmZmp(sc, "time_varying", 2.0), DcmZmp(sc, "constant", 2.0)
    np.testing.assert_allclose(tv.plan.omega, math.sqrt(9.81), rtol=1e-12)
    np.testing.assert_allclose(tv.plan.dcm, const.plan.dcm, atol=1e-12)


def test_the_runner_writes_cccs_columns_and_the_checks(tmp_path):
    cfg = copy.deepcopy(CONFIG)
    cfg["scenario"].update(end_time=4.0, footsteps=cfg["scenario"]["footsteps"][:1])
    cfg["methods"] = {"constant_dcm": {"feedback_gain": 2.0}}
    run(Section(cfg, ""), tmp_path, RunOptions(quiet=True))
    data = np.genfromtxt(tmp_path / "TestDcmTracking.txt", dtype=None, delimiter=None, names=True)
    assert data.dtype.names == tuple(COLUMNS.split())
    np.testing.assert_allclose(np.diff(data["time"]), 0.005, atol=1e-9)
    assert data.size == 800
    metrics = json.loads((tmp_path / "metrics.json").read_text())["methods"]["constant_dcm"]
    assert metrics["zmp_error_check_passed"] and metrics["final_check_passed"]
    assert (tmp_path / "ccc_scenario.png").stat().st_size > 10_000


@pytest.mark.parametrize("change, field", [
    (lambda c: c["methods"].update(kajita={}), "methods.kajita"),
    (lambda c: c["scenario"]["footsteps"][1].update(start=2.5), "scenario.footsteps[1].start"),
    (lambda c: c["methods"]["lmpc"].update(period=-0.02), "methods.lmpc.period"),
    (lambda c: c["scenario"].update(sim_dt=0.0), "scenario.sim_dt"),
])
def test_a_bad_ccc_config_is_refused_naming_the_field(change, field):
    cfg = copy.deepcopy(CONFIG)
    change(cfg)
    with pytest.raises(ConfigError) as err:
        parse(Section(cfg, ""))
    assert err.value.field == field
