"""Layer 3.5: the planner (layer 2) compiled by the code generator (layer 3): the C planner
(``c_sources``) called in place from Python (``CompiledPlanner``, ``CompiledHorizon``), writing into
caller-owned ``PlanBuffers``."""

from tvdcm_ocp.compiled.buffers import PlanBuffers
from tvdcm_ocp.compiled.horizon import CompiledHorizon
from tvdcm_ocp.compiled.planner import CompiledPlanner, mpc_horizon, mpc_weight_vector, plan_with_backend

__all__ = ["CompiledHorizon", "CompiledPlanner", "PlanBuffers", "mpc_horizon", "mpc_weight_vector",
           "plan_with_backend"]
