"""Blending the MPC window into a planner Plan: a pure Plan -> Plan function and its plan file."""

from __future__ import annotations

import numpy as np
import pytest

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.planning import PlannerParams, plan_residuals, plan_walk
from tvdcm_ocp.planning.mpc import blend, mpc_window, plan_with_mpc, solve_mpc
from tvdcm_ocp.planning.mpc_problem import MpcParams
from tvdcm_ocp.planning.plan import Plan
from tvdcm_ocp.references import walk_footsteps


@pytest.fixture(scope="module")
def plan() -> Plan:
    return plan_walk(walk_footsteps(2, 0.25))


def test_blended_plan_is_the_mpc_window_then_the_reverse_time_plan(plan):
    xi0 = plan.dcm[0] + [0.02, 0.03, 0.0]
    blended, solution = plan_with_mpc(plan, MpcParams(), xi0=xi0, xi_dot0=np.zeros(3))
    n = int(blended.extra["mpc_samples"])
    assert n == 101
    assert np.array_equal(blended.dcm[:n], solution.dcm) and np.array_equal(blended.vrp[:n], solution.vrp)
    assert np.array_equal(blended.dcm[n:], plan.dcm[n:]) and np.array_equal(blended.dcm_dot[n:], plan.dcm_dot[n:])
    assert np.array_equal(blended.extra["dcm_rk2"], plan.dcm) and np.array_equal(blended.extra["vrp_rk2"], plan.vrp)
    assert np.allclose(blended.dcm[0], xi0, atol=0) and np.all(blended.dcm_dot[0] == 0)
    assert plan.extra == {}  # the input plan is untouched


def test_blended_plan_keeps_every_relation_of_the_plan(plan):
    blended, _ = plan_with_mpc(plan, MpcParams(), xi0=plan.dcm[0] + [0.0, 0.03, 0.0], xi_dot0=np.zeros(3))
    before, after = plan_residuals(plan), plan_residuals(blended)
    assert after["vrp_offset"] < 1e-12 and after["omega_identity"] < 1e-12
    # eq. 10 holds exactly inside the window (double integrator + C_k); the junction adds
    # terminal_error / dt (measured 6.7e-7 m / 5 ms = 1.3e-4 m/s)
    assert after["dcm_dynamics"] < 2.5e-4
    # the CoM is the same Heun integration of eq. 7 along the new DCM: its O(dt^2) residual is
    # largest at t = 0, where the window's DCM starts 3 cm off the plan; measured 2.03e-5 m/s
    # against 1.57e-5 before (1.29x), and 5.2e-6 at dt = 2.5 ms (ratio 3.93: second order)
    assert after["com_dynamics"] < 1.5 * before["com_dynamics"]
    finer = plan_walk(walk_footsteps(2, 0.25), PlannerParams(dt=plan.dt / 2))
    fine, _ = plan_with_mpc(finer, MpcParams(), xi0=finer.dcm[0] + [0.0, 0.03, 0.0], xi_dot0=np.zeros(3))
    assert 3.5 < after["com_dynamics"] / plan_residuals(fine)["com_dynamics"] < 4.5
    eq10 = (blended.omega - blended.omega_dot / blended.omega)[:, None] * (blended.dcm - blended.vrp)
    assert np.max(np.abs(eq10 - blended.dcm_dot)) < 1e-12


def test_plan_file_carries_the_reverse_time_solution_and_the_window_length(plan, tmp_path):
    blended, _ = plan_with_mpc(plan, MpcParams(horizon=60))
    path = blended.save(tmp_path / "plan.npz")
    loaded = Plan.load(path)
    for key in ("dcm_rk2", "dcm_dot_rk2", "vrp_rk2"):
        assert np.array_equal(loaded.extra[key], blended.extra[key])
    assert int(loaded.extra["mpc_samples"]) == 61
    assert np.array_equal(loaded.dcm, blended.dcm)


def test_a_window_longer_than_the_plan_or_a_double_blend_is_rejected(plan):
    with pytest.raises(ConfigError, match="horizon"):
        mpc_window(plan, MpcParams(horizon=plan.n))
    params = MpcParams(horizon=20)
    blended = blend(plan, solve_mpc(mpc_window(plan, params), params))
    with pytest.raises(ConfigError, match="already blended"):
        blend(blended, solve_mpc(mpc_window(blended, params), params))
    with pytest.raises(ConfigError, match="mpc.solver"):
        solve_mpc(mpc_window(plan, params), params, solver="lu")


def test_constrained_blend_keeps_the_pushed_zmp_in_the_support_polygon():
    from tvdcm_ocp.planning.mpc import plan_with_constrained_mpc, zmp_constraints
    from tvdcm_ocp.planning.support_polygon import phase_polygons

    footsteps = walk_footsteps(2, 0.25)
    plan = plan_walk(footsteps)
    params = MpcParams()
    xi0 = plan.dcm[0] + [0.1, 0.0, 0.0]
    free, _ = plan_with_mpc(plan, params, xi0=xi0, xi_dot0=plan.dcm_dot[0])
    held, result = plan_with_constrained_mpc(plan, footsteps, params, xi0=xi0, xi_dot0=plan.dcm_dot[0], margin=0.0)
    polygons = phase_polygons(footsteps, plan.t[1:101])
    outside = lambda p: max(poly.distance_outside(z[:2])[0] for poly, z in zip(polygons, p.zmp[1:101]))  # noqa: E731
    assert outside(free) > 0.05 and outside(held) < 1e-6  # the blended plan's own zmp key
    assert int(held.extra["mpc_samples"]) == 101 and result.success
    assert zmp_constraints(plan, footsteps, params).n == 100
