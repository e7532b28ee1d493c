"""Dense time traces thinned to what a figure can show: per pixel column, the first, last, lowest
and highest sample (the M4 scheme of Jugel et al., VLDB 2014).

A walk logs every control tick (500 per simulated second): a 20 s walk puts 10 000 points in each
of Fig. 7's traces, ten or more per pixel column of an 880-pixel figure. Drawing them costs time
(Agg's path code, and a legend placed at ``loc="best"`` tests every point against every candidate
box) without changing a pixel: a line through the first, lowest, highest and last sample of each
column covers the same pixels of that column as the line through all of them, and joins the
neighbouring columns at the same samples. The global extremes are kept; so is every sample where a
trace turns non-finite or back (matplotlib breaks the line there).
"""

from __future__ import annotations

import numpy as np


def decimated_indices(t: np.ndarray, y: np.ndarray, columns: int) -> np.ndarray:
    """Sorted indices of the samples of ``y`` (n,) at times ``t`` (n,) [s, increasing] to draw in
    ``columns`` pixel columns spanning [t[0], t[-1]]: per column its first, last, lowest and highest
    finite sample, and the samples on each side of a change between finite and non-finite. A trace of
    at most 4 ``columns`` samples is kept whole."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    if t.ndim != 1 or y.shape != t.shape:
        raise ValueError(f"t and y must be 1-D arrays of one length; got {t.shape} and {y.shape}")
    if columns < 1:
        raise ValueError(f"columns must be at least 1, got {columns}")
    n = t.size
    if n <= 4 * columns:
        return np.arange(n)
    span = t[-1] - t[0]
    if not span > 0:
        raise ValueError("t must increase from its first to its last sample")
    column = np.minimum(((t - t[0]) * (columns / span)).astype(np.intp), columns - 1)
    starts = np.flatnonzero(np.r_[True, column[1:] != column[:-1]])  # first sample of each non-empty column
    ends = np.r_[starts[1:] - 1, n - 1]
    finite = np.isfinite(y)
    keep = [starts, ends]
    for sign in (1.0, -1.0):  # the lowest, then the highest sample of each column
        v = np.where(finite, sign * y, np.inf)
        low = np.minimum.reduceat(v, starts)
        counts = np.diff(np.r_[starts, n])
        hit = np.flatnonzero((v == np.repeat(low, counts)) & finite)
        _, first = np.unique(np.searchsorted(starts, hit, side="right"), return_index=True)
        keep.append(hit[first])
    change = np.flatnonzero(finite[1:] != finite[:-1])
    keep += [change, change + 1]
    return np.unique(np.concatenate(keep))


def decimated(t: np.ndarray, y: np.ndarray, columns: int) -> tuple[np.ndarray, np.ndarray]:
    """(t, y) at :func:`decimated_indices`: what to pass to ``ax.plot``."""
    i = decimated_indices(t, y, columns)
    return np.asarray(t)[i], np.asarray(y)[i]
