"""The figure of the ``ccc`` experiment: CoM, planned and reference ZMP per method and axis, and the
computation time per tick (the layout of CCC's plotTestZmpBasedMethodResults.py, drawn from our columns)."""

from __future__ import annotations

import numpy as np


def ccc_figure(results: dict[str, np.ndarray], names: dict[str, str]):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = list(results)
    fig, axes = plt.subplots(len(methods) + 1, 2, figsize=(12, 2.6 * (len(methods) + 1)), squeeze=False)
    for i, m in enumerate(methods):
        r = results[m]
        for a, axis in enumerate("xy"):
            ax = axes[i, a]
            ax.plot(r[:, 0], r[:, 3 + a], color="red", label="planned ZMP")
            ax.plot(r[:, 0], r[:, 5 + a], color="blue", linestyle="dashed", label="ref ZMP")
            ax.plot(r[:, 0], r[:, 1 + a], color="green", label="CoM")
            ax.set_title(f"{m} ({names[m]}) - {axis.upper()}")
            ax.set_xlabel("time [s]")
            ax.set_ylabel("pos [m]")
            ax.grid(True)
    axes[0, 0].legend(loc="lower right")
    ax = axes[-1, 0]
    ax.bar(np.arange(len(methods)), [np.median(results[m][:, 9]) for m in methods],
           yerr=[np.std(results[m][:, 9]) for m in methods], tick_label=methods, capsize=5, log=True)
    ax.set_ylabel("computation time per tick [ms] (median, std)")
    ax.grid(axis="y")
    axes[-1, 1].axis("off")
    fig.tight_layout()
    return fig
