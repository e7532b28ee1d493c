"""Experiment kind ``plan``: footsteps -> plan file, metrics and the paper's Fig. 2, 4 and 5."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tvdcm_ocp.codegen import CodegenOptions
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.codegen_config import backend_from_config
from tvdcm_ocp.experiments.io import save_figure, write_json
from tvdcm_ocp.experiments.mpc_config import MpcConfig, mpc_from_config
from tvdcm_ocp.experiments.planning_config import footsteps_from_config, planner_params_from_config
from tvdcm_ocp.experiments.registry import RunOptions, read_header
from tvdcm_ocp.experiments.report import write_report
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.planning.mpc import plan_with_mpc
from tvdcm_ocp.planning.plan import Plan
from tvdcm_ocp.planning.planner import PlannerParams, initial_com, plan_walk
from tvdcm_ocp.planning.residuals import plan_residuals
from tvdcm_ocp.references.footsteps import FootstepPlan

FIGURES = ("fig2", "fig4", "fig5")
INITIAL_DCM_MODES = ("standing", "plan")


@dataclass(frozen=True)
class InitialState:
    """The DCM state the MPC starts from (config ``initial:``).

    dcm: "standing" (the initial CoM, a transition from standing as in the paper's Fig. 3),
    "plan" (the reverse-time plan's own first DCM state: no discontinuity, dcm_velocity unused)
    or (3,) [m]; dcm_velocity: (3,) [m/s].
    """

    dcm: str | tuple[float, float, float] = "standing"
    dcm_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def resolve(self, footsteps: FootstepPlan, params: PlannerParams) -> tuple[np.ndarray, np.ndarray] | None:
        """(xi0, xi_dot0), or None for "plan" (the planner then starts from its own sample 0)."""
        if self.dcm == "plan":
            return None
        xi0 = initial_com(footsteps, params.com_height) if self.dcm == "standing" else np.array(self.dcm, float)
        return xi0, np.array(self.dcm_velocity, dtype=float)


def read_initial_state(sec: Section) -> InitialState:
    """The ``initial:`` section: dcm ("standing" | "plan" | [x, y, z]) and dcm_velocity."""
    raw = sec.raw("dcm", "standing")
    if isinstance(raw, str):
        if raw not in INITIAL_DCM_MODES:
            raise ConfigError(f"{sec.path}.dcm", f"must be 'standing', 'plan' or [x, y, z]; got {raw!r}")
        dcm = raw
    else:
        dcm = sec.vector("dcm", 3)
    state = InitialState(dcm, sec.vector("dcm_velocity", 3, (0.0, 0.0, 0.0)))
    sec.done()
    return state


def read_mpc(config: Section) -> MpcConfig | None:
    """The ``mpc:`` section: ``false`` turns the MPC off; otherwise MPC options (the paper's
    Q = I, R = 1e-4 I, F = 1e6 S_N, N = 100 by default)."""
    raw = config.raw("mpc", None)
    if raw is False:
        return None
    if raw is None or isinstance(raw, dict):
        return mpc_from_config(Section(raw, "mpc"))
    raise ConfigError("mpc", f"must be false or a mapping of MPC options, got {raw!r}")


@dataclass(frozen=True)
class PlanningSetup:
    """What a ``plan`` config asks the planner for.

    mpc: the MPC blending the start of the plan (Sec. IV-C), None for the reverse-time plan alone;
    initial: the DCM state the MPC starts from;
    backend: "numpy" (plan_walk + Riccati MPC), "vm" or "compiled" (one CasADi kernel, same plan).
    """

    footsteps: FootstepPlan
    params: PlannerParams
    mpc: MpcConfig | None
    initial: InitialState = InitialState()
    backend: str = "numpy"
    codegen: CodegenOptions = CodegenOptions()


def read_planning(config: Section) -> tuple[FootstepPlan, PlannerParams]:
    """footsteps + planner sections of a config (the planner section is closed here)."""
    footsteps = footsteps_from_config(config.section("footsteps", required=True))
    planner = config.section("planner")
    params = planner_params_from_config(planner)
    planner.done()
    return footsteps, params


def read_planning_setup(config: Section) -> PlanningSetup:
    """footsteps, planner (with ``backend`` and ``codegen``), mpc and initial sections of a config."""
    footsteps = footsteps_from_config(config.section("footsteps", required=True))
    planner = config.section("planner")
    params = planner_params_from_config(planner)
    backend, codegen = backend_from_config(planner)
    planner.done()
    return PlanningSetup(footsteps, params, read_mpc(config), read_initial_state(config.section("initial")),
                         backend, codegen)


def plan_setup(setup: PlanningSetup, params: PlannerParams | None = None) -> Plan:
    """The reverse-time plan, blended with the MPC from the initial state when it is on."""
    params = params or setup.params
    state = setup.initial.resolve(setup.footsteps, params)
    xi0, xi_dot0 = (None, None) if state is None else state
    if setup.backend != "numpy":
        from tvdcm_ocp.compiled.planner import plan_with_backend

        mpc = None if setup.mpc is None else setup.mpc.params
        return plan_with_backend(setup.footsteps, params, setup.backend, setup.codegen, mpc, xi0, xi_dot0)
    plan = plan_walk(setup.footsteps, params)
    if setup.mpc is None:
        return plan
    try:
        blended, _ = plan_with_mpc(plan, setup.mpc.params, xi0, xi_dot0, setup.mpc.solver)
    except ConfigError as exc:  # the MPC names its own fields; give them their YAML path
        raise ConfigError(f"mpc.{exc.field}", exc.reason) from None
    return blended


def plan_from_config(config: Section) -> Plan:
    """``tvdcm plan``: the plan of a config (validates the whole file)."""
    read_header(config)
    setup = read_planning_setup(config)
    config.raw("figures", None)
    config.done()
    return plan_setup(setup)


def plan_metrics(plan: Plan) -> dict:
    mpc = {}
    if "mpc_samples" in plan.extra:
        n = int(plan.extra["mpc_samples"]) - 1
        mpc = {"mpc": {
            "window_samples": n + 1,
            "initial_dcm_offset_from_rk2_m": float(np.linalg.norm(plan.dcm[0] - plan.extra["dcm_rk2"][0])),
            "window_end_dcm_error_m": float(np.linalg.norm(plan.dcm[n] - plan.extra["dcm_rk2"][n])),
            "max_vrp_change_m": float(np.abs(plan.vrp - plan.extra["vrp_rk2"]).max()),
        }}
    return {**mpc,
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


def parse(config: Section) -> tuple[PlanningSetup, list[str]]:
    """The planning setup and the figures to draw; everything validated (raises ConfigError)."""
    setup = read_planning_setup(config)
    figures = config.raw("figures", list(FIGURES))
    if not isinstance(figures, list) or any(f not in FIGURES for f in figures):
        raise ConfigError("figures", f"must be a list drawn from {', '.join(FIGURES)}; got {figures!r}")
    config.done()
    return setup, figures


def run(config: Section, out_dir: Path, options: RunOptions) -> dict:
    from tvdcm_ocp.experiments import plan_plots

    setup, figures = parse(config)
    footsteps, params = setup.footsteps, setup.params

    plan = plan_setup(setup)
    other_mode = "constant" if params.omega_mode == "time_varying" else "time_varying"
    other = plan_setup(setup, PlannerParams(**{**params.__dict__, "omega_mode": other_mode}))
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
    metrics = write_report(out_dir, metrics)  # rounded: the committed file repeats from run to run
    return {"samples": plan.n, "omega_identity_residual": metrics["plan"]["residuals"]["omega_identity"],
            "figures": len(figures)}
