"""Experiment kind ``ccc``: every planner on CentroidalControlCollection's shared scenario
(:mod:`.ccc_scenario`), in closed loop with the point mass, with CCC's checks and output columns.

Per method, each 5 ms tick: the planner gives the ZMP from the measured CoM state, the point mass
is driven by it, the disturbances are added. Methods (options under ``methods:``):

- ``preview``: Kajita's preview law (:mod:`tvdcm_ocp.planning.baselines.preview`) at the tick,
  the CoM acceleration estimated as CCC does, omega^2 (x - p_previous);
- ``lmpc``: Wieber's linear MPC re-solved every tick on CCC's ZMP boxes, its first jerk held for the tick;
- ``constant_dcm`` / ``tvdcm``: the DCM of the reference ZMP planned once (reverse-time RK2 with
  constant / time-varying omega: identical here, flat ground at constant height), tracked with
  p = v_ref + (1 + k / omega) (xi - xi_ref) (feedback gain k).

Both cart-table planners output p = C x(t + dt), the ZMP at the end of the held jerk (as CCC's
LinearMpcZmp). Written to results/<name>/: ``Test<Method>.txt`` with CCC's columns (time com_pos_x
com_pos_y planned_zmp_x planned_zmp_y ref_zmp_x ref_zmp_y capture_point_x capture_point_y
computation_time [ms]), readable by CCC's tests/scripts/plotTestZmpBasedMethodResults.py, metrics.json
(checks, errors, computation times) and ccc_scenario.png.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.ccc_scenario import CccScenario, PointMass, scenario_from_config
from tvdcm_ocp.experiments.io import write_text
from tvdcm_ocp.experiments.registry import RunOptions, read_header
from tvdcm_ocp.experiments.report import write_report
from tvdcm_ocp.experiments.planning_config import lmpc_from_config, preview_from_config
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.planning.baselines import CartTable, LinearMpc, LmpcParams, PreviewController, PreviewParams, preview_gains
from tvdcm_ocp.planning.planner import PlannerParams, plan_from_references
from tvdcm_ocp.references.footsteps import FootPose, Footstep, FootstepPlan, Side
from tvdcm_ocp.references.sampled import References

METHODS = ("preview", "lmpc", "constant_dcm", "tvdcm")
CCC_NAMES = {"preview": "PreviewControlZmp", "lmpc": "LinearMpcZmp", "constant_dcm": "DcmTracking",
             "tvdcm": "Tvdcm"}  # the file names CCC's plot script reads (Test<Name>.txt)
COLUMNS = ("time com_pos_x com_pos_y planned_zmp_x planned_zmp_y ref_zmp_x ref_zmp_y capture_point_x "
           "capture_point_y computation_time")
PLAN_HOLD = 5.0  # [s] the DCM plans run on at rest past end_time: the terminal DCM is far from the walk


@dataclass(frozen=True)
class Checks:
    """CCC's EXPECT_LT bounds: |planned - reference ZMP| every tick and the final errors [m, m/s]."""

    zmp_error_every_tick: float
    final_error: float


class PreviewZmp:
    def __init__(self, sc: CccScenario, params: PreviewParams):
        self.model = CartTable(sc.sim_dt, sc.com_height)
        self.controller = PreviewController(self.model, preview_gains(self.model, params))
        self.sc, self.n = sc, self.controller.n_preview
        self.previous = None

    def __call__(self, t, pos, vel):
        previous = pos if self.previous is None else self.previous
        x = np.stack([pos, vel, self.sc.omega**2 * (pos - previous)], axis=1)
        ref = self.sc.reference_zmp(t + self.sc.sim_dt * np.arange(self.n + 1))
        u = self.controller.step(x, ref)
        self.previous = (x @ self.model.a.T + u[:, None] * self.model.b[:, 0]) @ self.model.c[0]
        return self.previous


class LmpcZmp:
    def __init__(self, sc: CccScenario, params: LmpcParams):
        self.sc, self.params = sc, params
        self.mpc = LinearMpc(CartTable(params.period, sc.com_height), params, 4)
        self.fine = CartTable(sc.sim_dt, sc.com_height)
        self.previous = None

    def __call__(self, t, pos, vel):
        previous = pos if self.previous is None else self.previous
        x = np.stack([pos, vel, self.sc.omega**2 * (pos - previous)], axis=1)
        times = t + self.params.period * np.arange(1, self.mpc.n + 1)
        lo, hi = self.sc.zmp_limits(times)
        normals = np.tile(np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]), (self.mpc.n, 1, 1))
        offsets = np.stack([hi[:, 0] - self.params.margin, -lo[:, 0] - self.params.margin,
                            hi[:, 1] - self.params.margin, -lo[:, 1] - self.params.margin], axis=1)
        sol = self.mpc.solve(x, self.sc.reference_zmp(times), normals, offsets)
        self.previous = (x @ self.fine.a.T + sol.jerk[0][:, None] * self.fine.b[:, 0]) @ self.fine.c[0]
        return self.previous


def ccc_footsteps(sc: CccScenario, duration: float) -> FootstepPlan:
    """The scenario's footsteps as a FootstepPlan (its phases; the ZMP is the scenario's own)."""
    steps, t = [], 0.0
    half = 0.5 * sc.transit_duration
    for s in sc.steps:
        ds = s.start + half - t
        steps.append(Footstep(Side(s.foot), FootPose(*s.position, 0.0, 0.0), ds, sc.swing_duration))
        t = s.start + half + sc.swing_duration
    final_ds = half if steps else 0.1
    return FootstepPlan(FootPose(*sc.initial_left, 0.0, 0.0), FootPose(*sc.initial_right, 0.0, 0.0), tuple(steps),
                        final_ds_duration=final_ds, final_hold=max(duration - t - final_ds, 0.0))


class DcmZmp:
    """The DCM of the reference ZMP, planned once (reverse-time RK2), and the tracking law."""

    def __init__(self, sc: CccScenario, mode: str, gain: float):
        duration = sc.end_time + PLAN_HOLD
        fs = ccc_footsteps(sc, duration)
        n = int(math.floor(duration / sc.sim_dt + 1e-9)) + 1
        t = sc.sim_dt * np.arange(n)
        zmp = np.zeros((n, 3))
        zmp[:, :2] = sc.reference_zmp(t)
        refs = References(t, zmp, zmp.copy(), np.tile([sc.com_height, 0.0, 0.0], (n, 1)), np.zeros((n, 2)),
                          np.full(n, GRAVITY / sc.com_height), np.zeros(n, dtype=np.int8), np.zeros(n, dtype=np.int32))
        start = time.perf_counter()
        self.plan = plan_from_references(fs, refs, PlannerParams(dt=sc.sim_dt, com_height=sc.com_height, mass=1.0,
                                                                 omega_mode=mode))
        self.plan_time = time.perf_counter() - start
        self.sc, self.gain = sc, gain

    def __call__(self, t, pos, vel):
        k = min(int(round(t / self.sc.sim_dt)), self.plan.n - 1)
        omega = float(self.plan.omega[k])
        xi = pos + vel / omega
        return self.plan.vrp[k, :2] + (1.0 + self.gain / omega) * (xi - self.plan.dcm[k, :2])


def run_method(sc: CccScenario, controller) -> np.ndarray:
    """The closed loop of CCC's tests: rows of COLUMNS, one per tick."""
    sim = PointMass(sc.omega, sc.sim_dt)
    n = int(math.ceil(sc.end_time / sc.sim_dt - 1e-9))
    rows = np.empty((n, 10))
    for k in range(n):
        t = k * sc.sim_dt
        start = time.perf_counter()
        zmp = controller(t, sim.position.copy(), sim.velocity.copy())
        elapsed = time.perf_counter() - start
        ref = sc.reference_zmp(np.array([t]))[0]
        rows[k] = [t, *sim.position, *zmp, *ref, *(sim.position + sim.velocity / sc.omega), 1e3 * elapsed]
        sim.step(zmp)
        t_next = (k + 1) * sc.sim_dt
        if any(d <= t_next + 1e-12 < d + sc.sim_dt for d in sc.disturbance_times):
            sim.velocity = sim.velocity + np.array(sc.impulse_per_mass)
    final = {"position": sim.position.copy(), "velocity": sim.velocity.copy(), "zmp": zmp}
    return rows, final


def method_metrics(sc: CccScenario, rows: np.ndarray, final: dict, checks: Checks) -> dict:
    err = np.linalg.norm(rows[:, 3:5] - rows[:, 5:7], axis=1)
    ref_end = sc.final_zmp()
    finals = {"planned_zmp_error_m": float(np.linalg.norm(final["zmp"] - ref_end)),
              "com_error_m": float(np.linalg.norm(final["position"] - ref_end)),
              "com_velocity_mps": float(np.linalg.norm(final["velocity"]))}
    lo, hi = sc.zmp_limits(rows[:, 0])
    outside = np.maximum(np.maximum(lo - rows[:, 3:5], rows[:, 3:5] - hi), 0.0).max()
    ms = rows[:, 9]
    return {"max_zmp_error_m": float(err.max()),
            "zmp_error_check_passed": bool(err.max() < checks.zmp_error_every_tick),
            "final": finals, "final_check_passed": bool(max(finals.values()) < checks.final_error),
            "max_zmp_outside_limits_m": float(outside),
            "computation_time_ms": {"mean": float(ms.mean()), "std": float(ms.std()), "median": float(np.median(ms)),
                                    "p90": float(np.percentile(ms, 90)), "max": float(ms.max())}}


def _controller(name: str, sec: Section, sc: CccScenario):
    if name == "preview":
        params = preview_from_config(sec)
        return lambda: PreviewZmp(sc, params)
    if name == "lmpc":
        lmpc = lmpc_from_config(sec)
        return lambda: LmpcZmp(sc, lmpc)
    gain = sec.number("feedback_gain", 2.0, positive=True, maximum=100.0)
    mode = "constant" if name == "constant_dcm" else "time_varying"
    return lambda: DcmZmp(sc, mode, gain)


def parse(config: Section):
    read_header(config)
    sc = scenario_from_config(config.section("scenario", required=True))
    ch = config.section("checks")
    checks = Checks(ch.number("zmp_error_every_tick", 0.1, positive=True), ch.number("final_error", 1e-2, positive=True))
    ch.done()
    methods = config.section("methods", required=True)
    if not methods.data:
        raise ConfigError("methods", f"name at least one of {', '.join(METHODS)}")
    makers = {}
    for name in list(methods.data):
        if name not in METHODS:
            raise ConfigError(f"methods.{name}", f"unknown method; one of {', '.join(METHODS)}")
        sub = methods.section(name)
        makers[name] = _controller(name, sub, sc)
        sub.done()
    methods.done()
    config.done()
    return sc, checks, makers


def run(config: Section, out_dir: Path, options: RunOptions) -> dict:
    from tvdcm_ocp.experiments import ccc_plots

    sc, checks, makers = parse(config)
    results, metrics = {}, {"scenario": {"ticks": int(math.ceil(sc.end_time / sc.sim_dt - 1e-9)),
                                         "final_reference_zmp": sc.final_zmp().tolist()}, "methods": {}}
    for name, make in makers.items():
        if not options.quiet:
            print(f"ccc: {name} ...", flush=True)
        controller = make()
        rows, final = run_method(sc, controller)
        results[name] = rows
        text = COLUMNS + "\n" + "\n".join(" ".join(f"{v:.9g}" for v in r) for r in rows) + "\n"
        write_text(out_dir / f"Test{CCC_NAMES[name]}.txt", text)
        metrics["methods"][name] = method_metrics(sc, rows, final, checks)
        if isinstance(controller, DcmZmp):
            metrics["methods"][name]["plan_time_ms"] = 1e3 * controller.plan_time
    if "constant_dcm" in results and "tvdcm" in results:
        metrics["tvdcm_vs_constant_dcm_max_zmp_difference_m"] = float(
            np.abs(results["tvdcm"][:, 3:5] - results["constant_dcm"][:, 3:5]).max())
    from tvdcm_ocp.experiments.io import save_figure

    save_figure(ccc_plots.ccc_figure(results, CCC_NAMES), out_dir / "ccc_scenario.png")
    write_report(out_dir, metrics)
    return {name: {"zmp_check": m["zmp_error_check_passed"], "final_check": m["final_check_passed"],
                   "ms_per_tick": round(m["computation_time_ms"]["median"], 4)} for name, m in metrics["methods"].items()}
