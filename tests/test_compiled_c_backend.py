"""The compiled backend calls the C planner in place: the numbers of plan_function on the VM,
a cache found from the kernel's own inputs, plan_horizon's work by compiled C."""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tvdcm_ocp.codegen import CodegenOptions
from tvdcm_ocp.compiled.horizon import OUTPUTS, CompiledHorizon
from tvdcm_ocp.compiled.planner import CompiledPlanner, _initial_com_values
from tvdcm_ocp.dynamics.horizon import plan_horizon
from tvdcm_ocp.errors import InadmissiblePlanError
from tvdcm_ocp.planning import PlannerParams, plan_walk
from tvdcm_ocp.planning.mpc_problem import MpcParams
from tvdcm_ocp.planning.planner import initial_com, terminal_dcm
from tvdcm_ocp.references import FootPose, SoleGeometry, ZmpParams, sample_references, walk_footsteps
from tvdcm_ocp.references.footsteps import FootstepPlan

ROOT = Path(__file__).resolve().parents[1]
KEYS = ("t", "omega", "omega_dot", "alpha", "zmp", "ecmp", "vrp", "dcm", "dcm_dot", "com", "com_dot", "com_ddot",
        "force", "com_height_ref", "phase", "step_index")

pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="needs a C compiler")


@pytest.fixture(scope="module")
def options(tmp_path_factory):
    return CodegenOptions(cache_dir=tmp_path_factory.mktemp("c_backend_cache"))


def _walk(rng, n_steps=3):
    return walk_footsteps(n_steps, stride=rng.uniform(0.1, 0.3), heights=list(np.cumsum(rng.uniform(-0.05, 0.1, n_steps))),
                          turn_radius=float(rng.uniform(0.8, 3.0)), ds_duration=0.3, ss_duration=0.7,
                          sole=SoleGeometry(rng.uniform(0.07, 0.11), rng.uniform(0.09, 0.13), 0.12),
                          final_ds_duration=0.3, final_hold=0.23)


def _params(rng):
    return PlannerParams(dt=0.01, com_height=rng.uniform(0.75, 0.95), mass=rng.uniform(50, 100),
                         zmp=ZmpParams(rng.uniform(-0.03, 0.02), rng.uniform(0.0, 0.06)))


# The exported C's contract with plan_function (issue 11): every signal within 1e-12 of it relative
# to the signal's own largest magnitude (normwise; a signal that is zero throughout must be zero);
# the reverse-time plan, which the MPC window amplifies ~1e5-fold (a last-bit change of the
# terminal DCM velocity moves the window's DCM velocity by ~2e-11), to the bit.
BIT_EXACT = ("t", "omega", "omega_dot", "alpha", "zmp", "vrp", "dcm", "dcm_dot", "phase", "step_index")


def _per_signal(a, b) -> dict[str, float]:
    """max |a - b| / max |b| per plan array (max |a - b| where b is zero throughout)."""
    out = {}
    for key in KEYS:
        x, y = np.asarray(getattr(a, key), float), np.asarray(getattr(b, key), float)
        scale = float(np.max(np.abs(y)))
        out[key] = float(np.max(np.abs(x - y))) / (scale if scale > 0 else 1.0)
    for key in b.extra:
        if key != "mpc_samples":
            scale = float(np.max(np.abs(b.extra[key])))
            out[key] = float(np.max(np.abs(a.extra[key] - b.extra[key]))) / (scale if scale > 0 else 1.0)
    return out


def _worst(a, b) -> float:
    """Largest difference over every plan array, relative to max(1, |b|)."""
    out = 0.0
    for key in KEYS:
        x, y = np.asarray(getattr(a, key), float), np.asarray(getattr(b, key), float)
        out = max(out, float(np.max(np.abs(x - y)) / max(1.0, np.max(np.abs(y)))))
    for key in b.extra:
        if key != "mpc_samples":
            out = max(out, float(np.max(np.abs(a.extra[key] - b.extra[key]))))
    return out


@pytest.mark.parametrize("horizon", [0, 30])
def test_compiled_planner_is_the_c_library_and_plans_plan_functions_numbers_on_the_vm(options, horizon):
    rng = np.random.default_rng(21 + horizon)
    footsteps, params = _walk(rng), _params(rng)
    mpc = MpcParams(horizon=horizon) if horizon else None
    compiled = CompiledPlanner.for_footsteps(footsteps, params, mpc, options)
    vm = CompiledPlanner.for_footsteps(footsteps, params, mpc, CodegenOptions(mode="vm"))
    assert compiled.info.mode == "compiled" and compiled.info.library.suffix == ".so" and compiled.kernel is None
    for trial in range(3):
        if trial:
            footsteps, params = _walk(rng), _params(rng)
        push = {} if trial == 0 else {"dcm0": plan_walk(footsteps, params).dcm[0] + rng.uniform(-0.04, 0.04, 3),
                                      "dcm_dot0": rng.uniform(-0.1, 0.1, 3), "com0": rng.uniform(-0.1, 0.1, 3)}
        a, b = compiled.plan(footsteps, params, **push), vm.plan(footsteps, params, **push)
        errors = _per_signal(a, b)
        # the forward CoM recursion and the outputs hoist constants (measured <= 2e-14)
        assert max(errors.values()) <= 1e-12, errors
        assert all(errors[k] == 0.0 for k in BIT_EXACT + ("dcm_rk2", "dcm_dot_rk2", "vrp_rk2") if k in errors), errors
        assert a.phase.dtype == b.phase.dtype and a.step_index.dtype == b.step_index.dtype
        assert all(getattr(a, k).shape == getattr(b, k).shape for k in KEYS) and set(a.extra) == set(b.extra)
    first = compiled.plan(footsteps, params)
    second = compiled.plan(footsteps, dataclasses.replace(params, com_height=params.com_height + 0.01))
    assert not np.shares_memory(first.dcm, second.dcm)  # every plan owns its arrays
    assert np.all(first.com[0] == initial_com(footsteps, params.com_height))


def test_initial_com_on_floats_is_the_numpy_initial_com_to_the_bit():
    rng = np.random.default_rng(4)
    for _ in range(50):
        left = FootPose(*rng.uniform(-2, 2, 3), yaw=rng.uniform(-3.2, 3.2))
        right = FootPose(*rng.uniform(-2, 2, 3), yaw=rng.uniform(-3.2, 3.2))
        plan = FootstepPlan(initial_left=left, initial_right=right, steps=(),
                            sole=SoleGeometry(rng.uniform(0.05, 0.12), rng.uniform(0.08, 0.15), 0.12))
        height = rng.uniform(0.6, 1.0)
        assert _initial_com_values(plan, height) == tuple(initial_com(plan, height).tolist())


def test_c_planner_refuses_a_non_finite_initial_com_as_inadmissible(options):
    rng = np.random.default_rng(8)
    footsteps, params = _walk(rng), _params(rng)
    planner = CompiledPlanner.for_footsteps(footsteps, params, None, options)
    with pytest.raises(InadmissiblePlanError):
        planner.plan(footsteps, params, com0=np.array([0.0, math.nan, 0.9]))


_SECOND_PROCESS = """
import json, sys
import casadi as ca
import tvdcm_ocp.planning.pipeline_casadi as pc
from tvdcm_ocp.codegen import CodegenOptions
from tvdcm_ocp.compiled.planner import CompiledPlanner
from tvdcm_ocp.planning.planner import PlannerParams
from tvdcm_ocp.references import walk_footsteps

calls = {"c_stages": 0, "plan_function": 0, "CodeGenerator": 0}
def counted(name, fn):
    def wrapper(*args, **kwargs):
        calls[name] += 1
        return fn(*args, **kwargs)
    return wrapper
pc.c_stages = counted("c_stages", pc.c_stages)
pc.plan_function = counted("plan_function", pc.plan_function)
ca.CodeGenerator = counted("CodeGenerator", ca.CodeGenerator)
flags = tuple(sys.argv[2].split()) if len(sys.argv) > 2 else None
options = CodegenOptions(cache_dir=sys.argv[1]) if flags is None else CodegenOptions(cache_dir=sys.argv[1], flags=flags)
footsteps = walk_footsteps(2, stride=0.2, ds_duration=0.3, ss_duration=0.7, final_ds_duration=0.3, final_hold=0.2)
params = PlannerParams(dt=0.01)
planner = CompiledPlanner.for_footsteps(footsteps, params, None, options)
plan = planner.plan(footsteps, params)
print(json.dumps({"built": planner.info.built, "key": planner.info.key, "calls": calls,
                  "dcm0": plan.dcm[0].tolist()}))
"""


def _run(cache: Path, *flags: str) -> dict:
    out = subprocess.run([sys.executable, "-c", _SECOND_PROCESS, str(cache), *flags], capture_output=True, text=True,
                         check=True, cwd=ROOT)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_a_second_process_finds_the_cached_library_without_building_the_graph_and_a_changed_flag_misses(tmp_path):
    first = _run(tmp_path)
    assert first["built"] and first["calls"]["c_stages"] == 1 and first["calls"]["CodeGenerator"] == 1
    second = _run(tmp_path)
    assert not second["built"] and second["key"] == first["key"]
    assert second["calls"] == {"c_stages": 0, "plan_function": 0, "CodeGenerator": 0}
    assert second["dcm0"] == first["dcm0"]
    other = _run(tmp_path, "-O1 -fPIC -shared")
    assert other["built"] and other["key"] != first["key"] and other["calls"]["c_stages"] == 1
    assert other["dcm0"] == first["dcm0"]  # -O1 does the same operations


def test_compiled_horizon_computes_plan_horizons_numbers(options):
    rng = np.random.default_rng(2)
    footsteps, params = _walk(rng, n_steps=4), _params(rng)
    refs = sample_references(footsteps, dt=params.dt, com_height=params.com_height, mass=params.mass, zmp=params.zmp)
    n = refs.t.size
    assert (n - 1) % 8  # the remainder block is exercised
    omega_f = math.sqrt(refs.alpha2[-1])
    xi_f = terminal_dcm(footsteps, refs.ecmp[-1], refs.alpha2[-1])
    com0 = initial_com(footsteps, params.com_height)
    horizon = CompiledHorizon(n, options)
    out = horizon(refs.alpha2, refs.ecmp, omega_f, xi_f, com0, params.mass, params.dt)
    truth = plan_horizon(n)(refs.alpha2[None], refs.ecmp.T, omega_f, xi_f, com0, params.mass, params.dt)
    for name, value in zip(OUTPUTS, truth):
        value = np.array(value).T.reshape(out[name].shape)
        # the regrouped Heun steps of plan_function against plan_horizon's textbook form
        assert np.max(np.abs(out[name] - value)) <= 1e-12 * max(1.0, np.max(np.abs(value))), name
    again = horizon(refs.alpha2, refs.ecmp, omega_f, xi_f, com0, params.mass, params.dt)
    assert not np.shares_memory(out["dcm"], again["dcm"]) and np.array_equal(out["dcm"], again["dcm"])


def test_a_plan_keeps_its_numbers_while_it_or_any_view_of_it_lives_and_dropped_plans_lend_their_buffer(options):
    rng = np.random.default_rng(13)
    footsteps, params = _walk(rng), _params(rng)
    planner = CompiledPlanner.for_footsteps(footsteps, params, MpcParams(horizon=20), options)
    push = lambda: {"dcm0": rng.uniform(-0.1, 0.1, 3), "dcm_dot0": rng.uniform(-0.1, 0.1, 3)}  # noqa: E731
    held = planner.plan(footsteps, params, **push())
    kept = {"plan": held, "slice": planner.plan(footsteps, params, **push()).dcm[5:9],
            "extra": planner.plan(footsteps, params, **push()).extra["vrp_rk2"],
            "replaced": planner.plan(footsteps, params, **push()).replace(mass=1.0).com,
            "memoryview": memoryview(planner.plan(footsteps, params, **push()).force)}
    snapshot = {k: np.array(v.dcm if k == "plan" else v) for k, v in kept.items()}
    for _ in range(12):  # more plans than buffers kept for reuse
        planner.plan(footsteps, params, **push())
    for key, value in kept.items():
        np.testing.assert_array_equal(np.array(value.dcm if key == "plan" else value), snapshot[key], err_msg=key)
    addresses = set()
    for _ in range(5):
        addresses.add(planner.plan(footsteps, params, **push()).dcm.__array_interface__["data"][0])
    assert len(addresses) == 1  # each dropped plan's buffer serves the next
