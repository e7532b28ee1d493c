"""The MPC experiments run from their shipped configs (Fig. 3 in full, the others shortened)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from tvdcm_ocp.experiments.cli import main
from tvdcm_ocp.planning.plan import Plan

ROOT = Path(__file__).resolve().parents[1]


def _shortened(name: str, tmp_path: Path, **changes) -> Path:
    data = yaml.safe_load((ROOT / "configs" / f"{name}.yaml").read_text())
    for dotted, value in changes.items():
        *sections, key = dotted.split(".")
        node = data
        for section in sections:
            node = node[section]
        node[key] = value
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_fig3_runs_from_its_config_and_writes_the_blended_plan(tmp_path):
    path = _shortened("fig3_mpc_lateral", tmp_path)
    assert main(["run", str(path), "--results", str(tmp_path), "--quiet"]) == 0
    out = tmp_path / "fig3_mpc_lateral"
    assert (out / "fig3_lateral_dcm_vrp.png").stat().st_size > 10_000
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["horizon_samples"] == 100 and metrics["window_s"] == 0.5 and metrics["plan_duration_s"] == 2.0
    assert metrics["terminal_dcm_error_m"] < 1e-5  # measured 1.8e-6 m
    assert metrics["dense_vs_riccati"]["dcm_max_abs_m"] < 1e-9
    plan = Plan.load(out / "plan.npz")
    assert int(plan.extra["mpc_samples"]) == 101
    assert np.all(plan.dcm_dot[0] == 0)  # initial DCM velocity 0 (standing -> stepping)
    assert np.abs(plan.dcm[0] - plan.extra["dcm_rk2"][0]).max() > 0.01  # the discontinuity it removes


def test_push_sweep_table_shows_the_constraint_keeping_the_zmp_in_the_polygon(tmp_path):
    path = _shortened("mpc_push_flat", tmp_path, **{"base.constrained.timing_backends": ["daqp"]})
    data = yaml.safe_load(path.read_text())
    data["sweep"]["grid"]["push.offset"] = [0.0, 0.1]
    path.write_text(yaml.safe_dump(data))
    assert main(["run", str(path), "--results", str(tmp_path), "--quiet", "--serial"]) == 0
    out = tmp_path / "mpc_push_flat"
    rows = json.loads((out / "table.json").read_text())
    assert len(rows) == 4 and (out / "table.csv").read_text().count("\n") == 5
    assert all(r["status"] == "done" for r in rows)
    assert (out / "line_unconstrained_zmp_outside_m.png").exists()
    pushed = [r for r in rows if r["push.offset"] == 0.1]
    assert all(r["constrained_zmp_outside_m"] <= 1e-6 for r in rows)
    assert max(r["unconstrained_zmp_outside_m"] for r in pushed) > 0.05  # measured 71 mm forward
    # every backend solves the same QP: 1e-5 m is DAQP's primal tolerance on the VRP
    assert all(r["backends.daqp.vrp_difference_to_primary_m"] < 1e-5 for r in rows)


def test_omega_nlp_experiment_repairs_the_fast_step_down(tmp_path):
    path = ROOT / "configs" / "mpc_omega_nlp_step_down.yaml"
    assert main(["run", str(path), "--results", str(tmp_path), "--quiet"]) == 0
    metrics = json.loads((tmp_path / "mpc_omega_nlp_step_down" / "metrics.json").read_text())
    assert metrics["nominal"]["planner"].startswith("inadmissible")
    c = metrics["constrained"]
    assert c["omega_min"] >= metrics["bounds"]["rho"] - 1e-9 and c["alpha2_min"] >= metrics["bounds"]["beta"] - 1e-9
    assert c["active_samples"]["beta"] > 0 and c["plan_omega_matches_nlp"] < 1e-9


@pytest.mark.parametrize("name,changes,field", [
    ("fig3_mpc_lateral", {"mpc.horizon": 401}, "mpc.horizon"),
    ("fig3_mpc_lateral", {"mpc.input_weight": -1.0}, "mpc.input_weight"),
    ("mpc_push_flat", {"base.constrained.backend": "gurobi"}, "case 0 (push.direction='forward', "
                                                              "push.offset=0.0): constrained.backend"),
    ("mpc_push_flat", {"base.constrained.margin": 0.2}, "constrained.margin"),
    ("mpc_push_flat", {"base.constrained.formulation": "stagewise", "base.constrained.backend": "daqp"},
     "constrained.formulation"),
    ("mpc_omega_nlp_step_down", {"bounds.rho": 0.0}, "bounds.rho"),
    ("mpc_omega_nlp_step_down", {"bounds.beta": -2.0}, "bounds.beta"),
])
def test_bad_mpc_configs_exit_with_status_2_naming_the_field(name, changes, field, tmp_path, capsys):
    path = _shortened(name, tmp_path, **changes)
    assert main(["run", str(path), "--results", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{field}:" in err and err.startswith("tvdcm: error: ") and "Traceback" not in err
    assert not (tmp_path / name / "metrics.json").exists()
