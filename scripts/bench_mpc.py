"""Benchmark of the DCM MPC solvers vs window length N: dense Cholesky (paper, baseline) against the
O(N) Riccati recursion (numpy and the CasADi Function), and the constrained QP backends at N = 50, 100, 200.

Each solve_mpc time includes building the trajectories (a numpy rollout of eq. 18 and the cost);
the bare CasADi Function call is timed separately. Medians of repeated solves on windows of the reverse-time plan of configs/fig3-like 2-step walk
(extended so N up to 400 fits), initial DCM pushed 0.05 m. Writes results/bench/mpc.json.

    PYTHONPATH=$PWD python scripts/bench_mpc.py [--repeats 20] [--sizes 25 50 100 200 400] [--constrained-only]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tvdcm_ocp.errors import SolverError  # noqa: E402
from tvdcm_ocp.experiments.io import write_json  # noqa: E402
from tvdcm_ocp.planning.mpc import mpc_window, solve_mpc, zmp_constraints  # noqa: E402
from tvdcm_ocp.planning.mpc_problem import MpcParams  # noqa: E402
from tvdcm_ocp.planning.planner import plan_walk  # noqa: E402
from tvdcm_ocp.planning.riccati import riccati_function  # noqa: E402
from tvdcm_ocp.planning.zmp_qp import BACKENDS, ZmpQpParams, solve_zmp_qp  # noqa: E402
from tvdcm_ocp.experiments.timing import median_time  # noqa: E402
from tvdcm_ocp.references import walk_footsteps  # noqa: E402


QP_CASES = {  # initial DCM offset [m] (x, y) from the plan's: no / some / every sample with an active row
    "push_0.05_diagonal": (0.05, 0.05), "push_0.08_lateral": (0.0, 0.08), "push_0.1_forward": (0.1, 0.0)}
QP_VARIANTS = [(b, "auto") for b in BACKENDS] + [("daqp", "condensed")]  # + the previous daqp formulation


def time_stats(fn, repeats: int, budget_s: float = 1.5) -> dict:
    """Median and min wall time of fn() [s]; slow calls get fewer repeats (at least 3) within ~budget_s."""
    start = time.perf_counter()
    fn()
    first = time.perf_counter() - start
    times = []
    for _ in range(max(3, min(repeats, int(budget_s / max(first, 1e-6))))):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return {"median_s": float(np.median(times)), "min_s": float(np.min(times)), "repeats": len(times)}


def constrained_bench(plan, footsteps, sizes, repeats: int) -> dict:
    """The constrained QP end to end (solve_zmp_qp: assembly, conic call(s), rollout), per backend.

    cold: warm_start=False (a fresh backend per call; for "rows" no seeding from a previous solve);
    warm: from the solution of a 10 % smaller push (a neighbouring MPC tick). backend_s: the time
    inside the conic calls alone. The reference for agreement is the previous default formulation
    (daqp condensed, slacked, one conic call) of the same window.
    """
    out = {}
    for n in sizes:
        params = MpcParams(horizon=n)
        constraints = zmp_constraints(plan, footsteps, params, 0.01)
        for case, (px, py) in QP_CASES.items():
            window = mpc_window(plan, params, plan.dcm[0] + [px, py, 0.0], plan.dcm_dot[0])
            near = mpc_window(plan, params, plan.dcm[0] + [0.9 * px, 0.9 * py, 0.0], plan.dcm_dot[0])
            reference = solve_zmp_qp(window, params, constraints,
                                     ZmpQpParams(backend="daqp", formulation="condensed", warm_start=False))
            entry = {"reference_active_rows": int(np.sum(reference.lam_a > 0)), "variants": {}}
            for backend, formulation in QP_VARIANTS:
                cold_opts = ZmpQpParams(backend=backend, formulation=formulation, warm_start=False)
                warm_opts = ZmpQpParams(backend=backend, formulation=formulation, warm_start=True)
                name = f"{backend}/{cold_opts.formulation}"
                try:
                    cold = solve_zmp_qp(window, params, constraints, cold_opts)
                    previous = solve_zmp_qp(near, params, constraints, warm_opts)
                    row = {"cold": time_stats(lambda: solve_zmp_qp(window, params, constraints, cold_opts), repeats),
                           "warm": time_stats(lambda: solve_zmp_qp(window, params, constraints, warm_opts,
                                                                   warm=previous), repeats)}
                except SolverError as exc:
                    entry["variants"][name] = {"error": exc.status}
                    continue
                warm = solve_zmp_qp(window, params, constraints, warm_opts, warm=previous)
                row.update(cold_backend_s=cold.solve_time, warm_backend_s=warm.solve_time, status=cold.status,
                           rounds=cold.rounds, warm_rounds=warm.rounds, working_rows=cold.working_rows,
                           max_vrp_difference_to_reference_m=float(np.abs(cold.solution.vrp
                                                                          - reference.solution.vrp).max()),
                           warm_max_vrp_difference_to_reference_m=float(np.abs(warm.solution.vrp
                                                                               - reference.solution.vrp).max()),
                           max_violation_m=cold.max_violation)
                entry["variants"][name] = row
                print(f"constrained N = {n:3d} {case:20s} {name:18s}: cold {1e3 * row['cold']['median_s']:8.3f} "
                      f"(min {1e3 * row['cold']['min_s']:7.3f}) ms, warm {1e3 * row['warm']['median_s']:8.3f} "
                      f"(min {1e3 * row['warm']['min_s']:7.3f}) ms, backend {1e3 * cold.solve_time:7.3f} ms, "
                      f"rounds {cold.rounds}/{warm.rounds}, VRP diff {row['max_vrp_difference_to_reference_m']:.1e}"
                      f"/{row['warm_max_vrp_difference_to_reference_m']:.1e} m",
                      flush=True)
            out[f"N{n}_{case}"] = entry
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--sizes", type=int, nargs="+", default=[25, 50, 100, 200, 400])
    parser.add_argument("--qp-sizes", type=int, nargs="+", default=[50, 100, 200])
    parser.add_argument("--qp-repeats", type=int, default=200,
                        help="repeats of each constrained solve (fewer for slow backends)")
    parser.add_argument("--constrained-only", action="store_true", help="skip the unconstrained solvers (keeps their "
                        "numbers in the JSON)")
    args = parser.parse_args()

    footsteps = walk_footsteps(4, 0.25)
    plan = plan_walk(footsteps)
    push = plan.dcm[0] + [0.05, 0.05, 0.0]
    unconstrained = {}
    path = ROOT / "results" / "bench" / "mpc.json"
    if args.constrained_only and path.exists():
        unconstrained = json.loads(path.read_text())["unconstrained_median_s"]
    for n in [] if args.constrained_only else args.sizes:
        params = MpcParams(horizon=n)
        window = mpc_window(plan, params, push, plan.dcm_dot[0])
        row = {s: median_time(lambda s=s: solve_mpc(window, params, s), args.repeats)
               for s in ("dense", "riccati", "riccati_casadi")}
        fn = riccati_function(n)
        fn_args = (window.omega[None, :], window.omega_dot[None, :], window.dcm.T, window.dcm_dot.T, window.vrp.T,
                   window.xi0, window.xi_dot0, window.dt, params.vrp_weight, params.input_weight,
                   params.terminal_dcm_weight, params.terminal_dcm_velocity_weight)
        row["riccati_function_call"] = median_time(lambda: fn(*fn_args), args.repeats)
        row["dense_over_riccati_function_call"] = row["dense"] / row["riccati_function_call"]
        unconstrained[str(n)] = row
        print(f"N = {n:4d}: dense {1e3 * row['dense']:8.2f} ms, Riccati numpy {1e3 * row['riccati']:7.2f} ms, "
              f"Riccati CasADi {1e3 * row['riccati_casadi']:6.3f} ms (Function call alone "
              f"{1e3 * row['riccati_function_call']:6.3f} ms)", flush=True)

    constrained = constrained_bench(plan, footsteps, args.qp_sizes, args.qp_repeats)
    write_json(path, {
        "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine()},
        "repeats": args.repeats,
        "unconstrained_median_s": unconstrained,
        "constrained": constrained,
    })
    return 0


if __name__ == "__main__":
    sys.exit(main())
