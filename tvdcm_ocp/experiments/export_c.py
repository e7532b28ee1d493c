"""``tvdcm export-c``: the whole planner as a self-contained C library (no Python, no CasADi).

Writes into DIR:

==========================  =================================================================
tvdcm_stages.h              the planner's CasADi Functions generated to C, static inline for
                            the driver's translation unit (segment table, per-sample references,
                            terminal conditions, reverse-time omega/DCM blocks, MPC Riccati
                            blocks, forward CoM blocks with the outputs:
                            :func:`tvdcm_ocp.planning.pipeline_casadi.c_stages`)
tvdcm_config.h              sizes fixed at export: steps, capacity (the most samples of a plan),
                            MPC window, work sizes
tvdcm_planner.h, .c         the documented API: create/init, plan, destroy; input checks; the
                            driver: loops over the samples calling the stages with pointers
                            into the plan arrays (no arithmetic of the method)
main.c                      example: request text file -> plan text file; ``--bench REPS``
Makefile                    ``make`` builds libtvdcm_planner.a and ./tvdcm_plan
CMakeLists.txt              the same with CMake: static library target
                            ``tvdcm_planner::tvdcm_planner``, the example executable, install
                            rules and a package config (``find_package(tvdcm_planner)`` after
                            ``cmake --install``, or ``add_subdirectory(DIR)``)
request.txt                 a request for the exported footstep window (runnable example), with
                            the initial DCM state of the config (``initial:``) when it has one
README.md                   how to build, call and read the files
.tvdcm-export.json          the SHA-256 of every file written: a later export replaces them only
                            if unchanged (:mod:`tvdcm_ocp.experiments.export_folder`)
tvdcm_zmp_qp.c, .h,         with ``--zmp-qp daqp`` only: the ZMP-constrained MPC window as one
_config.h, .mk, daqp/       fixed-structure CasADi Function solved by DAQP
                            (:mod:`tvdcm_ocp.compiled.zmp_qp_export`), DAQP's headers and static
                            archive from the casadi wheel; the Makefile adds them to the library
==========================  =================================================================

The generated code keeps CasADi's fixed calling convention (arg, res, iw, w, mem); parameters a
function does not use get a ``(void)`` cast so that the library builds with
``-Wall -Wextra -Werror``. It holds no mutable static state: every work array lives in the
planner struct the caller owns.

Design: every number of the plan comes from a generated stage
(:func:`~tvdcm_ocp.planning.pipeline_casadi.c_stages`), built from the per-sample Functions that
``plan_function`` maps and iterates: the same expressions, so the C plan is the VM plan to the bit.
The driver ``tvdcm_planner.c`` is loops, pointers and memory: per sample the references (the
sample's segment found by walking the table), from t_f down blocks of ``TVDCM_BLOCK`` = 8 reverse
steps, the MPC window's Riccati blocks, from t_0 up blocks of forward CoM steps with the outputs;
each sample's status code from the stages (0: admissible) fails the plan at its first offending
sample. A request gives its sample count at run time, up to the capacity fixed at export, and
optionally the desired moments of eq. 14 per sample. The build uses ``-O3 -fno-math-errno``
(sqrt one instruction); ``-ffast-math`` is not used: it reorders operations. The generated source
is patched (:func:`tvdcm_ocp.compiled.c_sources.patch_generated`): fmax/fmin inline, no NULL
tests, each store right after the value it writes and each load at its first use; its
floating-point operations stay the same, bit for bit. The files themselves are written by
:func:`tvdcm_ocp.compiled.c_sources.write_c_planner`, which the compiled Python backend
(:class:`tvdcm_ocp.compiled.CompiledPlanner`) builds too.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tvdcm_ocp.compiled.c_sources import write_c_planner
from tvdcm_ocp.compiled.planner import mpc_weight_vector
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.planning.mpc_problem import MpcParams
from tvdcm_ocp.planning.planner import PlannerParams, initial_com
from tvdcm_ocp.planning.references_casadi import n_samples, pack_window
from tvdcm_ocp.references.footsteps import FootstepPlan, Side
from tvdcm_ocp.references.generators import walk_footsteps


def paper_case() -> tuple[FootstepPlan, PlannerParams]:
    """The paper's timing case: a 6.0 s horizon at dt = 5 ms (5 one-second steps, final double
    support and hold), sampled on 1201 points."""
    footsteps = walk_footsteps(5, stride=0.25, ds_duration=0.33, ss_duration=0.67, final_ds_duration=0.33,
                               final_hold=0.67)
    return footsteps, PlannerParams(dt=0.005)


@dataclass(frozen=True)
class ExportInfo:
    """What :func:`export_c` wrote: sizes, files and generated source size [bytes]."""

    out_dir: Path
    n_steps: int
    n_samples: int
    mpc_horizon: int
    kernel_source_bytes: int
    files: tuple[str, ...]
    zmp_qp: object = None  # tvdcm_ocp.compiled.zmp_qp_export.ZmpQpExport with --zmp-qp


def write_request(path: Path, footsteps: FootstepPlan, params: PlannerParams, mpc: MpcParams | None,
                  com0=None, dcm0=None, dcm_dot0=None) -> Path:
    """The request text file main.c reads (keys documented in main.c); desired moments
    (``params.moments``) as one ``moment`` line per sample."""
    window = pack_window(footsteps)
    com0 = initial_com(footsteps, params.com_height) if com0 is None else np.asarray(com0, dtype=float)
    f = lambda *v: " ".join(repr(float(x)) for x in v)  # noqa: E731  (repr: shortest exact digits)
    lines = ["# tvdcm plan request (see main.c for the keys)",
             f"initial_left {f(*window[0:4])}", f"initial_right {f(*window[4:8])}",
             f"sole {f(*window[8:11])}", f"final_ds_duration {f(window[11])}", f"final_hold {f(window[12])}",
             f"dt {f(params.dt)}", f"com_height {f(params.com_height)}", f"mass {f(params.mass)}",
             f"zmp {f(params.zmp.ds_end, params.zmp.ss_end)}",
             f"constant_omega {1 if params.omega_mode == 'constant' else 0}", f"com0 {f(*com0)}",
             f"mpc {f(*mpc_weight_vector(mpc))}"]
    if dcm0 is not None:
        lines += [f"dcm0 {f(*dcm0)}", f"dcm_dot0 {f(*(np.zeros(3) if dcm_dot0 is None else dcm_dot0))}"]
    for s in footsteps.steps:
        p = s.pose
        side = "left" if s.side is Side.LEFT else "right"
        lines.append(f"step {side} {f(p.x, p.y, p.z, p.yaw, s.ds_duration, s.ss_duration)}")
    if params.moments is not None:
        t = params.dt * np.arange(n_samples(footsteps.duration, params.dt))
        lines += [f"moment {f(*tau)}" for tau in params.moments(t)]
    path = Path(path)
    path.write_text("\n".join(lines) + "\n")
    return path


def read_plan_text(path: Path) -> dict[str, np.ndarray]:
    """The plan file main.c writes -> arrays keyed like the plan file, (N,) or (N, 3)."""
    path = Path(path)
    header = path.read_text().splitlines()[0].lstrip("# ").split()
    data = np.loadtxt(path, ndmin=2)
    columns = {name: data[:, j] for j, name in enumerate(header)}
    out: dict[str, np.ndarray] = {}
    for name in header:
        base = name[:-2]
        if name.endswith("_0") and f"{base}_1" in columns and f"{base}_2" in columns:
            out[base] = np.column_stack([columns[f"{base}_{i}"] for i in range(3)])
        elif not (name[-2:] in ("_1", "_2") and f"{base}_0" in columns):
            out[name] = columns[name]
    return out


# Peak memory of generating the --zmp-qp window (CasADi's unrolled Cholesky and substitutions), above
# the process's own, measured with ru_maxrss (scripts-free: tests/test_export_limits.py re-measures
# N = 100): N = 100: 22 MiB, 150: 52, 200: 103, 300: 277, 400: 598 (M = 4 rows); M = 8 at N = 100:
# 29 MiB. Fitted by a N^2 + b N^3 [MiB] times sqrt(M / 4), with a 25 % margin; the bound keeps a
# window generated within ZMP_QP_MEMORY_BYTES (N <= ~450 at M = 4, ~15 s to generate).
_ZMP_QP_MIB = (1.41e-3, 5.8e-6)
ZMP_QP_MEMORY_BYTES = 1 << 30


def zmp_qp_memory_bytes(n: int, m: int) -> float:
    """Estimated peak memory [bytes] of generating the ZMP-constrained window of N samples, M rows."""
    a, b = _ZMP_QP_MIB
    return 1.25 * (a * n ** 2 + b * n ** 3) * max(1.0, m / 4) ** 0.5 * (1 << 20)


def _zmp_qp_size(footsteps: FootstepPlan, params: PlannerParams, mpc: MpcParams | None) -> tuple[int, int]:
    from tvdcm_ocp.planning.support_polygon import phase_rows

    n = n_samples(footsteps.duration, params.dt)
    horizon = 0 if mpc is None else min(int(mpc.horizon), n - 1)
    return horizon, phase_rows(footsteps, np.array([0.0]))[0].shape[1]


def check_zmp_qp_window(footsteps: FootstepPlan, params: PlannerParams, mpc: MpcParams | None) -> None:
    """Refuse, before anything is written, a ``--zmp-qp`` export without an MPC window or whose window
    would not be generated within :data:`ZMP_QP_MEMORY_BYTES`. Raises ConfigError("--mpc-horizon")."""
    n, m = _zmp_qp_size(footsteps, params, mpc)
    if n < 1:
        raise ConfigError("--mpc-horizon", "--zmp-qp needs an MPC window of at least 1 sample (the config's "
                                           "mpc.horizon or --mpc-horizon); got none")
    if zmp_qp_memory_bytes(n, m) > ZMP_QP_MEMORY_BYTES:
        largest = max(k for k in range(1, n + 1) if zmp_qp_memory_bytes(k, m) <= ZMP_QP_MEMORY_BYTES)
        raise ConfigError("--mpc-horizon", f"a --zmp-qp window of N = {n} samples ({m} rows each) needs about "
                                           f"{zmp_qp_memory_bytes(n, m) / 2**30:.1f} GiB to generate, more than the "
                                           f"{ZMP_QP_MEMORY_BYTES / 2**30:g} GiB allowed; give --mpc-horizon "
                                           f"<= {largest}")


def export_c(out_dir: Path, n_steps: int, n: int, mpc_horizon: int = 100,
             request: tuple[FootstepPlan, PlannerParams] | None = None, descent: float = 0.0) -> ExportInfo:
    """Write the C planner for ``n_steps`` footsteps, ``n`` samples and an MPC window of
    ``mpc_horizon`` samples into ``out_dir`` (created; existing files are replaced: ``tvdcm export-c``
    writes through :func:`~tvdcm_ocp.experiments.export_folder.staged_export`, which checks the folder).
    ``descent``: ``planner.com_height_descent.fraction``, built into the generated segment table."""
    source_bytes, files = write_c_planner(Path(out_dir), n_steps, n, mpc_horizon, descent)
    if request is not None:
        footsteps, params = request
        write_request(Path(out_dir) / "request.txt", footsteps, params,
                      MpcParams(horizon=int(mpc_horizon)) if mpc_horizon else None)
        files.append("request.txt")
    return ExportInfo(Path(out_dir), int(n_steps), int(n), int(mpc_horizon), source_bytes, tuple(files))


MAX_CAPACITY = 100_000  # samples (500 s at 5 ms): the planner's memory is ~0.6 kB per sample


def export_for(out_dir: Path, footsteps: FootstepPlan, params: PlannerParams,
               mpc: MpcParams | None = MpcParams(), dcm0=None, dcm_dot0=None,
               zmp_qp: str | None = None, capacity: int | None = None) -> ExportInfo:
    """A planner sized for this footstep plan (window capped to the plan), with its request.txt.

    ``capacity``: the most samples a request may give (default: this plan's); at least this plan's,
    at most :data:`MAX_CAPACITY`.

    ``zmp_qp``: "daqp" adds the ZMP-constrained MPC window of N = the MPC horizon samples with M =
    the most polygon edges of any phase of this footstep plan (:func:`add_zmp_qp`); None: none.

    ``dcm0`` (3,) [m] and ``dcm_dot0`` (3,) [m/s]: the DCM state the MPC window starts from, as
    ``tvdcm plan`` resolves the config's ``initial:`` section; None: the request has no dcm0 line
    and the C planner starts the window on the reverse-time plan's own first sample."""
    if zmp_qp is not None:
        check_zmp_qp_window(footsteps, params, mpc)
    n = n_samples(footsteps.duration, params.dt)
    if capacity is not None and not (isinstance(capacity, int) and n <= capacity <= MAX_CAPACITY):
        raise ConfigError("--capacity", f"must be an integer in [{n}, {MAX_CAPACITY}] samples (this plan has {n}), "
                                        f"got {capacity!r}")
    if mpc is not None and mpc.horizon > n - 1:
        mpc = dataclasses.replace(mpc, horizon=n - 1)
    # the CoM's early descent is compiled into the planner: an export without it plans another CoM height
    info = export_c(out_dir, len(footsteps.steps), n if capacity is None else capacity, 0 if mpc is None else mpc.horizon,
                    descent=params.com_height_descent.fraction)
    write_request(Path(out_dir) / "request.txt", footsteps, params, mpc, dcm0=dcm0, dcm_dot0=dcm_dot0)
    if zmp_qp is not None:
        info = add_zmp_qp(info, footsteps, zmp_qp)
    return info


def add_zmp_qp(info: ExportInfo, footsteps: FootstepPlan, backend: str = "daqp") -> ExportInfo:
    """Write the ZMP-constrained window (:func:`tvdcm_ocp.compiled.zmp_qp_export.write_zmp_qp`) for
    the export's MPC horizon, with as many rows per sample as the footstep plan's largest support
    polygon has edges."""
    from tvdcm_ocp.compiled.zmp_qp_export import write_zmp_qp
    from tvdcm_ocp.planning.support_polygon import phase_rows

    rows = phase_rows(footsteps, np.array([0.0]))[0].shape[1]  # M of every phase (padded)
    written = write_zmp_qp(info.out_dir, info.mpc_horizon, rows, backend)
    return dataclasses.replace(info, files=info.files + written.files, zmp_qp=written)
