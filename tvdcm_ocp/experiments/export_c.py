"""``tvdcm export-c``: the whole planner as a self-contained C library (no Python, no CasADi).

Writes into DIR:

==========================  =================================================================
tvdcm_kernel.c, .h          the CasADi-generated stages of the planner (segment table,
                            reference, reverse omega/DCM, forward CoM and output blocks, MPC:
                            :func:`tvdcm_ocp.planning.pipeline_casadi.c_stages`)
tvdcm_config.h              sizes fixed at export: steps, samples, MPC window, work sizes
tvdcm_planner.h, .c         the documented API: create/init, plan, destroy; input checks; the
                            driver that calls the stages block by block on the plan arrays
main.c                      example: request text file -> plan text file; ``--bench REPS``
Makefile                    ``make`` builds libtvdcm_planner.a and ./tvdcm_plan
CMakeLists.txt              the same with CMake: static library target
                            ``tvdcm_planner::tvdcm_planner``, the example executable, install
                            rules and a package config (``find_package(tvdcm_planner)`` after
                            ``cmake --install``, or ``add_subdirectory(DIR)``)
request.txt                 a request for the exported footstep window (runnable example), with
                            the initial DCM state of the config (``initial:``) when it has one
README.md                   how to build, call and read the files
==========================  =================================================================

The generated code keeps CasADi's fixed calling convention (arg, res, iw, w, mem); parameters a
function does not use get a ``(void)`` cast so that the library builds with
``-Wall -Wextra -Werror``. It holds no mutable static state: every work array lives in the
planner struct the caller owns.

Design: the library holds small SX stages (:func:`~tvdcm_ocp.planning.pipeline_casadi.c_stages`)
rather than the single ``plan_function`` the Python path compiles, and ``tvdcm_planner.c`` drives
them over the grid in blocks of ``TVDCM_BLOCK`` = 8 samples with pointers into the caller's plan
arrays as their ``arg``/``res``: each number is written once where the caller reads it, the
reverse-time recursion runs in time order (no reversal copies), and a sample's segment is found by
a walk down the breaks (O(1) per sample). The latency-bound recursions and the throughput-bound
per-sample arithmetic share each block, so the CPU overlaps them; blocks of 8 beat 2, 4 (call
overhead), 16 and 32 (register pressure, code size). The floating-point operations are those of
``plan_function`` in the same order. The build uses ``-O3`` (portable, vectorised stores, the same
numbers as ``-O2``); ``-ffast-math`` is not used: it reorders operations and moves the plan by up
to 6e-12 relative for no speed. CasADi's ``casadi_fmax``/``casadi_fmin`` are written out
(:func:`_patch_generated`) so that they inline instead of calling libm.
"""

from __future__ import annotations

import dataclasses

import re
import shutil
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import casadi as ca
import numpy as np

from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import CodegenError, ConfigError
from tvdcm_ocp.compiled.planner import mpc_weight_vector
from tvdcm_ocp.planning.mpc_problem import MpcParams
from tvdcm_ocp.planning.pipeline_casadi import C_BLOCK, c_stages
from tvdcm_ocp.planning.planner import PlannerParams, initial_com
from tvdcm_ocp.planning.references_casadi import n_samples, n_segments, pack_window
from tvdcm_ocp.references.footsteps import FootstepPlan, Side
from tvdcm_ocp.references.generators import walk_footsteps

TEMPLATES = ("tvdcm_planner.h", "tvdcm_planner.c", "main.c", "Makefile", "CMakeLists.txt", "README.md")
VERSIONED = ("CMakeLists.txt",)  # @TVDCM_VERSION@: the package version of the exporting tvdcm_ocp
_UNUSED = re.compile(r"^(static int casadi_f\d+\(const casadi_real\*\* arg, casadi_real\*\* res, "
                     r"casadi_int\* iw, casadi_real\* w, int mem\) \{)$", re.M)
_UNUSED_MEM = re.compile(r"^(CASADI_SYMBOL_EXPORT void \w+_release\(int mem\) \{)$", re.M)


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


_ASSIGN = re.compile(r"^  (a\d+)=.*;$")
_STORE = re.compile(r"^  res\[\d+\]\[\d+\]=(a\d+);$")
_LOAD = re.compile(r"^  (a\d+)=arg\[\d+\]\[\d+\];$")
_VAR = re.compile(r"\ba\d+\b")
_SX_BODY = re.compile(r"^(static int casadi_f\d+\(const casadi_real\*\* arg, casadi_real\*\* res, "
                      r"casadi_int\* iw, casadi_real\* w, int mem\) \{\n)(.*?)^\}$", re.M | re.S)


def _schedule(statements: list[str]) -> list[str]:
    """Straight-line SX statements reordered for short live ranges, same operations.

    CasADi writes a block's outputs at the end, in output order, so every value stays live
    across the block and gcc spills it. Here each store moves up to just after the assignment
    it reads (its value is the same there), and each input load sinks down to its first use.
    Valid because the driver never lets a stage's outputs alias its inputs.
    """
    out: list[str] = []
    defined: dict[str, int] = {}  # variable -> index in out of its latest assignment
    pending: dict[str, str] = {}  # variable -> input load not emitted yet

    def emit(line: str, var: str | None) -> None:
        out.append(line)
        if var is not None:
            defined[var] = len(out) - 1

    for line in statements:
        store = _STORE.match(line)
        if store:
            var = store.group(1)
            if var in pending:
                emit(pending.pop(var), var)
            at = defined.get(var)
            if at is None:
                out.append(line)
                continue
            out.insert(at + 1, line)
            for name, index in defined.items():
                if index > at:
                    defined[name] = index + 1
            continue
        load = _LOAD.match(line)
        if load:
            pending[load.group(1)] = line
            continue
        assign = _ASSIGN.match(line)
        for var in sorted(set(_VAR.findall(line.split("=", 1)[1])) & pending.keys()):
            emit(pending.pop(var), var)
        pending.pop(assign.group(1), None)
        emit(line, assign.group(1))
    for var, line in pending.items():  # loads never used (none in practice)
        emit(line, var)
    return out


def _schedule_function(match: re.Match) -> str:
    lines = match.group(2).rstrip("\n").split("\n")
    head = [ln for ln in lines if ln.startswith(("  casadi_real ", "  (void)"))]
    tail = [ln for ln in lines if ln.startswith("  return")]
    body = [ln for ln in lines if ln not in head and ln not in tail]
    if not body or not all(_ASSIGN.match(ln) or _STORE.match(ln) for ln in body):
        return match.group(0)  # not a straight-line SX function (the MPC's MX code): unchanged
    return match.group(1) + "\n".join(head + _schedule(body) + tail) + "\n}"


def _patch_generated(source: str) -> str:
    """``(void)`` casts for unused parameters; fmax/fmin written out so that they inline; no
    NULL tests; the SX stages' statements scheduled for short live ranges (:func:`_schedule`).

    CasADi's C99 ``casadi_fmax``/``casadi_fmin`` call libm's fmax/fmin (a call per use; gcc does
    not inline them without -ffinite-math-only). The replacement has C99's semantics, a NaN
    argument yields the other argument, except for the sign of a zero result. The driver passes
    every argument and result of every stage, so ``arg[i] ? arg[i][j] : 0`` and
    ``if (res[i]!=0)`` are dropped. None of this changes a floating-point operation: the plan
    is the same to the bit.
    """
    source = _UNUSED.sub(r"\1\n  (void)arg; (void)res; (void)iw; (void)w; (void)mem;", source)
    source = source.replace("  return fmax(x, y);", "  return (x > y || y != y) ? x : y;")
    source = source.replace("  return fmin(x, y);", "  return (x < y || y != y) ? x : y;")
    source = re.sub(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0", r"arg[\1][\2]", source)
    source = re.sub(r"if \(res\[(\d+)\]!=0\) (res\[\1\]\[\d+\]=)", r"\2", source)
    source = _SX_BODY.sub(_schedule_function, source)
    return _UNUSED_MEM.sub(r"\1\n  (void)mem;", source)


def write_request(path: Path, footsteps: FootstepPlan, params: PlannerParams, mpc: MpcParams | None,
                  com0=None, dcm0=None, dcm_dot0=None) -> Path:
    """The request text file main.c reads (keys documented in main.c)."""
    if params.moments is not None:
        raise ConfigError("planner.moments", "desired moments are not supported by the exported planner")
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


def export_c(out_dir: Path, n_steps: int, n: int, mpc_horizon: int = 100,
             request: tuple[FootstepPlan, PlannerParams] | None = None) -> ExportInfo:
    """Write the C planner for ``n_steps`` footsteps, ``n`` samples and an MPC window of
    ``mpc_horizon`` samples into ``out_dir`` (created; existing files are replaced)."""
    if int(n_steps) != n_steps or n_steps < 0:
        raise ConfigError("steps", f"must be a non-negative integer, got {n_steps}")
    if int(n) != n or n < 3:
        raise ConfigError("samples", f"must be an integer >= 3, got {n}")
    if int(mpc_horizon) != mpc_horizon or not 0 <= mpc_horizon <= n - 1:
        raise ConfigError("mpc_horizon", f"must be an integer in [0, {n - 1}], got {mpc_horizon}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stages = c_stages(int(n_steps), int(mpc_horizon), C_BLOCK)
    gen = ca.CodeGenerator("tvdcm_kernel.c", {"with_header": True, "casadi_real": "double"})
    for function in stages.values():
        gen.add(function)
    try:
        gen.generate(str(out_dir) + "/")
    except RuntimeError as exc:
        raise CodegenError(f"CasADi could not generate the planner: {exc}") from None
    kernel = out_dir / "tvdcm_kernel.c"
    source = _patch_generated(kernel.read_text())
    kernel.write_text(source)
    size = {what: max(getattr(f, what)() for f in stages.values()) for what in ("sz_arg", "sz_res", "sz_iw", "sz_w")}
    config = [
        "/* tvdcm_config.h - sizes of this exported planner (generated by `tvdcm export-c`). */",
        "#ifndef TVDCM_CONFIG_H", "#define TVDCM_CONFIG_H",
        f"#define TVDCM_N_STEPS {int(n_steps)}", f"#define TVDCM_N_SAMPLES {int(n)}",
        f"#define TVDCM_MPC_HORIZON {int(mpc_horizon)}", f"#define TVDCM_GRAVITY {GRAVITY!r}",
        f"#define TVDCM_N_SEGMENTS {n_segments(int(n_steps))}", f"#define TVDCM_BLOCK {C_BLOCK}",
        *(f"#define TVDCM_{stage.upper()}_BLOCK tvdcm_{stage}_b{C_BLOCK}"
          for stage in ("reverse", "forward")),
        f"#define TVDCM_KERNEL_SZ_ARG {size['sz_arg']}", f"#define TVDCM_KERNEL_SZ_RES {size['sz_res']}",
        f"#define TVDCM_KERNEL_SZ_IW {size['sz_iw']}", f"#define TVDCM_KERNEL_SZ_W {size['sz_w']}",
        "#endif", ""]
    (out_dir / "tvdcm_config.h").write_text("\n".join(config))
    templates = resources.files("tvdcm_ocp.experiments") / "c_planner"
    for name in TEMPLATES:
        if name in VERSIONED:
            text = (templates / name).read_text().replace("@TVDCM_VERSION@", _version())
            (out_dir / name).write_text(text)
            continue
        with resources.as_file(templates / name) as src:
            shutil.copyfile(src, out_dir / name)
    files = ["tvdcm_kernel.c", "tvdcm_kernel.h", "tvdcm_config.h", *TEMPLATES]
    if request is not None:
        footsteps, params = request
        write_request(out_dir / "request.txt", footsteps, params,
                      MpcParams(horizon=int(mpc_horizon)) if mpc_horizon else None)
        files.append("request.txt")
    return ExportInfo(out_dir, int(n_steps), int(n), int(mpc_horizon), len(source.encode()), tuple(files))


def export_for(out_dir: Path, footsteps: FootstepPlan, params: PlannerParams,
               mpc: MpcParams | None = MpcParams(), dcm0=None, dcm_dot0=None) -> ExportInfo:
    """A planner sized for this footstep plan (window capped to the plan), with its request.txt.

    ``dcm0`` (3,) [m] and ``dcm_dot0`` (3,) [m/s]: the DCM state the MPC window starts from, as
    ``tvdcm plan`` resolves the config's ``initial:`` section; None: the request has no dcm0 line
    and the C planner starts the window on the reverse-time plan's own first sample."""
    n = n_samples(footsteps.duration, params.dt)
    if mpc is not None and mpc.horizon > n - 1:
        mpc = dataclasses.replace(mpc, horizon=n - 1)
    info = export_c(out_dir, len(footsteps.steps), n, 0 if mpc is None else mpc.horizon)
    write_request(Path(out_dir) / "request.txt", footsteps, params, mpc, dcm0=dcm0, dcm_dot0=dcm_dot0)
    return info


def _version() -> str:
    """tvdcm_ocp's version (major.minor.patch), 0.0.0 where the package metadata is missing."""
    from importlib import metadata

    try:
        match = re.match(r"\d+(\.\d+){0,2}", metadata.version("tvdcm_ocp"))
    except metadata.PackageNotFoundError:
        match = None
    return match.group(0) if match else "0.0.0"
