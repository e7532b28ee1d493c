"""Row generation ("rows", the default) returns the optimum of the slacked condensed QP it replaces."""

from __future__ import annotations

import numpy as np
import pytest

from tests.mpc_fixtures import reverse_time_plan
from tvdcm_ocp.planning.mpc_problem import (MpcParams, MpcWindow, condense, output_rows, rollout,
                                            stationarity_residual, transition)
from tvdcm_ocp.planning.riccati import solve_riccati
from tvdcm_ocp.planning.support_polygon import SoleRectangle, support_polygon
from tvdcm_ocp.planning.zmp_qp import ZmpConstraints, ZmpQpParams, condensed_factors, solve_zmp_qp

N = 40
PLAN = reverse_time_plan()
POLYGON = support_polygon([SoleRectangle((0.0, 0.1), 0.0, 0.11, 0.065),
                           SoleRectangle((0.2, -0.1), 0.0, 0.11, 0.065)], margin=0.01)
# a yawed single-support sole over the second half of the window: rows of two polygons are active
NARROW = support_polygon([SoleRectangle((0.1, 0.0), 0.4, 0.11, 0.065)], margin=0.01)
CONSTRAINTS = ZmpConstraints.from_polygons([POLYGON] * (N // 2) + [NARROW] * (N - N // 2))
PREVIOUS = ZmpQpParams(backend="daqp", formulation="condensed", warm_start=False)  # the formulation before


def _window(push_x: float, push_y: float) -> MpcWindow:
    omega, omega_dot, dcm, dcm_dot, vrp = PLAN
    return MpcWindow.from_plan_arrays(N, omega, omega_dot, dcm, dcm_dot, vrp, dcm[0] + [push_x, push_y, 0.0],
                                      np.zeros(3), 0.005)


@pytest.mark.parametrize("push", [(0.0, 0.0), (0.02, 0.0), (0.0, 0.04), (0.06, -0.05), (-0.1, 0.1)])
def test_row_generation_has_the_optimum_of_the_previous_slacked_formulation(push):
    window, params = _window(*push), MpcParams(horizon=N)
    rows = solve_zmp_qp(window, params, CONSTRAINTS, ZmpQpParams(warm_start=False))
    previous = solve_zmp_qp(window, params, CONSTRAINTS, PREVIOUS)
    # both are DAQP's exact active-set solutions of the same QP, 20-79 active rows: measured <= 3.7e-12 m
    # VRP, 2.5e-13 m DCM, 1.2e-12 relative cost
    assert np.max(np.abs(rows.solution.vrp - previous.solution.vrp)) < 1e-9
    assert np.max(np.abs(rows.solution.dcm - previous.solution.dcm)) < 1e-9
    assert rows.solution.total_cost == pytest.approx(previous.solution.total_cost, rel=1e-9)
    assert np.max(np.abs(rows.slack - previous.slack)) < 1e-9
    assert rows.max_violation <= 1e-9
    # the hard subproblems never see more rows than the full problem, and usually far fewer
    assert 0 <= rows.working_rows <= N * CONSTRAINTS.rows


def test_with_the_stage_wise_interior_point_too():
    window, params = _window(0.06, -0.05), MpcParams(horizon=N)
    rows = solve_zmp_qp(window, params, CONSTRAINTS, ZmpQpParams(warm_start=False))
    hpipm = solve_zmp_qp(window, params, CONSTRAINTS, ZmpQpParams(backend="hpipm", warm_start=False))
    assert np.max(np.abs(rows.solution.vrp - hpipm.solution.vrp)) < 1e-5  # HPIPM stops at residual 1e-9


def test_inactive_constraints_need_no_backend_call():
    window, params = _window(0.0, 0.0), MpcParams(horizon=N)
    far = ZmpConstraints.from_polygons([support_polygon([SoleRectangle((0.1, 0.0), 0.0, 2.0, 2.0)])] * N)
    result = solve_zmp_qp(window, params, far, ZmpQpParams(warm_start=False))
    assert result.rounds == 0 and result.working_rows == 0 and result.solve_time == 0.0
    free = solve_riccati(window, params)
    # measured 2.7e-10 m VRP, 1.4e-11 m DCM: the inputs carry the dense solve's cond(H) eps ~ 1e-8
    assert np.max(np.abs(result.solution.vrp - free.vrp)) < 1e-9
    assert np.max(np.abs(result.solution.dcm - free.dcm)) < 1e-10
    assert stationarity_residual(window, params, result.solution.u) < 1e-13  # measured 4.4e-15


def test_warm_start_from_a_nearby_solve_reuses_its_active_set_and_gives_the_same_optimum():
    params = MpcParams(horizon=N)
    options = ZmpQpParams()
    previous = solve_zmp_qp(_window(0.058, -0.048), params, CONSTRAINTS, options)
    cold = solve_zmp_qp(_window(0.06, -0.05), params, CONSTRAINTS, ZmpQpParams(warm_start=False))
    warm = solve_zmp_qp(_window(0.06, -0.05), params, CONSTRAINTS, options, warm=previous)
    assert np.array_equal(previous.lam_a > 0, cold.lam_a > 0)  # the same active rows (20)
    assert warm.status == "warm active set verified (KKT)" and warm.rounds == 0 and warm.solve_time == 0.0
    assert np.max(np.abs(warm.solution.vrp - cold.solution.vrp)) < 1e-12  # measured 6.5e-16 m
    assert np.max(np.abs(warm.lam_a - cold.lam_a)) < 1e-6 * np.max(cold.lam_a)


def test_a_stale_warm_active_set_is_rejected_and_row_generation_finds_the_optimum():
    params = MpcParams(horizon=N)
    options = ZmpQpParams()
    previous = solve_zmp_qp(_window(-0.1, 0.1), params, CONSTRAINTS, options)  # other rows active
    cold = solve_zmp_qp(_window(0.06, -0.05), params, CONSTRAINTS, ZmpQpParams(warm_start=False))
    warm = solve_zmp_qp(_window(0.06, -0.05), params, CONSTRAINTS, options, warm=previous)
    assert not np.array_equal(previous.lam_a > 0, cold.lam_a > 0)
    assert warm.status != "warm active set verified (KKT)" and warm.rounds >= 1
    assert np.max(np.abs(warm.solution.vrp - cold.solution.vrp)) < 1e-12


def test_an_unreachable_polygon_falls_back_to_the_slacked_qp():
    far = ZmpConstraints.from_polygons([support_polygon([SoleRectangle((1.0, 1.0), 0.3, 0.1, 0.05)])] * N)
    window, params = _window(0.0, 0.0), MpcParams(horizon=N)
    rows = solve_zmp_qp(window, params, far, ZmpQpParams(warm_start=False))
    previous = solve_zmp_qp(window, params, far, PREVIOUS)
    assert "slacked QP" in rows.status and rows.max_violation > 0.5
    assert np.max(np.abs(rows.solution.vrp - previous.solution.vrp)) < 1e-12  # the same QP, the same call


def test_a_cheap_slack_is_used_when_the_constraints_cost_more_than_its_penalty():
    # w1 below the hard QP's multipliers: the exact-penalty condition fails, the slacked QP decides
    window, params = _window(0.06, -0.05), MpcParams(horizon=N)
    cheap = dict(slack_linear_weight=1e-2, slack_quadratic_weight=1.0, warm_start=False)
    rows = solve_zmp_qp(window, params, CONSTRAINTS, ZmpQpParams(**cheap))
    previous = solve_zmp_qp(window, params, CONSTRAINTS, ZmpQpParams(backend="daqp", formulation="condensed", **cheap))
    assert "slacked QP" in rows.status and np.max(rows.slack) > 1e-3
    assert np.max(np.abs(rows.solution.vrp - previous.solution.vrp)) < 1e-12


def test_cached_factors_whiten_the_condensed_hessian_of_eq_19():
    window, params = _window(0.03, 0.01), MpcParams(horizon=N)
    fac, cond = condensed_factors(window, params), condense(window, params)
    assert condensed_factors(window, params) is fac  # built once per omega trajectory
    whitened = fac.l_inv_t.T @ cond.hessian @ fac.l_inv_t
    assert np.max(np.abs(whitened - np.eye(N))) < 1e-9  # measured 2e-12 (cond(H) ~ 1e7)
    assert np.array_equal(fac.whitened_gradient(window), fac.l_inv_t.T @ cond.gradient)
    assert np.allclose(fac.y_v @ np.linalg.solve(fac.l_inv_t, np.eye(N)), cond.phi_yu, rtol=0, atol=1e-9)


def test_the_vectorised_rollout_is_the_step_recursion_of_eq_18():
    window = _window(0.03, -0.02)
    u = np.random.default_rng(3).standard_normal((N, 3))
    a, b = transition(window.dt)
    x = np.zeros((N + 1, 2, 3))
    x[0] = np.stack([window.xi0, window.xi_dot0])
    for k in range(N):
        x[k + 1] = a @ x[k] + np.outer(b, u[k])
    vrp = np.einsum("ki,kia->ka", output_rows(window.omega, window.omega_dot), x)
    dcm, dcm_dot, vrp_fast = rollout(window, u)
    assert np.max(np.abs(dcm - x[:, 0])) < 1e-14 and np.max(np.abs(dcm_dot - x[:, 1])) < 1e-14
    assert np.max(np.abs(vrp_fast - vrp)) < 1e-14


@pytest.mark.parametrize("backend", ["daqp", "qpoases", "osqp", "proxqp", "hpipm"])
def test_a_cached_solver_re_solved_on_new_data_returns_the_new_optimum(backend):
    # the cached conic Functions are re-called with new data (Function.buffer() for all but hpipm,
    # whose buffered re-call returned the first call's solution): no state may leak between windows
    params = MpcParams(horizon=N)
    # OSQP (ADMM) at tolerance 1e-9 on this cond(H) ~ 1e7 QP needs more than the default 10000
    # iterations on 2 of these 3 windows, warm or cold (measured: "maximum iterations reached");
    # 100000 solves all three
    limit = {"max_iter": 100_000} if backend == "osqp" else {}
    options = ZmpQpParams(backend=backend, **limit)
    fresh = ZmpQpParams(backend=backend, warm_start=False, **limit)
    # the iterative backends stop at residual 1e-9 (ZmpQpParams.tolerance): measured <= 2.0e-8 m
    # (hpipm), 6.1e-9 m (osqp), 4.3e-13 m (proxqp) from DAQP's exact active-set optimum; the
    # active-set backends <= 6.7e-13 m. A leaked state would return the previous window's
    # optimum, centimetres away.
    tol = 1e-7 if backend in ("osqp", "hpipm", "proxqp") else 1e-9
    for push in [(0.0, 0.0), (0.03, 0.0), (0.06, -0.05)]:
        reused = solve_zmp_qp(_window(*push), params, CONSTRAINTS, options)
        cold = solve_zmp_qp(_window(*push), params, CONSTRAINTS, fresh)
        exact = solve_zmp_qp(_window(*push), params, CONSTRAINTS, PREVIOUS)
        assert np.max(np.abs(reused.solution.vrp - cold.solution.vrp)) < tol, push  # measured <= 7.2e-14
        assert np.max(np.abs(reused.solution.vrp - exact.solution.vrp)) < tol, push
