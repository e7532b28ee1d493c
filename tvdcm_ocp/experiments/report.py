"""What a run writes as its numbers: ``metrics.json`` repeats from run to run, wall times go apart.

A run on a fresh checkout leaves the committed ``metrics.json`` byte for byte unchanged unless a
result really changed. Two things would move it otherwise:

- wall-clock times (solver times, control ticks, real-time factors) differ on every run and with
  the load of the machine. They go to ``timing.json`` beside it, which is not committed
  (``.gitignore``: ``results/**/timing.json``);
- the last digits of floating-point results move with the order of the sums (multi-threaded BLAS,
  solver internals). :func:`rounded` keeps :data:`SIGNIFICANT` significant digits, and writes a
  quantity below :data:`NOISE_FLOOR` (a residual or a difference at the level of double rounding)
  as the power of ten above it: an upper bound that reads ``1e-15`` on every run.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from tvdcm_ocp.experiments.io import write_json

SIGNIFICANT = 4  # digits of a reported float: measured to repeat on the shipped configs
NOISE_FLOOR = 1e-12  # |x| below this is reported as the power of ten above it


def round_float(x: float, digits: int = SIGNIFICANT) -> float:
    """x to ``digits`` significant digits; |x| < NOISE_FLOOR as +-10**ceil(log10|x|); 0, NaN, inf unchanged."""
    if x == 0 or not math.isfinite(x):
        return x
    if abs(x) < NOISE_FLOOR:
        return math.copysign(10.0 ** math.ceil(math.log10(abs(x))), x)
    return float(f"{x:.{digits - 1}e}")


def rounded(data: Any, digits: int = SIGNIFICANT) -> Any:
    """``data`` (dicts, lists, numbers, numpy values) with every float rounded by :func:`round_float`."""
    if isinstance(data, dict):
        return {k: rounded(v, digits) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [rounded(v, digits) for v in data]
    if isinstance(data, np.ndarray):
        return rounded(data.tolist(), digits)
    if isinstance(data, (bool, np.bool_)):
        return bool(data)
    if isinstance(data, (int, np.integer)):
        return int(data)
    if isinstance(data, (float, np.floating)):
        return round_float(float(data), digits)
    return data


def split_timings(metrics: dict, keys: Iterable[str]) -> tuple[dict, dict]:
    """(metrics without ``keys``, {key: value} of the ones present): the wall times taken out."""
    keys = set(keys)
    return ({k: v for k, v in metrics.items() if k not in keys}, {k: v for k, v in metrics.items() if k in keys})


def write_report(out_dir: Path, metrics: dict, timing: dict | None = None) -> dict:
    """Write ``metrics.json`` (rounded) and, if any, ``timing.json`` (as measured) into out_dir.
    Returns the rounded metrics."""
    out_dir = Path(out_dir)
    stable = rounded(metrics)
    write_json(out_dir / "metrics.json", stable)
    if timing:
        write_json(out_dir / "timing.json", timing)
    return stable
