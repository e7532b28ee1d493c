"""Layer 2b: omega and DCM planning (reverse-time RK2), MPC and its constrained variants."""

from tvdcm_ocp.planning.plan import Plan
from tvdcm_ocp.planning.planner import PlannerParams, plan_from_references, plan_omega, plan_walk
from tvdcm_ocp.planning.residuals import plan_residuals

__all__ = [
    "Plan",
    "PlannerParams",
    "plan_from_references",
    "plan_omega",
    "plan_residuals",
    "plan_walk",
]
