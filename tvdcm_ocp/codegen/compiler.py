"""Locate the system C compiler and build shared libraries with it.

The compiler comes from the environment (``$TVDCM_CC``, else ``$CC``, else ``cc`` on ``PATH``) or
from the calling program, never from a config file: a config that chose it would choose what runs.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from functools import lru_cache
from pathlib import Path
from typing import Sequence

from tvdcm_ocp.errors import CodegenError


def resolve_compiler(compiler: str | None) -> str | None:
    """Absolute path of the compiler, or None if it does not exist.

    ``None`` selects :func:`compiler_name`.
    """
    name = compiler or compiler_name()
    if os.sep in name:
        path = Path(name).expanduser()
        return str(path.resolve()) if path.is_file() and os.access(path, os.X_OK) else None
    return shutil.which(name)


def compiler_name() -> str:
    """``$TVDCM_CC``, else ``$CC``, else ``cc``: the compiler when the program names none."""
    return os.environ.get("TVDCM_CC") or os.environ.get("CC") or "cc"


@lru_cache(maxsize=None)
def compiler_identity(path: str) -> str:
    """First line of ``<compiler> --version``: part of the cache key, so an upgrade rebuilds."""
    try:
        out = subprocess.run([path, "--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise CodegenError(f"cannot run compiler {path}: {exc}") from None
    first = (out.stdout or out.stderr).strip().splitlines()
    return f"{path}: {first[0] if first else 'unknown'}"


def compile_shared(compiler: str, flags: tuple[str, ...], source: Path | Sequence[Path], target: Path,
                   link_flags: tuple[str, ...] = ()) -> None:
    """Compile ``source`` (one C file or several) into the shared library ``target`` (written atomically).

    Raises:
        CodegenError: the compiler failed; the message carries the end of its output.
    """
    sources = [source] if isinstance(source, (str, Path)) else list(source)
    source = Path(sources[0])
    tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    cmd = [compiler, *flags, *map(str, sources), "-o", str(tmp), *link_flags, "-lm"]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise CodegenError(f"compiler {compiler} could not run: {exc}") from None
    if out.returncode != 0 or not tmp.is_file():
        tmp.unlink(missing_ok=True)
        tail = "\n".join((out.stderr or out.stdout).strip().splitlines()[-15:])
        raise CodegenError(f"compiling {source.name} failed ({' '.join(cmd)}):\n{tail}")
    os.chmod(tmp, 0o755)  # whatever the umask: a library the cache loads is writable by its owner only
    os.replace(tmp, target)
