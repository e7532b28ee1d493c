"""The whole planner as one CasADi Function: compiled, VM and the numpy planner agree."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tvdcm_ocp.codegen import CodegenOptions
from tvdcm_ocp.errors import ConfigError, InadmissiblePlanError
from tvdcm_ocp.experiments.config_file import load_yaml
from tvdcm_ocp.compiled.planner import CompiledPlanner
from tvdcm_ocp.experiments.planning_config import footsteps_from_config, planner_params_from_config
from tvdcm_ocp.planning import PlannerParams, plan_walk
from tvdcm_ocp.planning.mpc import plan_with_mpc
from tvdcm_ocp.planning.mpc_problem import MpcParams
from tvdcm_ocp.planning.pipeline_casadi import heun_affine, heun_omega_reverse, plan_function
from tvdcm_ocp.planning.references_casadi import pack_params, pack_window, reference_samples
from tvdcm_ocp.references import Side, SoleGeometry, ZmpParams, sample_references, walk_footsteps
from shipped_configs import PLANNABLE_CONFIGS

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = PLANNABLE_CONFIGS
FLOATS = ("t", "omega", "omega_dot", "alpha", "zmp", "ecmp", "vrp", "dcm", "dcm_dot", "com", "com_dot",
          "com_ddot", "force", "com_height_ref")


@pytest.fixture(scope="module")
def options(tmp_path_factory):
    return CodegenOptions(cache_dir=tmp_path_factory.mktemp("planner_cache"))


def _config(path):
    sec = load_yaml(path)
    return footsteps_from_config(sec.section("footsteps")), planner_params_from_config(sec.section("planner"))


def _random_walk(rng, n_steps=3):
    """Admissible random footsteps: stride, width, turn, foothold heights, first side; fixed timing."""
    return walk_footsteps(
        n_steps, stride=rng.uniform(0.1, 0.3), step_width=rng.uniform(0.18, 0.26),
        heights=list(np.cumsum(rng.uniform(-0.05, 0.12, n_steps))),
        turn_radius=float(rng.choice([-1.0, 1.0]) * rng.uniform(0.8, 3.0)),
        ds_duration=0.3, ss_duration=0.7, first_side=Side.LEFT if rng.uniform() < 0.5 else Side.RIGHT,
        sole=SoleGeometry(rng.uniform(0.07, 0.11), rng.uniform(0.09, 0.13), 0.12),
        final_ds_duration=0.3, final_hold=0.25)


def _random_params(rng, dt=0.01):
    return PlannerParams(dt=dt, com_height=rng.uniform(0.75, 0.95), mass=rng.uniform(50, 100),
                         zmp=ZmpParams(rng.uniform(-0.03, 0.02), rng.uniform(0.0, 0.06)))


def _max_relative_error(a, b) -> float:
    return max(float(np.max(np.abs(a.arrays()[k] - b.arrays()[k])) / max(1.0, np.max(np.abs(b.arrays()[k]))))
               for k in FLOATS)


@pytest.mark.parametrize("config", CONFIGS, ids=lambda p: p.stem)
def test_casadi_references_equal_the_numpy_references_on_every_shipped_config(config):
    footsteps, params = _config(config)
    packed = (pack_window(footsteps),
              pack_params(params.dt, params.com_height, params.mass, params.zmp.ds_end, params.zmp.ss_end))
    try:
        refs = sample_references(footsteps, dt=params.dt, com_height=params.com_height, mass=params.mass,
                                 zmp=params.zmp, descent=params.com_height_descent)
    except InadmissiblePlanError:  # inadmissible on purpose: the CasADi references show why
        from tvdcm_ocp.references.sampled import time_grid

        out = reference_samples(len(footsteps.steps), time_grid(footsteps.duration, params.dt).size,
                                params.com_height_descent.fraction)(*packed)
        assert np.min(np.array(out[2])[2] + 9.81) <= 0 or np.min(np.array(out[3])) <= 0
        return
    out = reference_samples(len(footsteps.steps), refs.t.size, params.com_height_descent.fraction)(*packed)
    t, zmp, height, alpha2, phase, step, duration, _ = (np.array(o) for o in out)
    np.testing.assert_array_equal(t.ravel(), refs.t)
    np.testing.assert_allclose(zmp.T, refs.zmp, rtol=0, atol=1e-12)
    np.testing.assert_allclose(height.T, refs.com_height, rtol=0, atol=1e-12 * np.abs(refs.com_height).max())
    np.testing.assert_allclose(alpha2.ravel(), refs.alpha2, rtol=1e-12)
    np.testing.assert_array_equal(phase.ravel(), refs.phase)
    np.testing.assert_array_equal(step.ravel(), refs.step_index)
    assert duration.item() == pytest.approx(footsteps.duration, rel=1e-14)


def test_regrouped_heun_steps_equal_the_symbolic_rk2_steps():
    from tvdcm_ocp.dynamics.symbolic import com_rk2_forward_step, dcm_rk2_reverse_step, omega_rk2_reverse_step

    rng = np.random.default_rng(0)
    for _ in range(100):
        w1, a1, a0, dt = 3.4 + rng.uniform(-1, 1), 11.5 + rng.uniform(-3, 3), 11.5 + rng.uniform(-3, 3), rng.uniform(1e-3, 1e-2)
        assert abs(heun_omega_reverse(w1, a1, a0, dt) - float(omega_rk2_reverse_step(w1, a1, a0, dt))) <= 1e-14 * w1
        x1, r1, r0 = rng.uniform(-1, 1, (3, 3))
        b1, b0 = rng.uniform(2, 5, 2)
        np.testing.assert_allclose(heun_affine(x1, r1, b1, r0, b0, dt),
                                   np.array(dcm_rk2_reverse_step(x1, r1, b1, r0, b0, dt)).ravel(), rtol=0, atol=1e-14)
        np.testing.assert_allclose(heun_affine(x1, r1, b1, r0, b0, dt),  # eq. 7 forward with b = omega, r = xi
                                   np.array(com_rk2_forward_step(x1, r1, b1, r0, b0, dt)).ravel(), rtol=0, atol=1e-14)


def test_compiled_vm_and_numpy_planners_agree_to_1e_12_on_random_admissible_footsteps(options):
    rng = np.random.default_rng(42)
    first, params = _random_walk(rng), _random_params(rng)
    compiled = CompiledPlanner.for_footsteps(first, params, None, options)
    vm = CompiledPlanner.for_footsteps(first, params, None, CodegenOptions(mode="vm"))
    assert compiled.info.mode == "compiled" and vm.info.mode == "vm"
    for trial in range(6):
        footsteps, params = (first, params) if trial == 0 else (_random_walk(rng), _random_params(rng))
        reference = plan_walk(footsteps, params)
        a, b = compiled.plan(footsteps, params), vm.plan(footsteps, params)
        assert _max_relative_error(a, reference) <= 1e-12
        assert _max_relative_error(b, reference) <= 1e-12
        assert _max_relative_error(a, b) <= 1e-13
        np.testing.assert_array_equal(a.phase, reference.phase)
        np.testing.assert_array_equal(a.step_index, reference.step_index)


def test_constant_omega_mode_matches_the_numpy_planner(options):
    rng = np.random.default_rng(3)
    footsteps = _random_walk(rng)
    params = PlannerParams(dt=0.01, omega_mode="constant")
    planner = CompiledPlanner.for_footsteps(footsteps, params, None, options)
    plan = planner.plan(footsteps, params)
    assert np.all(plan.omega == np.sqrt(9.81 / 0.85)) and np.all(plan.omega_dot == 0)
    assert _max_relative_error(plan, plan_walk(footsteps, params)) <= 1e-12


def test_compiled_mpc_pipeline_matches_the_vm_and_the_numpy_mpc_blend(options):
    rng = np.random.default_rng(11)
    footsteps, params = _random_walk(rng), _random_params(rng)
    weights = MpcParams(horizon=40)
    compiled = CompiledPlanner.for_footsteps(footsteps, params, weights, options)
    vm = CompiledPlanner.for_footsteps(footsteps, params, weights, CodegenOptions(mode="vm"))
    rk2 = plan_walk(footsteps, params)
    dcm0, dcm_dot0 = rk2.dcm[0] + rng.uniform(-0.05, 0.05, 3), rng.uniform(-0.1, 0.1, 3)
    a = compiled.plan(footsteps, params, dcm0=dcm0, dcm_dot0=dcm_dot0)
    b = vm.plan(footsteps, params, dcm0=dcm0, dcm_dot0=dcm_dot0)
    assert _max_relative_error(a, b) <= 1e-12
    reference, _ = plan_with_mpc(rk2, MpcParams(horizon=40), dcm0, dcm_dot0, solver="riccati")
    # eq. 19 has cond(H) ~ 1e7 (F = 1e6, R = 1e-4): rounding-level differences in the
    # reverse-time reference move its optimum by ~1e-12 relative (measured <= 3e-11)
    assert _max_relative_error(a, reference) <= 1e-9
    assert set(a.extra) == set(reference.extra)
    for key in ("dcm_rk2", "dcm_dot_rk2", "vrp_rk2"):
        np.testing.assert_allclose(a.extra[key], reference.extra[key], rtol=0, atol=1e-12)
    # without a measured state the window starts on the plan's own sample 0, as plan_with_mpc does
    default, _ = plan_with_mpc(rk2, MpcParams(horizon=40))
    assert _max_relative_error(compiled.plan(footsteps, params), default) <= 1e-9


def test_planner_rejects_a_footstep_plan_of_another_size(options):
    rng = np.random.default_rng(5)
    footsteps, params = _random_walk(rng), PlannerParams(dt=0.01)
    planner = CompiledPlanner.for_footsteps(footsteps, params, None, CodegenOptions(mode="vm"))
    with pytest.raises(ConfigError, match="footsteps.steps"):
        planner.plan(_random_walk(rng, n_steps=4), params)
    with pytest.raises(ConfigError, match="planner.dt"):  # more samples than the planner holds
        planner.plan(footsteps, PlannerParams(dt=0.005))


def test_inadmissible_footsteps_raise_the_numpy_planners_error(options):
    # a 0.6 m drop in a 0.2 s single support: zdd < -g
    footsteps = walk_footsteps(2, stride=0.2, heights=[-0.6, -0.6], ds_duration=0.3, ss_duration=0.2,
                               final_ds_duration=0.3)
    params = PlannerParams(dt=0.01)
    planner = CompiledPlanner.for_footsteps(footsteps, params, None, options)
    with pytest.raises(InadmissiblePlanError, match="free fall"):
        planner.plan(footsteps, params)


def test_generated_planner_source_has_no_mutable_static_state_and_stays_small():
    from tvdcm_ocp.codegen import generate_c
    import re

    source = generate_c(plan_function(3, 400, 50))
    statics = [line for line in source.splitlines() if re.match(r"\s*static\s", line)
               and not re.match(r"\s*static\s+(const\s|int\s+casadi_f\d+\(|casadi_real\s+casadi_\w+\(|"
                                r"casadi_int\s+casadi_\w+\(|void\s+casadi_\w+\()", line)]
    assert statics == []
    assert len(source) < 400_000
    assert len(generate_c(plan_function(3, 1600, 50))) < 4 * len(source)  # loops, not unrolled samples


def test_every_backend_gives_the_same_plan(options):
    from tvdcm_ocp.compiled.planner import plan_with_backend

    rng = np.random.default_rng(8)
    footsteps, params = _random_walk(rng), _random_params(rng)
    plans = {b: plan_with_backend(footsteps, params, b, options) for b in ("numpy", "vm", "compiled")}
    assert _max_relative_error(plans["compiled"], plans["numpy"]) <= 1e-12
    assert _max_relative_error(plans["vm"], plans["numpy"]) <= 1e-12
    with pytest.raises(ConfigError, match="planner.backend"):
        plan_with_backend(footsteps, params, "jit")
