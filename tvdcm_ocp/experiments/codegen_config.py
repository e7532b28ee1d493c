"""YAML -> :class:`~tvdcm_ocp.codegen.CodegenOptions` (the ``planner.backend`` keys).

::

    planner:
      backend: compiled          # or vm (CasADi virtual machine); numpy is the lead's default
      codegen:                   # optional, compiled backend only
        compiler: cc             # default $CC, else cc; missing -> VM with one warning
        flags: [-O2, -fPIC, -shared]
        cache_dir: ~/.cache/tvdcm_ocp
"""

from __future__ import annotations

from pathlib import Path

from tvdcm_ocp.codegen import DEFAULT_FLAGS, CodegenOptions
from tvdcm_ocp.errors import CodegenError, ConfigError
from tvdcm_ocp.experiments.schema import Section, excerpt

BACKENDS = ("numpy", "vm", "compiled")


def _probe(options: CodegenOptions, sec: Section, compiler_given: bool) -> None:
    """Compile a one-line kernel with the config's compiler and flags (cached after the first time), so
    that a flag the compiler rejects is a ConfigError now, naming it, not a failure in mid-run."""
    import casadi as ca

    from tvdcm_ocp.codegen import compile_function

    x = ca.SX.sym("x")
    try:
        compile_function(ca.Function("tvdcm_probe", [x], [2 * x]), options)
    except CodegenError as exc:
        lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
        said = next((line for line in lines[1:] if "error" in line.lower()), lines[-1] if lines else "")
        ran = not any(w in str(exc) for w in ("could not run", "cannot run compiler"))
        field = "flags" if (ran and options.flags != DEFAULT_FLAGS) or not compiler_given else "compiler"
        raise ConfigError(f"{sec.path}.{field}", f"the compiler rejects this build: {excerpt(said, 200, quote=False)}") \
            from None


def backend_from_config(planner: Section, default: str = "numpy") -> tuple[str, CodegenOptions]:
    """Reads ``backend`` and ``codegen`` of the ``planner:`` section (the caller calls ``done()``)."""
    backend = planner.string("backend", default, choices=BACKENDS)
    sec = planner.section("codegen")
    if sec.data and backend != "compiled":
        raise ConfigError(f"{planner.path}.codegen", f"only applies to backend: compiled (backend is {backend})")
    compiler = sec.raw("compiler", None)
    if compiler is not None and (not isinstance(compiler, str) or not compiler.strip()):
        raise ConfigError(f"{sec.path}.compiler", f"must be a non-empty string, got {excerpt(compiler)}")
    flags = sec.raw("flags", list(DEFAULT_FLAGS))
    if not isinstance(flags, list) or not all(isinstance(f, str) for f in flags):
        raise ConfigError(f"{sec.path}.flags", f"must be a list of strings, got {excerpt(flags)}")
    cache = sec.raw("cache_dir", None)
    if cache is not None and not isinstance(cache, str):
        raise ConfigError(f"{sec.path}.cache_dir", f"must be a path string, got {excerpt(cache)}")
    for key, value in (("compiler", [compiler or ""]), ("flags", flags), ("cache_dir", [cache or ""])):
        if any("\0" in v for v in value):
            raise ConfigError(f"{sec.path}.{key}", "must not contain a NUL character")
    sec.done()
    mode = "compiled" if backend == "compiled" else "vm"
    options = CodegenOptions(mode=mode, compiler=compiler, flags=tuple(flags), cache_dir=Path(cache) if cache else None)
    if mode == "compiled" and (compiler is not None or tuple(flags) != DEFAULT_FLAGS):
        _probe(options, sec, compiler is not None)
    return backend, options
