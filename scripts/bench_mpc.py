"""Benchmark of the DCM MPC solvers vs window length N: dense Cholesky (paper, baseline) against the
O(N) Riccati recursion (numpy and the CasADi Function), and the constrained QP backends at N = 100.

Each solve_mpc time includes building the trajectories (a numpy rollout of eq. 18 and the cost);
the bare CasADi Function call is timed separately. Medians of repeated solves on windows of the reverse-time plan of configs/fig3-like 2-step walk
(extended so N up to 400 fits), initial DCM pushed 0.05 m. Writes results/bench/mpc.json.

    PYTHONPATH=$PWD python scripts/bench_mpc.py [--repeats 20] [--sizes 25 50 100 200 400]
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tvdcm_ocp.experiments.io import write_json  # noqa: E402
from tvdcm_ocp.planning.mpc import mpc_window, solve_mpc, zmp_constraints  # noqa: E402
from tvdcm_ocp.planning.mpc_problem import MpcParams  # noqa: E402
from tvdcm_ocp.planning.planner import plan_walk  # noqa: E402
from tvdcm_ocp.planning.riccati import riccati_function  # noqa: E402
from tvdcm_ocp.planning.zmp_qp import BACKENDS, ZmpQpParams, solve_zmp_qp  # noqa: E402
from tvdcm_ocp.references import walk_footsteps  # noqa: E402


def median_time(fn, repeats: int) -> float:
    fn()  # first call builds CasADi functions / solvers
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--sizes", type=int, nargs="+", default=[25, 50, 100, 200, 400])
    args = parser.parse_args()

    footsteps = walk_footsteps(4, 0.25)
    plan = plan_walk(footsteps)
    push = plan.dcm[0] + [0.05, 0.05, 0.0]
    unconstrained = {}
    for n in args.sizes:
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

    params = MpcParams(horizon=100)
    window = mpc_window(plan, params, push, plan.dcm_dot[0])
    constraints = zmp_constraints(plan, footsteps, params, 0.01)
    constrained = {}
    for backend in BACKENDS:
        cold = ZmpQpParams(backend=backend, warm_start=False)
        times = [solve_zmp_qp(window, params, constraints, cold).solve_time for _ in range(max(3, args.repeats // 4))]
        constrained[backend] = {"conic_call_median_s": float(np.median(times)),
                                "unconstrained_riccati_casadi_baseline_s": unconstrained.get("100", {}).get("riccati_casadi")}
        print(f"constrained N = 100, {backend:8s}: {1e3 * np.median(times):7.2f} ms", flush=True)

    write_json(ROOT / "results" / "bench" / "mpc.json", {
        "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine()},
        "repeats": args.repeats,
        "unconstrained_median_s": unconstrained,
        "constrained_n100_push_0.05m": constrained,
    })
    return 0


if __name__ == "__main__":
    sys.exit(main())
