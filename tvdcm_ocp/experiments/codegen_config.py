"""YAML -> :class:`~tvdcm_ocp.codegen.CodegenOptions` (the ``planner.backend`` key).

::

    planner:
      backend: compiled          # or vm (CasADi virtual machine); numpy is the lead's default

A config file is data: it chooses neither the compiler, nor its flags, nor where libraries are
written and loaded from (each would let a downloaded config run a command). The compiler is
``$TVDCM_CC`` (else ``$CC``, else ``cc``); the cache folder ``--cache-dir`` or ``$TVDCM_CACHE_DIR``.
A ``planner.codegen`` section naming them is refused with one line that says so.
"""

from __future__ import annotations

from tvdcm_ocp.codegen import CodegenOptions
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section

BACKENDS = ("numpy", "vm", "compiled")
# what each removed key is set with now
_ELSEWHERE = {"compiler": "set the environment variable TVDCM_CC instead",
              "flags": "the compiler flags are the program's own (DEFAULT_FLAGS); set TVDCM_CC to wrap the compiler",
              "cache_dir": "use --cache-dir or TVDCM_CACHE_DIR instead"}


def backend_from_config(planner: Section, default: str = "numpy") -> tuple[str, CodegenOptions]:
    """Reads ``backend`` of the ``planner:`` section and refuses a ``codegen`` section (the caller calls
    ``done()``). Never runs a compiler: nothing in the config can make it run another one."""
    backend = planner.string("backend", default, choices=BACKENDS)
    if planner.has("codegen"):
        sec = planner.section("codegen")
        for key in _ELSEWHERE:
            if key in sec.data:
                raise ConfigError(f"{sec.path}.{key}", f"a config file cannot choose what the program runs or "
                                                       f"loads; remove it and {_ELSEWHERE[key]}")
        if sec.data:
            sec.done()  # an unknown key, named
        raise ConfigError(sec.path, "a config file cannot choose the compiler or the cache folder; remove this "
                                    "section (TVDCM_CC and --cache-dir set them)")
    return backend, CodegenOptions(mode="compiled" if backend == "compiled" else "vm")
