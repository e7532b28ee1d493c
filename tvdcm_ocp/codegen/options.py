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
    """Backend selection for every kernel (YAML: ``planner.backend``).

    Attributes:
        mode: ``"compiled"`` (generate C, compile, load with ``casadi.external``) or
            ``"vm"`` (CasADi's virtual machine, no compiler needed).
        compiler: C compiler executable (name on PATH or absolute path). ``None`` means
            ``$CC`` if set, else ``cc``.
        flags: compiler flags; must produce a shared library.
        cache_dir: where compiled libraries live. ``None`` means ``$TVDCM_CACHE_DIR``,
            else ``$XDG_CACHE_HOME/tvdcm_ocp``, else ``~/.cache/tvdcm_ocp``.
    """

    mode: str = "compiled"
    compiler: str | None = None
    flags: tuple[str, ...] = DEFAULT_FLAGS
    cache_dir: Path | None = None

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"codegen mode must be one of {MODES}, got {self.mode!r}")
        if isinstance(self.flags, str) or not all(isinstance(f, str) for f in self.flags):
            raise ValueError(f"codegen flags must be a sequence of strings, got {self.flags!r}")
        object.__setattr__(self, "flags", tuple(self.flags))
        if self.compiler is not None and not str(self.compiler).strip():
            raise ValueError("codegen compiler must be a non-empty string or None")
        if self.cache_dir is not None:
            object.__setattr__(self, "cache_dir", Path(self.cache_dir).expanduser())
