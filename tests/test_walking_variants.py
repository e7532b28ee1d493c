"""The ZMP-constrained MPC variant on the walking robot: identical to the unconstrained MPC while no
constraint is active, and its ZMP stays in the support polygon where the unconstrained one leaves it."""

import dataclasses

import numpy as np
import pytest

from tvdcm_ocp.control.walking.controller import ZmpLimit
from tvdcm_ocp.sim.loop import Push
from tvdcm_ocp.sim.walk_metrics import walk_metrics
from tvdcm_ocp.sim.walking import simulate_walk
from walking_fixtures import walk_setup


def walk(variant: str, pushes=(), n_steps=2):
    setup = walk_setup(n_steps=n_steps, stride=0.25, replan="every_tick")
    setup = dataclasses.replace(setup, walking=dataclasses.replace(setup.walking, variant=variant, zmp=ZmpLimit()),
                                pushes=tuple(pushes))
    result = simulate_walk(setup)
    return result, walk_metrics(setup, result)


@pytest.mark.slow
def test_the_zmp_polygon_variant_walks_exactly_like_the_unconstrained_mpc_while_no_constraint_is_active():
    free, free_m = walk("unconstrained")
    con, con_m = walk("zmp_polygon")
    assert free_m["completed"] and con_m["completed"]
    assert con.controller.constraint_checks == len(con.loop.log["t"]) + len(con.controller.replans)
    assert con_m["constrained_mpc"]["active_solves"] == 0
    # the same optimum (a feasible unconstrained optimum is the constrained one): the same walk
    for key in ("dcm_ref", "vrp_cmd", "tau"):
        assert np.abs(con.loop.log[key] - free.loop.log[key]).max() <= 1e-9, key
    assert free_m["mpc_zmp_outside_polygon_m"]["max"] == 0.0


@pytest.mark.slow
def test_pushed_mid_swing_the_constrained_mpc_keeps_its_zmp_in_the_support_polygon():
    # right foot swings 0.32 .. 1.60 s; 0.3 m/s forward at mid-swing moves the DCM ~9 cm, past the toe
    push = [Push(0.96, (0.3, 0.0, 0.0))]
    _, free = walk("unconstrained", push)
    con_result, con = walk("zmp_polygon", push)
    assert free["mpc_zmp_outside_polygon_m"]["max"] > 0.02  # measured 0.084 m (233 ticks over 5 mm)
    # row generation solves the polygon rows exactly (DAQP, primal tolerance 1e-6 m; measured 4e-12 m)
    assert con["mpc_zmp_outside_polygon_m"]["max"] <= 1e-6
    assert con["constrained_mpc"]["active_solves"] > 0 and con["constrained_mpc"]["qp_failures"] == 0
    assert con["completed"], con["fall_reason"]
    # MuJoCo's CoP stays on the soles (5 mm: the contact points of the sole box sit at its corners)
    assert con["cop_outside_polygon_m"]["max"] <= 0.005


def _step_down_controller(bounds):
    from tvdcm_ocp.codegen import CodegenOptions
    from tvdcm_ocp.control.walking.controller import OmegaLimit, WalkingController, WalkingParams, preview
    from tvdcm_ocp.planning import PlannerParams
    from tvdcm_ocp.references.generators import walk_footsteps

    steps = walk_footsteps(2, 0.25, 0.17, heights=[-0.15, -0.15], ds_duration=0.32, ss_duration=1.28,
                           final_ds_duration=0.32, final_hold=0.3)
    params = WalkingParams(PlannerParams(dt=0.005, com_height=0.76, mass=90.27), variant="omega_bounds",
                           omega=OmegaLimit(bounds), codegen=CodegenOptions(mode="vm"))
    ctrl = WalkingController(steps, params)
    return ctrl, preview(steps, 0, (steps.initial_left, steps.initial_right), params.preview_steps)


def test_omega_bounds_keep_the_nominal_plan_while_the_bounds_hold_and_enforce_them_when_they_do_not():
    from tvdcm_ocp.planning.omega_nlp import OmegaBounds

    # the nominal 0.15 m drop keeps omega >= 3.24 1/s and omega^2 - omega_dot >= 10.3 1/s^2
    loose, steps = _step_down_controller(OmegaBounds(rho=2.5, beta=2.0))
    com0 = np.array([0.0, 0.0, 0.76])
    xi, xi_dot = com0 + np.array([0.01, 0.0, 0.0]), np.zeros(3)
    variant, planner = loose.replanner.variant, loose.replanner.planner_for(steps)
    nominal, checked = variant.plan(0.0, planner, steps, com0, xi, xi_dot)
    assert checked and loose.height_replans == []  # the compiled planner's plan, untouched
    expected = planner.plan(steps, loose.params.planner, com0=com0, dcm0=xi, dcm_dot0=xi_dot)
    assert np.array_equal(nominal.dcm, expected.dcm) and np.array_equal(nominal.omega, expected.omega)
    tight, _ = _step_down_controller(OmegaBounds(rho=3.4, beta=11.5))
    plan, checked = tight.replanner.variant.plan(0.0, tight.replanner.planner_for(steps), steps, com0, xi, xi_dot)
    assert not checked
    (replan,) = tight.height_replans
    assert replan.active["rho"] > 0 and replan.active["beta"] > 0
    lam = plan.omega**2 - plan.omega_dot  # the plan's omega is the NLP's (same RK2, same omega_f)
    assert plan.omega.min() >= 3.4 - 1e-9 and lam.min() >= 11.5 - 1e-9  # measured 1.0e-10 below: IPOPT tolerance
    assert np.abs(plan.dcm[0] - xi).max() <= 1e-12, "the MPC window starts from the measured DCM"
    assert np.abs(plan.com[0] - com0).max() <= 1e-12, "and the CoM from the measured CoM"
    assert "dcm_rk2" in plan.extra
