"""Figures of the balance experiments (matplotlib, Agg)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def balance_figure(log: dict, metrics: dict, title: str):
    """CoM/DCM/VRP per axis, vertical foot forces (commanded vs MuJoCo), torques, QP time."""
    t = log["t"]
    fig, ax = plt.subplots(3, 2, figsize=(11, 8.5), sharex=True)
    for j, name in enumerate(("x", "y")):
        a = ax[0, j]
        a.plot(t, log["dcm_ref"][:, j], "k--", lw=1, label="DCM reference")
        a.plot(t, log["dcm"][:, j], "C0", lw=1.2, label="DCM")
        a.plot(t, log["com"][:, j], "C1", lw=1.2, label="CoM")
        a.plot(t, log["vrp_cmd"][:, j], "C2", lw=0.8, alpha=0.7, label="commanded VRP")
        a.set_ylabel(f"{name} [m]")
        a.legend(fontsize=7, loc="best")
    a = ax[1, 0]
    for i, (side, c) in enumerate((("left", "C0"), ("right", "C3"))):
        a.plot(t, log["force_cmd"][:, i, 2], c + "--", lw=1, label=f"{side} commanded")
        a.plot(t, log["force_meas"][:, i, 2], c, lw=1, alpha=0.8, label=f"{side} MuJoCo")
    a.set_ylabel("vertical sole force [N]")
    a.legend(fontsize=7)
    a = ax[1, 1]
    a.plot(t, log["com"][:, 2], "C1", label="CoM z")
    a.plot(t, log["dcm"][:, 2], "C0", lw=0.8, label="DCM z")
    a.set_ylabel("height [m]")
    a.legend(fontsize=7)
    a = ax[2, 0]
    a.plot(t, np.abs(log["tau"][:, :12]).max(axis=1), label="max |tau| legs")
    a.plot(t, np.abs(log["tau"][:, 12:]).max(axis=1), label="max |tau| upper body")
    a.set_ylabel("torque [N m]")
    a.set_xlabel("t [s]")
    a.legend(fontsize=7)
    a = ax[2, 1]
    a.plot(t, log["time_terms"] * 1e3, lw=0.6, label="Pinocchio terms")
    a.plot(t, log["time_build"] * 1e3, lw=0.6, label="QP assembly")
    a.plot(t, log["time_qp"] * 1e3, lw=0.6, label="QP solve")
    fb = log["fallback"] > 0
    if np.any(fb):
        a.plot(t[fb], np.zeros(fb.sum()), "rx", label="fallback")
    a.set_ylabel("time [ms]")
    a.set_xlabel("t [s]")
    a.legend(fontsize=7)
    state = "survived" if metrics["survived"] else f"fell at {metrics['fall_time']:.2f} s"
    fig.suptitle(f"{title}: {state}; DCM error max {metrics['dcm_error_max_m'] * 1e3:.1f} mm; "
                 f"RTF {metrics['real_time_factor']:.2f}", fontsize=10)
    fig.tight_layout()
    return fig


def frames_figure(frames: list, title: str):
    """A strip of offscreen frames [(t, image)]."""
    fig, ax = plt.subplots(1, len(frames), figsize=(3.2 * len(frames), 2.6))
    ax = np.atleast_1d(ax)
    for a, (t, img) in zip(ax, frames):
        a.imshow(img)
        a.set_title(f"t = {t:.2f} s", fontsize=8)
        a.axis("off")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def sweep_figure(summary: dict):
    """DCM excursion per push case, survived (green) or fell (red)."""
    names = list(summary)
    vals = [summary[n]["dcm_error_max_m"] * 1e3 for n in names]
    colors = ["C2" if summary[n]["survived"] else "C3" for n in names]
    fig, ax = plt.subplots(figsize=(1.0 + 0.8 * len(names), 3.2))
    ax.bar(range(len(names)), vals, color=colors)
    for i, n in enumerate(names):
        if not summary[n]["survived"]:
            ax.text(i, vals[i], f"fell\n{summary[n]['fall_time']:.1f} s", ha="center", va="bottom", fontsize=7)
    ax.set_yscale("log")
    ax.set_xticks(range(len(names)), names, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("max DCM error [mm]")
    ax.set_title("pushes in double support (green: survived, red: fell)", fontsize=9)
    fig.tight_layout()
    return fig
