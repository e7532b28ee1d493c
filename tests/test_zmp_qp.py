"""Constrained MPC: the ZMP stays in the support polygon, for every supported conic backend."""

from __future__ import annotations

import numpy as np
import pytest

from tests.mpc_fixtures import reverse_time_plan
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.planning.mpc_problem import MpcParams, MpcWindow
from tvdcm_ocp.planning.riccati import solve_riccati
from tvdcm_ocp.planning.support_polygon import SoleRectangle, support_polygon
from tvdcm_ocp.planning.zmp_qp import BACKENDS, ZmpConstraints, ZmpQpParams, solve_zmp_qp, zmp_from_vrp

N = 40
# Fresh backend per solve (warm_start=False) wherever the test is not about warm starts: a cached
# solver keeps its state between tests, and OSQP re-solving the problem it just solved from its own
# warm state can stop at "solved inaccurate" (measured), which would make the tests order-dependent.
PLAN = reverse_time_plan()
# double support over both soles (the plan moves its eCMP from one sole centre to the other)
POLYGON = support_polygon([SoleRectangle((0.0, 0.1), 0.0, 0.11, 0.065),
                           SoleRectangle((0.2, -0.1), 0.0, 0.11, 0.065)], margin=0.01)
CONSTRAINTS = ZmpConstraints.from_polygons([POLYGON] * N)


def _window(push: float) -> MpcWindow:
    omega, omega_dot, dcm, dcm_dot, vrp = PLAN
    return MpcWindow.from_plan_arrays(N, omega, omega_dot, dcm, dcm_dot, vrp, dcm[0] + [push, push, 0.0],
                                      np.zeros(3), 0.005)


def _unconstrained_violation(window):
    free = solve_riccati(window, MpcParams(horizon=N))
    return free, float(np.max(CONSTRAINTS.violation(zmp_from_vrp(free.vrp, CONSTRAINTS.moment_offset))))


@pytest.mark.parametrize("backend", BACKENDS)
def test_with_inactive_constraints_the_constrained_mpc_equals_the_unconstrained_one(backend):
    window = _window(0.0)
    free, violation = _unconstrained_violation(window)
    assert violation == 0.0
    result = solve_zmp_qp(window, MpcParams(horizon=N), CONSTRAINTS, ZmpQpParams(backend=backend, warm_start=False))
    assert result.success and result.max_violation == 0.0
    # measured 7e-11 m (3e-9 m for osqp, 8e-11 m for hpipm)
    assert np.max(np.abs(result.solution.vrp - free.vrp)) < 1e-8
    assert np.max(np.abs(result.solution.dcm - free.dcm)) < 1e-8
    assert result.solution.total_cost == pytest.approx(free.total_cost, rel=1e-8)


@pytest.mark.parametrize("backend", BACKENDS)
def test_with_active_constraints_every_zmp_constraint_holds_at_the_solution(backend):
    window = _window(0.04)
    free, violation = _unconstrained_violation(window)
    assert violation > 0.05  # measured 6.1 cm outside the polygon without constraints
    result = solve_zmp_qp(window, MpcParams(horizon=N), CONSTRAINTS, ZmpQpParams(backend=backend, warm_start=False))
    # the ZMP is recomputed from a rollout of eq. 18 with the returned inputs, not read from the solver
    zmp = zmp_from_vrp(result.solution.vrp, CONSTRAINTS.moment_offset)
    assert np.max(POLYGON.signed_distance(zmp[1:])) <= 1e-6
    assert result.max_violation <= 1e-6 and np.max(result.slack) <= 1e-6
    assert result.solution.total_cost > free.total_cost  # the constraint costs something
    assert np.all(np.isfinite(result.solution.dcm)) and result.solve_time > 0


def test_all_backends_find_the_same_constrained_optimum():
    window = _window(0.04)
    sols = [solve_zmp_qp(window, MpcParams(horizon=N), CONSTRAINTS, ZmpQpParams(backend=b, warm_start=False)).solution
            for b in BACKENDS]
    for backend, s in zip(BACKENDS[1:], sols[1:]):
        # active-set and proximal backends to 1e-9 m; OSQP (first order + polish) measured 2.4e-6 m,
        # HPIPM (interior point, stops at residual 1e-9) 1.4e-6 m
        tol = 1e-5 if backend in ("osqp", "hpipm") else 1e-9
        assert np.max(np.abs(s.vrp - sols[0].vrp)) < tol, backend


def test_warm_start_reproduces_the_solution_with_fewer_active_set_iterations():
    window = _window(0.04)
    cold = solve_zmp_qp(window, MpcParams(horizon=N), CONSTRAINTS, ZmpQpParams(backend="qpoases", warm_start=False))
    options = ZmpQpParams(backend="qpoases")
    previous = solve_zmp_qp(_window(0.035), MpcParams(horizon=N), CONSTRAINTS, options)  # a nearby solve
    warm = solve_zmp_qp(window, MpcParams(horizon=N), CONSTRAINTS, options, warm=previous)
    assert np.max(np.abs(warm.solution.vrp - cold.solution.vrp)) < 1e-9
    assert 0 <= warm.iterations < cold.iterations


def test_a_polygon_the_zmp_cannot_stay_in_is_softened_not_failed():
    # a sole far from the plan: no input keeps the ZMP inside over the first samples
    far = support_polygon([SoleRectangle((1.0, 1.0), 0.3, 0.1, 0.05)])
    constraints = ZmpConstraints.from_polygons([far] * N)
    result = solve_zmp_qp(_window(0.0), MpcParams(horizon=N), constraints, ZmpQpParams(warm_start=False))
    assert result.success and result.max_violation > 0.5
    assert np.allclose(result.slack, result.violation, atol=1e-6)  # the slack is the violation


def test_the_stagewise_formulation_has_the_condensed_optimum():
    window = _window(0.04)
    condensed = solve_zmp_qp(window, MpcParams(horizon=N), CONSTRAINTS, ZmpQpParams(backend="proxqp"))
    stagewise = solve_zmp_qp(window, MpcParams(horizon=N), CONSTRAINTS,
                             ZmpQpParams(backend="proxqp", formulation="stagewise"))
    assert np.max(np.abs(stagewise.solution.vrp - condensed.solution.vrp)) < 1e-8  # measured 7.5e-11 m
    assert stagewise.max_violation <= 1e-9


@pytest.mark.parametrize("kw,field", [({"backend": "hpipm", "formulation": "condensed"}, "formulation"),
                                      ({"backend": "daqp", "formulation": "stagewise"}, "formulation"),
                                      ({"formulation": "banded"}, "formulation"), ({"backend": "gurobi"}, "backend"), ({"slack_linear_weight": 0.0}, "slack_linear_weight"),
                                      ({"max_iter": 0}, "max_iter")])
def test_bad_constrained_mpc_options_are_rejected(kw, field):
    with pytest.raises(ConfigError) as err:
        ZmpQpParams(**kw)
    assert err.value.field == field


def test_one_polygon_per_window_sample_is_required():
    with pytest.raises(ConfigError, match="polygons"):
        solve_zmp_qp(_window(0.0), MpcParams(horizon=N), ZmpConstraints.from_polygons([POLYGON] * (N - 1)))


def test_the_moment_offset_of_eq_14_shifts_the_constrained_point():
    # ZMP = VRP - d: constraining the ZMP in P with offset d is constraining the VRP in P + d
    d = np.array([0.03, -0.02])
    shifted = support_polygon([SoleRectangle((0.0 + d[0], 0.1 + d[1]), 0.0, 0.11, 0.065),
                               SoleRectangle((0.2 + d[0], -0.1 + d[1]), 0.0, 0.11, 0.065)], margin=0.01)
    with_offset = ZmpConstraints.from_polygons([POLYGON] * N, np.tile(d, (N + 1, 1)))
    no_offset = ZmpConstraints.from_polygons([shifted] * N)
    window = _window(0.04)
    for backend in ("daqp", "hpipm"):
        a = solve_zmp_qp(window, MpcParams(horizon=N), with_offset, ZmpQpParams(backend=backend, warm_start=False))
        b = solve_zmp_qp(window, MpcParams(horizon=N), no_offset, ZmpQpParams(backend=backend, warm_start=False))
        # the same QP up to the rounding of the shifted halfspaces: measured 4.1e-14 m (daqp),
        # 1.1e-16 m (hpipm); 1e-9 is hpipm's stopping residual (ZmpQpParams.tolerance)
        assert np.max(np.abs(a.solution.vrp - b.solution.vrp)) < 1e-9
        assert np.allclose(a.zmp, a.solution.vrp[:, :2] - d, atol=1e-15)
        assert a.max_violation <= 1e-9  # measured 1.5e-13 m (daqp), 2.8e-17 m (hpipm)
