"""Experiment kind ``plan``: footsteps -> plan file, metrics and the paper's Fig. 2, 4 and 5."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.io import save_figure, write_json
from tvdcm_ocp.experiments.planning_config import footsteps_from_config, planner_params_from_config
from tvdcm_ocp.experiments.registry import RunOptions
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.planning.plan import Plan
from tvdcm_ocp.planning.planner import PlannerParams, plan_walk
from tvdcm_ocp.planning.residuals import plan_residuals
from tvdcm_ocp.references.footsteps import FootstepPlan

FIGURES = ("fig2", "fig4", "fig5")


def read_planning(config: Section) -> tuple[FootstepPlan, PlannerParams]:
    """footsteps + planner sections of a config (the planner section is closed here)."""
    footsteps = footsteps_from_config(config.section("footsteps", required=True))
    planner = config.section("planner")
    params = planner_params_from_config(planner)
    planner.done()
    return footsteps, params


def _root(config: Section) -> None:
    config.string("name", "")
    config.string("kind", "plan")
    config.string("description", "")


def plan_from_config(config: Section) -> Plan:
    """``tvdcm plan``: the plan of a config (validates the whole file)."""
    _root(config)
    footsteps, params = read_planning(config)
    config.raw("figures", None)
    config.done()
    return plan_walk(footsteps, params)


def plan_metrics(plan: Plan) -> dict:
    return {
        "samples": plan.n,
        "duration_s": float(plan.t[-1]),
        "omega_min": float(plan.omega.min()),
        "omega_max": float(plan.omega.max()),
        "alpha_min": float(plan.alpha.min()),
        "alpha_max": float(plan.alpha.max()),
        "normal_force_min_N": float(plan.force[:, 2].min()),
        "normal_force_max_N": float(plan.force[:, 2].max()),
        "terminal_com_dcm_gap_m": float(np.linalg.norm(plan.com[-1] - plan.dcm[-1])),
        "residuals": plan_residuals(plan),
    }


def run(config: Section, out_dir: Path, options: RunOptions) -> dict:
    from tvdcm_ocp.experiments import plan_plots

    _root(config)
    footsteps, params = read_planning(config)
    figures = config.raw("figures", list(FIGURES))
    if not isinstance(figures, list) or any(f not in FIGURES for f in figures):
        raise ConfigError("figures", f"must be a list drawn from {', '.join(FIGURES)}; got {figures!r}")
    config.done()

    plan = plan_walk(footsteps, params)
    other_mode = "constant" if params.omega_mode == "time_varying" else "time_varying"
    other = plan_walk(footsteps, PlannerParams(**{**params.__dict__, "omega_mode": other_mode}))
    plan.save(out_dir / "plan.npz")
    metrics = {"plan": plan_metrics(plan), f"plan_{other_mode}": plan_metrics(other),
               "dcm_difference_time_varying_vs_constant_max_m": float(np.abs(plan.dcm - other.dcm).max()),
               "force_difference_time_varying_vs_constant_max_N": float(np.abs(plan.force - other.force).max())}
    tv, const = (plan, other) if params.omega_mode == "time_varying" else (other, plan)
    if "fig2" in figures:
        save_figure(plan_plots.fig2_height_and_frequency(tv), out_dir / "fig2_height_frequency.png")
    if "fig4" in figures:
        save_figure(plan_plots.fig4_plan_3d(plan, footsteps), out_dir / "fig4_plan_3d.png")
    if "fig5" in figures:
        save_figure(plan_plots.fig5_constant_vs_time_varying(tv, const), out_dir / "fig5_constant_vs_time_varying.png")
    write_json(out_dir / "metrics.json", metrics)
    return {"samples": plan.n, "omega_identity_residual": metrics["plan"]["residuals"]["omega_identity"],
            "figures": len(figures)}
