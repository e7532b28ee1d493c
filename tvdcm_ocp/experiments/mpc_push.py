"""Experiment kind ``mpc_push``: one initial DCM push, unconstrained vs ZMP-constrained MPC.

The window at the start of the plan is solved from the pushed DCM (``push.offset`` [m] along
``push.direction``) by the unconstrained Riccati MPC (eqs. 18-19) and by the constrained QP (ZMP in
the support polygon shrunk by ``constrained.margin``). Metrics: the largest ZMP distance outside the
*unshrunk* polygon for each, the DCM error at the end of the window, the cost of eq. 19, and per
``timing_backends`` entry the iterations and the VRP difference to the primary backend (``backends``)
and, in ``timing.json`` (not committed), the solve time cold (fresh solver) and warm (started from the
unpushed window's solution). Push maps are sweeps over this kind (``configs/mpc_push_flat.yaml``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tvdcm_ocp.errors import ConfigError, SolverError
from tvdcm_ocp.experiments.report import write_report
from tvdcm_ocp.experiments.mpc_config import constrained_from_config, mpc_from_config
from tvdcm_ocp.experiments.planning import read_planning
from tvdcm_ocp.experiments.registry import RunOptions
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.planning.mpc import mpc_window, solve_mpc, zmp_constraints
from tvdcm_ocp.planning.planner import plan_walk
from tvdcm_ocp.planning.support_polygon import phase_polygons
from tvdcm_ocp.planning.zmp_qp import ZmpQpParams, solve_zmp_qp, zmp_from_vrp

DIRECTIONS = {"forward": (1.0, 0.0), "backward": (-1.0, 0.0), "lateral": (0.0, 1.0), "left": (0.0, 1.0),
              "right": (0.0, -1.0)}
MAX_OFFSET = 1.0  # [m] a DCM pushed further than a leg length is no longer a push


def _push(sec: Section) -> tuple[float, str, np.ndarray]:
    offset = sec.number("offset", nonnegative=True, maximum=MAX_OFFSET)
    raw = sec.raw("direction", "forward")
    if isinstance(raw, str):
        if raw not in DIRECTIONS:
            raise ConfigError(sec._field("direction"), f"must be one of {', '.join(DIRECTIONS)} or [x, y]; got {raw!r}")
        name, vector = raw, np.array(DIRECTIONS[raw])
    else:
        vector = np.array(sec.vector("direction", 2))
        if np.linalg.norm(vector) == 0:
            raise ConfigError(sec._field("direction"), "must be a non-zero direction")
        name = f"[{vector[0]:g}, {vector[1]:g}]"
    sec.done()
    return offset, name, vector / np.linalg.norm(vector)


def parse(config: Section):
    """Footsteps, planner, MPC, constrained-QP settings and the push; everything validated, including
    the window against the plan and the margin against the soles (a plan costs milliseconds)."""
    footsteps, params = read_planning(config)
    mpc = mpc_from_config(config.section("mpc"))
    con = constrained_from_config(config.section("constrained"))
    push = _push(config.section("push", required=True))
    config.done()
    plan = plan_walk(footsteps, params)
    try:
        mpc_window(plan, mpc.params)  # the window must fit the plan
    except ConfigError as exc:
        raise ConfigError(f"mpc.{exc.field}", exc.reason) from None
    try:
        constraints = zmp_constraints(plan, footsteps, mpc.params, con.margin)
    except ConfigError as exc:
        raise ConfigError(f"constrained.{exc.field}", exc.reason) from None
    return footsteps, params, mpc, con, push, plan, constraints


def _solve(window, mpc, constraints, options: ZmpQpParams, backend: str, warm_from=None):
    opts = ZmpQpParams(**{**options.__dict__, "backend": backend, "warm_start": warm_from is not None,
                          "formulation": "auto"})
    return solve_zmp_qp(window, mpc.params, constraints, opts, warm_from)


def run(config: Section, out_dir: Path, options: RunOptions) -> dict:
    footsteps, params, mpc, con, (offset, direction, vector), plan, constraints = parse(config)
    n = mpc.params.horizon
    actual = phase_polygons(footsteps, plan.t[1:n + 1], 0.0)

    def outside(vrp) -> float:
        zmp = zmp_from_vrp(vrp, constraints.moment_offset)[1:]
        return float(max(p.distance_outside(z)[0] for p, z in zip(actual, zmp)))

    window = mpc_window(plan, mpc.params, plan.dcm[0] + offset * np.array([*vector, 0.0]), plan.dcm_dot[0])
    free = solve_mpc(window, mpc.params, mpc.solver)
    res = solve_zmp_qp(window, mpc.params, constraints, con.options)
    unpushed = mpc_window(plan, mpc.params, plan.dcm[0], plan.dcm_dot[0])
    timing, agreement = {}, {}
    for backend in con.timing_backends:
        try:
            cold = _solve(window, mpc, constraints, con.options, backend)
            start = _solve(unpushed, mpc, constraints, con.options, backend)
            warm = _solve(window, mpc, constraints, con.options, backend, start)
        except SolverError as exc:  # recorded, not fatal: the primary backend decides the result
            agreement[backend] = {"failure": exc.status}
            continue
        # warm iterations go with the times: qpOASES hot-starts from the active set it kept from the
        # previous solve in this process, which depends on which cases a sweep worker ran before
        timing[backend] = {"cold_s": cold.solve_time, "warm_s": warm.solve_time, "cold_wall_s": cold.wall_time,
                           "warm_wall_s": warm.wall_time, "warm_iterations": warm.iterations}
        agreement[backend] = {"cold_iterations": cold.iterations,
                              "vrp_difference_to_primary_m": float(np.abs(cold.solution.vrp - res.solution.vrp).max())}
    metrics = {
        "direction": direction, "offset_m": offset, "horizon_samples": n, "margin_m": con.margin,
        "backend": con.options.backend,
        "unconstrained_zmp_outside_m": outside(free.vrp),
        "constrained_zmp_outside_m": outside(res.solution.vrp),
        "constrained_shrunk_polygon_violation_m": res.max_violation,
        "unconstrained_dcm_error_end_m": float(np.linalg.norm(free.dcm[-1] - plan.dcm[n])),
        "constrained_dcm_error_end_m": float(np.linalg.norm(res.solution.dcm[-1] - plan.dcm[n])),
        "unconstrained_cost": free.total_cost, "constrained_cost": res.solution.total_cost,
        "constrained_status": res.status, "constrained_iterations": res.iterations,
        "backends": agreement,
    }
    # wall times in timing.json (not committed): metrics.json and the sweep's table repeat run to run
    metrics = write_report(Path(out_dir), metrics, {"backend_solve_times": timing})
    return {k: metrics[k] for k in ("unconstrained_zmp_outside_m", "constrained_zmp_outside_m")}
