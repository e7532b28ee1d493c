"""How CasADi Functions are evaluated: compiled C or CasADi's virtual machine."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

MODES = ("compiled", "vm")

DEFAULT_FLAGS: tuple[str, ...] = ("-O2", "-fPIC", "-shared")
# Faster on the build machine, but the binary may not run on another CPU: opt-in only.
NATIVE_FLAGS: tuple[str, ...] = ("-O3", "-march=native", "-fPIC", "-shared")


@dataclass(frozen=True)
class CodegenOptions:
    """Backend selection for every kernel (YAML: ``planner.backend``, the mode only).

    The compiler, its flags and the cache folder are the program's choice (the caller's code, the
    environment, the command line), never a config file's: they decide what runs and what is loaded.

    Attributes:
        mode: ``"compiled"`` (generate C, compile, load with ``casadi.external``) or
            ``"vm"`` (CasADi's virtual machine, no compiler needed).
        compiler: C compiler executable (name on PATH or absolute path). ``None`` means
            ``$TVDCM_CC``, else ``$CC``, else ``cc``.
        flags: compiler flags; must produce a shared library.
        cache_dir: where compiled libraries live (created 0700, checked before every load:
            :mod:`~tvdcm_ocp.codegen.trust`). ``None`` means ``$TVDCM_CACHE_DIR`` (the CLI's
            ``--cache-dir``), else ``$XDG_CACHE_HOME/tvdcm_ocp``, else ``~/.cache/tvdcm_ocp``.
        link_flags: libraries after the source file, e.g. :func:`bundled_solver_flags`
            for Functions that call a QP solver CasADi ships (osqp, daqp).
    """

    mode: str = "compiled"
    compiler: str | None = None
    flags: tuple[str, ...] = DEFAULT_FLAGS
    cache_dir: Path | None = None
    link_flags: tuple[str, ...] = ()

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"codegen mode must be one of {MODES}, got {self.mode!r}")
        if isinstance(self.flags, str) or not all(isinstance(f, str) for f in self.flags):
            raise ValueError(f"codegen flags must be a sequence of strings, got {self.flags!r}")
        object.__setattr__(self, "flags", tuple(self.flags))
        if isinstance(self.link_flags, str) or not all(isinstance(f, str) for f in self.link_flags):
            raise ValueError(f"codegen link_flags must be a sequence of strings, got {self.link_flags!r}")
        object.__setattr__(self, "link_flags", tuple(self.link_flags))
        if self.compiler is not None and not str(self.compiler).strip():
            raise ValueError("codegen compiler must be a non-empty string or None")
        if self.cache_dir is not None:
            object.__setattr__(self, "cache_dir", Path(self.cache_dir).expanduser())


def bundled_solver_flags(*libraries: str) -> tuple[str, ...]:
    """Include and link flags for solver libraries shipped inside the casadi package.

    CasADi generates C for its osqp and daqp interfaces that includes ``<osqp/osqp.h>`` /
    ``<daqp/api.h>`` and calls the solver library; both ship with the casadi wheel. Returns
    ``-I<casadi>/include -L<casadi> -Wl,-rpath,<casadi> -l<lib>...`` (use as ``link_flags``,
    the include flag also works there as gcc/clang accept it anywhere).
    """
    import casadi

    root = Path(casadi.__file__).parent
    return (f"-I{root / 'include'}", f"-L{root}", f"-Wl,-rpath,{root}", *(f"-l{lib}" for lib in libraries))
