"""Layer 4: robot descriptions (any humanoid), the Pinocchio model built from one, and the MuJoCo
model generated from that."""

from tvdcm_ocp.robot.description import AddedFrame, Foot, JointGroup, RobotDescription
from tvdcm_ocp.robot.mjcf import SimConfig, build_mjcf, build_mujoco_model
from tvdcm_ocp.robot.model import Robot, StandingGeometry, load_robot
from tvdcm_ocp.robot.models import RobotModels
from tvdcm_ocp.robot.named import NAMED_ROBOTS, named_robot
from tvdcm_ocp.robot.state_map import mujoco_to_pinocchio, pinocchio_to_mujoco, velocity_map

__all__ = [
    "AddedFrame",
    "Foot",
    "JointGroup",
    "NAMED_ROBOTS",
    "Robot",
    "RobotDescription",
    "RobotModels",
    "SimConfig",
    "StandingGeometry",
    "build_mjcf",
    "build_mujoco_model",
    "load_robot",
    "mujoco_to_pinocchio",
    "named_robot",
    "pinocchio_to_mujoco",
    "velocity_map",
]
