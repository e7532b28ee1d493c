"""Benchmark of the omega/height NLP (Sec. III): IPOPT over the SX graph against the compiled
interior point (tvdcm_ocp.compiled.omega_nlp), in one run, on the replan-sized window of
configs/mpc_omega_nlp_step_down.yaml: two 0.3 m steps down, 0.4 s single supports, dt = 5 ms,
K = 359 samples (1.79 s; 4 K = 1436 decision variables for IPOPT), rho = 2.5 1/s, beta = 2 1/s^2.

Each path is timed as a user calls it: ``solve_omega_nlp`` end to end (start point, solve, result).
cold: the first call in the process (IPOPT: building the nlpsol; compiled: loading the cached
library, and its build time when the cache was empty, reported apart); warm: repeated calls on
the built solver. Medians and p90 of the warm calls; optimum agreement against IPOPT.
Writes results/bench/omega_nlp.json.

    OPENBLAS_NUM_THREADS=1 PYTHONPATH=$PWD python scripts/bench_omega_nlp.py [--repeats 30]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tvdcm_ocp.codegen import CodegenOptions  # noqa: E402
from tvdcm_ocp.compiled import omega_nlp as compiled  # noqa: E402
from tvdcm_ocp.experiments.io import write_json  # noqa: E402
from tvdcm_ocp.planning import omega_nlp as ipopt  # noqa: E402
from tvdcm_ocp.references import walk_footsteps  # noqa: E402


def stats(times) -> dict:
    t = np.asarray(times) * 1e3
    return {"median_ms": float(np.median(t)), "p90_ms": float(np.percentile(t, 90)), "min_ms": float(t.min()),
            "repeats": int(t.size)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "bench" / "omega_nlp.json")
    args = parser.parse_args()

    footsteps = walk_footsteps(2, 0.25, heights=[-0.3, -0.3], ss_duration=0.4)
    ref = ipopt.height_reference(footsteps, 0.005, 0.85, 90.0)
    bounds = ipopt.OmegaBounds(rho=2.5, beta=2.0, dz_min=0.55, dz_max=1.2)
    p_ipopt = ipopt.OmegaNlpParams(acceleration_weight=1e-4, jerk_weight=1e-3)
    p_comp = ipopt.OmegaNlpParams(acceleration_weight=1e-4, jerk_weight=1e-3, solver="compiled")

    # compiled: build (or load) the kernel, then its first and repeated solves
    start = time.perf_counter()
    solver = compiled.compiled_solver(ref.z.size, CodegenOptions())
    build_s = time.perf_counter() - start
    start = time.perf_counter()
    first_c = compiled.solve_omega_nlp(ref, bounds, p_comp)
    cold_c = time.perf_counter() - start
    # IPOPT: first call builds the SX graph and the nlpsol
    ipopt._solver.cache_clear()
    start = time.perf_counter()
    first_i = ipopt.solve_omega_nlp(ref, bounds, p_ipopt)
    cold_i = time.perf_counter() - start

    warm = {"ipopt": [], "compiled": []}
    inner = {"ipopt": [], "compiled": []}
    for _ in range(args.repeats):  # interleaved, so that load from other processes hits both alike
        for name, fn, p in (("ipopt", ipopt.solve_omega_nlp, p_ipopt), ("compiled", compiled.solve_omega_nlp, p_comp)):
            start = time.perf_counter()
            r = fn(ref, bounds, p)
            warm[name].append(time.perf_counter() - start)
            inner[name].append(r.solve_time)
    ri, rc = first_i, first_c
    agreement = {
        "cost_relative": abs(rc.cost - ri.cost) / abs(ri.cost),
        "z_max_abs_m": float(np.max(np.abs(rc.z - ri.z))),
        "z_relative_to_height_change": float(np.max(np.abs(rc.z - ri.z)) / ri.max_height_change),
        "zdd_max_abs_m_s2": float(np.max(np.abs(rc.zdd - ri.zdd))),
        "omega_max_abs_1_s": float(np.max(np.abs(rc.omega - ri.omega))),
        "omega_relative": float(np.max(np.abs(rc.omega - ri.omega)) / np.max(np.abs(ri.omega))),
        "active_equal": rc.active == ri.active,
    }
    w_i, w_c = stats(warm["ipopt"]), stats(warm["compiled"])
    out = {
        "window": {"config": "configs/mpc_omega_nlp_step_down.yaml", "samples": int(ref.z.size), "dt_s": 0.005,
                   "duration_s": float(ref.z.size - 1) * 0.005, "ipopt_variables": 4 * int(ref.z.size),
                   "bounds": bounds.__dict__, "active_samples": ri.active},
        "ipopt": {"warm": w_i, "cold_first_call_ms": 1e3 * cold_i, "iterations": ri.iterations,
                  "inside_nlpsol": stats(inner["ipopt"]), "status": ri.status, "cost": ri.cost},
        "compiled": {"warm": w_c, "cold_first_call_ms": 1e3 * cold_c, "iterations": rc.iterations,
                     "inside_solver": stats(inner["compiled"]), "status": rc.status, "cost": rc.cost,
                     "kernel_build_or_load_s": build_s, "kernel_built_now": bool(solver.info.built),
                     "kernel_source_bytes": int(solver.info.source_bytes), "mode": solver.info.mode},
        "speedup": {"warm_median": w_i["median_ms"] / w_c["median_ms"], "warm_p90": w_i["p90_ms"] / w_c["p90_ms"],
                    "cold_first_call": cold_i / cold_c},
        "agreement": agreement,
        "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine(),
                    "cpus": os.cpu_count(), "load_average_1min": os.getloadavg()[0],
                    "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS")},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_json(args.out, out)
    print(f"K = {ref.z.size}: IPOPT {w_i['median_ms']:.1f} ms (p90 {w_i['p90_ms']:.1f}), compiled "
          f"{w_c['median_ms']:.2f} ms (p90 {w_c['p90_ms']:.2f}), x{out['speedup']['warm_median']:.0f}; "
          f"cold {1e3 * cold_i:.0f} / {1e3 * cold_c:.1f} ms; cost agreement {agreement['cost_relative']:.1e}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
