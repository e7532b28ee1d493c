"""Layer 2b: the classic planners beside the time-varying DCM, one module each behind one interface.

Every planner has ``plan(footsteps, planner_params, com0=None, dcm0=None, dcm_dot0=None) -> Plan``
(the signature of :class:`tvdcm_ocp.compiled.planner.CompiledPlanner`), and every Plan carries the
same fields the walking controller tracks (CoM, ZMP/eCMP, VRP, DCM, omega, force):

=============  ==============================================================================
method         planner
=============  ==============================================================================
tvdcm          the paper's time-varying DCM (eqs. 15-17), :class:`.constant_dcm.DcmPlanner`
constant_dcm   Englsberger et al. 2015: omega = sqrt(g / com_height), the same reverse-time RK2
preview        Kajita et al. 2003: ZMP preview control of the cart-table, :mod:`.preview`
lmpc           Wieber 2006: linear MPC of the ZMP, in the support polygon, :mod:`.lmpc`
=============  ==============================================================================

The cart-table planners (preview, lmpc) plan the horizontal CoM at constant height and keep the
constant-height DCM's vertical axis; their omega is the constant sqrt(g / com_height).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.planning.baselines.cart_table import CartTable, plan_from_cart_table
from tvdcm_ocp.planning.baselines.constant_dcm import DcmPlanner
from tvdcm_ocp.planning.baselines.dare import solve_dare
from tvdcm_ocp.planning.baselines.lmpc import LinearMpc, LmpcParams, LmpcSolution
from tvdcm_ocp.planning.baselines.lmpc_planner import LmpcPlanner
from tvdcm_ocp.planning.baselines.preview import (PreviewController, PreviewGains, PreviewParams, PreviewPlanner,
                                                  preview_gains, preview_trajectory)
from tvdcm_ocp.planning.mpc_problem import MpcParams

METHODS = ("tvdcm", "constant_dcm", "preview", "lmpc")
CART_TABLE_METHODS = ("preview", "lmpc")  # horizontal CoM planned directly, no DCM MPC blend


@dataclass(frozen=True)
class PlannerMethod:
    """``planner.method`` and its options: name one of METHODS; preview, lmpc: their parameters;
    mpc: the blend of the DCM planners onto a measured state (eqs. 18-19)."""

    name: str = "tvdcm"
    preview: PreviewParams = field(default_factory=PreviewParams)
    lmpc: LmpcParams = field(default_factory=LmpcParams)
    mpc: MpcParams = field(default_factory=MpcParams)

    def __post_init__(self):
        if self.name not in METHODS:
            raise ConfigError("planner.method", f"must be one of {', '.join(METHODS)}; got {self.name!r}")


def make_planner(method: PlannerMethod):
    """The planner object of the method (build once, call ``plan`` many times)."""
    if method.name == "tvdcm":
        return DcmPlanner("time_varying", method.mpc)
    if method.name == "constant_dcm":
        return DcmPlanner("constant", method.mpc)
    if method.name == "preview":
        return PreviewPlanner(method.preview)
    return LmpcPlanner(method.lmpc)


__all__ = [
    "CART_TABLE_METHODS",
    "METHODS",
    "CartTable",
    "DcmPlanner",
    "LinearMpc",
    "LmpcParams",
    "LmpcPlanner",
    "LmpcSolution",
    "PlannerMethod",
    "PreviewController",
    "PreviewGains",
    "PreviewParams",
    "PreviewPlanner",
    "make_planner",
    "plan_from_cart_table",
    "preview_gains",
    "preview_trajectory",
    "solve_dare",
]
