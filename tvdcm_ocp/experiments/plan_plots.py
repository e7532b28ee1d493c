"""Figures of a plan: Fig. 2 (eCMP/CoM height, alpha vs omega), Fig. 4 (3D), Fig. 5 (constant vs
time-varying omega). Each function returns a matplotlib Figure; the caller saves it.

Every figure names the points the same way (CoM, eCMP, DCM, VRP) and keeps one colour per point
(:data:`COLORS`), so that the paper's figures can be compared side by side."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from tvdcm_ocp.planning.plan import Plan  # noqa: E402
from tvdcm_ocp.references.footsteps import FootstepPlan  # noqa: E402
from tvdcm_ocp.references.generators import terrain_for  # noqa: E402
from tvdcm_ocp.references.terrain import Box, Terrain  # noqa: E402

COLORS = {"CoM": "C1", "eCMP": "C3", "DCM": "C0", "VRP": "C2"}  # one colour per point in every figure


def _shade_single_support(ax, plan: Plan) -> None:
    ss = plan.phase == 1
    edges = np.flatnonzero(np.diff(np.r_[0, ss.astype(int), 0]))
    for a, b in zip(edges[::2], edges[1::2]):
        ax.axvspan(plan.t[a], plan.t[min(b, plan.n - 1)], color="0.92", lw=0)


def fig2_height_and_frequency(plan: Plan) -> plt.Figure:
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for ax in (top, bottom):
        _shade_single_support(ax, plan)
    top.plot(plan.t, plan.com_height_ref[:, 0], color="k", lw=2.5, alpha=0.35, label="CoM height, nominal quintic")
    top.plot(plan.t, plan.com[:, 2], "--", color=COLORS["CoM"], label="CoM height, planned")
    top.plot(plan.t, plan.ecmp[:, 2], color=COLORS["eCMP"], label="eCMP height")
    top.set_ylabel("height [m]")
    top.legend(loc="center right", fontsize=9)  # between the eCMP and the CoM: hides neither
    top.set_title("Fig. 2: CoM and eCMP height, natural frequencies (single support shaded)")
    bottom.plot(plan.t, plan.alpha, label=r"LIPM $\alpha$ (eq. 13)")
    bottom.plot(plan.t, plan.omega, label=r"time-varying DCM $\omega$ (eq. 16)")
    bottom.set_xlabel("time [s]")
    bottom.set_ylabel("natural frequency [1/s]")
    bottom.legend(loc="upper right", fontsize=9)
    return fig


def _soles(ax, footsteps: FootstepPlan) -> None:
    poses = [footsteps.initial_left, footsteps.initial_right] + [s.pose for s in footsteps.steps]
    for i, pose in enumerate(poses):
        c = pose.sole_corners(footsteps.sole)
        c = np.vstack([c, c[:1]])
        ax.plot(c[:, 0], c[:, 1], c[:, 2] + 1e-3, color="k", lw=1, zorder=2, label="soles" if i == 0 else None)


def _box_faces(box: Box) -> list[np.ndarray]:
    """The 5 visible faces (top and sides) of a box resting on z = 0, as (4, 3) corner arrays."""
    c, s = np.cos(box.yaw), np.sin(box.yaw)
    half = np.array(box.size) / 2
    local = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * half
    xy = local @ np.array([[c, s], [-s, c]]) + np.array(box.center)
    low = np.column_stack([xy, np.zeros(4)])
    high = np.column_stack([xy, np.full(4, box.height)])
    sides = [np.array([low[i], low[(i + 1) % 4], high[(i + 1) % 4], high[i]]) for i in range(4)]
    return [high] + sides


def fig4_plan_3d(plan: Plan, footsteps: FootstepPlan, terrain: Terrain | None = None) -> plt.Figure:
    """The paper's Fig. 4: CoM, eCMP, DCM and VRP over the blocks, one scale on all three axes
    (the climb reads at its true slope). ``terrain``: the blocks to draw (default: a block under
    every raised foothold, as ``terrain_for`` builds them for the simulation)."""
    if terrain is None:
        terrain = terrain_for(footsteps)
    fig = plt.figure(figsize=(9, 7))
    ax = fig.add_subplot(projection="3d")
    ax.computed_zorder = False  # drawing order: blocks, then soles and curves on top of them
    if terrain.boxes:
        faces = [f for b in terrain.boxes for f in _box_faces(b)]
        ax.add_collection3d(Poly3DCollection(faces, facecolor="0.75", edgecolor="0.45", lw=0.5, alpha=0.3, zorder=1))
        ax.plot([], [], "s", color="0.75", markersize=9, label="blocks")  # legend entry of the collection
    _soles(ax, footsteps)
    for name, key, style in (("CoM", "com", "-"), ("DCM", "dcm", "-"), ("VRP", "vrp", ":"), ("eCMP", "ecmp", "--")):
        xyz = getattr(plan, key)
        ax.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], style, color=COLORS[name], lw=1.6, zorder=3, label=name)
    points = np.vstack([plan.com, plan.dcm, plan.vrp, plan.ecmp, np.zeros((1, 3))])
    for b in terrain.boxes:
        points = np.vstack([points, np.column_stack([_box_faces(b)[0][:, :2], np.zeros(4)])])
    low, high = points.min(axis=0), points.max(axis=0)
    pad = 0.05 * (high - low).max()
    low, high = low - pad, high + pad
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_zlim(max(0.0, low[2]), high[2])
    ax.set_box_aspect((high[0] - low[0], high[1] - low[1], high[2] - max(0.0, low[2])))  # equal scales
    ax.view_init(elev=22, azim=-60)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title("Fig. 4: CoM, DCM, VRP and eCMP plans over the blocks (equal axis scales)")
    ax.legend(fontsize=9, loc="upper left")
    return fig


def fig5_constant_vs_time_varying(tv: Plan, const: Plan) -> plt.Figure:
    fig, axes = plt.subplots(3, 2, figsize=(10, 7), sharex=True)
    for i, axis in enumerate("xyz"):
        ax = axes[i, 0]
        ax.plot(tv.t, tv.dcm[:, i], label=r"time-varying $\omega$")
        ax.plot(const.t, const.dcm[:, i], "--", label=r"constant $\omega_0$")
        ax.set_ylabel(f"DCM {axis} [m]")
        ax = axes[i, 1]
        ax.plot(tv.t, tv.force[:, i], label=r"time-varying $\omega$")
        ax.plot(const.t, const.force[:, i], "--", label=r"constant $\omega_0$")
        ax.set_ylabel(f"force {axis} [N]")
    axes[0, 0].legend(fontsize=8)
    axes[0, 0].set_title("DCM")
    axes[0, 1].set_title("commanded contact force")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    return fig
