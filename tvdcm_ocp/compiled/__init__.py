"""Layer 3.5: the planner (layer 2) compiled by the code generator (layer 3) into one kernel."""

from tvdcm_ocp.compiled.planner import CompiledPlanner, mpc_horizon, mpc_weight_vector, plan_with_backend

__all__ = ["CompiledPlanner", "mpc_horizon", "mpc_weight_vector", "plan_with_backend"]
