"""Figures of the MPC experiments: Fig. 3 (lateral DCM/VRP, RK2 vs MPC)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tvdcm_ocp.experiments.plan_plots import COLORS  # noqa: E402
from tvdcm_ocp.planning.plan import Plan  # noqa: E402


def _mark_double_support(ax, plan: Plan) -> None:
    ds = plan.phase == 0
    edges = np.flatnonzero(np.diff(np.r_[0, ds.astype(int), 0]))
    for i, (a, b) in enumerate(zip(edges[::2], edges[1::2])):
        ax.axvspan(plan.t[a], plan.t[min(b, plan.n - 1)], color="0.9", lw=0,
                   label="double support" if i == 0 else None)


def fig3_lateral(blended: Plan, axis: int = 1) -> plt.Figure:
    """DCM and VRP along ``axis`` (1: lateral y): reverse-time RK2 vs the MPC-blended plan."""
    n = int(blended.extra["mpc_samples"])
    t = blended.t
    fig, ax = plt.subplots(figsize=(8, 4))
    _mark_double_support(ax, blended)
    dcm, vrp = COLORS["DCM"], COLORS["VRP"]
    ax.plot(t, blended.extra["dcm_rk2"][:, axis], color=dcm, ls="--", label="DCM, reverse-time RK2")
    ax.plot(t, blended.extra["vrp_rk2"][:, axis], color=vrp, ls="--", label="VRP, reverse-time RK2")
    ax.plot(t[:n], blended.dcm[:n, axis], color=dcm, lw=2, label="DCM, MPC")
    ax.plot(t[:n], blended.vrp[:n, axis], color=vrp, lw=2, label="VRP, MPC")
    ax.axvline(t[n - 1], color="k", lw=0.8, ls=":", label=f"end of the MPC window ({t[n - 1]:.2f} s)")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"{'xyz'[axis]} [m]")
    ax.set_title(f"Fig. 3: DCM and VRP, reverse-time RK2 over {t[-1]:.1f} s, MPC over the first {t[n - 1]:.2f} s "
                 f"(N = {n - 1})", fontsize=10)
    ax.legend(fontsize=9, loc="upper right")
    return fig
