"""Planner benchmark (issue 4) -> results/bench/planner.json and planner.png.

    python scripts/bench_planner.py [--quick] [--keep-qp] [--plot-only]

1. The paper's case (6.0 s horizon at dt = 5 ms, MPC window 0.5 s = 100 samples, 3 axes):
   a plain numpy implementation of the paper's method (Python RK2 loops, condensed MPC by dense
   Cholesky: the baseline, measured in the same run), the CasADi virtual machine, the compiled
   kernels called from Python, and the exported C library timed by its own harness
   (``tvdcm_plan request.txt --bench REPS``). Every kernel of the planner is also timed alone.
2. Per-call overhead of calling a compiled Function from Python (numpy, DM, CompiledKernel).
3. Scaling: horizons 1.5 .. 24 s (N = 100) and MPC windows N = 50 .. 800 (6 s horizon).
4. The constrained ZMP QP (issue 3) for N = 100 per backend, VM and compiled where CasADi can
   generate C for the backend.

All times are wall-clock medians (and min, max) of repeated calls on this machine; it has 2 cores
shared with other jobs, so the minimum is quoted too.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.linalg import cho_factor, cho_solve

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tvdcm_ocp.codegen import CodegenOptions, CompiledKernel, bundled_solver_flags, compile_function  # noqa: E402
from tvdcm_ocp.dynamics.horizon import dcm_com_horizon, omega_horizon  # noqa: E402
from tvdcm_ocp.dynamics.symbolic import GRAVITY  # noqa: E402
from tvdcm_ocp.errors import CodegenError  # noqa: E402
from tvdcm_ocp.compiled.planner import CompiledPlanner, mpc_weight_vector  # noqa: E402
from tvdcm_ocp.experiments.export_c import export_for, paper_case  # noqa: E402
from tvdcm_ocp.experiments.io import save_figure, write_json  # noqa: E402
from tvdcm_ocp.planning.mpc_problem import MpcParams, MpcWindow, condense  # noqa: E402
from tvdcm_ocp.planning.pipeline_casadi import plan_function  # noqa: E402
from tvdcm_ocp.planning.planner import PlannerParams, initial_com, terminal_dcm  # noqa: E402
from tvdcm_ocp.planning.references_casadi import n_samples, pack_params, pack_window, reference_samples  # noqa: E402
from tvdcm_ocp.planning.riccati import riccati_function  # noqa: E402
from tvdcm_ocp.references import sample_references, walk_footsteps  # noqa: E402

PUSH = np.array([0.03, -0.04, 0.01])  # initial DCM offset from the plan [m]: the MPC has work to do


def timed(fn, reps: int, warmup: int = 3) -> dict:
    """min / median / max wall time of fn() over reps calls [us]."""
    for _ in range(warmup):
        fn()
    times = np.empty(reps)
    for i in range(reps):
        t0 = time.perf_counter()
        fn()
        times[i] = time.perf_counter() - t0
    return {"median_us": float(np.median(times) * 1e6), "min_us": float(times.min() * 1e6),
            "max_us": float(times.max() * 1e6), "reps": reps}


# ---------------------------------------------------------------- the numpy baseline (paper's method)
def numpy_planner(footsteps, params: PlannerParams, horizon: int, dcm0, dcm_dot0):
    """Sec. IV: references, reverse-time RK2 for omega and the DCM, condensed MPC (eq. 19) solved by
    dense Cholesky, blend, CoM by forward RK2. Plain numpy/Python loops, as an unoptimised
    implementation of the paper would be. Returns dcm, com (N, 3)."""
    refs = sample_references(footsteps, dt=params.dt, com_height=params.com_height, mass=params.mass, zmp=params.zmp)
    a2, ecmp, dt, n = refs.alpha2, refs.ecmp, refs.dt, refs.t.size
    omega = np.empty(n)
    omega[-1] = math.sqrt(a2[-1])
    for k in range(n - 2, -1, -1):  # eq. 16, Heun
        k1 = omega[k + 1] ** 2 - a2[k + 1]
        wp = omega[k + 1] - dt * k1
        omega[k] = omega[k + 1] - 0.5 * dt * (k1 + wp**2 - a2[k])
    omega_dot = omega**2 - a2
    lam = omega**2 - omega_dot
    vrp = ecmp.copy()
    vrp[:, 2] += GRAVITY / lam  # eq. 11
    b = omega - omega_dot / omega
    dcm = np.empty((n, 3))
    dcm[-1] = terminal_dcm(footsteps, ecmp[-1], lam[-1])
    for k in range(n - 2, -1, -1):  # eq. 17, Heun
        d1 = b[k + 1] * (dcm[k + 1] - vrp[k + 1])
        xp = dcm[k + 1] - dt * d1
        dcm[k] = dcm[k + 1] - 0.5 * dt * (d1 + b[k] * (xp - vrp[k]))
    dcm_dot = b[:, None] * (dcm - vrp)
    window = MpcWindow.from_plan_arrays(horizon, omega, omega_dot, dcm, dcm_dot, vrp, dcm0, dcm_dot0, dt)
    qp = condense(window, MpcParams(horizon=horizon))  # Phi matrices and A_u, b_u of Sec. IV-C
    u = cho_solve(cho_factor(qp.hessian, lower=True), -qp.gradient)  # (N, 3): one QP per axis
    x = qp.phi_x0 @ qp.x0 + qp.phi_xu @ u  # (2N, 3) states 1..N
    dcm[1:horizon + 1], dcm_dot[1:horizon + 1] = x[0::2], x[1::2]
    dcm[0], dcm_dot[0] = dcm0, dcm_dot0
    vrp[:horizon + 1] = dcm[:horizon + 1] - (omega / lam)[:horizon + 1, None] * dcm_dot[:horizon + 1]  # eq. 18
    com = np.empty((n, 3))
    com[0] = initial_com(footsteps, params.com_height)
    for k in range(n - 1):  # eq. 7, Heun
        c0 = omega[k] * (dcm[k] - com[k])
        xp = com[k] + dt * c0
        com[k + 1] = com[k] + 0.5 * dt * (c0 + omega[k + 1] * (dcm[k + 1] - xp))
    return dcm, com


# ---------------------------------------------------------------- helpers
def walk_of_duration(horizon: float):
    """Flat 1 s steps, a final double support and a hold adding up to ``horizon`` [s]."""
    steps = max(1, int(round(horizon)) - 1)
    hold = horizon - steps * 1.0 - 0.33
    return walk_footsteps(steps, stride=0.25, ds_duration=0.33, ss_duration=0.67, final_ds_duration=0.33,
                          final_hold=max(hold, 0.0))


def kernel_inputs(footsteps, params, weights: MpcParams | None, dcm0, dcm_dot0):
    window = pack_window(footsteps)
    return [window, pack_params(params.dt, params.com_height, params.mass, params.zmp.ds_end, params.zmp.ss_end),
            initial_com(footsteps, params.com_height), 0.0, dcm0, dcm_dot0, 0.0, mpc_weight_vector(weights)]


C_RUNS = 3  # harness runs per C measurement


def c_bench(footsteps, params, horizon: int, reps: int, cflags: str, workdir: Path,
            count_instructions: bool = False) -> dict:
    out = workdir / f"c_{len(footsteps.steps)}_{n_samples(footsteps.duration, params.dt)}_{horizon}_{abs(hash(cflags))}"
    info = export_for(out, footsteps, params, MpcParams(horizon=horizon))
    # the request's MPC starts from the pushed state, like every other implementation here
    rk2 = CompiledPlanner.for_footsteps(footsteps, params, None, OPTIONS).plan(footsteps, params)
    text = (out / "request.txt").read_text()
    text += f"dcm0 {' '.join(map(repr, (rk2.dcm[0] + PUSH).tolist()))}\ndcm_dot0 0.0 0.0 0.0\n"
    (out / "request.txt").write_text(text)
    subprocess.run(["make", f"CFLAGS={cflags}"], cwd=out, check=True, capture_output=True)
    # the machine is shared: several harness runs, their median and the overall minimum
    runs = [json.loads(subprocess.run(["./tvdcm_plan", "request.txt", "--bench", str(reps)], cwd=out, check=True,
                                      capture_output=True, text=True).stdout) for _ in range(C_RUNS)]
    result = dict(runs[0])
    result.update(median_us=float(np.median([r["median_us"] for r in runs])),
                  min_us=min(r["min_us"] for r in runs), max_us=max(r["max_us"] for r in runs),
                  runs_median_us=[r["median_us"] for r in runs], runs=C_RUNS)
    result["kernel_source_bytes"] = info.kernel_source_bytes
    result["cflags"] = cflags
    if count_instructions:
        result["instructions_per_plan"] = c_instructions(out)
    return result


def c_instructions(out: Path) -> dict | None:
    """Instructions per C plan by callgrind (load-independent), in all and per generated stage.

    ``tvdcm_plan request.txt --bench 11`` plans 12 times; only plans call the planner and the
    stages, so their inclusive counts / 12 are per plan.
    """
    import re
    import shutil

    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        return None
    profile = out / "callgrind.out"
    run = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={profile}", "./tvdcm_plan",
                          "request.txt", "--bench", "11"], cwd=out, capture_output=True, text=True)
    if run.returncode != 0:
        return None
    text = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", str(profile)],
                          capture_output=True, text=True).stdout
    counts: dict = {}
    for line in text.splitlines():
        m = re.match(r"\s*([\d,]+) .*?:(tvdcm_\w+) \[", line)  # "file.c:function [binary]"
        once = ("tvdcm_planner_create", "tvdcm_planner_init", "tvdcm_planner_destroy", "tvdcm_request_defaults")
        if m and not m.group(2).startswith("tvdcm_kernel_") and m.group(2) not in once:
            counts.setdefault(m.group(2), int(m.group(1).replace(",", "")) // 12)
    if "tvdcm_planner_plan" not in counts:
        return None
    return {"plan": counts.pop("tvdcm_planner_plan"), "stages": counts}


def doubling_ratios(xs, times) -> list[float]:
    return [times[i + 1] / times[i] for i in range(len(xs) - 1)]


OPTIONS = CodegenOptions()


# ---------------------------------------------------------------- the benchmark
def paper_case_bench(reps: int, workdir: Path) -> dict:
    footsteps, params = paper_case()
    n, horizon = n_samples(footsteps.duration, params.dt), 100
    weights = MpcParams(horizon=horizon)
    rk2 = CompiledPlanner.for_footsteps(footsteps, params, None, OPTIONS).plan(footsteps, params)
    dcm0, dcm_dot0 = rk2.dcm[0] + PUSH, np.zeros(3)
    print(f"paper case: {len(footsteps.steps)} steps, {n} samples, MPC window {horizon}", flush=True)

    out: dict = {"samples": n, "steps": len(footsteps.steps), "mpc_horizon": horizon, "dt": params.dt}
    dcm_np, com_np = numpy_planner(footsteps, params, horizon, dcm0, dcm_dot0)
    out["numpy_dense_baseline"] = timed(lambda: numpy_planner(footsteps, params, horizon, dcm0, dcm_dot0),
                                        max(10, reps // 100), warmup=1)
    print(f"  numpy dense baseline   {out['numpy_dense_baseline']['median_us']:9.1f} us", flush=True)

    function = plan_function(len(footsteps.steps), n, horizon)
    args = kernel_inputs(footsteps, params, weights, dcm0, dcm_dot0)
    vm = CompiledKernel(function)
    out["casadi_vm"] = timed(vm.evaluate, max(20, reps // 50))
    t0 = time.perf_counter()
    compiled = CompiledKernel.build(function, OPTIONS)
    out["compile"] = {"seconds_this_run": time.perf_counter() - t0, "cached": not compiled.info.built,
                      "source_bytes": compiled.info.source_bytes}
    compiled(*args)
    vm(*args)
    d = compiled.as_dict()
    out["agreement"] = {
        "compiled_vs_vm_max_abs": float(max(np.max(np.abs(a - b)) for a, b in zip(compiled.outputs, vm.outputs))),
        "compiled_vs_numpy_baseline_dcm_max_abs": float(np.max(np.abs(d["dcm"].T - dcm_np))),
        "compiled_vs_numpy_baseline_com_max_abs": float(np.max(np.abs(d["com"].T - com_np))),
    }
    out["compiled_kernel_from_python"] = timed(lambda: compiled(*args), reps)
    out["compiled_kernel_evaluate_only"] = timed(compiled.evaluate, reps)
    planner = CompiledPlanner.for_footsteps(footsteps, params, weights, OPTIONS)
    out["compiled_planner_plan_object"] = timed(lambda: planner.plan(footsteps, params, dcm0=dcm0, dcm_dot0=dcm_dot0),
                                                max(50, reps // 5))
    print(f"  casadi VM              {out['casadi_vm']['median_us']:9.1f} us", flush=True)
    print(f"  compiled from Python   {out['compiled_kernel_from_python']['median_us']:9.1f} us", flush=True)
    out["exported_c"] = c_bench(footsteps, params, horizon, 5 * reps, "-O2", workdir, count_instructions=True)
    out["exported_c_O3"] = c_bench(footsteps, params, horizon, 5 * reps, "-O3", workdir)  # the Makefile default
    out["exported_c_native"] = c_bench(footsteps, params, horizon, 5 * reps, "-O3 -march=native", workdir)
    print(f"  exported C (-O2)       {out['exported_c']['median_us']:9.1f} us", flush=True)
    print(f"  exported C (-O3)       {out['exported_c_O3']['median_us']:9.1f} us", flush=True)
    print(f"  exported C (native)    {out['exported_c_native']['median_us']:9.1f} us", flush=True)

    # every kernel alone (compiled, evaluate on preallocated buffers) with its C source size
    kernels = {
        "references": reference_samples(len(footsteps.steps), n),
        "omega_horizon": omega_horizon(n),
        "dcm_com_horizon": dcm_com_horizon(n),
        "mpc_riccati_N100": riccati_function(horizon),
        "plan_without_mpc": plan_function(len(footsteps.steps), n, 0),
        "plan_with_mpc": function,
    }
    rng = np.random.default_rng(0)
    per_kernel = {}
    for name, fn in kernels.items():
        k = CompiledKernel.build(fn, OPTIONS)
        if name in ("plan_without_mpc", "plan_with_mpc"):
            k(*args)
        elif name == "references":
            k(*args[:2])
        else:  # admissible positive inputs: omega ~ 3.4, alpha^2 ~ 11.5, small dt
            for buf, nm in zip(k.inputs, k.names_in):
                buf[...] = {"dt": params.dt, "mass": 90.0, "q": 1.0, "r": 1e-4, "f_pos": 1e6, "f_vel": 1e6,
                            "omega_f": 3.4, "omega": 3.4, "alpha2": 11.5}.get(nm, 0.0) + (
                    0.01 * rng.uniform(size=buf.shape) if nm not in ("dt", "q", "r", "f_pos", "f_vel", "mass") else 0.0)
        kv = CompiledKernel(fn)
        for src, dst in zip(k.inputs, kv.inputs):
            dst[...] = src
        per_kernel[name] = {"source_bytes": k.info.source_bytes, "compiled": timed(k.evaluate, reps // 2),
                            "vm": timed(kv.evaluate, max(20, reps // 50))}
        assert all(np.allclose(a, b, rtol=1e-9, atol=1e-9, equal_nan=True) for a, b in zip(k.outputs, kv.outputs))
        print(f"  kernel {name:18s} {per_kernel[name]['compiled']['median_us']:8.1f} us compiled, "
              f"{per_kernel[name]['vm']['median_us']:8.1f} us VM, {k.info.source_bytes / 1e3:6.0f} kB C", flush=True)
    out["kernels"] = per_kernel
    return out


def overhead_bench(reps: int) -> dict:
    """What a call from Python costs on top of the C: a trivial kernel and the paper's planner."""
    x = ca.MX.sym("x", 3)
    trivial = CompiledKernel.build(ca.Function("trivial", [x], [2 * x]), OPTIONS)
    footsteps, params = paper_case()
    n = n_samples(footsteps.duration, params.dt)
    weights = MpcParams(horizon=100)
    plan = CompiledKernel.build(plan_function(len(footsteps.steps), n, 100), OPTIONS)
    args = kernel_inputs(footsteps, params, weights, np.zeros(3), np.zeros(3))
    out = {}
    for name, k, a in (("trivial_3", trivial, [np.ones(3)]), ("paper_plan", plan, args)):
        k(*a)
        fn = k.function
        dm = [ca.DM(v) for v in a]
        buffer, run = fn.buffer()
        keep = []
        for i, v in enumerate(a):
            arr = np.ascontiguousarray(np.asarray(v, dtype=float).ravel(order="F"))
            keep.append(arr)
            buffer.set_arg(i, memoryview(arr))
        for i in range(fn.n_out()):
            arr = np.zeros(fn.nnz_out(i))
            keep.append(arr)
            buffer.set_res(i, memoryview(arr))
        out[name] = {
            "function_call_numpy": timed(lambda: fn(*a), reps // 4),
            "function_call_dm": timed(lambda: fn(*dm), reps // 4),
            "function_buffer_raw": timed(run, reps),
            "compiled_kernel_call": timed(lambda: k(*a), reps),
            "compiled_kernel_evaluate": timed(k.evaluate, reps),
        }
    return out


def scaling_bench(reps: int, workdir: Path, quick: bool) -> dict:
    horizons = [1.5, 3.0, 6.0, 12.0, 24.0]
    windows = [50, 100, 200, 400, 800]
    out = {"horizon": {"seconds": horizons, "samples": [], "compiled_python_us": [], "exported_c_us": [],
                       "exported_c_min_us": [], "numpy_dense_us": []},
           "mpc_window": {"N": windows, "compiled_python_us": [], "exported_c_us": [], "exported_c_min_us": [],
                          "numpy_dense_us": []}}
    params = PlannerParams(dt=0.005)
    for horizon in horizons:
        footsteps = walk_of_duration(horizon)
        n = n_samples(footsteps.duration, params.dt)
        out["horizon"]["samples"].append(n)
        _scaling_point(out["horizon"], footsteps, params, 100, reps, workdir, quick)
        print(f"  horizon {horizon:5.1f} s ({n} samples): compiled {out['horizon']['compiled_python_us'][-1]:8.1f} us, "
              f"C {out['horizon']['exported_c_us'][-1]:8.1f} us, numpy {out['horizon']['numpy_dense_us'][-1]:9.0f} us",
              flush=True)
    footsteps = walk_of_duration(6.0)
    for horizon in windows:
        _scaling_point(out["mpc_window"], footsteps, params, horizon, reps, workdir, quick)
        print(f"  MPC window N = {horizon:4d}: compiled {out['mpc_window']['compiled_python_us'][-1]:8.1f} us, "
              f"C {out['mpc_window']['exported_c_us'][-1]:8.1f} us, numpy {out['mpc_window']['numpy_dense_us'][-1]:9.0f} us",
              flush=True)
    for key in ("horizon", "mpc_window"):
        for impl in ("compiled_python_us", "exported_c_us", "exported_c_min_us", "numpy_dense_us"):
            out[key][impl.replace("_us", "_doubling_ratio")] = doubling_ratios(out[key].get("N", horizons),
                                                                               out[key][impl])
    return out


def _scaling_point(store, footsteps, params, horizon, reps, workdir, quick):
    weights = MpcParams(horizon=horizon)
    rk2 = CompiledPlanner.for_footsteps(footsteps, params, None, OPTIONS).plan(footsteps, params)
    dcm0 = rk2.dcm[0] + PUSH
    k = CompiledKernel.build(plan_function(len(footsteps.steps), rk2.n, horizon), OPTIONS)
    k(*kernel_inputs(footsteps, params, weights, dcm0, np.zeros(3)))
    store["compiled_python_us"].append(timed(k.evaluate, reps // 2)["median_us"])
    c = c_bench(footsteps, params, horizon, 2 * reps, "-O2", workdir)
    store["exported_c_us"].append(c["median_us"])
    store["exported_c_min_us"].append(c["min_us"])
    numpy_reps = 3 if quick else 8
    store["numpy_dense_us"].append(timed(lambda: numpy_planner(footsteps, params, horizon, dcm0, np.zeros(3)),
                                         numpy_reps, warmup=1)["median_us"])


def qp_bench(reps: int) -> dict:
    """Constrained ZMP QP (issue 3) for N = 100, pushed 0.06 m sideways at the start of the paper
    case: each backend through CasADi's interface (VM) and, where CasADi can generate C for it,
    compiled. The QP is assembled once (numpy, not timed); the matrices are handed over as DMs
    with the solver's sparsity, so the times are solves, not conversions. The solver object is
    reused between calls without a primal/dual guess. DAQP's default formulation ("rows": several
    smaller hard QPs whose size varies per solve) is timed here in its slacked condensed form; every
    backend's default formulation is also timed end to end (``solve_zmp_qp``: assembly, conic
    call(s) through Function.buffer(), rollout; cold = warm_start=False), which is the figure the
    ≤ 1 ms target is about."""
    from tvdcm_ocp.errors import SolverError
    from tvdcm_ocp.planning import zmp_qp
    from tvdcm_ocp.planning.support_polygon import phase_polygons

    footsteps, params = paper_case()
    rk2 = CompiledPlanner.for_footsteps(footsteps, params, None, OPTIONS).plan(footsteps, params)
    n = 100
    window = MpcWindow.from_plan_arrays(n, rk2.omega, rk2.omega_dot, rk2.dcm, rk2.dcm_dot, rk2.vrp,
                                        rk2.dcm[0] + np.array([0.0, 0.06, 0.0]), np.zeros(3), rk2.dt)
    constraints = zmp_qp.ZmpConstraints.from_polygons(phase_polygons(footsteps, rk2.t[1:n + 1], 0.01))
    mpc = MpcParams(horizon=n)
    out = {"N": n, "rows_per_sample": constraints.rows, "push_m": 0.06, "margin_m": 0.01, "backends": {}}
    reference = None
    for backend in (*zmp_qp.BACKENDS, "qrqp"):
        opts = zmp_qp.ZmpQpParams(backend=backend if backend != "qrqp" else "daqp", warm_start=True)
        if opts.formulation == "rows":
            opts = zmp_qp.ZmpQpParams(backend=opts.backend, warm_start=True, formulation="condensed")
        formulation = opts.formulation
        build = zmp_qp.build_stagewise_zmp_qp if formulation == "stagewise" else zmp_qp.build_zmp_qp
        qp = build(window, mpc, constraints, opts)
        hs, asp = zmp_qp._sparsities(qp.n, qp.rows, formulation)
        if backend == "qrqp":
            solver = ca.conic("zmp_qp_qrqp", "qrqp", {"h": hs, "a": asp},
                              {"print_iter": False, "print_header": False, "error_on_fail": False, "max_iter": 10000})
        else:
            solver = zmp_qp._conic.__wrapped__(backend, qp.n, qp.rows, opts)
        args = dict(h=ca.project(ca.DM(qp.h), hs), g=ca.DM(qp.g), a=ca.project(ca.DM(qp.a), asp), lba=ca.DM(qp.lba),
                    uba=ca.DM(qp.uba), lbx=ca.DM(qp.lbx), ubx=ca.DM(qp.ubx))
        entry = {"formulation": formulation, "variables": int(qp.g.size), "constraints": int(qp.uba.size)}
        try:
            t0 = time.perf_counter()
            sol = solver(**args)
            first = time.perf_counter() - t0
            stats = solver.stats()
            x = np.asarray(sol["x"]).ravel()
            entry["vm"] = timed(lambda: solver(**args), 2 if first > 0.5 else max(5, reps // 20), warmup=0)
            entry["vm"].update(success=bool(stats.get("success", False)), iterations=int(stats.get("iter_count", -1)),
                               solver_wall_us=1e6 * float(stats.get("t_wall_solver", float("nan"))))
            ux, uy, _ = qp.split(x)
            if reference is None and entry["vm"]["success"]:
                reference = (backend, ux.copy(), uy.copy())
            entry["vm"]["input_diff_to_" + reference[0]] = float(max(np.max(np.abs(ux - reference[1])),
                                                                      np.max(np.abs(uy - reference[2]))))
        except RuntimeError as exc:
            entry["vm"] = {"error": str(exc).splitlines()[0][:200]}
            x = None
        libs = {"osqp": ("osqp",), "daqp": ("daqp",), "hpipm": ("hpipm", "blasfeo")}.get(backend, ())
        try:
            compiled, info = compile_function(solver, CodegenOptions(link_flags=bundled_solver_flags(*libs)))
            if info.mode != "compiled":
                raise CodegenError("no compiler")
            t0 = time.perf_counter()
            cx = np.asarray(compiled(**args)["x"]).ravel()
            first = time.perf_counter() - t0
            entry["compiled"] = timed(lambda: compiled(**args), 2 if first > 0.5 else max(5, reps // 20), warmup=0)
            entry["compiled"]["source_bytes"] = info.source_bytes
            if x is not None:
                entry["compiled"]["max_abs_diff_to_vm"] = float(np.max(np.abs(cx - x)))
        except (CodegenError, RuntimeError) as exc:
            entry["compiled"] = {"unsupported": " ".join(str(exc).split())[:300]}
        if backend != "qrqp":
            cold = zmp_qp.ZmpQpParams(backend=backend, warm_start=False)
            try:
                entry["end_to_end"] = timed(lambda: zmp_qp.solve_zmp_qp(window, mpc, constraints, cold),
                                            3 if backend in ("osqp", "proxqp", "qpoases") else max(5, reps // 10))
                entry["end_to_end"]["formulation"] = cold.formulation
            except SolverError as exc:
                entry["end_to_end"] = {"error": exc.status}
        out["backends"][backend] = entry
        vm_t = entry["vm"].get("median_us", float("nan"))
        c_t = entry["compiled"].get("median_us", float("nan"))
        print(f"  QP {backend:8s} ({formulation:10s}) VM {vm_t:10.1f} us "
              f"(solver {entry['vm'].get('solver_wall_us', float('nan')):9.1f}), compiled {c_t:10.1f} us", flush=True)
    out["default_backend"] = zmp_qp.DEFAULT_BACKEND
    return out


def _log_ticks(ax, axis: str, values) -> None:
    """Ticks at the measured points, plain numbers, no minor labels (log axes otherwise label
    2x10^2, 3x10^2, ... on top of each other)."""
    from matplotlib.ticker import FixedLocator, NullFormatter, ScalarFormatter

    target = ax.xaxis if axis == "x" else ax.yaxis
    target.set_major_locator(FixedLocator(list(values)))
    target.set_major_formatter(ScalarFormatter())
    target.set_minor_formatter(NullFormatter())


def _duration(us: float) -> str:
    """A time given in µs, written in the unit that keeps it short: 154 µs, 6.5 ms, 7.1 s."""
    if us < 1e3:
        return f"{us:.0f} µs"
    return f"{us / 1e3:.3g} ms" if us < 1e6 else f"{us / 1e6:.3g} s"


def plot(results: dict, path: Path) -> None:
    """planner.png from the results: the paper case per implementation, scaling with the horizon
    and the MPC window, and the constrained ZMP QP per backend (times in µs, log scales)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(14, 10))
    pc = results["paper_case"]
    labels = ["numpy\n(baseline)", "CasADi VM", "compiled,\nfrom Python", "exported C\n-O2", "exported C\n-O3",
              "exported C\n-O3 native"]
    keys = ["numpy_dense_baseline", "casadi_vm", "compiled_kernel_from_python", "exported_c", "exported_c_O3",
            "exported_c_native"]
    med = [pc[k]["median_us"] for k in keys]
    ax = axes[0, 0]
    bars = ax.bar(range(len(keys)), med, color=["0.5", "C1", "C0", "C2", "C2", "C2"])
    ax.set_xticks(range(len(keys)), labels, fontsize=9)
    ax.errorbar(range(len(keys)), med, yerr=[[m - pc[k]["min_us"] for m, k in zip(med, keys)], [0] * len(keys)],
                fmt="none", ecolor="k", capsize=3, label="bar: median; whisker: down to the minimum")
    for b, m in zip(bars, med):
        ax.text(b.get_x() + b.get_width() / 2, m * 1.12, f"{m:.0f}", ha="center", fontsize=9)
    ax.axhline(50, color="C2", ls="--", lw=0.8, label="target, C: 50 µs")
    ax.axhline(150, color="C0", ls="--", lw=0.8, label="target, from Python: 150 µs")
    ax.axhline(2000, color="C3", ls=":", lw=0.8, label="paper (i7, unoptimised): 2 ms")
    ax.set_yscale("log")
    ax.set_ylabel("one full plan [µs]")
    ax.set_title(f"paper case: 6 s horizon ({pc['samples']} samples), MPC N = {pc['mpc_horizon']}, 3 axes",
                 fontsize=10)
    ax.legend(fontsize=8, loc="upper right")

    sc = results["scaling"]
    ax = axes[0, 1]
    ns = np.array(sc["horizon"]["samples"], dtype=float)
    ax.loglog(ns, sc["horizon"]["exported_c_us"], "o-", color="C2", label="exported C")
    ax.loglog(ns, sc["horizon"]["compiled_python_us"], "s-", color="C0", label="compiled, from Python")
    ax.loglog(ns, sc["horizon"]["numpy_dense_us"], "^-", color="0.5", label="numpy baseline")
    ax.loglog(ns, sc["horizon"]["exported_c_us"][0] * ns / ns[0], ":", color="C2", lw=0.8, label="linear in samples")
    _log_ticks(ax, "x", [int(n) for n in ns])
    ax.set_xlabel("plan samples (horizons " + ", ".join(f"{h:g}" for h in sc["horizon"]["seconds"])
                  + " s at 5 ms), MPC N = 100")
    ax.set_ylabel("one full plan [µs]")
    ax.legend(fontsize=8)
    ax.set_title("scaling with the horizon", fontsize=10)

    ax = axes[1, 0]
    windows = sc["mpc_window"]["N"]
    ax.loglog(windows, sc["mpc_window"]["exported_c_us"], "o-", color="C2", label="exported C")
    ax.loglog(windows, sc["mpc_window"]["compiled_python_us"], "s-", color="C0", label="compiled, from Python")
    ax.loglog(windows, sc["mpc_window"]["numpy_dense_us"], "^-", color="0.5", label="numpy baseline (dense Cholesky)")
    _log_ticks(ax, "x", windows)
    ax.set_xlabel("MPC window N [samples] (6 s horizon)")
    ax.set_ylabel("one full plan [µs]")
    ax.legend(fontsize=8)
    ax.set_title("scaling with the MPC window", fontsize=10)

    ax = axes[1, 1]
    qp = results["zmp_qp"]
    default = qp.get("default_backend")
    names = [n for n in qp["backends"] if n != "qrqp"] + (["qrqp"] if "qrqp" in qp["backends"] else [])
    rows = (("end_to_end", "solve_zmp_qp end to end, the backend's default formulation", "C2"),
            ("vm", "condensed (hpipm: stage-wise) QP, CasADi VM", "C0"),
            ("compiled", "the same QP, code generated and compiled", "C1"))
    height = 0.27
    for j, (kind, label, color) in enumerate(rows):
        ys, xs = [], []
        for i, name in enumerate(names):
            value = qp["backends"][name].get(kind) or {}
            if isinstance(value, dict) and "median_us" in value:
                ys.append(i + (j - 1) * height)
                xs.append(value["median_us"])
        ax.barh(ys, xs, height=height, color=color, label=label)
        for y, x in zip(ys, xs):
            ax.text(x * 1.1, y, _duration(x), va="center", fontsize=8)
    tick_labels = []
    for name in names:
        e2e = qp["backends"][name].get("end_to_end") or {}
        form = e2e.get("formulation", qp["backends"][name].get("formulation", ""))
        tick_labels.append(f"{name} ({form})" + ("\ndefault" if name == default else ""))
    ax.set_yticks(range(len(names)), tick_labels, fontsize=9)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.axvline(1000, color="k", ls="--", lw=0.8, label="target, default end to end: 1 ms")
    ax.set_xlim(right=30 * max(b["vm"].get("median_us", 0) for b in qp["backends"].values()
                               if isinstance(b.get("vm"), dict)))
    ax.set_xlabel("one constrained QP [µs] (no bar: not supported)")
    ax.set_title(f"ZMP-constrained MPC QP, N = {qp['N']}, DCM pushed {100 * qp['push_m']:g} cm sideways",
                 fontsize=10)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2)
    fig.tight_layout()
    save_figure(fig, path)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (for a smoke run)")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "bench")
    parser.add_argument("--keep-qp", action="store_true",
                        help="do not rerun the constrained ZMP QP section: keep its numbers from the existing JSON")
    parser.add_argument("--plot-only", action="store_true",
                        help="measure nothing: redraw planner.png from the existing planner.json")
    args = parser.parse_args()
    if args.plot_only:
        plot(json.loads((args.out / "planner.json").read_text()), args.out / "planner.png")
        print(f"wrote {args.out / 'planner.png'}")
        return 0
    reps = 200 if args.quick else 2000
    results = {"machine": {"platform": platform.platform(), "processor": platform.processor(),
                           "python": platform.python_version(), "casadi": ca.__version__,
                           "note": "2 cores shared with other jobs: medians are noisy, min is the floor"}}
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        print("paper case", flush=True)
        results["paper_case"] = paper_case_bench(reps, workdir)
        print("per-call overhead", flush=True)
        results["call_overhead"] = overhead_bench(reps)
        print("scaling", flush=True)
        results["scaling"] = scaling_bench(reps, workdir, args.quick)
    previous = args.out / "planner.json"
    if args.keep_qp and previous.is_file() and "zmp_qp" in json.loads(previous.read_text()):
        results["zmp_qp"] = json.loads(previous.read_text())["zmp_qp"]
        results["zmp_qp"]["note"] = "kept from the previous run of this script (--keep-qp)"
        print("constrained ZMP QP: kept from the previous run", flush=True)
    else:
        print("constrained ZMP QP", flush=True)
        results["zmp_qp"] = qp_bench(reps)
    pc = results["paper_case"]
    base = pc["numpy_dense_baseline"]["median_us"]
    results["targets"] = {
        "exported_c_le_50us": {"median_us": pc["exported_c"]["median_us"], "met": pc["exported_c"]["median_us"] <= 50},
        "compiled_python_le_150us": {"median_us": pc["compiled_kernel_from_python"]["median_us"],
                                     "met": pc["compiled_kernel_from_python"]["median_us"] <= 150},
        "speedup_vs_numpy_ge_20x": {"compiled_python": base / pc["compiled_kernel_from_python"]["median_us"],
                                    "exported_c": base / pc["exported_c"]["median_us"],
                                    "met": base / pc["compiled_kernel_from_python"]["median_us"] >= 20},
        "linear_growth_doubling_le_2_2": {
            "horizon_c": results["scaling"]["horizon"]["exported_c_doubling_ratio"],
            "horizon_c_min": results["scaling"]["horizon"]["exported_c_min_doubling_ratio"],
            "window_c": results["scaling"]["mpc_window"]["exported_c_doubling_ratio"],
            "met": max(results["scaling"]["horizon"]["exported_c_doubling_ratio"]
                       + results["scaling"]["mpc_window"]["exported_c_doubling_ratio"]) <= 2.2},
        "zmp_qp_default_backend_le_1ms": {
            "backend": results["zmp_qp"]["default_backend"],
            "median_us": results["zmp_qp"]["backends"][results["zmp_qp"]["default_backend"]]["end_to_end"].get("median_us"),
        },
    }
    t = results["targets"]["zmp_qp_default_backend_le_1ms"]
    t["met"] = t["median_us"] is not None and t["median_us"] <= 1000
    args.out.mkdir(parents=True, exist_ok=True)
    write_json(args.out / "planner.json", results)
    plot(results, args.out / "planner.png")
    print(json.dumps(results["targets"], indent=1))
    print(f"wrote {args.out / 'planner.json'} and planner.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
