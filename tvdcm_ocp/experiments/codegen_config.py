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
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section

BACKENDS = ("numpy", "vm", "compiled")


def backend_from_config(planner: Section, default: str = "numpy") -> tuple[str, CodegenOptions]:
    """Reads ``backend`` and ``codegen`` of the ``planner:`` section (the caller calls ``done()``)."""
    backend = planner.string("backend", default, choices=BACKENDS)
    sec = planner.section("codegen")
    if sec.data and backend != "compiled":
        raise ConfigError(f"{planner.path}.codegen", f"only applies to backend: compiled (backend is {backend})")
    compiler = sec.raw("compiler", None)
    if compiler is not None and (not isinstance(compiler, str) or not compiler.strip()):
        raise ConfigError(f"{sec.path}.compiler", f"must be a non-empty string, got {compiler!r}")
    flags = sec.raw("flags", list(DEFAULT_FLAGS))
    if not isinstance(flags, list) or not all(isinstance(f, str) for f in flags):
        raise ConfigError(f"{sec.path}.flags", f"must be a list of strings, got {flags!r}")
    cache = sec.raw("cache_dir", None)
    if cache is not None and not isinstance(cache, str):
        raise ConfigError(f"{sec.path}.cache_dir", f"must be a path string, got {cache!r}")
    sec.done()
    mode = "compiled" if backend == "compiled" else "vm"
    return backend, CodegenOptions(mode=mode, compiler=compiler, flags=tuple(flags),
                                   cache_dir=Path(cache) if cache else None)
