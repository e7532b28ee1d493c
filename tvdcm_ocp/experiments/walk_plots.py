"""Figures of a closed-loop walk: the paper's Fig. 7 traces and planned vs landed footholds.

Time traces are drawn through :mod:`~tvdcm_ocp.experiments.trace_decimation` (the first, last, lowest
and highest sample of each pixel column: the same pixels as every tick of the log, a tenth of the
points). Fig. 7 and the push traces have fixed margins (:data:`FIG7_MARGINS`): their contents are
known, and a computed layout would draw the figure once more."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402
from matplotlib.patches import Polygon, Rectangle  # noqa: E402

from tvdcm_ocp.experiments.trace_decimation import decimated  # noqa: E402
from tvdcm_ocp.references.footsteps import FootstepPlan  # noqa: E402
from tvdcm_ocp.references.terrain import Terrain  # noqa: E402

# subplot margins of Fig. 7 [figure fractions]: room for the suptitle, 6-character tick labels
# and the axis labels of both columns
FIG7_MARGINS = {"left": 0.075, "right": 0.985, "bottom": 0.075, "top": 0.925, "wspace": 0.22, "hspace": 0.1}
PUSH_MARGINS = {"left": 0.09, "right": 0.98, "bottom": 0.11, "top": 0.93, "wspace": 0.25, "hspace": 0.1}


def _columns(fig) -> int:
    """Pixel columns of the whole figure at its own dpi: at least those of any of its axes."""
    return max(1, int(np.ceil(fig.get_figwidth() * fig.dpi)))


def _trace(ax, t: np.ndarray, y: np.ndarray, *args, **kwargs):
    """``ax.plot(t, y, ...)`` through the samples that differ in the figure's pixels."""
    return ax.plot(*decimated(t, y, _columns(ax.figure)), *args, **kwargs)


def _shade_double_support(ax, t: np.ndarray, phase: np.ndarray) -> None:
    """Grey bands over the double supports, full height: one collection (what one axvspan per band
    draws, pixel for pixel, without an artist per band)."""
    ds = phase != 1
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ds.astype(int), [0]])))
    bands = [(t[a], t[min(b, len(t) - 1)]) for a, b in zip(edges[::2], edges[1::2])]
    ax.add_collection(PolyCollection([[(a, 0.0), (a, 1.0), (b, 1.0), (b, 0.0)] for a, b in bands], facecolors="0.9",
                                     edgecolors="none", linewidths=0, transform=ax.get_xaxis_transform()), autolim=False)


def fig7_dcm_vrp(log: dict, title: str, fall_time: float | None = None, pushes: tuple[float, ...] = ()):
    """Estimated vs desired DCM and commanded vs planned VRP, x/y/z against time (double support shaded,
    pushes [s] as blue lines, a fall as a red one)."""
    t = log["t"]
    fig, ax = plt.subplots(3, 2, figsize=(11, 7.5), sharex=True)
    for j, axis in enumerate("xyz"):
        for col, (meas, des, lab) in enumerate(((log["dcm"], log["ref_dcm_plan"], "DCM"),
                                                (log["vrp_cmd"], log["ref_vrp"], "VRP"))):
            a = ax[j, col]
            _shade_double_support(a, t, log["ref_phase"])
            _trace(a, t, des[:, j], "k--", lw=1.0, label=f"{lab} desired")
            _trace(a, t, meas[:, j], "C0" if col == 0 else "C2", lw=1.1,
                   label=f"{lab} estimated" if col == 0 else f"{lab} commanded")
            if col == 0:
                _trace(a, t, log["ref_dcm_rk2"][:, j], "C1", lw=0.7, alpha=0.8, label="DCM reverse-time plan")
            for k, p in enumerate(pushes):
                a.axvline(p, color="C9", lw=1.5, label="push" if k == 0 else None)
            if fall_time is not None:
                a.axvline(fall_time, color="r", lw=1, label=f"fall ({fall_time:.2f} s)")
            a.set_ylabel(f"{lab} {axis} [m]")
            if j == 0:
                a.legend(fontsize=7, loc="best")
    if pushes:
        for p in pushes:
            ax[0, 0].annotate("push", (p, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -12),
                              textcoords="offset points", color="C9", fontsize=9, fontweight="bold")
    for a in ax[2]:
        a.set_xlabel("t [s]  (grey: double support)" + (", blue: push" if pushes else ""))
    fig.suptitle(title)
    fig.subplots_adjust(**FIG7_MARGINS)
    return fig


def _draw_boxes_top(ax, terrain: Terrain) -> None:
    for b in terrain.boxes:
        c, s = np.cos(b.yaw), np.sin(b.yaw)
        hx, hy = b.size[0] / 2, b.size[1] / 2
        pts = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]]) @ np.array([[c, s], [-s, c]]) + b.center
        ax.add_patch(Polygon(pts, closed=True, fc=(0.6, 0.55, 0.5, 0.25 + 0.5 * min(1.0, b.height / 0.3)),
                             ec="0.4", lw=0.8))


def _label_step(ax, text: str, corners: np.ndarray, left: bool, color, offset: float = 0.008) -> None:
    """The step's number beside its sole (above a left one, below a right one), clear of the + marks."""
    x = float(corners[:, 0].mean())
    y = float(corners[:, 1].max() + offset) if left else float(corners[:, 1].min() - offset)
    ax.annotate(text, (x, y), fontsize=9, ha="center", va="bottom" if left else "top", color=color,
                fontweight="bold")


def footholds_figure(footsteps: FootstepPlan, terrain: Terrain, landings: list[dict], log: dict, title: str,
                     adjusted: FootstepPlan | None = None):
    """Top view (soles: planned outlines, landed centres; blocks) and side view (x-z: blocks, sole path;
    drawn 3x taller than wide so that clearances are visible; the ticks are true heights). ``adjusted``: the footsteps
    as the step adjustment left them, drawn solid where they moved."""
    fig, (top, side) = plt.subplots(2, 1, figsize=(11, 7.6), gridspec_kw={"height_ratios": [1.0, 0.8]})
    _draw_boxes_top(top, terrain)
    for i, st in enumerate(footsteps.steps):
        c = st.pose.sole_corners(footsteps.sole)[:, :2]
        top.add_patch(Polygon(c, closed=True, fill=False, ec="C0" if st.side.value == "left" else "C3", lw=1,
                              ls="--"))
        _label_step(top, str(i), c, st.side.value == "left", "0.25")
    moved = [] if adjusted is None else [(i, b) for i, (a, b) in enumerate(zip(footsteps.steps, adjusted.steps))
                                         if a.pose != b.pose]
    for n, (i, st) in enumerate(moved):
        c = st.pose.sole_corners(footsteps.sole)[:, :2]
        top.add_patch(Polygon(c, closed=True, fill=False, ec="C0" if st.side.value == "left" else "C3", lw=1.6,
                              label="adjusted soles (solid)" if n == 0 else None))
        _label_step(top, f"{i}'", c, st.side.value == "left", "k", offset=0.035)
    for k, p in enumerate((footsteps.initial_left, footsteps.initial_right)):
        top.add_patch(Polygon(p.sole_corners(footsteps.sole)[:, :2], closed=True, fill=False, ec="0.3", lw=1,
                              label="standing soles" if k == 0 else None))
    top.plot([], [], "C0--", lw=1, label="planned soles (numbered)")
    if landings:
        landed = np.array([d["landed"] for d in landings])
        top.plot(landed[:, 0], landed[:, 1], "k+", ms=7, label="landed (measured)")
    for i, (lab, col) in enumerate((("left sole path", "C0"), ("right sole path", "C3"))):
        top.plot(log["foot_pos"][:, i, 0], log["foot_pos"][:, i, 1], col, lw=0.6, alpha=0.7, label=lab)
    top.plot(log["com"][:, 0], log["com"][:, 1], "C1", lw=1, label="CoM")
    top.set_aspect("equal")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    # below the axes: inside, it hides the standing soles at the start
    top.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=6, frameon=False)
    top.set_title("planned soles (dashed; left blue, right red) and landed sole centres (+)")
    top.autoscale_view()
    for b in terrain.boxes:  # side view of axis-aligned extents
        c, s = abs(np.cos(b.yaw)), abs(np.sin(b.yaw))
        half = 0.5 * (b.size[0] * c + b.size[1] * s)
        side.add_patch(Rectangle((b.center[0] - half, 0.0), 2 * half, b.height, fc=(0.6, 0.55, 0.5, 0.5), ec="0.4"))
    side.axhline(0.0, color="0.4", lw=0.8)
    for i, (lab, col) in enumerate((("left sole", "C0"), ("right sole", "C3"))):
        side.plot(log["foot_pos"][:, i, 0], log["foot_pos"][:, i, 2], col, lw=1, label=lab)
    target = log.get("ref_swing_target")
    if target is not None:
        side.plot(target[:, 0], target[:, 2], "k:", lw=0.8, label="swing target")
    planned = np.array([s.pose.position for s in footsteps.steps])
    if len(planned):
        side.plot(planned[:, 0], planned[:, 2], "kv", ms=4, label="planned foothold")
    side.set_aspect(3.0)
    side.set_xlabel("x [m]")
    side.set_ylabel("z [m]")
    side.set_title("side view (heights drawn 3x: the ticks are true heights)", fontsize=10)
    side.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.25), ncol=5, frameon=False)
    side.autoscale_view()
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def push_traces_figure(logs: dict[str, dict], pushes: list[float], fall_times: dict[str, float | None]):
    """Fig. 7-style traces of one push for each variant, side by side: DCM estimated vs desired and
    VRP commanded, along x and y (double support shaded, push times blue, falls red)."""
    names = list(logs)
    fig, ax = plt.subplots(2, len(names), figsize=(5.5 * len(names), 5.5), sharex=True, squeeze=False)
    for col, name in enumerate(names):
        log = logs[name]
        t = log["t"]
        for j, axis in enumerate("xy"):
            a = ax[j, col]
            _shade_double_support(a, t, log["ref_phase"])
            _trace(a, t, log["ref_dcm_plan"][:, j], "k--", lw=1.0, label="DCM desired")
            _trace(a, t, log["dcm"][:, j], "C0", lw=1.1, label="DCM estimated")
            _trace(a, t, log["vrp_cmd"][:, j], "C2", lw=0.8, alpha=0.8, label="VRP commanded")
            for p in pushes:
                a.axvline(p, color="C9", lw=1.2)
            if fall_times.get(name) is not None:
                a.axvline(fall_times[name], color="r", lw=1)
            a.set_ylabel(f"{axis} [m]")
            if j == 0:
                a.set_title(name + ("" if fall_times.get(name) is None else f" (fell at {fall_times[name]:.2f} s)"))
                a.legend(fontsize=7, loc="best")
        ax[1, col].set_xlabel("t [s]  (grey: double support, blue: push)")
    fig.subplots_adjust(**PUSH_MARGINS)
    return fig


OUTLIER_TICKS = 2  # the largest predictions left off the capture plot's scale (the push's own ticks)


def capture_figure(capture_log: np.ndarray, trigger: float, adjusted: list[float], title: str):
    """The DCM offset predicted at touch-down on every single-support tick, by the time-varying DCM
    (the adjustment's) and by the constant-omega capture point, with the measured DCM error, the
    trigger and the ticks where footholds changed. capture_log: (K, 4) [s, m, m, m]. The axis is
    linear up to 1.3x the largest prediction but OUTLIER_TICKS (at least twice the trigger): the
    tick of a push jumps by far more than the offsets the adjustment then answers, and would flatten
    them; values above it are drawn as triangles on the top edge, the largest with its value."""
    fig, ax = plt.subplots(figsize=(10, 4.0))
    t = capture_log[:, 0]
    cm = capture_log[:, 1:] * 100
    pred = np.sort(np.nan_to_num(np.nanmax(cm[:, 1:], axis=1), nan=0.0)) if len(cm) else np.zeros(1)
    top = max(2.0 * trigger * 100, 1.3 * float(pred[-min(OUTLIER_TICKS + 1, pred.size)]))
    for i, a in enumerate(adjusted):
        ax.axvline(a, color="C3", lw=0.8, alpha=0.35, zorder=1, label="footholds changed" if i == 0 else None)
    ax.plot(t, np.minimum(cm[:, 0], top), ".", ms=3, color="0.7", zorder=2, label="DCM error now")
    ax.plot(t, np.minimum(cm[:, 2], top), ".", ms=4, color="C1", zorder=3, label="predicted, constant-omega capture point")
    ax.plot(t, np.minimum(cm[:, 1], top), ".", ms=4, color="C0", zorder=4,
            label="predicted, time-varying DCM (the adjustment's)")
    over = np.flatnonzero(np.nanmax(cm, axis=1) > top)
    if over.size:
        ax.plot(t[over], np.full(over.size, top), "^", ms=7, color="k", clip_on=False, zorder=5,
                label=f"off the scale ({over.size} tick{'s' if over.size > 1 else ''})")
        k = over[np.argmax(np.nanmax(cm[over], axis=1))]
        ax.annotate(f"{np.nanmax(cm[k]):.0f} cm", (t[k], top), xytext=(6, -12), textcoords="offset points", fontsize=8)
    ax.axhline(trigger * 100, color="k", lw=1.0, ls="--", label=f"trigger ({trigger * 100:g} cm)")
    ax.set_ylim(0.0, top)
    ax.set_xlabel("t [s] (single support ticks)")
    ax.set_ylabel("horizontal DCM offset\nat touch-down [cm]")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    return fig


def comparison_figure(rows: dict[str, dict], title: str = "", names: dict[str, str] | None = None):
    """Horizontal DCM error (RMS, max) and landing error per variant; ``names``: the label of a row
    (e.g. the config's name for the base walk)."""
    keys = list(rows)
    labels = [(names or {}).get(k, k) for k in keys]
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    x = np.arange(len(keys))
    rms = [rows[n]["dcm_error_m"].get("horizontal_rms", np.nan) * 100 for n in keys]
    mx = [rows[n]["dcm_error_m"].get("horizontal_max", np.nan) * 100 for n in keys]
    ax[0].bar(x - 0.2, rms, 0.4, label="RMS")
    ax[0].bar(x + 0.2, mx, 0.4, label="max")
    ax[0].set_ylabel("horizontal DCM error [cm]")
    ax[0].set_title("DCM tracking", fontsize=10)
    land = [rows[n].get("landing_error_m", {}).get("max", np.nan) * 1000 for n in keys]
    ax[1].bar(x, land, 0.5, color="C2")
    ax[1].set_ylabel("max landing error [mm]")
    ax[1].set_title("landing", fontsize=10)
    for a in ax:
        a.set_xticks(x, [lab + ("" if rows[n]["completed"] else "\n(fell)") for n, lab in zip(keys, labels)], fontsize=8)
    ax[0].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
