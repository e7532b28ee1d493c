"""Benchmark of ``tvdcm export-c --zmp-qp daqp``: the exported fixed-structure ZMP-constrained window
(C, DAQP) against the Python constrained MPC (``solve_zmp_qp``: DAQP with row generation), end to end
with the result in hand, at N = 100 on pushed windows of a 4-step walk; agreement, code size and
compile time; and qrqp, CasADi's self-contained QP solver, on the same QP (stage-wise, banded).

The two paths are timed interleaved (one C call, one Python call, repeated) so that load from other
processes hits both alike; medians and p90 are written. The C library is compiled from the exported
files with the exported Makefile's flags (-O3 -fno-math-errno) into a shared object and called
through a CasADi FunctionBuffer (preallocated arrays, no conversion). Writes
results/bench/export_zmp_qp.json.

    PYTHONPATH=$PWD python scripts/bench_export_zmp_qp.py [--horizon 100] [--repeats 200]
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tvdcm_ocp.codegen import CompiledKernel  # noqa: E402
from tvdcm_ocp.compiled.zmp_qp_export import weight_vector, write_zmp_qp  # noqa: E402
from tvdcm_ocp.experiments.io import write_json  # noqa: E402
from tvdcm_ocp.planning.mpc import mpc_window, zmp_constraints  # noqa: E402
from tvdcm_ocp.planning.mpc_problem import MpcParams  # noqa: E402
from tvdcm_ocp.planning.planner import plan_walk  # noqa: E402
from tvdcm_ocp.planning.zmp_qp import ZmpQpParams, build_stagewise_zmp_qp, solve_zmp_qp  # noqa: E402
from tvdcm_ocp.references import walk_footsteps  # noqa: E402

CASES = {  # initial DCM offset [m] (x, y) from the plan's (as scripts/bench_mpc.py, plus larger pushes)
    "push_0.05_diagonal": (0.05, 0.05), "push_0.08_lateral": (0.0, 0.08), "push_0.1_forward": (0.1, 0.0),
    "push_0.15_diagonal": (0.15, -0.1), "push_0.3_forward": (0.3, 0.0), "push_0.58_infeasible": (0.5, 0.3)}
CFLAGS = ["-O3", "-fno-math-errno", "-fPIC", "-shared", "-std=c99"]


def stats(times) -> dict:
    t = np.asarray(times)
    return {"median_s": float(np.median(t)), "p90_s": float(np.percentile(t, 90)), "min_s": float(t.min()),
            "repeats": int(t.size)}


def qrqp_stagewise(window, params, constraints, reference, max_iter: int) -> dict:
    """qrqp (CasADi's active-set QP, sparse QR of the KKT system) on the banded stage-wise QP."""
    qp = build_stagewise_zmp_qp(window, params, constraints, ZmpQpParams(backend="hpipm"))
    h, a = ca.sparsify(ca.DM(qp.h)), ca.sparsify(ca.DM(qp.a))
    solver = ca.conic("qrqp", "qrqp", {"h": h.sparsity(), "a": a.sparsity()},
                      {"print_iter": False, "print_header": False, "max_iter": max_iter, "error_on_fail": False})
    start = time.perf_counter()
    out = solver(h=h, g=qp.g, a=a, lba=qp.lba, uba=qp.uba, lbx=qp.lbx, ubx=qp.ubx)
    elapsed = time.perf_counter() - start
    st = solver.stats()
    ux, uy, _ = qp.split(np.asarray(out["x"]).ravel())
    return {"solve_s": elapsed, "success": bool(st["success"]), "iterations": int(st.get("iter_count", -1)),
            "status": str(st.get("return_status")),
            "max_input_difference": float(max(np.abs(ux - reference.solution.u[:, 0]).max(),
                                              np.abs(uy - reference.solution.u[:, 1]).max()))}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--horizon", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--qrqp-max-iter", type=int, default=5000)
    args = parser.parse_args()

    footsteps = walk_footsteps(4, 0.25)
    plan = plan_walk(footsteps)
    params = MpcParams(horizon=args.horizon)
    constraints = zmp_constraints(plan, footsteps, params, 0.01)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        start = time.perf_counter()
        info = write_zmp_qp(out, args.horizon, constraints.rows)
        generate_s = time.perf_counter() - start
        start = time.perf_counter()
        run = subprocess.run(["gcc", *CFLAGS, "-I.", "tvdcm_zmp_qp.c", "daqp/libdaqp.a", "-lm", "-o", "zq.so"],
                             cwd=out, capture_output=True, text=True)
        compile_s = time.perf_counter() - start
        if run.returncode != 0:
            print(run.stderr, file=sys.stderr)
            return 1
        obj = subprocess.run(["gcc", *[f for f in CFLAGS if f != "-shared"], "-I.", "-c", "tvdcm_zmp_qp.c", "-o",
                              "zq.o"], cwd=out, capture_output=True, text=True)
        text_bytes = int(subprocess.run(["size", "zq.o"], cwd=out, capture_output=True, text=True)
                         .stdout.splitlines()[1].split()[0]) if obj.returncode == 0 else -1
        kernel = CompiledKernel(ca.external("tvdcm_zmp_qp", str(out / "zq.so")))
        work = kernel.function.sz_w()
        print(f"N = {args.horizon}, M = {constraints.rows}: generated in {generate_s:.1f} s, "
              f"{info.source_bytes / 1e6:.2f} MB of C, compiled in {compile_s:.1f} s (-O3), .text "
              f"{text_bytes / 1e3:.0f} kB, work {8 * work / 1e6:.1f} MB", flush=True)
        cases = {}
        for case, (px, py) in CASES.items():
            window = mpc_window(plan, params, plan.dcm[0] + [px, py, 0.0], plan.dcm_dot[0])
            c_args = (window.omega, window.omega_dot, window.dcm.T, window.dcm_dot.T, window.vrp.T, window.xi0,
                      window.xi_dot0, constraints.normals.reshape(-1, 2).T, constraints.offsets.T,
                      constraints.moment_offset.T, window.dt, weight_vector(params))
            python = solve_zmp_qp(window, params, constraints)
            c = kernel.as_dict(kernel(*c_args, copy=True))
            c_times, py_times = [], []
            for _ in range(args.repeats):  # interleaved
                start = time.perf_counter()
                kernel(*c_args)
                c_times.append(time.perf_counter() - start)
                start = time.perf_counter()
                solve_zmp_qp(window, params, constraints)
                py_times.append(time.perf_counter() - start)
            row = {"c_daqp": stats(c_times), "python_daqp_rows": stats(py_times),
                   "python_over_c_median": float(np.median(py_times) / np.median(c_times)),
                   "active_rows": int(np.sum(python.lam_a > 0)), "python_status": python.status,
                   "c_status": int(c["status"].item()), "python_rounds": python.rounds,
                   "max_zmp_difference_m": float(np.abs(c["zmp"].T - python.zmp).max()),
                   "max_vrp_difference_m": float(np.abs(c["vrp_out"].T - python.solution.vrp).max()),
                   "max_slack_m": float(python.slack.max()),
                   "qrqp_stagewise": qrqp_stagewise(window, params, constraints, python, args.qrqp_max_iter)}
            cases[case] = row
            print(f"{case:22s}: C {1e3 * row['c_daqp']['median_s']:7.3f} ms (p90 "
                  f"{1e3 * row['c_daqp']['p90_s']:7.3f}), Python rows {1e3 * row['python_daqp_rows']['median_s']:7.3f}"
                  f" ms (p90 {1e3 * row['python_daqp_rows']['p90_s']:7.3f}), active rows {row['active_rows']:3d}, "
                  f"ZMP diff {row['max_zmp_difference_m']:.1e} m, status C {row['c_status']}; qrqp stage-wise "
                  f"{1e3 * row['qrqp_stagewise']['solve_s']:.0f} ms, {row['qrqp_stagewise']['status']}", flush=True)
    write_json(ROOT / "results" / "bench" / "export_zmp_qp.json", {
        "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine(),
                    "casadi": ca.__version__},
        "horizon": args.horizon, "rows_per_sample": constraints.rows, "repeats": args.repeats,
        "code": {"generate_s": generate_s, "source_bytes": info.source_bytes, "compile_s": compile_s,
                 "compile_flags": " ".join(CFLAGS), "text_bytes": text_bytes, "work_doubles": int(work)},
        "cases": cases,
        "qrqp_condensed_note": "qrqp on the condensed QP (the fixed-structure graph of this export with qrqp for "
                               "DAQP), measured once while choosing the backend: 21.0 s for push_0.05_diagonal at "
                               "N = 100 (dense KKT of 700 rows, one sparse QR per iteration); not rerun here",
    })
    return 0


if __name__ == "__main__":
    sys.exit(main())
