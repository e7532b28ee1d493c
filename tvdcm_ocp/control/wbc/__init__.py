"""The whole-body QP: tasks and constraints over x = [a; f], solved by CasADi ``conic``."""

from tvdcm_ocp.control.wbc.constraints import (FloatingBaseDynamics, FrictionPyramids, JointRanges, StanceFeetFixed,
                                               TorqueLimits)
from tvdcm_ocp.control.wbc.controller import WbcCommand, WbcConfig, WbcOutput, WholeBodyController
from tvdcm_ocp.control.wbc.problem import Constraint, Objective, RobotTerms
from tvdcm_ocp.control.wbc.qp import BACKENDS, DenseQp, QpSolution
from tvdcm_ocp.control.wbc.tasks import (AngularMomentumTask, FrameTask, LinearMomentumTask, PostureTask,
                                         RegularizationTask)

__all__ = [
    "BACKENDS",
    "AngularMomentumTask",
    "Constraint",
    "DenseQp",
    "FloatingBaseDynamics",
    "FrameTask",
    "FrictionPyramids",
    "JointRanges",
    "LinearMomentumTask",
    "Objective",
    "PostureTask",
    "QpSolution",
    "RegularizationTask",
    "RobotTerms",
    "StanceFeetFixed",
    "TorqueLimits",
    "WbcCommand",
    "WbcConfig",
    "WbcOutput",
    "WholeBodyController",
]
