"""The CoM height's early descent onto a lower foothold (planner.com_height_descent): C2, reaches the
lower height, the default bit-identical to the plain quintic; the CasADi references follow it; the
leg-reach check uses the planned touch-down height (a 0.30 m drop accepted iff reachable)."""

import numpy as np
import pytest

from tvdcm_ocp.control.walking.feasibility import LegGeometry, check_reach
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.experiments.planning_config import planner_params_from_config
from tvdcm_ocp.planning.references_casadi import pack_params, pack_window, reference_samples
from tvdcm_ocp.references import sample_references, walk_footsteps
from tvdcm_ocp.references.com_height import (ComHeightDescent, com_height_trajectory, initial_com_height,
                                             touchdown_com_heights)
from tvdcm_ocp.references.footsteps import PhaseKind
from tvdcm_ocp.references.polynomials import piecewise_hermite
from tvdcm_ocp.robot.talos import load_talos

H = 0.76
DROP = 0.30


def _step_down(drop=DROP, stride=0.25):
    """From the platform at z = 0 straight down ``drop`` (to z = -drop), then three steps there."""
    return walk_footsteps(4, stride=stride, step_width=0.17, heights=[-drop] * 4, ds_duration=0.32,
                          ss_duration=1.28, final_ds_duration=0.32, final_hold=0.5)


def _quintic_without_option(plan, height):
    """The height reference as it was before the option: the knots stance.z + height."""
    times, values = [0.0], [initial_com_height(plan, height)]
    z = values[0]
    for ph in plan.phases():
        if ph.kind is PhaseKind.SINGLE:
            z = ph.foot(ph.stance).z + height
        times.append(ph.t1)
        values.append(z)
    return piecewise_hermite(np.array(times), np.array(values)[:, None], order=5)


def test_the_default_is_the_plain_quintic_to_the_bit():
    plan = _step_down()
    t = np.arange(0.0, plan.duration, 0.005)
    old = _quintic_without_option(plan, H)
    for traj in (com_height_trajectory(plan, H), com_height_trajectory(plan, H, ComHeightDescent(0.0))):
        for d in range(3):
            assert np.array_equal(traj(t, d), old(t, d))
    refs = sample_references(plan, dt=0.005, com_height=H, mass=90.0, check=False)
    assert np.array_equal(refs.com_height[:, 0], old(refs.t, 0)[:, 0])


@pytest.mark.parametrize("fraction", [0.25, 0.5, 0.75])
def test_the_descent_is_c2_and_reaches_the_lower_height(fraction):
    plan = _step_down()
    traj = com_height_trajectory(plan, H, ComHeightDescent(fraction))
    phases = plan.phases()
    ss0, ss1 = [p for p in phases if p.kind is PhaseKind.SINGLE][:2]
    assert traj(np.array([ss0.t0]))[0, 0] == pytest.approx(H)
    # at the touch-down the CoM has taken `fraction` of the drop, after the next swing all of it
    assert traj(np.array([ss0.t1]))[0, 0] == pytest.approx(H - fraction * DROP, abs=1e-12)
    assert traj(np.array([ss1.t1]))[0, 0] == pytest.approx(H - DROP, abs=1e-12)
    assert touchdown_com_heights(plan, H, ComHeightDescent(fraction))[:2] == pytest.approx(
        [H - fraction * DROP, H - DROP])
    eps = 1e-7
    for ph in phases[:-1]:  # C2 across every phase boundary: z, zd, zdd agree from both sides
        for d in range(3):
            left, right = traj(np.array([ph.t1 - eps]), d)[0, 0], traj(np.array([ph.t1 + eps]), d)[0, 0]
            assert abs(left - right) < 1e-4, (ph, d)
    t = np.linspace(0.0, plan.duration, 4001)
    assert np.all(np.diff(traj(t, 0)[:, 0]) <= 1e-15)  # it only descends
    assert traj(t, 2)[:, 0].min() > -9.81


@pytest.mark.parametrize("fraction", [0.0, 0.5])
def test_the_casadi_references_follow_the_descent(fraction):
    plan, dt = _step_down(), 0.005
    refs = sample_references(plan, dt=dt, com_height=H, mass=90.0, descent=ComHeightDescent(fraction), check=False)
    out = reference_samples(len(plan.steps), refs.t.size, fraction)(
        pack_window(plan), pack_params(dt, H, 90.0, 0.0, 0.04))
    assert np.max(np.abs(np.array(out[2]).T - refs.com_height)) < 1e-12
    assert np.max(np.abs(np.array(out[3]).ravel() - refs.alpha2)) < 1e-10


def test_a_fraction_outside_0_1_is_refused_naming_the_field():
    with pytest.raises(ConfigError, match=r"planner.com_height_descent.fraction"):
        ComHeightDescent(1.5)
    with pytest.raises(ConfigError, match=r"planner.com_height_descent.fraction"):
        planner_params_from_config(Section({"com_height_descent": {"fraction": -0.1}}, "planner"))
    params = planner_params_from_config(Section({"com_height_descent": {"fraction": 0.5}}, "planner"))
    assert params.com_height_descent == ComHeightDescent(0.5)


@pytest.fixture(scope="module")
def legs():
    return LegGeometry.of(load_talos())


def test_reach_uses_the_planned_touch_down_height(legs):
    plan = _step_down()
    with pytest.raises(ConfigError, match=r"footsteps.steps\[0\]: out of reach: at touch-down the right hip is "
                                          r"0.8\d\d m from its ankle"):
        check_reach(plan, legs, H)  # the CoM still H above the platform foot
    with pytest.raises(ConfigError, match=r"footsteps.steps\[0\]: out of reach"):
        check_reach(plan, legs, H, descent=ComHeightDescent(0.25))  # lowered 7.5 cm: still too far
    check_reach(plan, legs, H, descent=ComHeightDescent(0.5))  # lowered 15 cm: the leg reaches
    with pytest.raises(ConfigError, match=r"footsteps.steps\[0\]: out of reach"):  # too long a stride anyway
        check_reach(_step_down(stride=0.45), legs, H, descent=ComHeightDescent(0.5))


def test_the_compiled_planner_plans_the_descent_as_numpy_does():
    from tvdcm_ocp.codegen import CodegenOptions
    from tvdcm_ocp.compiled.planner import CompiledPlanner
    from tvdcm_ocp.planning import PlannerParams, plan_walk

    plan = walk_footsteps(2, stride=0.25, step_width=0.17, heights=[-DROP] * 2, ds_duration=0.32,
                          ss_duration=1.28, final_ds_duration=0.32)
    params = PlannerParams(dt=0.01, com_height=H, mass=90.0, com_height_descent=ComHeightDescent(0.5))
    planner = CompiledPlanner.for_footsteps(plan, params, None, CodegenOptions(mode="vm"))
    a, b = plan_walk(plan, params), planner.plan(plan, params)
    for key in ("omega", "dcm", "com", "com_height_ref"):
        assert np.max(np.abs(a.arrays()[key] - b.arrays()[key])) < 1e-12
    with pytest.raises(ConfigError, match="planner.com_height_descent: this compiled planner was built for"):
        planner.plan(plan, PlannerParams(dt=0.01, com_height=H, mass=90.0))
