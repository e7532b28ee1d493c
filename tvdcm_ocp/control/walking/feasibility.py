"""Checks of a footstep plan against the robot before anything runs: leg reach and swing timing.

Reach (Pinocchio model): at each touch-down both feet are on the ground with the CoM over the
middle of the two soles at the planned height (the nominal CoM height reference's knot there:
``com_height`` above the foot it stood on, less the early descent of
:class:`~tvdcm_ocp.references.com_height.ComHeightDescent` onto a lower foothold). The hip
joint sits at its standing offset from the CoM (rotated by the walking yaw); the distance from hip
to ankle must not exceed the leg (thigh + shank, from the robot's standing geometry) times
``reach_margin``. The check is the straight-leg bound of that posture: a plan refused by it cannot
be walked, one accepted may still be hard.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.control.walking.swing import SwingParams, SwingTrajectory, swept_height
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.references.com_height import NO_DESCENT, ComHeightDescent, touchdown_com_heights
from tvdcm_ocp.references.footsteps import FootstepPlan, Side, mean_yaw, yaw_matrix
from tvdcm_ocp.references.terrain import Terrain
from tvdcm_ocp.robot.model import Robot


@dataclass(frozen=True)
class LegGeometry:
    """From the standing posture: leg length hip -> knee -> ankle [m], ankle height above the sole [m],
    hip offsets from the CoM (left, right) in the robot's heading frame (2, 3) [m]."""

    length: float
    ankle_height: float
    hip_from_com: np.ndarray

    @classmethod
    def of(cls, robot: Robot) -> "LegGeometry":
        g = robot.geometry  # computed by the robot's model from its description
        return cls(g.leg_length, g.ankle_height, g.hip_from_com.copy())


def check_reach(footsteps: FootstepPlan, legs: LegGeometry, com_height: float, reach_margin: float = 1.0,
                descent: ComHeightDescent = NO_DESCENT) -> None:
    """ConfigError naming the first footstep whose touch-down posture over-stretches a leg; the CoM
    is at the planned height of the nominal reference at the touch-down (``descent`` as the planner's)."""
    feet = {Side.LEFT: footsteps.initial_left, Side.RIGHT: footsteps.initial_right}
    heights = touchdown_com_heights(footsteps, com_height, descent)
    for i, step in enumerate(footsteps.steps):
        feet[step.side] = step.pose
        left, right = feet[Side.LEFT], feet[Side.RIGHT]
        com = 0.5 * (left.position + right.position)
        com[2] = heights[i]
        R = yaw_matrix(mean_yaw(left.yaw, right.yaw))
        for k, foot in enumerate((left, right)):
            hip = com + R @ legs.hip_from_com[k]
            ankle = foot.position + np.array([0.0, 0.0, legs.ankle_height])
            need = float(np.linalg.norm(hip - ankle))
            if need > reach_margin * legs.length:
                raise ConfigError(f"footsteps.steps[{i}]", f"out of reach: at touch-down the {('left', 'right')[k]} "
                                                           f"hip is {need:.3f} m from its ankle, the leg reaches "
                                                           f"{reach_margin * legs.length:.3f} m (stride or height "
                                                           f"change too large, or planner.com_height too high; on a "
                                                           f"step down planner.com_height_descent lowers the CoM "
                                                           f"before the touch-down)")


def check_swings(footsteps: FootstepPlan, params: SwingParams, terrain: Terrain | None = None) -> None:
    """ConfigError naming the first single support too short for its swing (speed/acceleration
    limits), the swing clearing the terrain under its path where ``terrain`` is given."""
    feet = {Side.LEFT: footsteps.initial_left, Side.RIGHT: footsteps.initial_right}
    for i, step in enumerate(footsteps.steps):
        floor = -math.inf if terrain is None else swept_height(terrain, feet[step.side], step.pose, footsteps.sole)
        SwingTrajectory(feet[step.side], step.pose, step.ss_duration, params, floor).check_feasible(
            f"footsteps.steps[{i}].ss_duration")
        feet[step.side] = step.pose
