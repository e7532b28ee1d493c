"""Planner benchmark (issues 4, 11) -> results/bench/planner.json and planner.png.

    python scripts/bench_planner.py [--quick] [--keep-qp] [--plot-only]

1. The paper's case (6.0 s horizon at dt = 5 ms, MPC window 0.5 s = 100 samples, 3 axes, initial
   DCM pushed 5 cm), end to end (the plan's arrays in hand), every implementation timed
   interleaved in the same run (round robin, so a load burst hits them alike):
   - baselines: the paper's method with its three RK2 loops on Python floats (the rest
     vectorised: references, eq. 19 condensed and solved by dense Cholesky), the same with the
     loops in numba (optional: ``pip install -e .[bench]``; "numba not installed" otherwise), and
     the numpy version of issue 4 (numpy calls on 3-vectors inside Python loops), labelled as such;
     the project's own numpy backend (plan_walk + plan_with_mpc) for reference;
   - the project: ``CompiledPlanner.plan`` -> ``Plan`` (compiled C called in place by ctypes),
     the same on CasADi's VM, and the exported C library timed by its own harness
     (``tvdcm_plan request.txt --bench REPS``, runs interleaved with the Python rounds).
   Outputs are checked in the script: floats = numpy loops to the bit, numba = floats to the bit,
   the compiled plan = the floats baseline to <= 1e-12 relative (dense Cholesky vs Riccati).
2. plan_horizon's work (omega and the DCM by reverse RK2, VRP, CoM by forward RK2, rates, force)
   on the paper case's references: Python floats, numba, the compiled plan_horizon kernel
   (CompiledKernel), and CompiledHorizon (the C stages called in place) - the same numbers.
3. Per-call overhead of calling a compiled Function from Python (numpy, DM, CompiledKernel).
4. Scaling: horizons 1.5 .. 24 s (N = 100) and MPC windows N = 50 .. 800 (6 s horizon):
   CompiledPlanner.plan end to end, the exported C, the floats baseline.
5. The constrained ZMP QP (issue 3) for N = 100 per backend.

Times are wall-clock medians and 90th percentiles of single calls; the machine has 2 cores shared
with other jobs, so the minimum and the load average are recorded too. Instruction counts
(callgrind) do not depend on the load. Targets (``targets`` in the JSON) are ratios to the numba
core measured in the same run (section 2's numba, plan_horizon's work): the exported C <= 0.6x,
``CompiledPlanner.plan`` <= 1.2x. The exported C is also timed built with ``-fno-inline`` beside
the default build (what the generated stages' sharing the driver's translation unit buys).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one BLAS thread: the 2 shared cores, measured fairly
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import casadi as ca
import numpy as np
from scipy.linalg import cho_factor, cho_solve

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tvdcm_ocp.codegen import CodegenOptions, CompiledKernel, bundled_solver_flags, compile_function  # noqa: E402
from tvdcm_ocp.dynamics.symbolic import GRAVITY  # noqa: E402
from tvdcm_ocp.errors import CodegenError  # noqa: E402
from tvdcm_ocp.compiled.horizon import OUTPUTS as HORIZON_OUTPUTS, CompiledHorizon  # noqa: E402
from tvdcm_ocp.compiled.planner import CompiledPlanner, mpc_weight_vector, plan_with_backend  # noqa: E402
from tvdcm_ocp.dynamics.horizon import plan_horizon  # noqa: E402
from tvdcm_ocp.experiments.export_c import export_for, paper_case  # noqa: E402
from tvdcm_ocp.experiments.io import save_figure, write_json  # noqa: E402
from tvdcm_ocp.planning.mpc_problem import MpcParams, MpcWindow, condense  # noqa: E402
from tvdcm_ocp.planning.pipeline_casadi import plan_function  # noqa: E402
from tvdcm_ocp.planning.planner import PlannerParams, initial_com, terminal_dcm  # noqa: E402
from tvdcm_ocp.planning.references_casadi import n_samples, pack_params, pack_window  # noqa: E402
from tvdcm_ocp.references import sample_references, walk_footsteps  # noqa: E402

PUSH = np.array([0.03, -0.04, 0.01])  # initial DCM offset from the plan [m]: the MPC has work to do


def _stats(times) -> dict:
    t = np.asarray(times) * 1e6
    return {"median_us": float(np.median(t)), "p90_us": float(np.percentile(t, 90)), "min_us": float(t.min()),
            "max_us": float(t.max()), "reps": int(t.size)}


def timed(fn, reps: int, warmup: int = 3) -> dict:
    """median / p90 / min / max wall time of fn() over reps calls [us]."""
    for _ in range(warmup):
        fn()
    times = np.empty(reps)
    for i in range(reps):
        t0 = time.perf_counter()
        fn()
        times[i] = time.perf_counter() - t0
    return _stats(times)


def interleaved(fns: dict, per_round: dict, rounds: int, between=None) -> dict:
    """Round-robin timing: each round calls every fn per_round[name] times (single calls timed),
    the order rotating from round to round; ``between(r)`` runs after round r (e.g. a C harness
    run). Returns name -> stats [us] over all rounds."""
    names = list(fns)
    samples = {name: [] for name in names}
    for name in names:  # warm-up
        fns[name]()
    for r in range(rounds):
        order = names[r % len(names):] + names[:r % len(names)]
        for name in order:
            fn = fns[name]
            for _ in range(per_round[name]):
                t0 = time.perf_counter()
                fn()
                samples[name].append(time.perf_counter() - t0)
        if between is not None:
            between(r)
    return {name: _stats(v) for name, v in samples.items()}


def ratios(stats: dict, ours: list[str], baselines: list[str]) -> dict:
    """baseline median / our median (how many times faster), and the same for the p90."""
    out = {}
    for o in ours:
        for b in baselines:
            if o in stats and b in stats:
                out[f"{b}/{o}"] = {"median": stats[b]["median_us"] / stats[o]["median_us"],
                                   "p90": stats[b]["p90_us"] / stats[o]["p90_us"]}
    return out


def load_average() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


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


def _references(footsteps, params):
    return sample_references(footsteps, dt=params.dt, com_height=params.com_height, mass=params.mass, zmp=params.zmp)


def _mpc_blend(footsteps, horizon, omega, omega_dot, lam, dcm, dcm_dot, vrp, dcm0, dcm_dot0, dt):
    """Eq. 19 condensed and solved by dense Cholesky, blended into dcm, dcm_dot, vrp (in place):
    the numpy baseline's code, shared by the floats and numba baselines."""
    window = MpcWindow.from_plan_arrays(horizon, omega, omega_dot, dcm, dcm_dot, vrp, dcm0, dcm_dot0, dt)
    qp = condense(window, MpcParams(horizon=horizon))
    u = cho_solve(cho_factor(qp.hessian, lower=True), -qp.gradient)
    x = qp.phi_x0 @ qp.x0 + qp.phi_xu @ u
    dcm[1:horizon + 1], dcm_dot[1:horizon + 1] = x[0::2], x[1::2]
    dcm[0], dcm_dot[0] = dcm0, dcm_dot0
    vrp[:horizon + 1] = dcm[:horizon + 1] - (omega / lam)[:horizon + 1, None] * dcm_dot[:horizon + 1]


def float_planner(footsteps, params: PlannerParams, horizon: int, dcm0, dcm_dot0):
    """The paper's method as a Python user would write it well: references and the MPC
    vectorised (numpy), the three RK2 recursions (eqs. 16, 17, 7) as loops on Python floats.
    The same floating-point operations as :func:`numpy_planner` (x**2 written x*x, as numpy's
    square is). Returns dcm, com (N, 3)."""
    refs = _references(footsteps, params)
    a2, dt = refs.alpha2.tolist(), refs.dt
    omega = np.array(_omega_floats(a2, math.sqrt(a2[-1]), dt))
    omega_dot = omega**2 - refs.alpha2
    lam = omega**2 - omega_dot
    vrp = refs.ecmp.copy()
    vrp[:, 2] += GRAVITY / lam  # eq. 11
    b = (omega - omega_dot / omega).tolist()
    xi_f = terminal_dcm(footsteps, refs.ecmp[-1], lam[-1])
    dcm = np.array([_dcm_floats(b, vrp[:, axis].tolist(), float(xi_f[axis]), dt) for axis in range(3)]).T.copy()
    dcm_dot = np.asarray(b)[:, None] * (dcm - vrp)
    _mpc_blend(footsteps, horizon, omega, omega_dot, lam, dcm, dcm_dot, vrp, dcm0, dcm_dot0, dt)
    w = omega.tolist()
    com0 = initial_com(footsteps, params.com_height)
    return dcm, np.array([_com_floats(w, dcm[:, axis].tolist(), float(com0[axis]), dt) for axis in range(3)]).T.copy()


def _omega_floats(a2: list, omega_f: float, dt: float) -> list:
    """Eq. 16 by reverse Heun, Python floats: alpha^2 samples, omega at the end."""
    n, h = len(a2), 0.5 * dt
    omega = [0.0] * n
    w1 = omega[-1] = omega_f
    for k in range(n - 2, -1, -1):
        k1 = w1 * w1 - a2[k + 1]
        wp = w1 - dt * k1
        w1 = omega[k] = w1 - h * (k1 + wp * wp - a2[k])
    return omega


def _dcm_floats(b: list, r: list, xi_f: float, dt: float) -> list:
    """Eq. 17 by reverse Heun on one axis, Python floats: b = omega - omega_dot/omega, r the VRP."""
    n, h = len(r), 0.5 * dt
    x = [0.0] * n
    x1 = x[-1] = xi_f
    for k in range(n - 2, -1, -1):
        d1 = b[k + 1] * (x1 - r[k + 1])
        xp = x1 - dt * d1
        x1 = x[k] = x1 - h * (d1 + b[k] * (xp - r[k]))
    return x


def _com_floats(w: list, xi: list, x0: float, dt: float) -> list:
    """Eq. 7 by forward Heun on one axis, Python floats: w = omega, xi the DCM."""
    n, h = len(xi), 0.5 * dt
    c = [0.0] * n
    c1 = c[0] = x0
    for k in range(n - 1):
        c0 = w[k] * (xi[k] - c1)
        xp = c1 + dt * c0
        c1 = c[k + 1] = c1 + h * (c0 + w[k + 1] * (xi[k + 1] - xp))
    return c


def float_horizon(alpha2, ecmp, omega_f, xi_f, x0, mass, dt):
    """plan_horizon's work on Python floats (loops) and numpy (per-sample algebra). -> dict."""
    omega = np.array(_omega_floats(alpha2.tolist(), omega_f, dt))
    n = omega.size
    omega_dot = omega**2 - alpha2
    lam = omega**2 - omega_dot
    vrp = ecmp.copy()
    vrp[:, 2] += GRAVITY / lam
    b = (omega - omega_dot / omega).tolist()
    w = omega.tolist()
    dcm, com = np.empty((n, 3)), np.empty((n, 3))
    for axis in range(3):
        x = _dcm_floats(b, vrp[:, axis].tolist(), float(xi_f[axis]), dt)
        dcm[:, axis], com[:, axis] = x, _com_floats(w, x, float(x0[axis]), dt)
    dcm_dot = np.asarray(b)[:, None] * (dcm - vrp)
    com_dot = omega[:, None] * (dcm - com)
    com_ddot = lam[:, None] * (com - vrp)
    force = mass * (com_ddot + np.array([0.0, 0.0, GRAVITY]))
    return {"omega": omega, "omega_dot": omega_dot, "vrp": vrp, "dcm": dcm, "dcm_dot": dcm_dot, "com": com,
            "com_dot": com_dot, "com_ddot": com_ddot, "force": force}


try:
    import numba
except ImportError:  # optional: pip install -e .[bench]
    numba = None

if numba is not None:
    @numba.njit(cache=False)
    def _nb_reverse(alpha2, ecmp, omega_f, xi_f, dt):
        """omega (eq. 16), VRP (eq. 11), the DCM (eq. 17) by reverse Heun; the floats baseline's
        operations, as a numba user writes them."""
        n = alpha2.shape[0]
        h = 0.5 * dt
        omega = np.empty(n)
        omega_dot = np.empty(n)
        lam = np.empty(n)
        b = np.empty(n)
        vrp = np.empty((n, 3))
        dcm = np.empty((n, 3))
        w1 = omega_f
        omega[n - 1] = w1
        for k in range(n - 2, -1, -1):
            k1 = w1 * w1 - alpha2[k + 1]
            wp = w1 - dt * k1
            w1 = w1 - h * (k1 + wp * wp - alpha2[k])
            omega[k] = w1
        for k in range(n):
            omega_dot[k] = omega[k] * omega[k] - alpha2[k]
            lam[k] = omega[k] * omega[k] - omega_dot[k]
            b[k] = omega[k] - omega_dot[k] / omega[k]
            vrp[k, 0] = ecmp[k, 0]
            vrp[k, 1] = ecmp[k, 1]
            vrp[k, 2] = ecmp[k, 2] + GRAVITY_NB / lam[k]
        for axis in range(3):
            x1 = xi_f[axis]
            dcm[n - 1, axis] = x1
            for k in range(n - 2, -1, -1):
                d1 = b[k + 1] * (x1 - vrp[k + 1, axis])
                xp = x1 - dt * d1
                x1 = x1 - h * (d1 + b[k] * (xp - vrp[k, axis]))
                dcm[k, axis] = x1
        return omega, omega_dot, lam, b, vrp, dcm

    @numba.njit(cache=False)
    def _nb_forward(omega, dcm, x0, dt):
        n = omega.shape[0]
        h = 0.5 * dt
        com = np.empty((n, 3))
        for axis in range(3):
            c1 = x0[axis]
            com[0, axis] = c1
            for k in range(n - 1):
                c0 = omega[k] * (dcm[k, axis] - c1)
                xp = c1 + dt * c0
                c1 = c1 + h * (c0 + omega[k + 1] * (dcm[k + 1, axis] - xp))
                com[k + 1, axis] = c1
        return com

    @numba.njit(cache=False)
    def _nb_horizon(alpha2, ecmp, omega_f, xi_f, x0, mass, dt):
        omega, omega_dot, lam, b, vrp, dcm = _nb_reverse(alpha2, ecmp, omega_f, xi_f, dt)
        com = _nb_forward(omega, dcm, x0, dt)
        n = omega.shape[0]
        dcm_dot = np.empty((n, 3))
        com_dot = np.empty((n, 3))
        com_ddot = np.empty((n, 3))
        force = np.empty((n, 3))
        for k in range(n):
            for axis in range(3):
                dcm_dot[k, axis] = b[k] * (dcm[k, axis] - vrp[k, axis])
                com_dot[k, axis] = omega[k] * (dcm[k, axis] - com[k, axis])
                com_ddot[k, axis] = lam[k] * (com[k, axis] - vrp[k, axis])
                force[k, axis] = mass * (com_ddot[k, axis] + (GRAVITY_NB if axis == 2 else 0.0))
        return omega, omega_dot, vrp, dcm, dcm_dot, com, com_dot, com_ddot, force

GRAVITY_NB = GRAVITY


def numba_horizon(alpha2, ecmp, omega_f, xi_f, x0, mass, dt):
    """plan_horizon's work in numba (compiled on first call). -> dict."""
    return dict(zip(HORIZON_OUTPUTS, _nb_horizon(alpha2, ecmp, float(omega_f), xi_f, x0, float(mass), float(dt))))


def numba_planner(footsteps, params: PlannerParams, horizon: int, dcm0, dcm_dot0):
    """The floats baseline with its three recursions in numba: references and the MPC numpy."""
    refs = _references(footsteps, params)
    a2 = refs.alpha2
    omega_f = math.sqrt(a2[-1])
    lam_f = omega_f * omega_f - (omega_f * omega_f - a2[-1])
    xi_f = terminal_dcm(footsteps, refs.ecmp[-1], lam_f)
    omega, omega_dot, lam, b, vrp, dcm = _nb_reverse(a2, refs.ecmp, omega_f, xi_f, refs.dt)
    dcm_dot = b[:, None] * (dcm - vrp)
    _mpc_blend(footsteps, horizon, omega, omega_dot, lam, dcm, dcm_dot, vrp, dcm0, dcm_dot0, refs.dt)
    return dcm, _nb_forward(omega, dcm, initial_com(footsteps, params.com_height), refs.dt)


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
            initial_com(footsteps, params.com_height), 0.0, dcm0, dcm_dot0, 0.0, mpc_weight_vector(weights),
            np.zeros((2, n_samples(footsteps.duration, params.dt)))]


C_RUNS = 3  # harness runs per C measurement
INSTRUCTIONS_BEFORE = {"plan": 671363, "stages": {"tvdcm_reverse_b8": 324300, "tvdcm_forward_b8": 160800,
                                                  "tvdcm_mpc": 101384}}
# callgrind on commit 70fb3d0's export (the generated reverse/forward blocks, before the driver's own passes)
INSTRUCTIONS_70FB3D0 = {"commit": "70fb3d0", "plan": 496267, "stages": {"tvdcm_reverse_b8": 265662,
                                                                       "tvdcm_forward_b8": 140550}}
# callgrind on commit 3bbff15's export (the driver's passes block by block, one sample per step),
# its passes counted apart as c_instructions does (inclusive: segments within references_and_reverse,
# the MPC stages within blend)
INSTRUCTIONS_PREVIOUS = {"commit": "3bbff15", "plan": 360810,
                         "passes": {"segments": 10818, "references_and_reverse": 183768, "blend": 26423,
                                    "forward": 148366}}
# the same on commit cd198dd's export (block-by-block references, SSE2 only: the hand-written
# per-sample driver that the generated stages replaced)
INSTRUCTIONS_CD198DD = {"commit": "cd198dd", "plan": 305725,
                        "passes": {"segments": 4599, "references_and_reverse": 159662, "blend": 26423,
                                   "forward": 118603}}
C_CFLAGS = "-O3 -fno-math-errno"  # the exported Makefile's default


def export_c_dir(footsteps, params, horizon: int, workdir: Path, dcm0, cflags: str = C_CFLAGS) -> Path:
    """Export and build the C planner for this case; its request starts the MPC from dcm0 (pushed)."""
    out = workdir / f"c_{len(footsteps.steps)}_{n_samples(footsteps.duration, params.dt)}_{horizon}_{abs(hash(cflags))}"
    export_for(out, footsteps, params, MpcParams(horizon=horizon) if horizon else None, dcm0=dcm0,
               dcm_dot0=np.zeros(3))
    subprocess.run(["make", f"CFLAGS={cflags}"], cwd=out, check=True, capture_output=True)
    return out


def c_harness(out: Path, reps: int) -> dict:
    """One run of the exported harness: median/p90/min/max over ``reps`` plans [us]."""
    return json.loads(subprocess.run(["./tvdcm_plan", "request.txt", "--bench", str(reps)], cwd=out, check=True,
                                     capture_output=True, text=True).stdout)


def merge_c_runs(runs: list[dict]) -> dict:
    return {"median_us": float(np.median([r["median_us"] for r in runs])),
            "p90_us": float(np.median([r.get("p90_us", r["max_us"]) for r in runs])),
            "min_us": min(r["min_us"] for r in runs), "max_us": max(r["max_us"] for r in runs),
            "runs_median_us": [r["median_us"] for r in runs], "runs": len(runs), "reps": runs[0]["reps"]}


def c_bench(footsteps, params, horizon: int, reps: int, workdir: Path, dcm0, cflags: str = C_CFLAGS) -> dict:
    out = export_c_dir(footsteps, params, horizon, workdir, dcm0, cflags)
    result = merge_c_runs([c_harness(out, reps) for _ in range(C_RUNS)])
    result["cflags"] = cflags
    return result


def _callgrind(out: Path, name: str) -> dict | None:
    """Inclusive instructions per plan by function: ``tvdcm_plan request.txt --bench 11`` plans 12
    times; only plans call the planner, its passes and the stages, so their counts / 12 are per plan."""
    import re

    profile = out / f"{name}.callgrind"
    run = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={profile}", "./tvdcm_plan",
                          "request.txt", "--bench", "11"], cwd=out, capture_output=True, text=True)
    if run.returncode != 0:
        return None
    text = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", str(profile)],
                          capture_output=True, text=True).stdout
    counts: dict = {}
    for line in text.splitlines():
        m = re.match(r"\s*([\d,]+) .*?:(\w+?)(?:\.\w+)* \[", line)  # "file.c:function[.clone] [binary]"
        if m:
            counts.setdefault(m.group(2), int(m.group(1).replace(",", "")) // 12)
    return counts


def c_instructions(out: Path) -> dict | None:
    """Instructions per C plan by callgrind (load-independent), in all: the generated stages are
    inlined into the driver (one translation unit), so there is no count per stage."""
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        return None
    counts = _callgrind(out, "default")
    if not counts or "tvdcm_planner_plan" not in counts:
        return None
    return {"plan": counts["tvdcm_planner_plan"]}


def cli_bench(workdir: Path, runs: int) -> dict:
    """Wall time [s] of ``tvdcm plan`` on the Fig. 4 config with the compiled backend, its library
    cached (one warm-up run first): the whole process, interpreter start-up and imports included.

    Timed twice, alternating: as Python runs by default, its bytecode cached after the first import
    (``PYTHONPYCACHEPREFIX`` in ``workdir``, so the tree stays clean); and with
    ``PYTHONDONTWRITEBYTECODE=1``, where every run compiles every imported module from source
    again (some sandboxes set it). The target is read on the first: what a pip-installed user runs."""
    import yaml

    config = yaml.safe_load((ROOT / "configs" / "fig4_stairs_turn.yaml").read_text())
    config.setdefault("planner", {})["backend"] = "compiled"
    path = workdir / "fig4_compiled.yaml"
    path.write_text(yaml.safe_dump(config))
    command = [sys.executable, "-m", "tvdcm_ocp.experiments.cli", "plan", str(path), "--out", str(workdir / "p.npz")]
    cached = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    cached["PYTHONPYCACHEPREFIX"] = str(workdir / "pycache")
    envs = {"bytecode_cached": cached, "no_bytecode_cache": dict(os.environ, PYTHONDONTWRITEBYTECODE="1")}
    for env in envs.values():  # builds or finds the cached library; writes the bytecode
        subprocess.run(command, check=True, capture_output=True, env=env)
    walls: dict[str, list[float]] = {name: [] for name in envs}
    for _ in range(runs):
        for name, env in envs.items():
            start = time.perf_counter()
            subprocess.run(command, check=True, capture_output=True, env=env)
            walls[name].append(time.perf_counter() - start)
    out = {"config": "configs/fig4_stairs_turn.yaml with planner.backend: compiled", "runs": runs}
    for name, w in walls.items():
        out[name] = {"median_s": float(np.median(w)), "min_s": float(min(w)), "max_s": float(max(w))}
    out["median_s"] = out["bytecode_cached"]["median_s"]
    return out


def doubling_ratios(xs, times) -> list[float]:
    return [times[i + 1] / times[i] for i in range(len(xs) - 1)]


OPTIONS = CodegenOptions()


# ---------------------------------------------------------------- the benchmark
def _rel(a, b) -> float:
    """max |a - b| / max(1, max |b|)."""
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(1.0, float(np.max(np.abs(b)))))


def paper_case_bench(reps: int, workdir: Path) -> dict:
    footsteps, params = paper_case()
    n, horizon = n_samples(footsteps.duration, params.dt), 100
    weights = MpcParams(horizon=horizon)
    rk2 = CompiledPlanner.for_footsteps(footsteps, params, None, OPTIONS).plan(footsteps, params)
    dcm0, dcm_dot0 = rk2.dcm[0] + PUSH, np.zeros(3)
    print(f"paper case: {len(footsteps.steps)} steps, {n} samples, MPC window {horizon}", flush=True)
    out: dict = {"samples": n, "steps": len(footsteps.steps), "mpc_horizon": horizon, "dt": params.dt,
                 "push_m": PUSH.tolist(), "load_average_before": load_average()}

    t0 = time.perf_counter()
    planner = CompiledPlanner.for_footsteps(footsteps, params, weights, OPTIONS)
    out["compiled_planner_construction"] = {"seconds": time.perf_counter() - t0, "cached": not planner.info.built,
                                            "source_bytes": planner.info.source_bytes}
    vm = CompiledPlanner.for_footsteps(footsteps, params, weights, CodegenOptions(mode="vm"))
    fns = {
        "numpy_per_sample_loops": lambda: numpy_planner(footsteps, params, horizon, dcm0, dcm_dot0),
        "python_floats": lambda: float_planner(footsteps, params, horizon, dcm0, dcm_dot0),
        "project_numpy_backend": lambda: plan_with_backend(footsteps, params, "numpy", mpc=weights, dcm0=dcm0,
                                                           dcm_dot0=dcm_dot0),
        "casadi_vm_plan": lambda: vm.plan(footsteps, params, dcm0=dcm0, dcm_dot0=dcm_dot0),
        "compiled_planner_plan": lambda: planner.plan(footsteps, params, dcm0=dcm0, dcm_dot0=dcm_dot0),
    }
    per_round = {"numpy_per_sample_loops": 1, "python_floats": 2, "project_numpy_backend": 2, "casadi_vm_plan": 4,
                 "compiled_planner_plan": 50}
    if numba is not None:
        numba_planner(footsteps, params, horizon, dcm0, dcm_dot0)  # JIT compile outside the timing
        fns["numba"] = lambda: numba_planner(footsteps, params, horizon, dcm0, dcm_dot0)
        per_round["numba"] = 10
    else:
        print("  numba not installed: its baseline is skipped (pip install -e .[bench])", flush=True)

    # the numbers first: every implementation plans the same thing
    dcm_np, com_np = numpy_planner(footsteps, params, horizon, dcm0, dcm_dot0)
    dcm_f, com_f = float_planner(footsteps, params, horizon, dcm0, dcm_dot0)
    plan = planner.plan(footsteps, params, dcm0=dcm0, dcm_dot0=dcm_dot0)
    plan_vm = vm.plan(footsteps, params, dcm0=dcm0, dcm_dot0=dcm_dot0)
    agreement = {
        "floats_vs_numpy_loops_max_abs": float(max(np.max(np.abs(dcm_f - dcm_np)), np.max(np.abs(com_f - com_np)))),
        # per signal, max |C - VM| / max |VM|: the C stages are the VM's expressions, the same bits
        "compiled_vs_vm_rel": {k: float(np.max(np.abs(getattr(plan, k) - getattr(plan_vm, k)))
                                        / np.max(np.abs(getattr(plan_vm, k)))) for k in ("dcm", "vrp", "com", "force")},
        "compiled_vs_floats_dcm_rel": _rel(plan.dcm, dcm_f), "compiled_vs_floats_com_rel": _rel(plan.com, com_f),
    }
    assert agreement["floats_vs_numpy_loops_max_abs"] == 0.0, agreement
    assert max(agreement["compiled_vs_vm_rel"].values()) == 0.0, agreement
    assert max(agreement["compiled_vs_floats_dcm_rel"], agreement["compiled_vs_floats_com_rel"]) <= 1e-12, agreement
    if numba is not None:
        dcm_nb, com_nb = numba_planner(footsteps, params, horizon, dcm0, dcm_dot0)
        agreement["numba_vs_floats_max_abs"] = float(max(np.max(np.abs(dcm_nb - dcm_f)), np.max(np.abs(com_nb - com_f))))
        assert agreement["numba_vs_floats_max_abs"] == 0.0, agreement
    out["agreement"] = agreement

    # the exported C: its harness runs between the Python rounds
    c_runs: list[dict] = []
    c_dir = export_c_dir(footsteps, params, horizon, workdir, dcm0)
    rounds = max(6, reps // 100)
    c_every = max(1, rounds // C_RUNS)

    def between(r):
        if (r + 1) % c_every == 0 and len(c_runs) < C_RUNS:
            c_runs.append(c_harness(c_dir, 5 * reps))

    timing = interleaved(fns, per_round, rounds, between)
    while len(c_runs) < C_RUNS:
        c_runs.append(c_harness(c_dir, 5 * reps))
    timing["exported_c"] = merge_c_runs(c_runs)
    # the same export built without inlining (-fno-inline): what the stages' sharing the driver's
    # translation unit buys, runs alternating with the default build's
    no_inline = export_c_dir(footsteps, params, horizon, workdir, dcm0, C_CFLAGS + " -fno-inline")
    pairs = [(c_harness(c_dir, 5 * reps), c_harness(no_inline, 5 * reps)) for _ in range(C_RUNS)]
    out["exported_c_inlining"] = {"inlined": merge_c_runs([a for a, _ in pairs]),
                                  "not_inlined": merge_c_runs([b for _, b in pairs]),
                                  "cflags_not_inlined": C_CFLAGS + " -fno-inline"}
    out["timing"] = timing
    out["exported_c_instructions_per_plan"] = c_instructions(c_dir)
    # the same callgrind count on the exports of commits ddd414e (before issue 11's changes), 70fb3d0
    # (generated blocks) and 3bbff15 (the driver's passes, one sample per step)
    out["exported_c_instructions_per_plan_before"] = INSTRUCTIONS_BEFORE
    out["exported_c_instructions_per_plan_70fb3d0"] = INSTRUCTIONS_70FB3D0
    out["exported_c_instructions_per_plan_previous"] = INSTRUCTIONS_PREVIOUS
    out["exported_c_instructions_per_plan_cd198dd"] = INSTRUCTIONS_CD198DD
    out["exported_c_cflags"] = C_CFLAGS
    out["ratios"] = ratios(timing, ["compiled_planner_plan", "exported_c"],
                           ["numpy_per_sample_loops", "python_floats", "numba", "project_numpy_backend",
                            "casadi_vm_plan"])
    out["load_average_after"] = load_average()
    for name, st in timing.items():
        print(f"  {name:26s} median {st['median_us']:10.1f} us  p90 {st['p90_us']:10.1f} us", flush=True)
    return out


def horizon_bench(reps: int) -> dict:
    """plan_horizon's work on the paper case's references, four implementations interleaved."""
    footsteps, params = paper_case()
    refs = _references(footsteps, params)
    n = refs.t.size
    a2, ecmp = refs.alpha2, np.ascontiguousarray(refs.ecmp)
    omega_f = math.sqrt(a2[-1])
    xi_f = terminal_dcm(footsteps, ecmp[-1], omega_f * omega_f - (omega_f * omega_f - a2[-1]))
    x0 = initial_com(footsteps, params.com_height)
    args = (a2, ecmp, omega_f, xi_f, x0, params.mass, params.dt)
    compiled = CompiledHorizon(n, OPTIONS)
    kernel = CompiledKernel.build(plan_horizon(n), OPTIONS)
    kernel_args = (a2[None], ecmp.T, omega_f, xi_f, x0, params.mass, params.dt)
    fns = {"python_floats": lambda: float_horizon(*args),
           "compiled_kernel_plan_horizon": lambda: kernel(*kernel_args, copy=True),
           "compiled_horizon_ctypes": lambda: compiled(*args)}
    per_round = {"python_floats": 2, "compiled_kernel_plan_horizon": 20, "compiled_horizon_ctypes": 20}
    if numba is not None:
        numba_horizon(*args)
        fns["numba"] = lambda: numba_horizon(*args)
        per_round["numba"] = 20
    truth = float_horizon(*args)
    agreement = {"compiled_horizon_vs_floats_rel": max(_rel(compiled(*args)[k], truth[k]) for k in HORIZON_OUTPUTS),
                 "compiled_kernel_vs_floats_rel": max(_rel(np.asarray(v).T.reshape(truth[k].shape), truth[k])
                                                      for k, v in zip(HORIZON_OUTPUTS, kernel(*kernel_args)))}
    if numba is not None:
        nb = numba_horizon(*args)
        agreement["numba_vs_floats_max_abs"] = float(max(np.max(np.abs(nb[k] - truth[k])) for k in HORIZON_OUTPUTS))
        assert agreement["numba_vs_floats_max_abs"] == 0.0, agreement
    assert agreement["compiled_horizon_vs_floats_rel"] <= 1e-12 and agreement["compiled_kernel_vs_floats_rel"] <= 1e-12
    timing = interleaved(fns, per_round, max(10, reps // 40))
    for name, st in timing.items():
        print(f"  horizon {name:28s} median {st['median_us']:9.1f} us  p90 {st['p90_us']:9.1f} us", flush=True)
    return {"samples": n, "agreement": agreement, "timing": timing,
            "ratios": ratios(timing, ["compiled_horizon_ctypes"],
                             ["python_floats", "numba", "compiled_kernel_plan_horizon"]),
            "load_average": load_average()}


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
    """CompiledPlanner.plan -> Plan, the exported C and the floats baseline per horizon (N = 100)
    and per MPC window (6 s). Every point of a sweep runs in the same rounds (the Python ones
    interleaved, each point's C harness once between two rounds): the doubling ratios compare
    points timed side by side, not minutes apart while this machine's speed drifts."""
    horizons = [1.5, 3.0, 6.0, 12.0, 24.0]
    windows = [50, 100, 200, 400, 800]
    keys = ("compiled_planner_plan_us", "compiled_planner_plan_p90_us", "exported_c_us", "exported_c_p90_us",
            "exported_c_min_us", "python_floats_us")
    out = {"horizon": {"seconds": horizons, "samples": [], **{k: [] for k in keys}},
           "mpc_window": {"N": windows, **{k: [] for k in keys}}}
    params = PlannerParams(dt=0.005)
    walks = [walk_of_duration(h) for h in horizons]
    out["horizon"]["samples"] = [n_samples(f.duration, params.dt) for f in walks]
    _scaling_series(out["horizon"], [(f, params, 100) for f in walks], reps, workdir, quick)
    six = walk_of_duration(6.0)
    _scaling_series(out["mpc_window"], [(six, params, n) for n in windows], reps, workdir, quick)
    for key, label, points in (("horizon", "horizon {:5.1f} s", horizons), ("mpc_window", "MPC window N = {:4d}", windows)):
        s = out[key]
        for i, point in enumerate(points):
            print(f"  {label.format(point)}: plan {s['compiled_planner_plan_us'][i]:8.1f} us, "
                  f"C {s['exported_c_us'][i]:8.1f} us, floats {s['python_floats_us'][i]:9.0f} us", flush=True)
        for impl in ("compiled_planner_plan_us", "exported_c_us", "exported_c_min_us", "python_floats_us"):
            s[impl.replace("_us", "_doubling_ratio")] = doubling_ratios(points, s[impl])
    return out


def _scaling_series(store, cases, reps, workdir, quick):
    """The points ``cases`` ((footsteps, params, MPC window), ...) timed in the same rounds."""
    fns, per_round, c_dirs = {}, {}, []
    for i, (footsteps, params, horizon) in enumerate(cases):
        rk2 = CompiledPlanner.for_footsteps(footsteps, params, None, OPTIONS).plan(footsteps, params)
        dcm0, dcm_dot0 = rk2.dcm[0] + PUSH, np.zeros(3)
        planner = CompiledPlanner.for_footsteps(footsteps, params, MpcParams(horizon=horizon), OPTIONS)
        fns[f"plan{i}"] = (lambda planner=planner, f=footsteps, p=params, d=dcm0, v=dcm_dot0:
                           planner.plan(f, p, dcm0=d, dcm_dot0=v))
        fns[f"floats{i}"] = (lambda f=footsteps, p=params, h=horizon, d=dcm0, v=dcm_dot0: float_planner(f, p, h, d, v))
        per_round[f"plan{i}"], per_round[f"floats{i}"] = 40, 1
        c_dirs.append(export_c_dir(footsteps, params, horizon, workdir, dcm0))
    rounds = 4 if quick else 10
    c_runs = [[] for _ in cases]
    plans = max(2 * reps * C_RUNS // rounds, 200)  # as many C plans per point as C_RUNS runs of 2 reps

    def c_round(r):
        for i in (range(len(cases)) if r % 2 == 0 else reversed(range(len(cases)))):
            c_runs[i].append(c_harness(c_dirs[i], plans))

    timing = interleaved(fns, per_round, rounds, between=c_round)
    for i in range(len(cases)):
        store["compiled_planner_plan_us"].append(timing[f"plan{i}"]["median_us"])
        store["compiled_planner_plan_p90_us"].append(timing[f"plan{i}"]["p90_us"])
        store["python_floats_us"].append(timing[f"floats{i}"]["median_us"])
        c = merge_c_runs(c_runs[i])
        store["exported_c_us"].append(c["median_us"])
        store["exported_c_p90_us"].append(c["p90_us"])
        store["exported_c_min_us"].append(c["min_us"])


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
    tm = pc["timing"]
    names = [("numpy_per_sample_loops", "numpy\nper-sample", "0.7"), ("python_floats", "Python\nfloats", "0.45"),
             ("numba", "numba", "0.3"), ("project_numpy_backend", "project\nnumpy", "0.55"),
             ("casadi_vm_plan", "CasADi\nVM", "C1"), ("compiled_planner_plan", "Compiled\nPlanner", "C0"),
             ("exported_c", "exported\nC", "C2")]
    names = [x for x in names if x[0] in tm]
    med = [tm[k]["median_us"] for k, _, _ in names]
    p90 = [tm[k]["p90_us"] for k, _, _ in names]
    ax = axes[0, 0]
    bars = ax.bar(range(len(names)), med, color=[c for _, _, c in names])
    ax.set_xticks(range(len(names)), [label for _, label, _ in names], fontsize=8)
    ax.errorbar(range(len(names)), med, yerr=[[0] * len(names), [q - m for q, m in zip(p90, med)]],
                fmt="none", ecolor="k", capsize=3, label="bar: median; whisker: up to the 90th percentile")
    for b, m, q in zip(bars, med, p90):  # the median's value above its whisker, clear of it
        ax.text(b.get_x() + b.get_width() / 2, max(m, q) * 1.3, _duration(m), ha="center", va="bottom", fontsize=9)
    core = results.get("plan_horizon_work", {}).get("timing", {}).get("numba", {}).get("median_us")
    if core:  # the targets: ratios to the numba core (plan_horizon's work in numba) of the same run
        ax.axhline(1.2 * core, color="C0", ls="--", lw=0.8,
                   label=f"target, CompiledPlanner.plan: 1.2x the numba core = {1.2 * core:.0f} µs")
        ax.axhline(0.6 * core, color="C2", ls="--", lw=0.8,
                   label=f"target, exported C: 0.6x the numba core = {0.6 * core:.0f} µs")
    ax.set_yscale("log")
    ax.set_ylim(top=40 * max(p90))
    ax.set_ylabel("one full plan, arrays in hand [µs]")
    ax.set_title(f"paper case: 6 s ({pc['samples']} samples), MPC N = {pc['mpc_horizon']}, 3 axes; interleaved",
                 fontsize=10)
    ax.legend(fontsize=8, loc="upper right")

    sc = results["scaling"]
    ax = axes[0, 1]
    ns = np.array(sc["horizon"]["samples"], dtype=float)
    ax.loglog(ns, sc["horizon"]["exported_c_us"], "o-", color="C2", label="exported C")
    ax.loglog(ns, sc["horizon"]["compiled_planner_plan_us"], "s-", color="C0", label="CompiledPlanner.plan -> Plan")
    ax.loglog(ns, sc["horizon"]["python_floats_us"], "^-", color="0.45", label="paper's method, Python floats")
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
    ax.loglog(windows, sc["mpc_window"]["compiled_planner_plan_us"], "s-", color="C0", label="CompiledPlanner.plan -> Plan")
    ax.loglog(windows, sc["mpc_window"]["python_floats_us"], "^-", color="0.45",
              label="Python floats (dense Cholesky MPC)")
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
                           "numba": None if numba is None else numba.__version__,
                           "note": "2 cores shared with other jobs: medians are noisy, min is the floor; "
                                   "implementations interleaved in the same run"}}
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        print("paper case", flush=True)
        results["paper_case"] = paper_case_bench(reps, workdir)
        print("plan_horizon's work", flush=True)
        results["plan_horizon_work"] = horizon_bench(reps)
        print("per-call overhead", flush=True)
        results["call_overhead"] = overhead_bench(reps)
        print("scaling", flush=True)
        results["scaling"] = scaling_bench(reps, workdir, args.quick)
        print("command line", flush=True)
        results["cli_plan"] = cli_bench(workdir, 3 if args.quick else 7)
    previous = args.out / "planner.json"
    if args.keep_qp and previous.is_file() and "zmp_qp" in json.loads(previous.read_text()):
        results["zmp_qp"] = json.loads(previous.read_text())["zmp_qp"]
        results["zmp_qp"]["note"] = "kept from the previous run of this script (--keep-qp)"
        print("constrained ZMP QP: kept from the previous run", flush=True)
    else:
        print("constrained ZMP QP", flush=True)
        results["zmp_qp"] = qp_bench(reps)
    pc, hz = results["paper_case"], results["plan_horizon_work"]
    tm = pc["timing"]
    plan_us = tm["compiled_planner_plan"]["median_us"]
    growth = results["scaling"]["horizon"]["compiled_planner_plan_doubling_ratio"]
    numba_us = hz["timing"].get("numba", {}).get("median_us")
    ours_us = hz["timing"]["compiled_horizon_ctypes"]["median_us"]
    results["targets"] = {
        "plan_horizon_work_le_numba": {"compiled_horizon_ctypes_us": ours_us, "numba_us": numba_us,
                                       "met": None if numba_us is None else ours_us <= numba_us},
        "compiled_planner_plan_le_1_2_numba_core": {
            "median_us": plan_us, "p90_us": tm["compiled_planner_plan"]["p90_us"], "numba_core_us": numba_us,
            "ratio": None if numba_us is None else plan_us / numba_us,
            "met": None if numba_us is None else plan_us <= 1.2 * numba_us},
        "plan_doubling_growth_le_2_2": {"compiled_planner_plan": growth, "met": max(growth) <= 2.2},
        "exported_c_le_0_6_numba_core": {
            "median_us": tm["exported_c"]["median_us"], "numba_core_us": numba_us,
            "ratio": None if numba_us is None else tm["exported_c"]["median_us"] / numba_us,
            "instructions_per_plan": (pc.get("exported_c_instructions_per_plan") or {}).get("plan"),
            "met": None if numba_us is None else tm["exported_c"]["median_us"] <= 0.6 * numba_us},
        "cli_plan_fig4_le_0_4s": {"median_s": results["cli_plan"]["median_s"],
                                  "met": results["cli_plan"]["median_s"] <= 0.4},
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
