"""Atomic writers for everything an experiment puts under ``results/``.

Each writer fills a temporary file in the target directory and renames it, so an
interrupted run leaves either the previous file or the new one, never half a file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from tvdcm_ocp._atomic import atomic_write as _atomic


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if np.isfinite(v) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def write_json(path: Path, data: Any) -> Path:
    """Write data as indented JSON; numpy values become plain numbers, non-finite become null."""
    return _atomic(path, lambda p: p.write_text(json.dumps(_jsonable(data), indent=2) + "\n"), ".json")


def write_text(path: Path, text: str) -> Path:
    return _atomic(path, lambda p: p.write_text(text), ".txt")


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> Path:
    return _atomic(path, lambda p: np.savez_compressed(p, **arrays), ".npz")


def save_figure(fig, path: Path, dpi: int = 110) -> Path:
    """Save a matplotlib figure atomically (format from the suffix) and close it."""
    import matplotlib.pyplot as plt

    fmt = Path(path).suffix.lstrip(".") or "png"
    out = _atomic(path, lambda p: fig.savefig(p, dpi=dpi, format=fmt, bbox_inches="tight"), "." + fmt)
    plt.close(fig)
    return out
