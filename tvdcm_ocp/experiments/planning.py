"""Experiment kind ``plan``: footsteps -> plan file, metrics and the paper's Fig. 2, 4 and 5."""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tvdcm_ocp.codegen import CodegenOptions
from tvdcm_ocp.errors import ConfigError, InadmissiblePlanError
from tvdcm_ocp.experiments.codegen_config import backend_from_config
from tvdcm_ocp.experiments.io import save_figure
from tvdcm_ocp.experiments.mpc_config import MpcConfig, mpc_from_config
from tvdcm_ocp.experiments.planning_config import (check_planning, footsteps_from_config, planner_method_from_config,
                                                   planner_params_from_config)
from tvdcm_ocp.experiments.registry import RunOptions, read_header
from tvdcm_ocp.experiments.report import write_report
from tvdcm_ocp.experiments.schema import Section, excerpt
from tvdcm_ocp.planning.baselines import CART_TABLE_METHODS, PlannerMethod, make_planner
from tvdcm_ocp.planning.mpc import plan_with_mpc
from tvdcm_ocp.planning.mpc_problem import MpcParams
from tvdcm_ocp.planning.plan import Plan
from tvdcm_ocp.planning.planner import PlannerParams, initial_com, plan_walk
from tvdcm_ocp.planning.residuals import plan_residuals
from tvdcm_ocp.references.footsteps import FootstepPlan

FIGURES = ("fig2", "fig4", "fig5")
INITIAL_DCM_MODES = ("standing", "plan")
CHECK_MODES = ("refuse", "warn")  # planner.checks: what a plan that fails its own checks does

# Checks of a finished plan (planner.checks). Shipped configs at dt = 5 ms measure residuals of at
# most 3.6e-4 m/s (eq. 10, with the MPC) and 3.3e-5 m/s (eq. 7); the MPC lands within 1.8e-6 m and
# 6.8e-8 m/s of the reverse-time plan, with DCM speeds up to 0.64 m/s.
RESIDUAL_TOLERANCE = {"dcm_dynamics": 5e-3, "com_dynamics": 5e-3}  # [m/s] eqs. 10 and 7 (trapezoid)
MPC_END_TOLERANCE = (1e-3, 1e-2)  # DCM [m] and DCM velocity [m/s] at the end of the MPC window
MAX_DCM_SPEED = 5.0  # [m/s] anywhere in the MPC window
MAX_INITIAL_DCM_VELOCITY = 5.0  # [m/s] initial.dcm_velocity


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
            raise ConfigError(f"{sec.path}.dcm", f"must be 'standing', 'plan' or [x, y, z]; got {excerpt(raw)}")
        dcm = raw
    else:
        dcm = sec.vector("dcm", 3)
    velocity = sec.vector("dcm_velocity", 3, (0.0, 0.0, 0.0))
    if math.hypot(*velocity) > MAX_INITIAL_DCM_VELOCITY:
        raise ConfigError(f"{sec.path}.dcm_velocity", f"{math.hypot(*velocity):.3g} m/s; at most "
                                                      f"{MAX_INITIAL_DCM_VELOCITY:g} m/s")
    state = InitialState(dcm, velocity)
    sec.done()
    return state


def check_initial_state(initial: InitialState, footsteps: FootstepPlan, params: PlannerParams) -> None:
    """An initial DCM within a leg's reach (com_height) of the standing CoM: farther, no step recovers."""
    if isinstance(initial.dcm, str):
        return
    offset = np.array(initial.dcm) - initial_com(footsteps, params.com_height)
    if np.linalg.norm(offset) > params.com_height:
        raise ConfigError("initial.dcm", f"is {np.linalg.norm(offset):.3g} m from the standing CoM; at most "
                                         f"{params.com_height:g} m (planner.com_height)")


def read_mpc(config: Section) -> MpcConfig | None:
    """The ``mpc:`` section: ``false`` turns the MPC off; otherwise MPC options (the paper's
    Q = I, R = 1e-4 I, F = 1e6 S_N, N = 100 by default)."""
    raw = config.raw("mpc", None)
    if raw is False:
        return None
    if raw is None or isinstance(raw, dict):
        return mpc_from_config(Section(raw, "mpc"))
    raise ConfigError("mpc", f"must be false or a mapping of MPC options, got {excerpt(raw)}")


@dataclass(frozen=True)
class PlanningSetup:
    """What a ``plan`` config asks the planner for.

    mpc: the MPC blending the start of the plan (Sec. IV-C), None for the reverse-time plan alone;
    initial: the DCM state the MPC starts from;
    backend: "numpy" (plan_walk + Riccati MPC), "vm" or "compiled" (one CasADi kernel, same plan);
    method: ``planner.method`` (tvdcm, constant_dcm: the paths above; preview, lmpc: the cart-table
    planners of :mod:`tvdcm_ocp.planning.baselines`, numpy, no MPC blend).
    """

    footsteps: FootstepPlan
    params: PlannerParams
    mpc: MpcConfig | None
    initial: InitialState = InitialState()
    backend: str = "numpy"
    codegen: CodegenOptions = CodegenOptions()
    checks: str = "refuse"  # a plan failing its own checks: "refuse" (exit 2) or "warn"
    changed: tuple[str, ...] = ()  # MPC and initial-state fields the config sets away from their defaults
    method: PlannerMethod = PlannerMethod()


def read_planning(config: Section) -> tuple[FootstepPlan, PlannerParams]:
    """footsteps + planner sections of a config (the planner section is closed here)."""
    footsteps = footsteps_from_config(config.section("footsteps", required=True))
    planner = config.section("planner")
    params = planner_params_from_config(planner)
    planner.done()
    check_planning(footsteps, params, config)
    return footsteps, params


def _changed(config: Section) -> tuple[str, ...]:
    """The MPC and initial fields given with a value other than the default (blame candidates)."""
    out = []
    mpc = config.data.get("mpc")
    if isinstance(mpc, dict):
        d = MpcParams()
        out += [f"mpc.{k}" for k in ("horizon", "terminal_dcm_weight", "terminal_dcm_velocity_weight",
                                     "input_weight", "vrp_weight") if k in mpc and mpc[k] != getattr(d, k)]
    initial = config.data.get("initial")
    if isinstance(initial, dict):
        if initial.get("dcm", "standing") != "standing":
            out.append("initial.dcm")
        if "dcm_velocity" in initial and list(initial["dcm_velocity"]) != [0, 0, 0]:
            out.append("initial.dcm_velocity")
    return tuple(out)


def _check_window_fits(footsteps: FootstepPlan, params: PlannerParams, mpc: MpcConfig | None,
                       changed: tuple[str, ...], config: Section) -> None:
    """The MPC window needs horizon + 1 plan samples; name the horizon if the config changed it, else
    the footsteps that make the plan so short."""
    if mpc is None:
        return
    n = math.floor(footsteps.duration / params.dt + 1e-9) + 1
    horizon = mpc.params.horizon
    if horizon + 1 <= n:
        return
    if params.dt > PlannerParams().dt:
        raise ConfigError("planner.dt", f"the MPC window of N = {horizon} samples lasts {horizon * params.dt:g} s at "
                                        f"dt = {params.dt:g} s, longer than the {footsteps.duration:g} s plan")
    if "mpc.horizon" in changed:
        raise ConfigError("mpc.horizon", f"window of N = {horizon} steps from sample 0 needs {horizon + 1} plan "
                                         f"samples, the plan has {n}")
    fs = config.data.get("footsteps") if isinstance(config.data.get("footsteps"), dict) else {}
    field = ("footsteps.steps" if not footsteps.steps else "footsteps") if "steps" in fs else \
        ("footsteps.generator.n_steps" if not footsteps.steps else "footsteps")
    what = "has no steps: " if not footsteps.steps else ""
    raise ConfigError(field, f"{what}the plan lasts {footsteps.duration:g} s ({n} samples), shorter than the MPC "
                             f"window of N = {horizon} steps (mpc.horizon); lengthen it (final_hold) or set mpc: false")


def read_planning_setup(config: Section) -> PlanningSetup:
    """footsteps, planner (with ``backend``, ``codegen`` and ``checks``), mpc and initial sections of a
    config, with the plausibility checks of :func:`~tvdcm_ocp.experiments.planning_config.check_planning`."""
    footsteps = footsteps_from_config(config.section("footsteps", required=True))
    planner = config.section("planner")
    params = planner_params_from_config(planner)
    method, params = planner_method_from_config(planner, params)
    backend, codegen = backend_from_config(planner)
    checks = planner.string("checks", "refuse", choices=CHECK_MODES)
    planner.done()
    check_planning(footsteps, params, config)
    if method.name in CART_TABLE_METHODS:
        if backend != "numpy":
            raise ConfigError("planner.backend", f"planner.method {method.name} is planned in numpy; remove backend")
        if isinstance(config.data.get("mpc"), dict):
            raise ConfigError("mpc", f"blends a DCM plan (tvdcm, constant_dcm), not planner.method {method.name}; "
                                     "set mpc: false or remove it")
        config.raw("mpc", None)
        if config.has("initial"):
            raise ConfigError("initial", f"is the MPC's initial DCM state; planner.method {method.name} starts "
                                         "at rest on the initial feet: remove it")
        return PlanningSetup(footsteps, params, None, InitialState(), backend, codegen, checks, (), method)
    mpc = read_mpc(config)
    initial = read_initial_state(config.section("initial"))
    check_initial_state(initial, footsteps, params)
    changed = _changed(config)
    _check_window_fits(footsteps, params, mpc, changed, config)
    return PlanningSetup(footsteps, params, mpc, initial, backend, codegen, checks, changed, method)


def plan_setup(setup: PlanningSetup, params: PlannerParams | None = None) -> Plan:
    """The plan of ``planner.method``: a cart-table planner's, or the reverse-time DCM plan blended
    with the MPC from the initial state when it is on (:func:`dcm_plan`)."""
    params = params or setup.params
    if setup.method.name in CART_TABLE_METHODS:
        return make_planner(setup.method).plan(setup.footsteps, params)
    return dcm_plan(setup, params)


def dcm_plan(setup: PlanningSetup, params: PlannerParams) -> Plan:
    """The reverse-time plan (omega by params.omega_mode), blended with the MPC when it is on."""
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


def _mpc_violations(plan: Plan) -> list[str]:
    """How the MPC window fails to join the reverse-time plan (empty when it joins it)."""
    if "mpc_samples" not in plan.extra:
        return []
    n = int(plan.extra["mpc_samples"]) - 1
    out = []
    jump = float(np.linalg.norm(plan.dcm[n] - plan.extra["dcm_rk2"][n]))
    vjump = float(np.linalg.norm(plan.dcm_dot[n] - plan.extra["dcm_dot_rk2"][n]))
    if not jump <= MPC_END_TOLERANCE[0]:
        out.append(f"the DCM jumps by {jump:.3g} m at the end of the MPC window (tolerance {MPC_END_TOLERANCE[0]:g} m)")
    if not vjump <= MPC_END_TOLERANCE[1]:
        out.append(f"the DCM velocity jumps by {vjump:.3g} m/s at the end of the MPC window "
                   f"(tolerance {MPC_END_TOLERANCE[1]:g} m/s)")
    speed = float(np.linalg.norm(plan.dcm_dot[: n + 1], axis=1).max())
    if not speed <= MAX_DCM_SPEED:
        out.append(f"the DCM moves at {speed:.3g} m/s in the MPC window (at most {MAX_DCM_SPEED:g} m/s)")
    return out


def _residual_violations(plan: Plan) -> list[str]:
    res = plan_residuals(plan)
    return [f"the plan's {eq} residual is {res[key]:.3g} m/s (tolerance {RESIDUAL_TOLERANCE[key]:g} m/s)"
            for key, eq in (("dcm_dynamics", "eq. 10 (DCM)"), ("com_dynamics", "eq. 7 (CoM)"))
            if not res[key] <= RESIDUAL_TOLERANCE[key]]


def _with_default(setup: PlanningSetup, field: str) -> PlanningSetup:
    """The setup with one MPC or initial field back at its default."""
    if field.startswith("mpc."):
        key = field[4:]
        params = dataclasses.replace(setup.mpc.params, **{key: getattr(MpcParams(), key)})
        return dataclasses.replace(setup, mpc=dataclasses.replace(setup.mpc, params=params))
    key = field[len("initial."):]
    return dataclasses.replace(setup, initial=dataclasses.replace(setup.initial, **{key: getattr(InitialState(), key)}))


def _culprit(setup: PlanningSetup, mpc_failed: bool) -> str:
    """The field to blame for a plan failing its checks: the changed MPC / initial field whose default
    alone makes the plan pass (solved with the numpy planner); else dt for residuals of the
    reverse-time plan, or the MPC field whose default comes closest to joining the plan."""
    if setup.mpc is None:
        return "planner.dt"
    reverse = plan_walk(setup.footsteps, setup.params)
    best, best_score = "mpc", math.inf
    for field in setup.changed:
        trial = _with_default(setup, field)
        state = trial.initial.resolve(trial.footsteps, trial.params)
        xi0, xi_dot0 = (None, None) if state is None else state
        try:
            blended, _ = plan_with_mpc(reverse, trial.mpc.params, xi0, xi_dot0, trial.mpc.solver)
        except ConfigError:
            continue
        if not _mpc_violations(blended) and not _residual_violations(blended):
            return field
        n = int(blended.extra["mpc_samples"]) - 1
        score = float(np.linalg.norm(blended.dcm[n] - blended.extra["dcm_rk2"][n]))
        if score < best_score:
            best, best_score = field, score
    return best if mpc_failed else "planner.dt"


def check_plan(plan: Plan, setup: PlanningSetup) -> list[str]:
    """Reasons the plan fails its own checks: the MPC window joining the reverse-time plan (DCM and
    its velocity at the window's end, DCM speed in it) and the residuals of eqs. 10 and 7. Refused
    with InadmissiblePlanError naming the responsible field (see :func:`_culprit`) unless
    ``planner.checks: warn``, which prints them as warnings."""
    mpc = _mpc_violations(plan)
    failures = mpc + _residual_violations(plan)
    if not failures:
        return []
    field = _culprit(setup, bool(mpc))
    reason = "; ".join(failures)
    if field == "planner.dt":
        reason += f": dt = {setup.params.dt:g} s is too coarse for these phases"
    if setup.checks == "refuse":
        raise InadmissiblePlanError(field, f"{reason} (planner.checks: warn keeps such a plan)")
    print(f"tvdcm: warning: {field}: {reason}", file=sys.stderr)
    return failures


def checked_plan(setup: PlanningSetup) -> Plan:
    """The plan of the setup, refused when it fails :func:`check_plan`."""
    plan = plan_setup(setup)
    check_plan(plan, setup)
    return plan


def plan_from_config(config: Section) -> Plan:
    """``tvdcm plan``: the plan of a config (validates the whole file)."""
    read_header(config)
    setup = read_planning_setup(config)
    config.raw("figures", None)
    config.done()
    return checked_plan(setup)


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
        raise ConfigError("figures", f"must be a list drawn from {', '.join(FIGURES)}; got {excerpt(figures)}")
    config.done()
    return setup, figures


def run(config: Section, out_dir: Path, options: RunOptions) -> dict:
    from tvdcm_ocp.experiments import plan_plots

    setup, figures = parse(config)
    footsteps, params = setup.footsteps, setup.params

    plan = checked_plan(setup)
    # beside the plan, the DCM plan of the other omega mode (the paper's Fig. 5; a cart-table
    # method is compared with the time-varying DCM)
    other_mode = "constant" if params.omega_mode == "time_varying" and setup.method.name not in CART_TABLE_METHODS \
        else "time_varying"
    other = dcm_plan(setup, PlannerParams(**{**params.__dict__, "omega_mode": other_mode}))
    plan.save(out_dir / "plan.npz")
    metrics = {"method": setup.method.name, "plan": plan_metrics(plan), f"plan_{other_mode}": plan_metrics(other),
               "dcm_difference_time_varying_vs_constant_max_m": float(np.abs(plan.dcm - other.dcm).max()),
               "force_difference_time_varying_vs_constant_max_N": float(np.abs(plan.force - other.force).max())}
    tv, const = (other, plan) if other_mode == "time_varying" else (plan, other)
    if "fig2" in figures:
        save_figure(plan_plots.fig2_height_and_frequency(tv), out_dir / "fig2_height_frequency.png")
    if "fig4" in figures:
        save_figure(plan_plots.fig4_plan_3d(plan, footsteps), out_dir / "fig4_plan_3d.png")
    if "fig5" in figures:
        save_figure(plan_plots.fig5_constant_vs_time_varying(tv, const), out_dir / "fig5_constant_vs_time_varying.png")
    metrics = write_report(out_dir, metrics)  # rounded: the committed file repeats from run to run
    return {"samples": plan.n, "omega_identity_residual": metrics["plan"]["residuals"]["omega_identity"],
            "figures": len(figures)}
