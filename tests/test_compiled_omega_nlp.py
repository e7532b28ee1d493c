"""The compiled omega/height NLP (interior point on the reverse-time formulation, generated C) finds
the optimum of the IPOPT problem on random admissible windows, and refuses bad input by name."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from tvdcm_ocp.compiled.omega_nlp import compiled_solver, solve_omega_nlp
from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import ConfigError, SolverError
from tvdcm_ocp.experiments.cli import main
from tvdcm_ocp.planning import omega_nlp as ipopt
from tvdcm_ocp.planning.omega_nlp import OmegaBounds, OmegaNlpParams, height_reference
from tvdcm_ocp.references import walk_footsteps

ROOT = Path(__file__).resolve().parents[1]
DT = 0.005
COMPILED = OmegaNlpParams(solver="compiled")
REFERENCE = OmegaNlpParams()  # IPOPT as a user calls it: tolerance 1e-10 on the scaled objective


def _random_window(rng):
    """A step-down/up window whose nominal height breaks beta (or comes close), with bounds its
    fixed ends satisfy: the admissible windows of the NLP."""
    while True:
        heights = list(rng.uniform(-0.3, 0.1, size=2))
        fs = walk_footsteps(2, float(rng.uniform(0.15, 0.3)), heights=heights,
                            ss_duration=float(rng.choice([0.4, 0.5])))
        ref = height_reference(fs, DT, float(rng.uniform(0.8, 0.9)), 90.0)
        alpha2_ends = min(ref.alpha2[0], ref.alpha2[-1])
        bounds = OmegaBounds(rho=float(rng.uniform(1.0, 0.9 * np.sqrt(ref.alpha2[-1]))),
                             beta=float(rng.uniform(1.0, min(4.0, 0.9 * alpha2_ends))), dz_min=0.55, dz_max=1.2)
        if ref.alpha2.min() < bounds.beta + 2.0:  # a constraint matters somewhere
            return ref, bounds


def _agreement(a, b):
    return {"cost": abs(a.cost - b.cost) / abs(b.cost), "z": float(np.max(np.abs(a.z - b.z))),
            "zdd": float(np.max(np.abs(a.zdd - b.zdd))), "omega": float(np.max(np.abs(a.omega - b.omega)))}


@pytest.mark.parametrize("seed", range(5))
def test_the_compiled_nlp_finds_the_ipopt_optimum_on_random_windows(seed, tmp_path):
    rng = np.random.default_rng(seed)
    ref, bounds = _random_window(rng)
    reference = ipopt.solve_omega_nlp(ref, bounds, REFERENCE)
    result = solve_omega_nlp(ref, bounds, COMPILED)
    diff = _agreement(result, reference)
    # Both stop at tolerance 1e-10 on the objective scaled by (1 cm)^-2. Measured over these seeds:
    # cost <= 3.4e-8 relative, z <= 4.6e-10 m, zdd <= 1.2e-5 m/s^2, omega <= 5.3e-8 1/s. The bound on
    # the cost is the 1e-6; the others are ~30x the measured worst.
    assert diff["cost"] <= 1e-6, diff
    assert diff["z"] <= 1e-8 and diff["zdd"] <= 5e-4 and diff["omega"] <= 2e-6, diff
    # the compiled solution is feasible by itself, to its tolerance
    assert result.omega.min() >= bounds.rho - 1e-9 and result.alpha2.min() >= bounds.beta - 1e-9
    gap = result.z - ref.z_ecmp
    assert gap.min() >= bounds.dz_min - 1e-9 and gap.max() <= bounds.dz_max + 1e-9
    for arr, nominal in ((result.z, ref.z), (result.zd, ref.zd), (result.zdd, ref.zdd)):
        assert abs(arr[0] - nominal[0]) <= 1e-10 and abs(arr[-1] - nominal[-1]) <= 1e-10
    assert abs(result.omega[-1] - np.sqrt(ref.alpha2[-1])) <= 1e-10  # omega_f = alpha_f (eq. 16)
    assert result.active == reference.active


def test_the_compiled_nlp_repairs_the_fast_step_down_like_ipopt():
    fs = walk_footsteps(2, 0.25, heights=[-0.3, -0.3], ss_duration=0.4)
    ref = height_reference(fs, DT, 0.85, 90.0)
    bounds = OmegaBounds(rho=2.5, beta=2.0)
    result = solve_omega_nlp(ref, bounds, COMPILED)
    default_ipopt = ipopt.solve_omega_nlp(ref, bounds, OmegaNlpParams())
    assert result.status == "Solve_Succeeded" and result.active["rho"] > 0 and result.active["beta"] > 0
    # measured 2.5e-10 against IPOPT as a user calls it (tolerance 1e-10, objective scaled by 1e4)
    assert _agreement(result, default_ipopt)["cost"] <= 1e-6
    # the solution's omega is the RK2 omega of its own height (eq. 16), to the equality tolerance
    alpha2 = (result.zdd + GRAVITY) / (result.z - ref.z_ecmp)
    np.testing.assert_allclose(ipopt.reverse_time_omega(alpha2, DT), result.omega, rtol=0, atol=1e-9)
    assert compiled_solver(ref.z.size).info.mode in ("compiled", "vm")


def test_the_ipopt_path_stays_the_default_and_its_function_refuses_the_compiled_option():
    assert OmegaNlpParams().solver == "ipopt"
    ref = height_reference(walk_footsteps(2, 0.25, heights=[-0.2, -0.2], ss_duration=0.4), DT, 0.85, 90.0)
    with pytest.raises(ConfigError) as err:
        ipopt.solve_omega_nlp(ref, OmegaBounds(), COMPILED)
    assert err.value.field == "solver"


def test_an_unknown_solver_is_refused_naming_the_field():
    with pytest.raises(ConfigError) as err:
        OmegaNlpParams(solver="fatrop")
    assert err.value.field == "solver" and "ipopt, compiled" in err.value.reason


def test_an_infeasible_window_is_a_solver_error_carrying_the_problem():
    ref = height_reference(walk_footsteps(2, 0.25, heights=[-0.3, -0.3], ss_duration=0.4), DT, 0.85, 90.0)
    # the window starts and ends 0.85 m above the eCMP: dz_max = 0.7 excludes it (as for IPOPT)
    with pytest.raises(SolverError) as err:
        solve_omega_nlp(ref, OmegaBounds(dz_min=0.5, dz_max=0.7), COMPILED)
    assert err.value.solver == "compiled" and "Infeasible" in err.value.status and err.value.problem is ref


def _config(tmp_path, solver):
    cfg = yaml.safe_load((ROOT / "configs" / "mpc_omega_nlp_step_down.yaml").read_text())
    cfg["nlp"]["solver"] = solver
    path = tmp_path / f"step_down_{solver}.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def test_the_compiled_solver_is_selected_from_yaml(tmp_path):
    assert main(["run", str(_config(tmp_path, "compiled")), "--results", str(tmp_path), "--quiet"]) == 0
    metrics = json.loads((tmp_path / "mpc_omega_nlp_step_down" / "metrics.json").read_text())
    c = metrics["constrained"]
    assert c["solver"] == "compiled" and c["status"] == "Solve_Succeeded"
    assert c["omega_min"] >= metrics["bounds"]["rho"] - 1e-9 and c["plan_omega_matches_nlp"] < 1e-9


def test_a_bad_solver_in_yaml_exits_with_status_2_naming_the_field(tmp_path, capsys):
    assert main(["run", str(_config(tmp_path, "fatrop")), "--results", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "nlp.solver:" in err and "Traceback" not in err
