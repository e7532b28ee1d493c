"""The constant-height DCM (Englsberger, Ott, Albu-Schaeffer 2015, "Three-dimensional bipedal walking
control based on divergent component of motion", IEEE T-RO) and the time-varying DCM it is compared with.

Englsberger et al. keep omega = sqrt(g / dz) constant: the VRP is the eCMP raised by dz = g / omega^2
(eq. 11 with omega_dot = 0), and the DCM xi_dot = omega (xi - v) is integrated backwards from its
rest at the end. For a VRP constant over [t, T] this is xi(t) = v + e^{omega (t - T)} (xi(T) - v),
and for a linear one, v(t) = v_T + (t - T) v', xi(t) = v(t) + v'/omega + e^{omega (t - T)}
(xi(T) - v_T - v'/omega). The toolbox plans it with the same reverse-time RK2 (eq. 17) and forward CoM
(eq. 7) as the time-varying DCM, ``omega_mode = "constant"``: one definition of the integration, the
planners differ only in omega(t). Both take the measured state through the MPC blend of eqs. 18-19.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from tvdcm_ocp.planning.mpc import plan_with_mpc
from tvdcm_ocp.planning.mpc_problem import MpcParams
from tvdcm_ocp.planning.plan import Plan
from tvdcm_ocp.planning.planner import PlannerParams, plan_walk
from tvdcm_ocp.references.footsteps import FootstepPlan


class DcmPlanner:
    """The reverse-time DCM plan with omega_mode ``mode`` ("time_varying": the paper's eqs. 15-17;
    "constant": Englsberger et al. 2015), blended onto a measured DCM state when one is given."""

    def __init__(self, mode: str, mpc: MpcParams = MpcParams()):
        self.mode, self.mpc = mode, mpc

    def plan(self, footsteps: FootstepPlan, params: PlannerParams, com0=None, dcm0=None, dcm_dot0=None) -> Plan:
        plan = plan_walk(footsteps, dataclasses.replace(params, omega_mode=self.mode))
        if com0 is not None:
            com = plan.com.copy()
            com[0] = np.asarray(com0, dtype=float)
            plan = plan.replace(com=com)
        if dcm0 is None:
            return plan
        blended, _ = plan_with_mpc(plan, self.mpc, np.asarray(dcm0, dtype=float), np.asarray(dcm_dot0, dtype=float))
        return blended

