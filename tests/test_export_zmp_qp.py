"""``tvdcm export-c --zmp-qp daqp``: the exported fixed-structure ZMP-constrained window, compiled
from the exported C, has the optimum of the Python constrained MPC (``solve_zmp_qp``) and, where no
polygon row is active, that of the unconstrained MPC (Riccati)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from tvdcm_ocp.compiled.zmp_qp_export import weight_vector, write_zmp_qp
from tvdcm_ocp.planning.mpc import mpc_window, solve_mpc, zmp_constraints
from tvdcm_ocp.planning.mpc_problem import MpcParams
from tvdcm_ocp.planning.planner import plan_walk
from tvdcm_ocp.planning.zmp_qp import solve_zmp_qp
from tvdcm_ocp.references import walk_footsteps

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None or shutil.which("make") is None,
                                reason="needs gcc and make")
N = 40  # a short window keeps the compile at a few seconds; the benchmark runs N = 100
PUSHES = {"none": (0.0, 0.0), "forward": (0.1, 0.0), "lateral": (0.0, 0.1), "diagonal": (0.08, -0.06),
          "large_forward": (0.3, 0.0), "lateral_0.4": (0.0, 0.4), "infeasible": (0.5, 0.3)}


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    footsteps = walk_footsteps(4, 0.25)
    plan = plan_walk(footsteps)
    params = MpcParams(horizon=N)
    constraints = zmp_constraints(plan, footsteps, params, 0.01)
    out = tmp_path_factory.mktemp("zmp_qp")
    write_zmp_qp(out, N, constraints.rows)
    run = subprocess.run(["gcc", "-O2", "-fPIC", "-shared", "-std=c99", "-I.", "tvdcm_zmp_qp.c", "daqp/libdaqp.a",
                          "-lm", "-o", "zmp_qp.so"], cwd=out, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    return ca.external("tvdcm_zmp_qp", str(out / "zmp_qp.so")), plan, params, constraints


def _solve(function, window, params, constraints) -> dict:
    out = function(window.omega, window.omega_dot, window.dcm.T, window.dcm_dot.T, window.vrp.T, window.xi0,
                   window.xi_dot0, constraints.normals.reshape(-1, 2).T, constraints.offsets.T,
                   constraints.moment_offset.T, window.dt, weight_vector(params))
    return {name: np.asarray(v) for name, v in zip(function.name_out(), out)}


@pytest.mark.parametrize("push", PUSHES, ids=str)
def test_exported_window_has_the_python_constrained_optimum_on_pushed_windows(exported, push):
    function, plan, params, constraints = exported
    px, py = PUSHES[push]
    window = mpc_window(plan, params, plan.dcm[0] + [px, py, 0.0], plan.dcm_dot[0])
    python = solve_zmp_qp(window, params, constraints)
    c = _solve(function, window, params, constraints)
    np.testing.assert_allclose(c["zmp"].T, python.zmp, rtol=0, atol=1e-9)
    np.testing.assert_allclose(c["vrp_out"].T, python.solution.vrp, rtol=0, atol=1e-9)
    np.testing.assert_allclose(c["dcm_out"].T, python.solution.dcm, rtol=0, atol=1e-9)
    np.testing.assert_allclose(c["slack"].ravel(), python.slack, rtol=0, atol=1e-9)
    np.testing.assert_allclose(c["u0"].ravel(), c["u"][:, 0], rtol=0, atol=0)
    # status 1 exactly when the hard polygon cannot hold (the slacked QP was solved)
    assert c["status"].item() == (1.0 if python.slack.max() > 0 else 0.0)
    assert abs(c["max_violation"].item() - python.max_violation) <= 1e-9


def test_exported_window_without_active_rows_is_the_unconstrained_mpc(exported):
    function, plan, params, constraints = exported
    window = mpc_window(plan, params)  # the plan's own state: the ZMP stays inside every polygon
    c = _solve(function, window, params, constraints)
    riccati = solve_mpc(window, params)
    assert c["status"].item() == 0.0 and c["max_violation"].item() == 0.0
    np.testing.assert_allclose(c["vrp_out"].T, riccati.vrp, rtol=0, atol=1e-9)
    np.testing.assert_allclose(c["dcm_out"].T, riccati.dcm, rtol=0, atol=1e-9)


@pytest.mark.slow
def test_cli_export_c_with_zmp_qp_builds_a_library_that_holds_the_window(tmp_path, capsys):
    from tvdcm_ocp.experiments.cli import main

    root = Path(__file__).resolve().parents[1]
    config = root / "configs" / "fig4_stairs_turn.yaml"
    assert main(["export-c", "--out", str(tmp_path), "--config", str(config), "--mpc-horizon", "20",
                 "--zmp-qp", "daqp"]) == 0
    assert "ZMP-constrained window" in capsys.readouterr().out
    run = subprocess.run(["make", "CC=gcc"], cwd=tmp_path, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    symbols = subprocess.run(["nm", "libtvdcm_planner.a"], cwd=tmp_path, capture_output=True, text=True).stdout
    assert " T tvdcm_zmp_qp\n" in symbols and " T daqp_solve\n" in symbols and " T tvdcm_planner_plan" in symbols
    config_h = (tmp_path / "tvdcm_zmp_qp_config.h").read_text()
    assert "#define TVDCM_ZMP_QP_HORIZON 20" in config_h
