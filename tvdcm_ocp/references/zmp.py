"""ZMP and eCMP references: piecewise cubic, heel-to-toe, 3D with foothold heights (Sec. IV-A)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.references.footsteps import FootstepPlan, PhaseKind
from tvdcm_ocp.references.polynomials import PiecewisePolynomial, piecewise_hermite


@dataclass(frozen=True)
class ZmpParams:
    """Where the ZMP goes on the stance sole, as offsets from the sole centre along the foot x-axis.

    ds_end: end of double support (the paper: the centre of the new support foot, 0) [m]
    ss_end: end of single support, the toe-off point (0 gives flat-footed walking) [m]
    """

    ds_end: float = 0.0
    ss_end: float = 0.04

    def __post_init__(self):
        for name in ("ds_end", "ss_end"):
            if not math.isfinite(getattr(self, name)):
                raise ConfigError(f"zmp.{name}", "must be finite")

    def check_within(self, plan: FootstepPlan) -> None:
        for name in ("ds_end", "ss_end"):
            value = getattr(self, name)
            if abs(value) > plan.sole.half_length:
                raise ConfigError(f"zmp.{name}", f"offset {value:g} m leaves the sole (half length {plan.sole.half_length:g} m)")


def zmp_knots(plan: FootstepPlan, params: ZmpParams) -> tuple[np.ndarray, np.ndarray]:
    """Phase boundary times (M + 1,) and the ZMP at each boundary (M + 1, 3)."""
    params.check_within(plan)
    phases = plan.phases()
    first = phases[0]
    times = [0.0]
    points = [0.5 * (first.left.sole_center(plan.sole) + first.right.sole_center(plan.sole))]
    for ph in phases:
        times.append(ph.t1)
        if ph.kind is PhaseKind.SINGLE:
            stance = ph.foot(ph.stance)
            points.append(stance.point(plan.sole.center_offset + params.ss_end))
        elif ph.step_index >= 0:
            stance = ph.foot(plan.steps[ph.step_index].side.other)
            points.append(stance.point(plan.sole.center_offset + params.ds_end))
        else:  # final double support and hold: between both feet
            points.append(0.5 * (ph.left.sole_center(plan.sole) + ph.right.sole_center(plan.sole)))
    return np.array(times), np.array(points)


def zmp_trajectory(plan: FootstepPlan, params: ZmpParams = ZmpParams()) -> PiecewisePolynomial:
    """C1 piecewise cubic ZMP through the phase knots, zero velocity at each knot. dim 3 [m]."""
    times, points = zmp_knots(plan, params)
    return piecewise_hermite(times, points, order=3)


def ecmp_from_zmp(zmp: np.ndarray, moments: np.ndarray | None, mass: float, com_zdd: np.ndarray) -> np.ndarray:
    """eq. 14: r_ecmp = r_zmp + [tau_y, -tau_x, 0] / (m (g + zdd)).

    zmp: (N, 3) [m]; moments: (N, 2) desired horizontal moments about the CoM [N m] or None;
    com_zdd: (N,) [m/s^2]. Returns (N, 3) [m].
    """
    ecmp = np.array(zmp, dtype=float, copy=True)
    if moments is not None:
        scale = 1.0 / (mass * (GRAVITY + np.asarray(com_zdd)))
        ecmp[:, 0] += moments[:, 1] * scale
        ecmp[:, 1] -= moments[:, 0] * scale
    return ecmp
