"""Residuals of the plan's defining equations, evaluated on a finished Plan (for tests and metrics)."""

from __future__ import annotations

import numpy as np

from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.planning.plan import Plan


def _trapezoid_residual(x: np.ndarray, rate: np.ndarray, dt: float) -> float:
    return float(np.max(np.abs((x[1:] - x[:-1]) / dt - 0.5 * (rate[1:] + rate[:-1]))))


def plan_residuals(plan: Plan) -> dict[str, float]:
    """Largest absolute residual of each relation along the plan.

    omega_identity: |omega^2 - omega_dot - alpha^2| (eq. 13/15), exact by construction [1/s^2]
    vrp_offset: |vrp - ecmp - [0, 0, g / (omega^2 - omega_dot)]| (eq. 11) [m]
    dcm_dynamics: |(xi_{k+1} - xi_k)/dt - mean of eq. 10 at k, k+1| (trapezoid), O(dt^2) [m/s]
    com_dynamics: the same for the CoM and eq. 7, O(dt^2) [m/s]
    com_height_tracking: |planned CoM z - nominal z| [m]
    """
    lam = plan.omega**2 - plan.omega_dot
    offset = plan.vrp - plan.ecmp
    offset[:, 2] -= GRAVITY / lam
    b = (plan.omega - plan.omega_dot / plan.omega)[:, None]
    dcm_rate = b * (plan.dcm - plan.vrp)  # eq. 10
    com_rate = plan.omega[:, None] * (plan.dcm - plan.com)  # eq. 7
    return {
        "omega_identity": float(np.max(np.abs(lam - plan.alpha**2))),
        "vrp_offset": float(np.max(np.abs(offset))),
        "dcm_dynamics": _trapezoid_residual(plan.dcm, dcm_rate, plan.dt),
        "com_dynamics": _trapezoid_residual(plan.com, com_rate, plan.dt),
        "com_height_tracking": float(np.max(np.abs(plan.com[:, 2] - plan.com_height_ref[:, 0]))),
    }
