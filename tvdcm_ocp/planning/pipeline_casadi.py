"""The whole planner, footstep window -> plan, as one CasADi Function (so one C function).

Stages (each a CasADi Function, so each can also be compiled alone):

1. :func:`~tvdcm_ocp.planning.references_casadi.references_function`: ZMP/eCMP, CoM height,
   alpha^2 on the grid (Sec. IV-A, eq. 13);
2. :func:`~tvdcm_ocp.dynamics.horizon.omega_horizon`: omega by reverse-time RK2 (eqs. 15-16)
   from omega_f = alpha(t_f), or the constant omega_0 = sqrt(g / com_height) (Fig. 5);
3. :func:`~tvdcm_ocp.dynamics.horizon.dcm_com_horizon`: VRP (eq. 11), DCM by reverse-time
   RK2 (eq. 17) from the DCM at rest above the centre of the final double support, CoM forward
   (eq. 7) from the given initial CoM.

These are the numbers of :func:`tvdcm_ocp.planning.planner.plan_walk` (without desired moments).
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from tvdcm_ocp.dynamics.horizon import dcm_com_horizon, omega_horizon
from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.planning.references_casadi import PARAM_NAMES, references_function, window_size

PLAN_OUTPUTS = ("t", "omega", "omega_dot", "alpha", "zmp", "ecmp", "vrp", "dcm", "dcm_dot", "com",
                "com_dot", "com_ddot", "force", "com_height_ref", "phase", "step_index", "duration")


def _sole_centre_middle(window: ca.MX, feet: tuple[ca.MX, ca.MX]) -> ca.MX:
    heel, toe = window[8], window[9]
    centre = 0.5 * (toe - heel)
    pts = [ca.vertcat(f[0] + ca.cos(f[3]) * centre, f[1] + ca.sin(f[3]) * centre, f[2]) for f in feet]
    return 0.5 * (pts[0] + pts[1])


def _final_feet(window: ca.MX, n_steps: int) -> tuple[ca.MX, ca.MX]:
    left, right = window[0:4], window[4:8]
    for i in range(n_steps):
        s = window[13 + 7 * i: 20 + 7 * i]
        swing_is_right = s[0] > 0.5
        left = ca.if_else(swing_is_right, left, s[1:5])
        right = ca.if_else(swing_is_right, s[1:5], right)
    return left, right


@lru_cache(maxsize=None)
def plan_function(n_steps: int, n: int) -> ca.Function:
    """Footstep window (S steps) -> the plan on n samples.

    Inputs:  window (13 + 7 S,) and params (5,) as in :mod:`~tvdcm_ocp.planning.references_casadi`;
             com0 (3,) initial CoM [m]; constant_omega (1,): 1 for omega = sqrt(g / com_height).
    Outputs: the keys of :data:`PLAN_OUTPUTS`: scalars per sample (1, n), 3D signals (3, n),
             ``com_height_ref`` (3, n) rows z, zd, zdd; ``duration`` (1, 1) of the window [s].
    """
    window = ca.MX.sym("window", window_size(n_steps))
    params = ca.MX.sym("params", len(PARAM_NAMES))
    com0 = ca.MX.sym("com0", 3)
    constant = ca.MX.sym("constant_omega")
    dt, com_height, mass = params[0], params[1], params[2]

    t, zmp, ecmp, height, alpha2, phase, step_index, duration = references_function(n_steps, n)(window, params)
    omega_rk2, omega_dot_rk2 = omega_horizon(n)(alpha2, ca.sqrt(alpha2[0, n - 1]), dt)
    use_constant = constant > 0.5
    omega = ca.if_else(use_constant, ca.DM.ones(1, n) * ca.sqrt(GRAVITY / com_height), omega_rk2)
    omega_dot = ca.if_else(use_constant, ca.DM.zeros(1, n), omega_dot_rk2)

    lam_f = omega[0, n - 1] ** 2 - omega_dot[0, n - 1]
    centre = _sole_centre_middle(window, _final_feet(window, n_steps))
    xi_f = ca.vertcat(centre[0], centre[1], ecmp[2, n - 1] + GRAVITY / lam_f)  # at rest: DCM = VRP (eq. 11)
    vrp, dcm, dcm_dot, com, com_dot, com_ddot, force = dcm_com_horizon(n)(
        omega, omega_dot, ecmp, xi_f, com0, mass, dt)
    outs = [t, omega, omega_dot, ca.sqrt(alpha2), zmp, ecmp, vrp, dcm, dcm_dot, com, com_dot, com_ddot,
            force, height, phase, step_index, duration]
    return ca.Function("tvdcm_plan", [window, params, com0, constant], outs,
                       ["window", "params", "com0", "constant_omega"], list(PLAN_OUTPUTS))


def initial_com_of_window(window: np.ndarray, com_height_z0: float) -> np.ndarray:
    """The planner's default initial CoM: above the middle of the initial soles (3,) [m]."""
    w = np.asarray(window, dtype=float)
    centre = 0.5 * (w[9] - w[8])
    pts = [np.array([f[0] + np.cos(f[3]) * centre, f[1] + np.sin(f[3]) * centre]) for f in (w[0:4], w[4:8])]
    mid = 0.5 * (pts[0] + pts[1])
    return np.array([mid[0], mid[1], com_height_z0])
