"""The tasks and constraints of the whole-body QP, built once from the robot and the weights.

Both assemblies (:mod:`~tvdcm_ocp.control.wbc.numpy_assembly`, the readable sum of these objects,
and :mod:`~tvdcm_ocp.control.wbc.compiled_assembly`, one generated function) read their weights,
gains and limits from here, so a weight changed on a task changes the QP of either.
"""

from __future__ import annotations

from dataclasses import dataclass

from tvdcm_ocp.control.wbc.command import WbcConfig
from tvdcm_ocp.control.wbc.constraints import (FloatingBaseDynamics, FrictionPyramids, JointRanges, StanceFeetFixed,
                                               TorqueLimits)
from tvdcm_ocp.control.wbc.tasks import (AngularMomentumTask, FrameTask, LinearMomentumTask, PostureTask,
                                         RegularizationTask)
from tvdcm_ocp.robot.model import Robot


@dataclass
class WbcTasks:
    """Constraints (eq. of motion, fixed stance feet, friction pyramids, joint ranges, torque limits) and tasks
    (momentum rates, swing feet, pelvis and torso orientation, posture, regularization)."""

    dynamics: FloatingBaseDynamics
    contacts: StanceFeetFixed
    friction: FrictionPyramids
    joint_ranges: JointRanges
    torque_limits: TorqueLimits
    linear_momentum: LinearMomentumTask
    angular_momentum: AngularMomentumTask
    swing: dict
    pelvis: FrameTask
    torso: FrameTask
    posture: PostureTask
    regularization: RegularizationTask

    @classmethod
    def of(cls, robot: Robot, config: WbcConfig) -> "WbcTasks":
        c = config
        return cls(
            dynamics=FloatingBaseDynamics(), contacts=StanceFeetFixed(kd=c.contact_kd),
            friction=FrictionPyramids(c.friction, c.min_normal_force),
            joint_ranges=JointRanges.of(robot.model, horizon=c.joint_limit_horizon, margin=c.joint_limit_margin,
                                        max_deceleration=c.joint_limit_deceleration,
                                        reference=robot.q_standing[7:].copy(), enabled=c.joint_limits),
            torque_limits=TorqueLimits(robot.effort_limit, robot.damping),
            linear_momentum=LinearMomentumTask(c.w_linear_momentum),
            angular_momentum=AngularMomentumTask(c.w_angular_momentum, c.k_angular_momentum),
            swing={side: FrameTask(f"{side}_foot", c.w_swing_foot, c.kp_swing_foot, c.kd_swing_foot)
                   for side in ("left", "right")},
            pelvis=FrameTask("pelvis", c.w_pelvis, c.kp_orientation, c.kd_orientation, orientation_only=True),
            torso=FrameTask("torso", c.w_torso, c.kp_orientation, c.kd_orientation, orientation_only=True),
            posture=PostureTask(c.w_posture, c.kp_posture, c.kd_posture, robot.q_standing[7:].copy()),
            regularization=RegularizationTask(c.w_acceleration, c.w_force))

    @staticmethod
    def rows(nu: int) -> int:
        """Constraint rows: 6 (eq. of motion, floating base) + 12 (two fixed feet) + the friction
        pyramids + nu (joint ranges) + nu (torque limits, last)."""
        return 6 + 12 + FrictionPyramids.rows() + nu + nu
