"""Along every shipped planning config: the defining identities hold and the dynamics converge at 2nd order."""

from pathlib import Path

import numpy as np
import pytest

from tvdcm_ocp.experiments.config_file import load_yaml
from tvdcm_ocp.experiments.planning import read_planning
from tvdcm_ocp.planning.planner import PlannerParams, plan_walk
from tvdcm_ocp.planning.residuals import plan_residuals
from tvdcm_ocp.references.com_height import com_height_trajectory
from tvdcm_ocp.references.sampled import references_from_height

ROOT = Path(__file__).resolve().parents[1]
PLAN_CONFIGS = sorted(p for p in (ROOT / "configs").glob("*.yaml") if "kind: plan" in p.read_text())


def _inputs(path):
    return read_planning(load_yaml(path))


def _rk4_reverse_omega(footsteps, params, t_f, substeps=8):
    """omega on the plan grid by classical RK4 of eq. 15 backwards from omega(t_f) = alpha(t_f),
    step dt / substeps, with alpha^2 (eq. 13) sampled at the RK4 stages off the plan grid."""
    h = params.dt / substeps
    n = int(round(t_f / h))
    t = t_f - 0.5 * h * np.arange(2 * n + 1)  # t_f, t_f - h/2, t_f - h, ...
    height = com_height_trajectory(footsteps, params.com_height)
    z = np.column_stack([height(t, d)[:, 0] for d in range(3)])
    a2 = references_from_height(footsteps, t, z, mass=params.mass, zmp=params.zmp, moments=params.moments).alpha2
    w = np.empty(n + 1)
    w[0] = np.sqrt(a2[0])
    for j in range(n):  # in reverse time s = t_f - t: d omega / ds = alpha^2 - omega^2
        a0, am, a1 = a2[2 * j], a2[2 * j + 1], a2[2 * j + 2]
        k1 = a0 - w[j] ** 2
        k2 = am - (w[j] + 0.5 * h * k1) ** 2
        k3 = am - (w[j] + 0.5 * h * k2) ** 2
        k4 = a1 - (w[j] + h * k3) ** 2
        w[j + 1] = w[j] + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return w[::-1][::substeps], a2[::-1][::2 * substeps]


@pytest.mark.parametrize("path", PLAN_CONFIGS, ids=lambda p: p.stem)
def test_omega_converges_at_second_order_to_a_fine_step_rk4_of_eq_15(path):
    footsteps, params = _inputs(path)
    errs = []
    for dt in (0.01, 0.005, 0.0025):
        p = PlannerParams(**{**params.__dict__, "dt": dt})
        plan = plan_walk(footsteps, p)
        omega, alpha2 = _rk4_reverse_omega(footsteps, p, plan.t[-1])
        assert omega.size == plan.n
        errs.append(np.max(np.abs(plan.omega - omega)))
        # omega_dot against eq. 15 on the independent omega: off by (omega error) * (2 omega + error)
        bound = errs[-1] * (2 * omega.max() + errs[-1]) + 1e-12
        assert np.max(np.abs(plan.omega_dot - (omega**2 - alpha2))) < bound
    # RK4 at dt / 8 is 7e-13 from RK4 at dt / 16 (measured): it is the truth at this scale.
    # Stairs: 5.8e-5 (fig4_stairs_turn), 8.6e-5 (stairs_up) 1/s at dt = 5 ms, ratios 4.03-4.06.
    # Flat ground: alpha^2 = g / h is constant and omega = alpha its fixed point: exact.
    assert errs[1] < 2e-4
    if errs[0] > 1e-12:
        ratios = [errs[i] / errs[i + 1] for i in range(2)]
        assert all(3.5 < r < 4.5 for r in ratios), ratios


def test_on_flat_ground_omega_is_the_lipm_frequency_in_closed_form():
    footsteps, params = _inputs(ROOT / "configs" / "flat_walk.yaml")
    plan = plan_walk(footsteps, params)
    np.testing.assert_allclose(plan.omega, np.sqrt(9.81 / 0.85), rtol=0, atol=1e-12)
    np.testing.assert_allclose(plan.omega_dot, 0.0, rtol=0, atol=1e-12)


@pytest.mark.parametrize("path", PLAN_CONFIGS, ids=lambda p: p.stem)
def test_plan_satisfies_the_vrp_offset_and_positive_omega(path):
    footsteps, params = _inputs(path)
    plan = plan_walk(footsteps, params)
    res = plan_residuals(plan)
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
    # by hand from the config: six 0.25 m strides then the feet close side by side at x = 1.5 m,
    # y = +-0.1 m (step width 0.2); heel = toe = 0.1 m puts each sole centre at its ankle
    np.testing.assert_allclose(plan.dcm[-1], [6 * 0.25, 0.0, 0.85], rtol=0, atol=1e-12)
    np.testing.assert_allclose(plan.dcm_dot[-1], 0.0, rtol=0, atol=1e-12)  # at rest: DCM on the VRP
    np.testing.assert_allclose(plan.com[0], [0.0, 0.0, params.com_height], atol=1e-12)
    assert np.linalg.norm(plan.com[-1] - plan.dcm[-1]) < 2e-3  # CoM converges onto the DCM: 0.95 mm after 1 s hold


def test_plan_round_trips_through_the_plan_file(tmp_path):
    footsteps, params = _inputs(ROOT / "configs" / "turning.yaml")
    plan = plan_walk(footsteps, params)
    from tvdcm_ocp.planning.plan import Plan

    back = Plan.load(plan.save(tmp_path / "p.npz"))
    for key, value in plan.arrays().items():
        np.testing.assert_array_equal(back.arrays()[key], value)
