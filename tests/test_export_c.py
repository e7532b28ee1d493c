"""``tvdcm export-c``: the C library builds warning-free and plans what Python plans."""

from __future__ import annotations

import dataclasses
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tvdcm_ocp.errors import InadmissiblePlanError
from tvdcm_ocp.experiments.cli import main
from tvdcm_ocp.experiments.config_file import load_yaml
from tvdcm_ocp.experiments.export_c import export_for, read_plan_text, write_request
from tvdcm_ocp.experiments.planning_config import footsteps_from_config, planner_params_from_config
from tvdcm_ocp.planning import plan_walk
from shipped_configs import PLANNABLE_CONFIGS

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = PLANNABLE_CONFIGS
STRICT = ["CC=gcc", "CFLAGS=-O2", "WARNINGS=-Wall -Wextra -Werror"]
KEYS = ("t", "omega", "omega_dot", "alpha", "zmp", "ecmp", "vrp", "dcm", "dcm_dot", "com", "com_dot", "com_ddot",
        "force", "com_height_ref", "phase", "step_index")

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None or shutil.which("make") is None,
                                reason="needs gcc and make")


def _weights(sec):
    """The config's MPC (MpcParams, None when it has ``mpc: false``)."""
    from tvdcm_ocp.experiments.planning import read_mpc

    mpc = read_mpc(sec)
    return None if mpc is None else mpc.params


def _capped(weights, horizon):
    return dataclasses.replace(weights, horizon=horizon) if weights is not None and horizon else None


def _python_plan(footsteps, params, mpc, dcm0=None, dcm_dot0=None):
    from tvdcm_ocp.planning.mpc import plan_with_mpc

    plan = plan_walk(footsteps, params)
    if mpc is not None:
        plan, _ = plan_with_mpc(plan, mpc, dcm0, dcm_dot0)
    return plan


def _build(out: Path) -> None:
    result = subprocess.run(["make", *STRICT], cwd=out, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "warning" not in (result.stdout + result.stderr).lower()


def _compare(c_plan: dict, plan) -> float:
    worst = 0.0
    for key in KEYS:
        ref = np.asarray(plan.arrays()[key], dtype=float)
        worst = max(worst, float(np.max(np.abs(c_plan[key] - ref)) / max(1.0, np.max(np.abs(ref)))))
    if "dcm_rk2" in plan.extra:
        for key in ("dcm_rk2", "dcm_dot_rk2", "vrp_rk2"):
            worst = max(worst, float(np.max(np.abs(c_plan[key] - plan.extra[key]))))
    return worst


# the fast tier builds two (flat; stairs with a turn: yaw != 0 and omega_dot != 0), CI all of them
FAST_CONFIGS = ("walk_flat", "fig4_stairs_turn")


@pytest.mark.parametrize("config", [c if c.stem in FAST_CONFIGS else pytest.param(c, marks=pytest.mark.slow)
                                    for c in CONFIGS], ids=lambda p: p.stem)
def test_exported_c_planner_builds_with_werror_and_matches_python_on_shipped_config(config, tmp_path):
    sec = load_yaml(config)
    footsteps = footsteps_from_config(sec.section("footsteps"))
    params = planner_params_from_config(sec.section("planner"))
    weights = _weights(sec)
    info = export_for(tmp_path, footsteps, params, weights)
    _build(tmp_path)
    weights = _capped(weights, info.mpc_horizon)
    run = subprocess.run(["./tvdcm_plan", "request.txt", "plan.txt"], cwd=tmp_path, capture_output=True, text=True)
    try:
        python_plan = _python_plan(footsteps, params, weights)
    except InadmissiblePlanError:  # a config that is inadmissible on purpose: C refuses it too
        assert run.returncode == 1 and "inadmissible" in run.stderr
        return
    assert run.returncode == 0, run.stderr
    c_plan = read_plan_text(tmp_path / "plan.txt")
    assert c_plan["t"].shape == (info.n_samples,)
    assert _compare(c_plan, python_plan) <= 1e-10
    # a push: the MPC starts from a measured DCM state away from the plan
    rk2 = plan_walk(footsteps, params)
    dcm0, dcm_dot0 = rk2.dcm[0] + np.array([0.03, -0.05, 0.01]), np.array([0.1, 0.0, 0.0])
    write_request(tmp_path / "push.txt", footsteps, params, weights, dcm0=dcm0, dcm_dot0=dcm_dot0)
    run = subprocess.run(["./tvdcm_plan", "push.txt", "push_plan.txt"], cwd=tmp_path, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    pushed = read_plan_text(tmp_path / "push_plan.txt")
    np.testing.assert_allclose(pushed["dcm"][0], dcm0, rtol=0, atol=1e-15)
    assert _compare(pushed, _python_plan(footsteps, params, weights, dcm0, dcm_dot0)) <= 1e-10


def test_exported_sources_hold_no_mutable_static_state_and_allocate_only_at_creation(tmp_path):
    footsteps, params = footsteps_from_config(load_yaml(CONFIGS[0]).section("footsteps")), \
        planner_params_from_config(load_yaml(CONFIGS[0]).section("planner"))
    export_for(tmp_path, footsteps, params)
    allowed = re.compile(r"\s*static\s+(const\s|inline\s|(int|void|casadi_real|casadi_int)\s+casadi_\w+\()")
    for name in ("tvdcm_stages.h", "tvdcm_planner.c"):
        text = (tmp_path / name).read_text()
        statics = [ln for ln in text.splitlines() if re.match(r"\s*static\s", ln) and not allowed.match(ln)
                   and not re.match(r"\s*static\s+(inline\s+)?\w+\s+\w+\(", ln)]  # function definitions
        assert statics == [], (name, statics[:3])
    planner_c = (tmp_path / "tvdcm_planner.c").read_text()
    assert planner_c.count("malloc(") == 1
    assert "tvdcm_planner* tvdcm_planner_create(void) {\n  void* memory = malloc(" in planner_c
    assert "malloc" not in (tmp_path / "tvdcm_stages.h").read_text()


def test_the_hand_written_driver_holds_no_arithmetic_of_the_method_and_no_simd(tmp_path):
    """Every number of the plan comes from the generated stages: the driver calls no math function,
    knows no physical constant or polynomial coefficient, multiplies, divides, adds or subtracts no
    double (its + and - index arrays and count samples), and uses no vector intrinsics."""
    driver = (ROOT / "tvdcm_ocp" / "compiled" / "c_planner" / "tvdcm_planner.c").read_text()
    code = re.sub(r"/\*.*?\*/", "", driver, flags=re.S)
    code = re.sub(r'"([^"\\]|\\.)*"', '""', code)
    for word in ("sqrt", "GRAVITY", "fabs", "floor", "__m128", "__m256", "_mm_", "intrin.h", "vector_size",
                 "__builtin_shufflevector", "target_clones"):
        assert word not in code, word
    defaults = re.search(r"void tvdcm_request_defaults\(tvdcm_request\* r\) \{.*?\n\}", code, flags=re.S)
    code = code.replace(defaults.group(0), "")  # the request's documented defaults: data
    literals = set(re.findall(r"(?<![\w.])\d+\.\d*(?:e[-+]?\d+)?", code))
    assert literals <= {"0.0", "1.0"}, literals  # the request checks: > 0, 0 or 1
    doubles = re.findall(r"\bdouble\s+(\w+)\s*=\s*([^;]+);", code)
    assert all(re.fullmatch(r"\(double\)\w+", value.strip()) for _, value in doubles), doubles


def test_exported_planner_plans_fewer_samples_and_refuses_more_than_its_capacity_with_its_code(tmp_path):
    sec = load_yaml(CONFIGS[0])
    footsteps = footsteps_from_config(sec.section("footsteps"))
    params = planner_params_from_config(sec.section("planner"))
    export_for(tmp_path, footsteps, params, None)
    _build(tmp_path)
    text = (tmp_path / "request.txt").read_text()
    coarse = dataclasses.replace(params, dt=2 * params.dt)  # half the samples: within the capacity
    (tmp_path / "coarse.txt").write_text(re.sub(r"^dt .*$", f"dt {coarse.dt!r}", text, flags=re.M))
    run = subprocess.run(["./tvdcm_plan", "coarse.txt", "coarse_plan.txt"], cwd=tmp_path, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    c_plan = read_plan_text(tmp_path / "coarse_plan.txt")
    assert _compare(c_plan, plan_walk(footsteps, coarse)) <= 1e-10
    for dt in ("0.5e-3", "1e-320"):  # more samples than the capacity; none representable
        (tmp_path / "bad.txt").write_text(re.sub(r"^dt .*$", f"dt {dt}", text, flags=re.M))
        run = subprocess.run(["./tvdcm_plan", "bad.txt"], cwd=tmp_path, capture_output=True, text=True)
        assert run.returncode == 2 and "TVDCM_CAPACITY" in run.stderr and "status -5" in run.stderr, run.stderr


def test_cli_export_c_writes_a_buildable_library(tmp_path, capsys):
    config = CONFIGS[0]
    assert main(["export-c", "--out", str(tmp_path / "lib"), "--config", str(config)]) == 0
    assert "wrote" in capsys.readouterr().out
    for name in ("tvdcm_stages.h", "tvdcm_planner.h", "tvdcm_planner.c", "main.c", "Makefile",
                 "request.txt", "README.md", "tvdcm_config.h"):
        assert (tmp_path / "lib" / name).is_file()


def test_exported_stages_compute_the_numbers_of_the_single_compiled_plan_function(tmp_path):
    """The C driver over the generated stages does the floating-point operations of ``plan_function``
    in the same order: MPC, a push and a sample count that leaves a remainder in both recursions."""
    from tvdcm_ocp.codegen import CodegenOptions
    from tvdcm_ocp.compiled.planner import CompiledPlanner

    sec = load_yaml(ROOT / "configs" / "mpc_push_fig4.yaml").section("base")
    footsteps = footsteps_from_config(sec.section("footsteps"))
    params = planner_params_from_config(sec.section("planner"))
    weights = _weights(sec)
    info = export_for(tmp_path, footsteps, params, weights)
    assert (info.n_samples - 1) % 8 and info.mpc_horizon > 0  # remainders and the MPC are exercised
    _build(tmp_path)
    weights = _capped(weights, info.mpc_horizon)
    rk2 = plan_walk(footsteps, params)
    dcm0, dcm_dot0 = rk2.dcm[0] + np.array([-0.02, 0.04, 0.0]), np.array([0.0, 0.1, 0.0])
    write_request(tmp_path / "push.txt", footsteps, params, weights, dcm0=dcm0, dcm_dot0=dcm_dot0)
    run = subprocess.run(["./tvdcm_plan", "push.txt", "plan.txt"], cwd=tmp_path, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    c_plan = read_plan_text(tmp_path / "plan.txt")  # %.17g: the doubles exactly
    planner = CompiledPlanner.for_footsteps(footsteps, params, weights, CodegenOptions(mode="vm"))  # plan_function
    compiled = planner.plan(footsteps, params, dcm0=dcm0, dcm_dot0=dcm_dot0)
    # the stages are plan_function's per-sample expressions: the same operations, the same bits
    for key in KEYS + ("dcm_rk2", "dcm_dot_rk2", "vrp_rk2"):
        ref = np.asarray(compiled.arrays()[key] if key in KEYS else compiled.extra[key], dtype=float)
        np.testing.assert_array_equal(c_plan[key], ref, err_msg=key)


def test_cli_export_c_capacity_sizes_the_planner_for_longer_plans_and_refuses_less_than_the_configs(tmp_path, capsys):
    config = CONFIGS[0]
    sec = load_yaml(config)
    footsteps = footsteps_from_config(sec.section("footsteps"))
    params = planner_params_from_config(sec.section("planner"))
    n = plan_walk(footsteps, params).n
    assert main(["export-c", "--out", str(tmp_path / "big"), "--config", str(config), "--capacity", str(2 * n)]) == 0
    assert f"#define TVDCM_CAPACITY {2 * n}\n" in (tmp_path / "big" / "tvdcm_config.h").read_text()
    _build(tmp_path / "big")
    slow = dataclasses.replace(params, dt=params.dt / 2)  # twice the samples: the capacity
    text = (tmp_path / "big" / "request.txt").read_text()
    (tmp_path / "big" / "fine.txt").write_text(re.sub(r"^dt .*$", f"dt {slow.dt!r}", text, flags=re.M))
    run = subprocess.run(["./tvdcm_plan", "fine.txt", "fine_plan.txt"], cwd=tmp_path / "big", capture_output=True,
                         text=True)
    if run.returncode == 1:  # this config is inadmissible at the finer dt too: the C says so as Python does
        with pytest.raises(InadmissiblePlanError):
            plan_walk(footsteps, slow)
        return
    assert run.returncode == 0, run.stderr
    c_plan = read_plan_text(tmp_path / "big" / "fine_plan.txt")
    assert c_plan["t"].shape == (plan_walk(footsteps, slow).n,)
    for bad in (str(n - 1), "100001"):
        assert main(["export-c", "--out", str(tmp_path / f"bad{bad}"), "--config", str(config), "--capacity", bad]) == 2
        assert "--capacity" in capsys.readouterr().err
        assert not (tmp_path / f"bad{bad}" / "tvdcm_planner.c").exists()
