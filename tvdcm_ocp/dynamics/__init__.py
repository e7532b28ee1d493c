"""Layer 1: symbolic time-varying DCM dynamics in CasADi (eqs. 7-17). Pure functions, no I/O."""

from tvdcm_ocp.dynamics.symbolic import (
    GRAVITY,
    alpha_squared,
    com_rate,
    com_rk2_forward_step,
    dcm_rate,
    dcm_rk2_reverse_step,
    ecmp_from_force,
    ecmp_from_zmp,
    omega_rate,
    omega_rk2_reverse_step,
    vrp_from_com,
    vrp_from_ecmp,
)
from tvdcm_ocp.dynamics.horizon import dcm_com_horizon, omega_horizon, plan_horizon

__all__ = [
    "GRAVITY",
    "alpha_squared",
    "com_rate",
    "com_rk2_forward_step",
    "dcm_com_horizon",
    "dcm_rate",
    "dcm_rk2_reverse_step",
    "ecmp_from_force",
    "ecmp_from_zmp",
    "omega_horizon",
    "omega_rate",
    "omega_rk2_reverse_step",
    "plan_horizon",
    "vrp_from_com",
    "vrp_from_ecmp",
]
