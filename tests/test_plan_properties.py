"""Along every shipped planning config: the defining identities hold and the dynamics converge at 2nd order."""

from pathlib import Path

import numpy as np
import pytest

from tvdcm_ocp.experiments.config_file import load_yaml
from tvdcm_ocp.experiments.planning import read_planning
from tvdcm_ocp.planning.planner import PlannerParams, plan_walk
from tvdcm_ocp.planning.residuals import plan_residuals

ROOT = Path(__file__).resolve().parents[1]
PLAN_CONFIGS = sorted(p for p in (ROOT / "configs").glob("*.yaml") if "kind: plan" in p.read_text())


def _inputs(path):
    return read_planning(load_yaml(path))


@pytest.mark.parametrize("path", PLAN_CONFIGS, ids=lambda p: p.stem)
def test_plan_satisfies_omega_identity_vrp_offset_and_positive_omega(path):
    footsteps, params = _inputs(path)
    plan = plan_walk(footsteps, params)
    res = plan_residuals(plan)
    assert res["omega_identity"] < 1e-12  # omega^2 - omega_dot = alpha^2 by construction of eq. 15
    assert res["vrp_offset"] < 1e-12  # eq. 11
    assert plan.omega.min() > 0
    for key in ("omega", "omega_dot", "vrp", "dcm", "com", "force"):
        assert np.all(np.isfinite(getattr(plan, key))), key


@pytest.mark.parametrize("path", PLAN_CONFIGS, ids=lambda p: p.stem)
def test_dcm_and_com_satisfy_eqs_7_and_10_to_second_order(path):
    footsteps, params = _inputs(path)
    res = []
    for dt in (0.01, 0.005, 0.0025):
        p = PlannerParams(**{**params.__dict__, "dt": dt})
        res.append(plan_residuals(plan_walk(footsteps, p)))
    for key in ("dcm_dynamics", "com_dynamics"):
        ratios = [res[i][key] / res[i + 1][key] for i in range(2)]
        assert all(3.5 < r < 4.5 for r in ratios), (key, ratios)
    assert res[1]["dcm_dynamics"] < 2e-4  # at dt = 5 ms [m/s]; measured 5.0e-5 ... 1.1e-4
    assert res[1]["com_dynamics"] < 5e-5  # measured 1.6e-5 ... 3.2e-5


def test_planned_com_height_follows_the_nominal_quintic():
    footsteps, params = _inputs(ROOT / "configs" / "fig4_stairs_turn.yaml")
    errs = [plan_residuals(plan_walk(footsteps, PlannerParams(**{**params.__dict__, "dt": dt})))["com_height_tracking"]
            for dt in (0.005, 0.0025)]
    assert errs[0] < 1e-5 and 3.5 < errs[0] / errs[1] < 4.5


def test_constant_mode_uses_the_lipm_frequency_and_a_fixed_vrp_height():
    footsteps, params = _inputs(ROOT / "configs" / "fig4_stairs_turn.yaml")
    plan = plan_walk(footsteps, PlannerParams(**{**params.__dict__, "omega_mode": "constant"}))
    np.testing.assert_allclose(plan.omega, np.sqrt(9.81 / params.com_height), rtol=1e-15)
    np.testing.assert_allclose(plan.vrp[:, 2] - plan.ecmp[:, 2], params.com_height, rtol=1e-12)


def test_the_plan_starts_at_the_initial_com_and_ends_at_rest_above_the_final_feet():
    footsteps, params = _inputs(ROOT / "configs" / "flat_walk.yaml")
    plan = plan_walk(footsteps, params)
    left, right = footsteps.final_feet()
    centre = 0.5 * (left.sole_center(footsteps.sole) + right.sole_center(footsteps.sole))
    np.testing.assert_allclose(plan.dcm[-1, :2], centre[:2], atol=1e-12)
    np.testing.assert_allclose(plan.dcm[-1, 2], params.com_height, atol=1e-12)
    np.testing.assert_allclose(plan.com[0], [0.0, 0.0, params.com_height], atol=1e-12)
    assert np.linalg.norm(plan.com[-1] - plan.dcm[-1]) < 2e-3  # CoM converges onto the DCM: 0.95 mm after 1 s hold


def test_plan_round_trips_through_the_plan_file(tmp_path):
    footsteps, params = _inputs(ROOT / "configs" / "turning.yaml")
    plan = plan_walk(footsteps, params)
    from tvdcm_ocp.planning.plan import Plan

    back = Plan.load(plan.save(tmp_path / "p.npz"))
    for key, value in plan.arrays().items():
        np.testing.assert_array_equal(back.arrays()[key], value)
