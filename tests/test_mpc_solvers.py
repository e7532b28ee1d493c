"""The dense Cholesky (paper) and O(N) Riccati solvers of eq. 19 return the same optimum."""

from __future__ import annotations

import numpy as np
import pytest

from tests.mpc_fixtures import random_window, reverse_time_plan
from tvdcm_ocp.planning.mpc_dense import solve_dense
from tvdcm_ocp.planning.mpc_problem import MpcParams, MpcWindow, condense, stationarity_residual
from tvdcm_ocp.planning.riccati import riccati_function, solve_riccati, solve_riccati_casadi

EPS = np.finfo(float).eps


def _rel(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b)


def _least_squares_inputs(window, params):
    """Third implementation: eq. 19 as a stacked least-squares problem solved by QR (cond(H)^0.5)."""
    qp = condense(window, params)
    sq, sr = np.sqrt(params.vrp_weight), np.sqrt(params.input_weight)
    sf = np.sqrt([params.terminal_dcm_weight, params.terminal_dcm_velocity_weight])[:, None]
    x_ref = np.stack([window.dcm[-1], window.dcm_dot[-1]])
    m = np.vstack([sq * qp.phi_yu, sf * qp.phi_xu[-2:], sr * np.eye(window.n)])
    d = np.vstack([-sq * (qp.phi_y0 @ qp.x0 - window.vrp[1:]), -sf * (qp.phi_x0[-2:] @ qp.x0 - x_ref),
                   np.zeros((window.n, 3))])
    return np.linalg.lstsq(m, d, rcond=None)[0]


@pytest.mark.parametrize("seed", [0, 1] + [pytest.param(s, marks=pytest.mark.slow) for s in range(2, 8)])
def test_riccati_and_dense_cholesky_agree_on_random_admissible_windows(seed):
    rng = np.random.default_rng(seed)
    window = random_window(rng, int(rng.integers(2, 161)))
    params = MpcParams(horizon=window.n, vrp_weight=rng.uniform(0.1, 10), input_weight=10 ** rng.uniform(-5, -2))
    dense, riccati = solve_dense(window, params), solve_riccati(window, params)
    # the planned trajectories (what the plan file carries) agree to 1e-9 relative
    for name in ("dcm", "dcm_dot", "vrp"):
        assert _rel(getattr(riccati, name), getattr(dense, name)) < 1e-9, name
    assert abs(riccati.total_cost - dense.total_cost) <= 1e-9 * dense.total_cost
    # the inputs agree to the dense solver's own forward error bound, cond(H) eps (measured ~1e-9)
    cond = np.linalg.cond(condense(window, params).hessian)
    assert _rel(riccati.u, dense.u) < 10 * cond * EPS
    # and the Riccati inputs match a QR least-squares solution of the same QP to 1e-9 relative
    assert _rel(riccati.u, _least_squares_inputs(window, params)) < 1e-9


@pytest.mark.parametrize("seed", range(4))
def test_both_solvers_satisfy_the_kkt_conditions_of_the_qp(seed):
    window = random_window(np.random.default_rng(100 + seed), 100)
    params = MpcParams()
    for solution in (solve_dense(window, params), solve_riccati(window, params)):
        assert stationarity_residual(window, params, solution.u) < 1e-12, solution.solver
    # the check can fail: a 1e-6 relative perturbation of the optimum is far from stationary
    assert stationarity_residual(window, params, 1.000001 * solve_riccati(window, params).u) > 1e-8


def test_casadi_riccati_function_equals_the_numpy_recursion():
    window = random_window(np.random.default_rng(7), 100)
    params = MpcParams(vrp_weight=2.0, input_weight=3e-4, terminal_dcm_weight=1e5, terminal_dcm_velocity_weight=1e3)
    a, b = solve_riccati(window, params), solve_riccati_casadi(window, params)
    assert np.max(np.abs(a.u - b.u)) <= 1e-10 * np.max(np.abs(a.u))
    assert np.max(np.abs(a.dcm - b.dcm)) < 1e-12


def test_mpc_returns_nearly_the_reference_when_it_starts_on_it():
    omega, omega_dot, dcm, dcm_dot, vrp = reverse_time_plan()
    window = MpcWindow.from_plan_arrays(100, omega, omega_dot, dcm, dcm_dot, vrp, dcm[0], dcm_dot[0], 0.005)
    default = solve_riccati(window, MpcParams())
    # measured: 1.2 mm DCM, 3.9 mm VRP; R = 1e-4 trades VRP tracking for a smoother DCM acceleration
    assert np.max(np.abs(default.dcm - window.dcm)) < 2e-3
    assert np.max(np.abs(default.vrp - window.vrp)) < 6e-3
    # with a tiny input weight the only remaining error is eq. 18 vs the RK2 plan (O(dt^2))
    tight = solve_riccati(window, MpcParams(input_weight=1e-9))
    assert np.max(np.abs(tight.dcm - window.dcm)) < 2e-5


@pytest.mark.parametrize("offset", [0.01, 0.05, 0.1])
def test_mpc_converges_onto_the_plan_by_the_end_of_the_window(offset):
    omega, omega_dot, dcm, dcm_dot, vrp = reverse_time_plan()
    xi0 = dcm[0] + offset
    window = MpcWindow.from_plan_arrays(100, omega, omega_dot, dcm, dcm_dot, vrp, xi0, np.zeros(3), 0.005)
    solution = solve_riccati(window, MpcParams())
    assert np.allclose(solution.dcm[0], xi0, rtol=0, atol=1e-15)  # starts at the measured state
    # measured terminal DCM error: 4.9e-7, 2.1e-6, 4.2e-6 m for 0.01, 0.05, 0.1 m offsets
    assert np.max(np.abs(solution.dcm[-1] - window.dcm[-1])) < 5e-5 * offset / 0.1
    assert np.max(np.abs(solution.dcm_dot[-1] - window.dcm_dot[-1])) < 1e-5


def test_casadi_riccati_function_is_a_loop_whose_size_does_not_grow_with_the_window():
    # mapaccum keeps the graph (and generated C, issue 4) at two loops instead of N unrolled steps
    sizes = {n: riccati_function(n).n_instructions() for n in (10, 100, 400)}
    assert len(set(sizes.values())) == 1, sizes
    assert not riccati_function(100).has_free()


def test_prediction_matrices_reproduce_a_rollout_of_eq_18():
    from tvdcm_ocp.planning.mpc_problem import prediction_matrices, rollout

    window = random_window(np.random.default_rng(3), 30)
    u = np.random.default_rng(4).normal(0, 2.0, (30, 3))
    phi_x0, phi_xu, phi_y0, phi_yu = prediction_matrices(window.omega, window.omega_dot, window.dt)
    x0 = np.stack([window.xi0, window.xi_dot0])
    states = (phi_x0 @ x0 + phi_xu @ u).reshape(30, 2, 3)
    dcm, dcm_dot, vrp = rollout(window, u)
    assert np.max(np.abs(states[:, 0] - dcm[1:])) < 1e-14
    assert np.max(np.abs(states[:, 1] - dcm_dot[1:])) < 1e-13
    assert np.max(np.abs(phi_y0 @ x0 + phi_yu @ u - vrp[1:])) < 1e-13
