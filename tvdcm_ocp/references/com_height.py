"""Nominal CoM height: piecewise quintic, constant in double support, rising in single support.

By default the CoM reaches ``height`` above the stance foot at the end of each single support, so
on a step down it stays high until the touch-down and descends only in the next single support.
:class:`ComHeightDescent` lets it take a fraction of the drop already during the swing onto the
lower foothold: the touch-down then happens with the CoM lower (a drop of 0.4 leg lengths is out
of a humanoid's reach otherwise), the rest follows in the next single support.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.references.footsteps import FootstepPlan, PhaseKind
from tvdcm_ocp.references.polynomials import PiecewisePolynomial, piecewise_hermite


@dataclass(frozen=True)
class ComHeightDescent:
    """fraction: share (0..1) of a step down (stance foot above the foothold) the CoM descends during
    the single support that swings onto the lower foothold; 0 (default) keeps it ``height`` above the
    stance foot until the touch-down (the plan is then bit-identical to the one without the option)."""

    fraction: float = 0.0

    def __post_init__(self):
        f = self.fraction
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not math.isfinite(f) or not 0.0 <= f <= 1.0:
            raise ConfigError("planner.com_height_descent.fraction", f"must be a number in [0, 1], got {f!r}")


NO_DESCENT = ComHeightDescent()


def initial_com_height(plan: FootstepPlan, height: float) -> float:
    """CoM height at t = 0: ``height`` above the mean of the initial feet [m]."""
    return height + 0.5 * (plan.initial_left.z + plan.initial_right.z)


def single_support_end_height(stance_z: float, target_z: float, height: float,
                              descent: ComHeightDescent = NO_DESCENT) -> float:
    """CoM height at the end of a single support (the touch-down) [m]: ``height`` above the stance
    foot at ``stance_z``, lowered by ``descent.fraction`` of the drop to the foothold at ``target_z``
    when it is lower (the operations of the CasADi segment table, the same bits)."""
    z = stance_z + height
    if descent.fraction > 0.0:
        z = z - descent.fraction * max(stance_z - target_z, 0.0)
    return z


def touchdown_com_heights(plan: FootstepPlan, height: float, descent: ComHeightDescent = NO_DESCENT) -> list[float]:
    """The planned CoM height at each footstep's touch-down (the knots of :func:`com_height_trajectory`) [m]."""
    return [single_support_end_height(ph.foot(ph.stance).z, ph.swing_target.z, height, descent)
            for ph in plan.phases() if ph.kind is PhaseKind.SINGLE]


def com_height_trajectory(plan: FootstepPlan, height: float,
                          descent: ComHeightDescent = NO_DESCENT) -> PiecewisePolynomial:
    """z_com(t) [m], C2 with zero velocity and acceleration at every phase boundary.

    height: CoM height above the stance foot reached at the end of each single support [m]
    (0.85 m in the paper), less ``descent.fraction`` of a step down onto the swing foot's foothold.
    At t = 0 the CoM is ``height`` above the mean of the initial feet.
    """
    phases = plan.phases()
    z = initial_com_height(plan, height)
    times, values = [0.0], [z]
    for ph in phases:
        if ph.kind is PhaseKind.SINGLE:
            z = single_support_end_height(ph.foot(ph.stance).z, ph.swing_target.z, height, descent)
        times.append(ph.t1)
        values.append(z)
    return piecewise_hermite(np.array(times), np.array(values)[:, None], order=5)
