"""CoM-height/omega NLP: keeps omega > rho and omega^2 - omega_dot > beta where the nominal plan cannot."""

from __future__ import annotations

import numpy as np
import pytest

from reference_numpy import omega_reverse_rk2
from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import ConfigError, InadmissiblePlanError, SolverError
from tvdcm_ocp.planning import PlannerParams, plan_walk
from tvdcm_ocp.planning.omega_nlp import (
    OmegaBounds,
    OmegaNlpParams,
    height_reference,
    plan_with_height,
    reverse_time_omega,
    solve_omega_nlp,
)
from tvdcm_ocp.references import walk_footsteps

DT = 0.005
# two 0.3 m steps down in 0.4 s single supports: the quintic descends at 10.8 m/s^2 > g
FAST_STEP_DOWN = walk_footsteps(2, 0.25, heights=[-0.3, -0.3], ss_duration=0.4)


@pytest.fixture(scope="module")
def repaired():
    ref = height_reference(FAST_STEP_DOWN, DT, 0.85, 90.0)
    return ref, solve_omega_nlp(ref, OmegaBounds(rho=1.0, beta=2.0))


def test_the_fast_step_down_is_inadmissible_without_the_nlp(repaired):
    ref, _ = repaired
    assert ref.zdd.min() < -GRAVITY and ref.alpha2.min() < 0
    with pytest.raises(InadmissiblePlanError, match="faster than free fall"):
        plan_walk(FAST_STEP_DOWN)


def test_the_nlp_solution_keeps_both_bounds_and_the_height_limits(repaired):
    ref, result = repaired
    b = OmegaBounds(rho=1.0, beta=2.0)
    assert result.success
    assert result.omega.min() >= b.rho - 1e-9
    assert (result.omega**2 - result.omega_dot).min() >= b.beta - 1e-9
    gap = result.z - ref.z_ecmp
    assert gap.min() >= b.dz_min - 1e-9 and gap.max() <= b.dz_max + 1e-9
    assert result.active["beta"] > 0 and result.active_times["beta"][0] > 1.0  # during the second descent
    # least deviation: measured 3.8 mm from the nominal quintic
    assert 0 < result.max_height_change < 0.01


def _alpha2_and_heun_omega(result, ref):
    """eq. 13 on the solved height, and omega by the plain-numpy Heun loop of the test oracle."""
    alpha2 = (result.zdd + GRAVITY) / (result.z - ref.z_ecmp)
    return alpha2, *omega_reverse_rk2(alpha2, np.sqrt(alpha2[-1]), DT)


def test_the_nlp_solution_satisfies_the_rk2_omega_and_height_dynamics(repaired):
    ref, result = repaired
    alpha2, omega, omega_dot = _alpha2_and_heun_omega(result, ref)
    np.testing.assert_allclose(result.alpha2, alpha2, rtol=0, atol=1e-12)  # measured 0
    # IPOPT holds the RK2 rows to constr_viol_tol = 1e-10; measured 6.2e-13 (omega), 5.2e-12 (omega_dot)
    assert np.max(np.abs(omega - result.omega)) < 1e-9
    assert np.max(np.abs(omega_dot - result.omega_dot)) < 1e-9
    zd_trap = result.zd[:-1] + DT * 0.5 * (result.zdd[:-1] + result.zdd[1:])
    assert np.max(np.abs(zd_trap - result.zd[1:])) < 1e-9
    for arr, nominal in ((result.z, ref.z), (result.zd, ref.zd), (result.zdd, ref.zdd)):
        assert arr[0] == pytest.approx(nominal[0], abs=1e-12) and arr[-1] == pytest.approx(nominal[-1], abs=1e-12)


def test_the_repaired_height_gives_an_admissible_reverse_time_plan(repaired):
    ref, result = repaired
    plan = plan_with_height(FAST_STEP_DOWN, result, PlannerParams())
    alpha2, omega, _ = _alpha2_and_heun_omega(result, ref)
    np.testing.assert_allclose(plan.alpha**2, alpha2, rtol=0, atol=1e-12)  # the NLP's height: measured 3.6e-15
    assert np.max(np.abs(plan.omega - omega)) < 1e-12  # the same Heun recursion: measured 0
    assert np.max(np.abs(plan.omega - result.omega)) < 1e-9  # IPOPT's tolerance as above
    assert plan.force[:, 2].min() > 0  # the feet keep pushing: no flight phase


def test_a_tight_rho_bound_becomes_active_where_the_plan_would_break_it():
    ref = height_reference(walk_footsteps(2, 0.25, heights=[-0.25, -0.25], ss_duration=0.4), DT, 0.85, 90.0)
    assert reverse_time_omega(ref.alpha2, DT).min() < 2.7  # nominal omega dips to 2.63 1/s
    result = solve_omega_nlp(ref, OmegaBounds(rho=2.7, beta=2.0))
    assert result.active["rho"] > 0 and result.omega.min() >= 2.7 - 1e-9


@pytest.mark.parametrize("kw,field", [({"rho": 0.0}, "rho"), ({"beta": -1.0}, "beta"), ({"rho": float("nan")}, "rho"),
                                      ({"dz_min": 1.0, "dz_max": 0.9}, "dz_max")])
def test_non_positive_bounds_are_rejected(kw, field):
    with pytest.raises(ConfigError) as err:
        OmegaBounds(**kw)
    assert err.value.field == field


def test_bad_nlp_weights_are_rejected():
    with pytest.raises(ConfigError, match="jerk_weight"):
        OmegaNlpParams(jerk_weight=-1.0)


def test_an_infeasible_nlp_is_reported_as_a_solver_error(repaired):
    ref, _ = repaired
    # the plan starts and ends at the nominal height 0.85 m above the eCMP: dz_max = 0.7 excludes it
    with pytest.raises(SolverError) as err:
        solve_omega_nlp(ref, OmegaBounds(dz_min=0.5, dz_max=0.7))
    assert err.value.solver == "ipopt" and "Infeasible" in err.value.status
