"""Experiment kind ``mpc_fig3``: the paper's Fig. 3, MPC blending of a 2-step reverse-time plan.

Also measures the dense Cholesky (paper) vs O(N) Riccati agreement and solve times on this window.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.io import save_figure
from tvdcm_ocp.experiments.report import write_report
from tvdcm_ocp.experiments.mpc_config import mpc_from_config
from tvdcm_ocp.experiments.planning import read_initial_state, read_planning
from tvdcm_ocp.experiments.registry import RunOptions
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.experiments.timing import median_time
from tvdcm_ocp.planning.mpc import blend, mpc_window, solve_mpc
from tvdcm_ocp.planning.mpc_problem import stationarity_residual
from tvdcm_ocp.planning.planner import plan_walk

MAX_REPEATS = 1000  # timing repeats of each of the three solvers


def run(config: Section, out_dir: Path, options: RunOptions) -> dict:
    from tvdcm_ocp.experiments import mpc_plots

    footsteps, params = read_planning(config)
    mpc = mpc_from_config(config.section("mpc"))
    initial = read_initial_state(config.section("initial"))
    repeats = config.integer("timing_repeats", 20, minimum=1)
    if repeats > MAX_REPEATS:
        raise ConfigError("timing_repeats", f"must be at most {MAX_REPEATS}, got {repeats}")
    config.done()

    plan = plan_walk(footsteps, params)
    state = initial.resolve(footsteps, params)
    xi0, xi_dot0 = (plan.dcm[0], plan.dcm_dot[0]) if state is None else state
    try:
        window = mpc_window(plan, mpc.params, xi0, xi_dot0)
    except ConfigError as exc:  # the window does not fit the plan: name the YAML key
        raise ConfigError(f"mpc.{exc.field}", exc.reason) from None
    solutions = {name: solve_mpc(window, mpc.params, name) for name in ("dense", "riccati", "riccati_casadi")}
    solution = solutions[mpc.solver]
    blended = blend(plan, solution)
    blended.save(out_dir / "plan.npz")
    save_figure(mpc_plots.fig3_lateral(blended), out_dir / "fig3_lateral_dcm_vrp.png")

    dense, ric = solutions["dense"], solutions["riccati"]
    n = window.n
    metrics = {
        "horizon_samples": n,
        "window_s": float(n * plan.dt),
        "plan_duration_s": float(plan.t[-1]),
        "initial_dcm_discontinuity_m": float(np.linalg.norm(xi0 - plan.dcm[0])),
        "terminal_dcm_error_m": float(np.linalg.norm(solution.dcm[-1] - plan.dcm[n])),
        "terminal_dcm_velocity_error_mps": float(np.linalg.norm(solution.dcm_dot[-1] - plan.dcm_dot[n])),
        "max_vrp_deviation_from_rk2_m": float(np.abs(solution.vrp - plan.vrp[: n + 1]).max()),
        "cost": solution.total_cost,
        "dense_vs_riccati": {
            "u_relative": float(np.linalg.norm(dense.u - ric.u) / np.linalg.norm(dense.u)),
            "dcm_max_abs_m": float(np.abs(dense.dcm - ric.dcm).max()),
            "vrp_max_abs_m": float(np.abs(dense.vrp - ric.vrp).max()),
            "cost_relative": abs(dense.total_cost - ric.total_cost) / dense.total_cost,
        },
        "riccati_numpy_vs_casadi_u_max_abs": float(np.abs(solutions["riccati_casadi"].u - ric.u).max()),
        "kkt_residual": {k: stationarity_residual(window, mpc.params, s.u) for k, s in solutions.items()},
    }
    timing = {"solve_time_median_s": {k: median_time(lambda k=k: solve_mpc(window, mpc.params, k), repeats)
                                      for k in solutions}}
    metrics = write_report(out_dir, metrics, timing)  # wall times in timing.json, not committed
    if not options.quiet:
        print(f"  MPC N = {n}: terminal DCM error {metrics['terminal_dcm_error_m']:.2e} m, "
              f"dense vs Riccati u {metrics['dense_vs_riccati']['u_relative']:.1e} relative")
    return {"terminal_dcm_error_m": metrics["terminal_dcm_error_m"],
            "dense_vs_riccati_u_relative": metrics["dense_vs_riccati"]["u_relative"]}
