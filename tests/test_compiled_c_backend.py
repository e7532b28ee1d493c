"""The compiled backend calls the C planner in place: the numbers of plan_function on the VM,
a cache found from the kernel's own inputs, plan_horizon's work by compiled C."""

from __future__ import annotations

import dataclasses
import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tvdcm_ocp.codegen import CodegenOptions
from tvdcm_ocp.compiled.horizon import OUTPUTS, CompiledHorizon
from tvdcm_ocp.compiled import CompiledPlanner, PlanBuffers
from tvdcm_ocp.dynamics.horizon import plan_horizon
from tvdcm_ocp.errors import ConfigError, InadmissiblePlanError
from tvdcm_ocp.planning import PlannerParams, plan_walk
from tvdcm_ocp.planning.mpc_problem import MpcParams
from tvdcm_ocp.planning.planner import initial_com, terminal_dcm
from tvdcm_ocp.references import SoleGeometry, ZmpParams, sample_references, walk_footsteps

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
    assert compiled.info.mode == "compiled" and compiled.info.library.suffix == ".so" and vm.info.mode == "vm"
    for trial in range(3):
        if trial:
            footsteps, params = _walk(rng), _params(rng)
        push = {} if trial == 0 else {"dcm0": plan_walk(footsteps, params).dcm[0] + rng.uniform(-0.04, 0.04, 3),
                                      "dcm_dot0": rng.uniform(-0.1, 0.1, 3), "com0": rng.uniform(-0.1, 0.1, 3)}
        a, b = compiled.plan(footsteps, params, **push), vm.plan(footsteps, params, **push)
        errors = _per_signal(a, b)
        # the C stages are the VM's expressions: the same operations in the same order, the same bits
        assert all(e == 0.0 for e in errors.values()), errors
        assert a.phase.dtype == b.phase.dtype and a.step_index.dtype == b.step_index.dtype
        assert all(getattr(a, k).shape == getattr(b, k).shape for k in KEYS) and set(a.extra) == set(b.extra)
    first = compiled.plan(footsteps, params)
    second = compiled.plan(footsteps, dataclasses.replace(params, com_height=params.com_height + 0.01))
    assert all(np.array_equal(getattr(first, k), getattr(vm.plan(footsteps, params), k)) for k in KEYS)
    assert not np.shares_memory(first.dcm, second.dcm)  # every plan owns its arrays
    assert np.all(first.com[0] == initial_com(footsteps, params.com_height))


def test_c_planner_refuses_a_non_finite_initial_com_naming_the_coordinate(options):
    rng = np.random.default_rng(8)
    footsteps, params = _walk(rng), _params(rng)
    planner = CompiledPlanner.for_footsteps(footsteps, params, None, options)
    with pytest.raises(ConfigError, match=r"com0\[1\]: .*non-finite"):
        planner.plan(footsteps, params, com0=np.array([0.0, math.nan, 0.9]))
    with pytest.raises(ConfigError, match=r"dcm_dot0\[2\]: .*non-finite"):
        CompiledPlanner.for_footsteps(footsteps, params, MpcParams(horizon=10), options).plan(
            footsteps, params, dcm0=np.zeros(3), dcm_dot0=[0.0, 0.0, math.inf])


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


def test_plan_returns_plans_owning_their_memory_and_plan_into_writes_the_callers_buffers(options):
    rng = np.random.default_rng(13)
    footsteps, params = _walk(rng), _params(rng)
    planner = CompiledPlanner.for_footsteps(footsteps, params, MpcParams(horizon=20), options)
    push = lambda: {"dcm0": rng.uniform(-0.1, 0.1, 3), "dcm_dot0": rng.uniform(-0.1, 0.1, 3)}  # noqa: E731
    first, first_push = planner.plan(footsteps, params, **(a := push())), a
    snapshot = first.dcm.copy()
    for _ in range(3):
        planner.plan(footsteps, params, **push())
    np.testing.assert_array_equal(first.dcm, snapshot)  # fresh memory per plan: nothing overwrites it
    buffers = planner.buffers()
    assert isinstance(buffers, PlanBuffers) and buffers.capacity == planner.capacity
    into = planner.plan_into(buffers, footsteps, params, **first_push)
    assert np.shares_memory(into.dcm, buffers.array) and np.array_equal(into.dcm, snapshot)
    for key in KEYS:
        np.testing.assert_array_equal(getattr(into, key), getattr(first, key), err_msg=key)
    again = planner.plan_into(buffers, footsteps, params, **push())  # the same memory, the new plan
    assert np.shares_memory(again.dcm, into.dcm) and not np.array_equal(into.dcm, snapshot)
    with pytest.raises(ConfigError, match="buffers"):
        planner.plan_into(PlanBuffers(planner.capacity + 1), footsteps, params)


def _timed_walk(ss: float, n_steps=3):
    return walk_footsteps(n_steps, stride=0.2, heights=[0.0, 0.05, 0.08][:n_steps], turn_radius=1.5, ds_duration=0.25,
                          ss_duration=ss, final_ds_duration=0.3, final_hold=0.1)


def test_one_planner_plans_any_sample_count_up_to_its_capacity_as_numpy_does(options):
    params = PlannerParams(dt=0.01, com_height=0.82, mass=70.0)
    longest = _timed_walk(0.8)
    mpc = MpcParams(horizon=25)
    planner = CompiledPlanner.for_footsteps(longest, params, mpc, options)
    from tvdcm_ocp.planning.mpc import plan_with_mpc

    for ss in (0.8, 0.73, 0.61, 0.5):  # other step timings: fewer samples, odd and even remainders
        footsteps = _timed_walk(ss)
        plan = planner.plan(footsteps, params)
        truth, _ = plan_with_mpc(plan_walk(footsteps, params), mpc)
        assert plan.n == truth.n < planner.capacity or ss == 0.8
        assert _worst(plan, truth) <= 1e-10, ss
        np.testing.assert_array_equal(plan.t, truth.t)
    too_long = _timed_walk(0.9)
    with pytest.raises(ConfigError, match=rf"planner.dt: .*sample count outside .* = \[26, {planner.capacity}\]"):
        planner.plan(too_long, params)
    with pytest.raises(ConfigError, match=r"planner.dt"):  # dt underflows: no representable sample count
        planner.plan(longest, PlannerParams(dt=1e-320))


def test_desired_moments_shift_the_ecmp_as_eq_14_and_the_plan_equals_numpys(options):
    from tvdcm_ocp.planning.mpc import plan_with_mpc
    from tvdcm_ocp.references.polynomials import PiecewisePolynomial

    footsteps = _timed_walk(0.7)
    moments = PiecewisePolynomial(np.array([0.0, 1.1, 2.5, 4.0]),
                                  np.array([[[2.0, -3.0], [4.0, 1.0]], [[-1.0, 5.0], [0.5, -2.0]], [[3.0, 0.0], [0.0, 1.0]]]))
    params = PlannerParams(dt=0.01, mass=75.0, moments=moments)
    for mpc in (None, MpcParams(horizon=30)):
        plan = CompiledPlanner.for_footsteps(footsteps, params, mpc, options).plan(footsteps, params)
        truth = plan_walk(footsteps, params)
        if mpc is not None:
            truth, _ = plan_with_mpc(truth, mpc)
        assert _worst(plan, truth) <= 1e-10
        # eq. 14 in the test: the eCMP offset is (tau_y, -tau_x, 0) / (m (g + zdd)) of the references
        tau = moments(plan.t)
        scale = 1.0 / (params.mass * (9.81 + plan.com_height_ref[:, 2]))
        offset = np.column_stack([tau[:, 1] * scale, -tau[:, 0] * scale, np.zeros(plan.n)])
        np.testing.assert_allclose(plan.ecmp - plan.zmp, offset, rtol=0, atol=1e-12)
        assert np.max(np.abs(offset)) > 1e-3  # the moments move it


def _numpy_error(footsteps, params) -> InadmissiblePlanError:
    with pytest.raises(InadmissiblePlanError) as err:
        plan_walk(footsteps, params)
    return err.value


@pytest.mark.parametrize("case", ["free_fall", "below_ecmp"])
def test_each_inadmissible_plan_reports_the_c_planners_own_status_at_the_numpy_planners_footstep_and_time(
        options, case):
    if case == "free_fall":  # a 0.6 m drop in a 0.2 s single support: zdd < -g
        footsteps = walk_footsteps(2, stride=0.2, heights=[-0.6, -0.6], ds_duration=0.3, ss_duration=0.2,
                                   final_ds_duration=0.3)
        params, match = PlannerParams(dt=0.01), r"footsteps.steps\[1\].ss_duration: .*free fall"
    else:  # a 0.3 m step up under a 5 cm CoM height: the ZMP rises above the CoM in double support
        footsteps = walk_footsteps(2, stride=0.2, heights=[0.3, 0.3], ds_duration=0.3, ss_duration=0.9,
                                   final_ds_duration=0.3)
        params, match = PlannerParams(dt=0.01, com_height=0.05), r"footsteps.steps\[1\]: .*not above the eCMP"
    truth = _numpy_error(footsteps, params)
    for backend in (options, CodegenOptions(mode="vm")):
        planner = CompiledPlanner.for_footsteps(footsteps, params, None, backend)
        with pytest.raises(InadmissiblePlanError, match=match) as err:
            planner.plan(footsteps, params)
        assert (err.value.field, err.value.time) == (truth.field, truth.time)


def test_every_function_in_compiled_is_at_most_60_lines_and_every_class_at_most_200():
    import ast

    too_long = []
    for path in sorted((ROOT / "tvdcm_ocp" / "compiled").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                limit = 200 if isinstance(node, ast.ClassDef) else 60
                if node.end_lineno - node.lineno + 1 > limit:
                    too_long.append(f"{path.name}:{node.name} ({node.end_lineno - node.lineno + 1} lines)")
    assert too_long == []


def test_the_compiled_planner_holds_no_refcount_tricks_identity_caches_or_skipped_constructors():
    sources = {p.name: p.read_text() for p in (ROOT / "tvdcm_ocp" / "compiled").glob("*.py")}
    for name, text in sources.items():
        for pattern in (r"getrefcount", r"object\.__new__", r"\bid\(", r"WeakKeyDictionary", r"from_checked_arrays"):
            assert not re.search(pattern, text), (name, pattern)
