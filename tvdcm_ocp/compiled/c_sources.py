"""The C planner's sources: CasADi-generated stages, their patch, the driver templates.

Layer 3.5 (like :mod:`tvdcm_ocp.compiled.planner`, which compiles them for Python through
ctypes); ``tvdcm export-c`` (:mod:`tvdcm_ocp.experiments.export_c`) writes the same files for a
standalone C library. :func:`write_c_planner` writes into a folder:

- ``tvdcm_stages.h``: the stages of :func:`~tvdcm_ocp.planning.pipeline_casadi.c_stages` as static
  inline functions, patched by :func:`patch_generated` (the same floating-point operations, fewer
  instructions), for the driver's translation unit (:func:`stages_header`);
- ``tvdcm_config.h``: steps, capacity (the most samples of a plan), MPC window, block size, work sizes;
- the templates of ``c_planner/``: ``tvdcm_planner.h``, ``.c`` (API and driver: loops, pointers and
  memory only), ``main.c``
  (example, ``--bench``), ``Makefile``, ``CMakeLists.txt``, ``README.md``.
"""

from __future__ import annotations

import re
import shutil
from importlib import resources
from pathlib import Path

import casadi as ca

from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import CodegenError, ConfigError
from tvdcm_ocp.planning.pipeline_casadi import C_BLOCK, c_stages
from tvdcm_ocp.planning.references_casadi import N_ROWS, n_segments

TEMPLATES = ("tvdcm_planner.h", "tvdcm_planner.c", "main.c", "Makefile", "CMakeLists.txt", "README.md")
VERSIONED = ("CMakeLists.txt",)  # @TVDCM_VERSION@: the package version of the exporting tvdcm_ocp
_UNUSED = re.compile(r"^(static int casadi_f\d+\(const casadi_real\*\* arg, casadi_real\*\* res, "
                     r"casadi_int\* iw, casadi_real\* w, int mem\) \{)$", re.M)
_UNUSED_MEM = re.compile(r"^(CASADI_SYMBOL_EXPORT void \w+_release\(int mem\) \{)$", re.M)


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


def patch_generated(source: str) -> str:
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


_DEFINITION = re.compile(r"^(?!static |#|/)([A-Za-z_][\w \*]*\b\w+\([^;{]*\)\s*\{)", re.M)


def stages_header(source: str) -> str:
    """The generated stages as a header of static inline functions (patched, :func:`patch_generated`):
    included by ``tvdcm_planner.c`` alone, they join its translation unit, so the compiler inlines
    them into the driver's loops, and the library exports none of their symbols."""
    source = patch_generated(source).replace("CASADI_SYMBOL_EXPORT ", "")
    source = _DEFINITION.sub(r"static inline \1", source)
    return ("/* tvdcm_stages.h - the planner's CasADi Functions generated to C (tvdcm_ocp.planning.pipeline_casadi."
            "c_stages);\n * static inline: include from tvdcm_planner.c only. */\n"
            "#ifndef TVDCM_STAGES_H\n#define TVDCM_STAGES_H\n" + source + "\n#endif /* TVDCM_STAGES_H */\n")


def _config_header(n_steps: int, capacity: int, mpc_horizon: int, size: dict) -> str:
    blocks = ("reverse", "forward") + (("mpc_backward", "mpc_forward") if mpc_horizon else ())
    return "\n".join([
        "/* tvdcm_config.h - sizes of this exported planner (generated by `tvdcm export-c`). */",
        "#ifndef TVDCM_CONFIG_H", "#define TVDCM_CONFIG_H",
        f"#define TVDCM_N_STEPS {int(n_steps)}", f"#define TVDCM_CAPACITY {int(capacity)}",
        f"#define TVDCM_MPC_HORIZON {int(mpc_horizon)}", f"#define TVDCM_GRAVITY {GRAVITY!r}",
        f"#define TVDCM_N_SEGMENTS {n_segments(int(n_steps))}", f"#define TVDCM_SEGMENT_ROWS {N_ROWS}",
        f"#define TVDCM_BLOCK {C_BLOCK}",
        *(f"#define TVDCM_{stage.upper()}_BLOCK tvdcm_{stage}_b{C_BLOCK}" for stage in blocks),
        *(f"#define TVDCM_STAGES_{what.upper()} {value}" for what, value in size.items()),
        "#endif", ""])


def write_c_planner(out_dir: Path, n_steps: int, n: int, mpc_horizon: int = 100,
                    descent: float = 0.0) -> tuple[int, list[str]]:
    """Write the C planner for ``n_steps`` footsteps, plans of up to ``n`` samples (its capacity)
    and an MPC window of ``mpc_horizon`` samples into ``out_dir`` (created; existing files are
    replaced); ``descent``: the CoM height's early descent onto lower footholds, built into the
    segment table (0: none).

    Returns the generated stages' source size [bytes] and the names of the files written."""
    if int(n_steps) != n_steps or n_steps < 0:
        raise ConfigError("steps", f"must be a non-negative integer, got {n_steps}")
    if int(n) != n or n < 3:
        raise ConfigError("samples", f"must be an integer >= 3, got {n}")
    if int(mpc_horizon) != mpc_horizon or not 0 <= mpc_horizon <= n - 1:
        raise ConfigError("mpc_horizon", f"must be an integer in [0, {n - 1}], got {mpc_horizon}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stages = c_stages(int(n_steps), int(mpc_horizon), C_BLOCK, float(descent))
    gen = ca.CodeGenerator("tvdcm_stages.c", {"with_header": False, "casadi_real": "double"})
    for function in stages.values():
        gen.add(function)
    try:
        source = gen.dump()
    except RuntimeError as exc:
        raise CodegenError(f"CasADi could not generate the planner: {exc}") from None
    header = stages_header(source)
    (out_dir / "tvdcm_stages.h").write_text(header)
    size = {what: max(getattr(f, what)() for f in stages.values()) for what in ("sz_arg", "sz_res", "sz_iw", "sz_w")}
    (out_dir / "tvdcm_config.h").write_text(_config_header(n_steps, n, mpc_horizon, size))
    templates = resources.files("tvdcm_ocp.compiled") / "c_planner"
    for name in TEMPLATES:
        if name in VERSIONED:
            text = (templates / name).read_text().replace("@TVDCM_VERSION@", _version())
            (out_dir / name).write_text(text)
            continue
        with resources.as_file(templates / name) as src:
            shutil.copyfile(src, out_dir / name)
    return len(header.encode()), ["tvdcm_stages.h", "tvdcm_config.h", *TEMPLATES]


def _version() -> str:
    """tvdcm_ocp's version (major.minor.patch), 0.0.0 where the package metadata is missing."""
    from importlib import metadata

    try:
        match = re.match(r"\d+(\.\d+){0,2}", metadata.version("tvdcm_ocp"))
    except metadata.PackageNotFoundError:
        match = None
    return match.group(0) if match else "0.0.0"
