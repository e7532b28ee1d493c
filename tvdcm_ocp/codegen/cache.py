"""On-disk cache of compiled kernels, keyed by everything that changes the binary."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Mapping

import casadi as ca


def default_cache_dir() -> Path:
    """``$TVDCM_CACHE_DIR``, else ``$XDG_CACHE_HOME/tvdcm_ocp``, else ``~/.cache/tvdcm_ocp``."""
    if os.environ.get("TVDCM_CACHE_DIR"):
        return Path(os.environ["TVDCM_CACHE_DIR"]).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "tvdcm_ocp"


def cache_key(source: str, compiler_id: str, flags: tuple[str, ...]) -> str:
    """SHA-256 (hex, 24 chars) of the C source, the compiler, its flags and the CasADi version.

    The generated source already encodes the Function (its graph, sizes and constants), so
    any change of the kernel changes the key.
    """
    h = hashlib.sha256()
    for part in (source, compiler_id, "\0".join(flags), ca.__version__):
        h.update(part.encode())
        h.update(b"\x00\x01")
    return h.hexdigest()[:24]


def inputs_key(parts: Mapping, compiler_id: str, flags: tuple[str, ...]) -> str:
    """SHA-256 (hex, 24 chars) of what a generated library is made from, known before generating it.

    ``parts``: JSON-serialisable description of the kernel (its sizes, options and the digest of
    the code that generates it, :func:`sources_digest`); with the compiler, its flags and the
    CasADi version. Unlike :func:`cache_key` it needs neither the CasADi graph nor the C source.
    """
    h = hashlib.sha256()
    for part in (json.dumps(parts, sort_keys=True, default=str), compiler_id, "\0".join(flags), ca.__version__):
        h.update(part.encode())
        h.update(b"\x00\x01")
    return h.hexdigest()[:24]


def sources_digest(paths) -> str:
    """SHA-256 (hex) of the named files' bytes (the generator's own source): part of an inputs key."""
    h = hashlib.sha256()
    for path in paths:
        h.update(Path(path).name.encode())
        h.update(b"\x00")
        h.update(Path(path).read_bytes())
        h.update(b"\x00\x01")
    return h.hexdigest()


def file_digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
