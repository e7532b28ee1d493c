"""Nominal CoM height: piecewise quintic, constant in double support, rising in single support."""

from __future__ import annotations

import numpy as np

from tvdcm_ocp.references.footsteps import FootstepPlan, PhaseKind
from tvdcm_ocp.references.polynomials import PiecewisePolynomial, piecewise_hermite


def initial_com_height(plan: FootstepPlan, height: float) -> float:
    """CoM height at t = 0: ``height`` above the mean of the initial feet [m]."""
    return height + 0.5 * (plan.initial_left.z + plan.initial_right.z)


def com_height_trajectory(plan: FootstepPlan, height: float) -> PiecewisePolynomial:
    """z_com(t) [m], C2 with zero velocity and acceleration at every phase boundary.

    height: CoM height above the stance foot reached at the end of each single support [m]
    (0.85 m in the paper). At t = 0 the CoM is ``height`` above the mean of the initial feet.
    """
    phases = plan.phases()
    z = initial_com_height(plan, height)
    times, values = [0.0], [z]
    for ph in phases:
        if ph.kind is PhaseKind.SINGLE:
            z = ph.foot(ph.stance).z + height
        times.append(ph.t1)
        values.append(z)
    return piecewise_hermite(np.array(times), np.array(values)[:, None], order=5)
