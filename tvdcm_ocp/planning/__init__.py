"""Layer 2b: omega and DCM planning (reverse-time RK2), MPC and its constrained variants."""

from tvdcm_ocp.planning.mpc import blend, plan_with_constrained_mpc, plan_with_mpc, solve_mpc
from tvdcm_ocp.planning.mpc_dense import solve_dense
from tvdcm_ocp.planning.mpc_problem import MpcParams, MpcSolution, MpcWindow
from tvdcm_ocp.planning.omega_nlp import OmegaBounds, solve_omega_nlp
from tvdcm_ocp.planning.plan import Plan
from tvdcm_ocp.planning.planner import PlannerParams, plan_from_references, plan_omega, plan_walk
from tvdcm_ocp.planning.residuals import plan_residuals
from tvdcm_ocp.planning.riccati import riccati_function, solve_riccati
from tvdcm_ocp.planning.support_polygon import Polygon, SoleRectangle, support_polygon
from tvdcm_ocp.planning.zmp_qp import ZmpQpParams, ZmpQpResult, solve_zmp_qp

__all__ = [
    "MpcParams",
    "MpcSolution",
    "MpcWindow",
    "OmegaBounds",
    "Plan",
    "PlannerParams",
    "Polygon",
    "SoleRectangle",
    "ZmpQpParams",
    "ZmpQpResult",
    "blend",
    "plan_from_references",
    "plan_omega",
    "plan_residuals",
    "plan_walk",
    "plan_with_constrained_mpc",
    "plan_with_mpc",
    "riccati_function",
    "solve_dense",
    "solve_mpc",
    "solve_omega_nlp",
    "solve_riccati",
    "solve_zmp_qp",
    "support_polygon",
]
