"""Figures of a plan: Fig. 2 (eCMP/CoM height, alpha vs omega), Fig. 4 (3D), Fig. 5 (constant vs
time-varying omega). Each function returns a matplotlib Figure; the caller saves it."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tvdcm_ocp.planning.plan import Plan  # noqa: E402
from tvdcm_ocp.references.footsteps import FootstepPlan  # noqa: E402


def _shade_single_support(ax, plan: Plan) -> None:
    ss = plan.phase == 1
    edges = np.flatnonzero(np.diff(np.r_[0, ss.astype(int), 0]))
    for a, b in zip(edges[::2], edges[1::2]):
        ax.axvspan(plan.t[a], plan.t[min(b, plan.n - 1)], color="0.92", lw=0)


def fig2_height_and_frequency(plan: Plan) -> plt.Figure:
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for ax in (top, bottom):
        _shade_single_support(ax, plan)
    top.plot(plan.t, plan.com_height_ref[:, 0], label="CoM height (nominal)")
    top.plot(plan.t, plan.com[:, 2], "--", label="CoM height (planned)")
    top.plot(plan.t, plan.ecmp[:, 2], label="eCMP height")
    top.set_ylabel("height [m]")
    top.legend(loc="upper left", fontsize=8)
    top.set_title("Reference CoM and eCMP height (single support shaded)")
    bottom.plot(plan.t, plan.alpha, label=r"LIPM $\alpha$")
    bottom.plot(plan.t, plan.omega, label=r"time-varying DCM $\omega$")
    bottom.set_xlabel("time [s]")
    bottom.set_ylabel("natural frequency [1/s]")
    bottom.legend(loc="upper left", fontsize=8)
    return fig


def _soles(ax, footsteps: FootstepPlan) -> None:
    poses = [footsteps.initial_left, footsteps.initial_right] + [s.pose for s in footsteps.steps]
    for pose in poses:
        c = pose.sole_corners(footsteps.sole)
        c = np.vstack([c, c[:1]])
        ax.plot(c[:, 0], c[:, 1], c[:, 2], color="0.4", lw=1)


def fig4_plan_3d(plan: Plan, footsteps: FootstepPlan) -> plt.Figure:
    fig = plt.figure(figsize=(8, 6))
    ax = fig.add_subplot(projection="3d")
    _soles(ax, footsteps)
    for key, style in (("dcm", "-"), ("com", "-"), ("vrp", ":"), ("ecmp", "--")):
        xyz = getattr(plan, key)
        ax.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], style, label=key.upper())
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title("DCM, CoM, VRP and eCMP plans")
    ax.legend(fontsize=8)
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
