"""The compiled C planner against truths of its own, not only the numbers of its VM/numpy twins: on
stairs with a turn (omega_dot != 0, yaw != 0) its omega converges at second order to a fine-step
RK4 of eq. 15, and its DCM and CoM satisfy eqs. 10 and 7 to second order; on flat ground omega is
the LIPM frequency in closed form."""

import dataclasses
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from test_plan_properties import _rk4_reverse_omega
from tvdcm_ocp.compiled import CompiledPlanner
from tvdcm_ocp.experiments.config_file import load_yaml
from tvdcm_ocp.experiments.planning import read_planning
from tvdcm_ocp.planning.residuals import plan_residuals

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="needs a C compiler")


def _compiled_plans(config, dts):
    footsteps, params = read_planning(load_yaml(ROOT / "configs" / config))
    fine = dataclasses.replace(params, dt=min(dts))
    planner = CompiledPlanner.for_footsteps(footsteps, fine)  # capacity for the finest grid: plans every dt
    assert planner.info.mode == "compiled"
    return footsteps, [(dataclasses.replace(params, dt=dt), planner.plan(footsteps, dataclasses.replace(params, dt=dt)))
                       for dt in dts]


def test_the_compiled_planners_omega_converges_at_second_order_to_an_rk4_of_eq_15_on_turning_stairs():
    footsteps, plans = _compiled_plans("fig4_stairs_turn.yaml", (0.01, 0.005, 0.0025))
    errs = []
    for params, plan in plans:
        omega, alpha2 = _rk4_reverse_omega(footsteps, params, plan.t[-1])
        errs.append(float(np.max(np.abs(plan.omega - omega))))
        # omega_dot = omega^2 - alpha^2 (eq. 15) on the independent omega, up to its error
        bound = errs[-1] * (2 * omega.max() + errs[-1]) + 1e-12
        assert np.max(np.abs(plan.omega_dot - (omega**2 - alpha2))) < bound
    assert np.ptp(plans[1][1].omega_dot) > 0.1  # the stairs make omega vary
    assert errs[1] < 2e-4 and all(3.5 < errs[i] / errs[i + 1] < 4.5 for i in range(2)), errs


def test_the_compiled_planners_dcm_and_com_satisfy_eqs_10_and_7_to_second_order():
    _, plans = _compiled_plans("fig4_stairs_turn.yaml", (0.01, 0.005, 0.0025))
    res = [plan_residuals(plan) for _, plan in plans]
    for key in ("dcm_dynamics", "com_dynamics"):
        ratios = [res[i][key] / res[i + 1][key] for i in range(2)]
        assert all(3.5 < r < 4.5 for r in ratios), (key, ratios)
    assert res[1]["vrp_offset"] < 1e-12  # eq. 11


def test_on_flat_ground_the_compiled_planners_omega_is_the_lipm_frequency():
    footsteps, ((params, plan),) = _compiled_plans("flat_walk.yaml", (0.005,))
    np.testing.assert_allclose(plan.omega, math.sqrt(9.81 / params.com_height), rtol=0, atol=1e-12)
    np.testing.assert_allclose(plan.omega_dot, 0.0, rtol=0, atol=1e-12)
