"""Figures of the balance experiments (matplotlib, Agg)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tvdcm_ocp.experiments.plan_plots import COLORS  # noqa: E402


def balance_figure(log: dict, metrics: dict, title: str):
    """CoM/DCM/VRP per axis, vertical sole forces (commanded vs MuJoCo), CoM and DCM height,
    torques and the height of each sole (a lifted swing foot). Only simulated quantities: the
    figure repeats from run to run (wall times are in timing.json, not here)."""
    t = log["t"]
    fs = 10  # legend font size
    fig, ax = plt.subplots(3, 2, figsize=(12, 9.5), sharex=True)
    for j, name in enumerate(("x", "y")):
        a = ax[0, j]
        a.plot(t, log["dcm_ref"][:, j], "k--", lw=1, label="DCM reference")
        a.plot(t, log["dcm"][:, j], COLORS["DCM"], lw=1.2, label="DCM")
        a.plot(t, log["com"][:, j], COLORS["CoM"], lw=1.2, label="CoM")
        a.plot(t, log["vrp_cmd"][:, j], COLORS["VRP"], lw=0.8, alpha=0.8, label="VRP, commanded")
        a.set_ylabel(f"{name} [m]")
        a.legend(fontsize=fs, loc="best")
    a = ax[1, 0]
    for i, (side, c) in enumerate((("left", "C0"), ("right", "C3"))):
        a.plot(t, log["force_cmd"][:, i, 2], c + "--", lw=1, label=f"{side}, commanded")
        a.plot(t, log["force_meas"][:, i, 2], c, lw=1, alpha=0.8, label=f"{side}, MuJoCo")
    a.set_ylabel("vertical sole force [N]")
    a.set_ylim(0.0, 1.3 * np.nanmax(log["force_cmd"][:, :, 2]))  # from 0, room for the legend above
    a.legend(fontsize=fs, loc="upper center", ncol=2)
    a = ax[1, 1]
    a.plot(t, log["com"][:, 2], COLORS["CoM"], label="CoM z")
    a.plot(t, log["dcm"][:, 2], COLORS["DCM"], lw=0.8, label="DCM z")
    a.set_ylabel("height [m]")
    a.legend(fontsize=fs, loc="best")
    a = ax[2, 0]
    a.plot(t, np.abs(log["tau"][:, :12]).max(axis=1), label="max |tau|, legs")
    a.plot(t, np.abs(log["tau"][:, 12:]).max(axis=1), label="max |tau|, upper body")
    a.set_ylabel("torque [N m]")
    a.set_xlabel("time [s]")
    a.legend(fontsize=fs, loc="best")
    a = ax[2, 1]
    feet = log["foot_pos"][:, :, 2]
    for i, (side, c) in enumerate((("left", "C0"), ("right", "C3"))):
        a.plot(t, 1e3 * (feet[:, i] - feet[0, i]), c, lw=1.2, label=f"{side} sole")
    fb = log["fallback"] > 0
    if np.any(fb):
        a.plot(t[fb], np.zeros(fb.sum()), "rx", label="QP fallback")
    a.set_ylabel("sole height above its start [mm]")
    a.set_xlabel("time [s]")
    a.legend(fontsize=fs, loc="best")
    state = "survived" if metrics["survived"] else \
        f"{metrics.get('outcome', 'failed').replace('_', ' ')} at {metrics.get('outcome_time', 0.0):.2f} s"
    err = metrics.get("dcm_error_max_m")
    rms = metrics.get("dcm_error_rms_m")
    numbers = f"; DCM error max {err * 1e3:.2f} mm, RMS {rms * 1e3:.2f} mm" if err is not None and rms is not None else ""
    fig.suptitle(f"{title}: {state}{numbers} (t = 0: after settling on the ground)", fontsize=11)
    fig.tight_layout()
    return fig


def frames_figure(frames: list, title: str):
    """A strip of offscreen frames [(t, image)], each 6.4 x 4.8 in."""
    fig, ax = plt.subplots(1, len(frames), figsize=(6.4 * len(frames), 5.0))
    ax = np.atleast_1d(ax)
    for a, (t, img) in zip(ax, frames):
        a.imshow(img)
        a.set_title(f"t = {t:.2f} s", fontsize=12)
        a.axis("off")
    fig.suptitle(title, fontsize=13)
    fig.tight_layout()
    return fig
