"""Layer 4: Talos in Pinocchio (free-flyer) and the MuJoCo model generated from it."""

from tvdcm_ocp.robot.mjcf import SimConfig, build_mjcf, build_mujoco_model
from tvdcm_ocp.robot.state_map import mujoco_to_pinocchio, pinocchio_to_mujoco, velocity_map
from tvdcm_ocp.robot.talos import RobotConfig, Talos, load_talos, srdf_path, urdf_path

__all__ = [
    "RobotConfig",
    "SimConfig",
    "Talos",
    "build_mjcf",
    "build_mujoco_model",
    "load_talos",
    "mujoco_to_pinocchio",
    "pinocchio_to_mujoco",
    "srdf_path",
    "urdf_path",
    "velocity_map",
]
