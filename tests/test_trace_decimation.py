"""A decimated trace keeps what a figure shows: per pixel column its first, last, lowest and highest
sample, so every extremum a column can show, the global ones, and the gaps of non-finite samples;
drawn, it covers the same pixels as the full trace."""

from __future__ import annotations

import io

import numpy as np
import pytest

from tvdcm_ocp.experiments.trace_decimation import decimated, decimated_indices


def _columns_truth(t, y, columns):
    """Per column, by a plain loop: the indices of its first, last, lowest and highest finite sample."""
    edges = t[0] + (t[-1] - t[0]) * np.arange(columns + 1) / columns
    out = []
    for c in range(columns):
        inside = np.flatnonzero((t >= edges[c]) & ((t < edges[c + 1]) if c < columns - 1 else (t <= edges[-1])))
        if inside.size == 0:
            continue
        out.append((c, inside[0], inside[-1], inside[np.argmin(y[inside])], inside[np.argmax(y[inside])]))
    return out


def test_every_pixel_column_keeps_its_first_last_lowest_and_highest_sample():
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.5e-3, 1.5e-3, 12_000))  # uneven ticks
    y = np.cumsum(rng.normal(size=t.size))
    kept = set(decimated_indices(t, y, 150).tolist())
    truth = _columns_truth(t, y, 150)
    assert len(truth) == 150
    for _, first, last, low, high in truth:
        assert {first, last} <= kept
        assert y[low] in y[sorted(kept & set(range(first, last + 1)))]  # the column's minimum value
        assert y[high] in y[sorted(kept & set(range(first, last + 1)))]
    assert len(kept) <= 4 * 150


def test_the_global_maximum_and_minimum_survive_even_as_single_spikes():
    t = np.linspace(0.0, 20.0, 10_001)
    y = 0.01 * np.sin(t)
    y[4321], y[8765] = 3.0, -2.0  # one-tick spikes
    td, yd = decimated(t, y, 100)
    assert yd.max() == 3.0 and yd.min() == -2.0
    assert td[np.argmax(yd)] == t[4321] and td[np.argmin(yd)] == t[8765]
    assert td[0] == t[0] and td[-1] == t[-1]


def test_every_local_extremum_more_than_a_column_apart_is_kept():
    t = np.linspace(0.0, 10.0, 20_000)
    y = np.sin(2 * np.pi * 1.3 * t) * (1 + 0.1 * t)  # 26 extrema, columns of 0.05 s: ~8 columns apart
    i = np.arange(1, t.size - 1)
    extrema = i[((y[i] > y[i - 1]) & (y[i] > y[i + 1])) | ((y[i] < y[i - 1]) & (y[i] < y[i + 1]))]
    assert extrema.size == 26
    assert set(extrema.tolist()) <= set(decimated_indices(t, y, 200).tolist())


def test_a_trace_with_at_most_four_samples_a_column_is_kept_whole():
    t = np.linspace(0.0, 1.0, 400)
    np.testing.assert_array_equal(decimated_indices(t, np.cos(t), 100), np.arange(400))


def test_a_gap_of_non_finite_samples_stays_a_gap_with_its_edges():
    t = np.linspace(0.0, 10.0, 5000)
    y = np.sin(t)
    y[2000:2600] = np.nan  # e.g. the traces after a fall
    y[3000] = np.inf
    i = decimated_indices(t, y, 50)
    assert {1999, 2000, 2599, 2600, 2999, 3000, 3001} <= set(i.tolist())
    yd = y[i]
    assert np.isnan(yd[(t[i] > t[2000]) & (t[i] < t[2599])]).all()  # nothing drawn inside the gap
    columns = np.minimum((t * 5).astype(int), 49)
    assert np.isfinite(yd).sum() >= 2 * np.unique(columns[np.isfinite(y)]).size  # a first and a last each


def test_drawn_the_decimated_trace_covers_the_pixels_of_the_full_one():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 19.4, 9710)  # a Fig. 6 walk's ticks
    y = np.cumsum(rng.normal(size=t.size)) * 1e-3 + 0.05 * np.sin(3 * t)

    def pixels(x, v):
        fig = plt.figure(figsize=(4, 2), dpi=100)
        ax = fig.add_axes((0, 0, 1, 1))
        ax.plot(x, v, "k", lw=1.0, antialiased=False)
        ax.set_xlim(t[0], t[-1])
        ax.set_ylim(y.min() - 0.01, y.max() + 0.01)
        ax.axis("off")
        buf = io.BytesIO()
        fig.savefig(buf, format="rgba", dpi=100)
        plt.close(fig)
        return np.frombuffer(buf.getvalue(), np.uint8).reshape(200, 400, 4)[..., 0] < 128

    def grown(p):  # the pixels within one pixel (8-neighbourhood) of p
        q = np.pad(p, 1)
        return np.logical_or.reduce([q[1 + i:201 + i, 1 + j:401 + j] for i in (-1, 0, 1) for j in (-1, 0, 1)])

    full, thin = pixels(t, y), pixels(*decimated(t, y, 400))
    assert abs(int(thin.sum()) - int(full.sum())) <= 0.05 * full.sum()
    assert not (full & ~grown(thin)).any() and not (thin & ~grown(full)).any()  # no pixel more than one off
    assert np.array_equal(full.any(axis=0), thin.any(axis=0))  # every column drawn in both


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="one length"):
        decimated_indices(np.arange(5.0), np.arange(4.0), 1)
    with pytest.raises(ValueError, match="columns"):
        decimated_indices(np.arange(5.0), np.arange(5.0), 0)
    with pytest.raises(ValueError, match="increase"):
        decimated_indices(np.zeros(50), np.arange(50.0), 2)
