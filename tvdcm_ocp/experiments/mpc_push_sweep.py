"""Experiment kind ``mpc_push_sweep``: unconstrained vs ZMP-constrained MPC under initial DCM pushes.

For each push (initial DCM offset along each configured direction) the window is solved by the
unconstrained Riccati MPC and by the constrained QP (ZMP in the support polygon shrunk by the
margin). Per case: the largest ZMP distance outside the *unshrunk* support polygon, the DCM error
at the end of the window, the cost of eq. 19 and the solve time (backend calls; ``wall``: the whole
``solve_zmp_qp`` call); every ``timing_backends`` entry is also timed cold (fresh solver) and warm
(from the previous push of the same direction), each with its default formulation.
"""

from __future__ import annotations

import csv
import io
import time
from pathlib import Path

import numpy as np

from tvdcm_ocp.errors import ConfigError, SolverError
from tvdcm_ocp.experiments.io import save_figure, write_json, write_text
from tvdcm_ocp.experiments.mpc_config import constrained_from_config, mpc_from_config
from tvdcm_ocp.experiments.planning import read_planning
from tvdcm_ocp.experiments.registry import RunOptions
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.planning.mpc import mpc_window, solve_mpc, zmp_constraints
from tvdcm_ocp.planning.planner import plan_walk
from tvdcm_ocp.planning.support_polygon import phase_polygons
from tvdcm_ocp.planning.zmp_qp import ZmpQpParams, solve_zmp_qp, zmp_from_vrp


def _sweep(sec: Section) -> tuple[list[float], dict[str, np.ndarray]]:
    offsets = list(sec.vector("offsets", None, [0.0, 0.025, 0.05, 0.075, 0.1, 0.125]))
    if any(o < 0 for o in offsets):
        raise ConfigError(f"{sec.path}.offsets", "must be non-negative distances [m]")
    dirs_sec = sec.section("directions")
    names = list(dirs_sec.data) or ["forward", "lateral"]
    defaults = {"forward": [1.0, 0.0], "lateral": [0.0, 1.0]}
    directions = {}
    for name in names:
        v = np.array(dirs_sec.vector(name, 2, defaults.get(name)))
        if np.linalg.norm(v) == 0:
            raise ConfigError(f"{dirs_sec.path}.{name}", "must be a non-zero direction")
        directions[name] = v / np.linalg.norm(v)
    dirs_sec.done()
    sec.done()
    return offsets, directions


def run(config: Section, out_dir: Path, options: RunOptions) -> dict:
    from tvdcm_ocp.experiments import mpc_plots

    title = config.string("description", "push sweep")
    footsteps, params = read_planning(config)
    mpc = mpc_from_config(config.section("mpc"))
    con = constrained_from_config(config.section("constrained"))
    offsets, directions = _sweep(config.section("sweep"))
    config.done()

    plan = plan_walk(footsteps, params)
    n = mpc.params.horizon
    try:
        mpc_window(plan, mpc.params)  # validates the window length before the sweep
    except ConfigError as exc:
        raise ConfigError(f"mpc.{exc.field}", exc.reason) from None
    try:
        constraints = zmp_constraints(plan, footsteps, mpc.params, con.margin)
    except ConfigError as exc:
        raise ConfigError(f"constrained.{exc.field}", exc.reason) from None
    actual = phase_polygons(footsteps, plan.t[1:n + 1], 0.0)
    moment = constraints.moment_offset

    def outside(vrp):
        zmp = zmp_from_vrp(vrp, moment)[1:]
        return float(max(p.distance_outside(z)[0] for p, z in zip(actual, zmp)))

    rows, backend_times = [], {b: {"cold_s": [], "warm_s": [], "cold_iter": [], "warm_iter": [],
                                   "cold_wall_s": [], "warm_wall_s": []} for b in con.timing_backends}
    for dname, direction in directions.items():
        warm = {}
        for off in offsets:
            xi0 = plan.dcm[0] + off * np.array([*direction, 0.0])
            window = mpc_window(plan, mpc.params, xi0, plan.dcm_dot[0])
            start = time.perf_counter()
            free = solve_mpc(window, mpc.params, mpc.solver)
            free_time = time.perf_counter() - start
            res = solve_zmp_qp(window, mpc.params, constraints, con.options, warm.get(con.options.backend))
            warm[con.options.backend] = res
            for b in con.timing_backends:
                bt = backend_times[b]
                try:
                    cold = solve_zmp_qp(window, mpc.params, constraints,
                                        ZmpQpParams(**{**con.options.__dict__, "backend": b, "warm_start": False,
                                                       "formulation": "auto"}))
                    hot_opts = ZmpQpParams(**{**con.options.__dict__, "backend": b, "warm_start": True,
                                              "formulation": "auto"})
                    hot = solve_zmp_qp(window, mpc.params, constraints, hot_opts, warm.get(b))
                except SolverError as exc:  # recorded, not fatal: the primary backend decides the table
                    bt.setdefault("failures", []).append(f"{dname} {off:g} m: {exc.status}")
                    warm.pop(b, None)
                    continue
                warm[b] = hot
                bt["cold_s"].append(cold.solve_time)
                bt["warm_s"].append(hot.solve_time)
                bt["cold_wall_s"].append(cold.wall_time)
                bt["warm_wall_s"].append(hot.wall_time)
                bt["formulation"] = hot_opts.formulation
                bt["cold_iter"].append(cold.iterations)
                bt["warm_iter"].append(hot.iterations)
                bt.setdefault("max_vrp_difference_to_primary_m", 0.0)
                bt["max_vrp_difference_to_primary_m"] = max(bt["max_vrp_difference_to_primary_m"], float(
                    np.abs(hot.solution.vrp - res.solution.vrp).max()))
            row = {
                "direction": dname, "offset_m": off,
                "unconstrained_zmp_outside_m": outside(free.vrp),
                "constrained_zmp_outside_m": outside(res.solution.vrp),
                "constrained_shrunk_polygon_violation_m": res.max_violation,
                "unconstrained_dcm_error_end_m": float(np.linalg.norm(free.dcm[-1] - plan.dcm[n])),
                "constrained_dcm_error_end_m": float(np.linalg.norm(res.solution.dcm[-1] - plan.dcm[n])),
                "unconstrained_cost": free.total_cost,
                "constrained_cost": res.solution.total_cost,
                "unconstrained_solve_time_s": free_time,
                "constrained_solve_time_s": res.solve_time,
                "constrained_wall_time_s": res.wall_time,
                "constrained_status": res.status,
                "constrained_iterations": res.iterations,
            }
            rows.append(row)
            if not options.quiet:
                print(f"  {dname:8s} {off:.3f} m: ZMP outside {1e3 * row['unconstrained_zmp_outside_m']:6.1f} -> "
                      f"{1e3 * row['constrained_zmp_outside_m']:6.1f} mm, DCM error at N "
                      f"{row['unconstrained_dcm_error_end_m']:.1e} -> {row['constrained_dcm_error_end_m']:.1e} m, "
                      f"{1e3 * res.solve_time:.1f} ms", flush=True)

    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    write_text(out_dir / "table.csv", buf.getvalue())
    write_json(out_dir / "table.json", rows)
    save_figure(mpc_plots.push_sweep(rows, title), out_dir / "push_sweep.png")
    backends = {b: {"cold_median_s": float(np.median(v["cold_s"])), "warm_median_s": float(np.median(v["warm_s"])),
                    "cold_max_s": float(np.max(v["cold_s"])), "warm_max_s": float(np.max(v["warm_s"])),
                    "cold_wall_median_s": float(np.median(v["cold_wall_s"])),
                    "warm_wall_median_s": float(np.median(v["warm_wall_s"])),
                    "formulation": v.get("formulation"),
                    "cold_median_iterations": float(np.median(v["cold_iter"])),
                    "warm_median_iterations": float(np.median(v["warm_iter"])),
                    "max_vrp_difference_to_primary_m": v.get("max_vrp_difference_to_primary_m", 0.0),
                    "failures": v.get("failures", [])}
                for b, v in backend_times.items() if v["cold_s"]}
    big = max(offsets)
    headline = {f"{d}_{variant}_zmp_outside_at_{big:g}m_mm": 1e3 * next(
        r[f"{variant}_zmp_outside_m"] for r in rows if r["direction"] == d and r["offset_m"] == big)
        for d in directions for variant in ("unconstrained", "constrained")}
    metrics = {"horizon_samples": n, "margin_m": con.margin, "backend": con.options.backend,
               "headline": headline,
               "max_constrained_zmp_outside_m": max(r["constrained_zmp_outside_m"] for r in rows),
               "max_unconstrained_zmp_outside_m": max(r["unconstrained_zmp_outside_m"] for r in rows),
               "backend_solve_times": backends, "cases": len(rows)}
    write_json(out_dir / "metrics.json", metrics)
    return {"cases": len(rows), "max_unconstrained_zmp_outside_m": metrics["max_unconstrained_zmp_outside_m"],
            "max_constrained_zmp_outside_m": metrics["max_constrained_zmp_outside_m"]}
