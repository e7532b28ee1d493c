"""Talos (``talos_reduced.urdf`` of example-robot-data) as a Pinocchio model with a free-flyer base.

The URDF ships with the pip package ``example-robot-data`` under its cmeel prefix; the Python
module of that package is not importable, so the files are located through the distribution's
file list.  32 revolute joints (legs 2x6, torso 2, arms 2x7, grippers 2, head 2), about 90 kg.
"""

from __future__ import annotations

import importlib.metadata
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from tvdcm_ocp.errors import ConfigError

FOOT_FRAMES = ("left_sole_link", "right_sole_link")  # left, right
PELVIS_FRAME = "base_link"
TORSO_FRAME = "torso_2_link"
# Sole box of talos_reduced_box.urdf: 0.21 m x 0.13 m, centred under the ankle.
SOLE_LENGTH = 0.21
SOLE_WIDTH = 0.13


@lru_cache(maxsize=None)
def _robot_data_file(suffix: str) -> Path:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise ConfigError("robot.urdf", "pip package example-robot-data is not installed") from None
    for f in dist.files or ():
        if str(f).endswith(suffix):
            return Path(dist.locate_file(f))
    raise ConfigError("robot.urdf", f"example-robot-data has no file ending in {suffix}")


def urdf_path() -> Path:
    """Path of ``talos_reduced.urdf`` inside the installed example-robot-data."""
    return _robot_data_file("talos_data/robots/talos_reduced.urdf")


def srdf_path() -> Path:
    """Path of ``talos.srdf`` (reference posture ``half_sitting``)."""
    return _robot_data_file("talos_data/srdf/talos.srdf")


def _group(joint: str) -> str:
    return joint.split("_")[0]  # leg, torso, arm, gripper, head


@dataclass(frozen=True)
class RobotConfig:
    """Actuator model shared by both engines.

    armature: reflected rotor inertia per joint group [kg m^2], keys leg/torso/arm/gripper/head
    damping: viscous joint damping per joint group [N m s/rad]
    sole_length, sole_width: contact rectangle of each sole [m]
    """

    armature: dict = field(default_factory=lambda: {"leg": 0.08, "torso": 0.08, "arm": 0.02,
                                                    "gripper": 0.005, "head": 0.005})
    damping: dict = field(default_factory=lambda: {"leg": 0.5, "torso": 0.5, "arm": 0.3,
                                                   "gripper": 0.1, "head": 0.1})
    sole_length: float = SOLE_LENGTH
    sole_width: float = SOLE_WIDTH

    def __post_init__(self):
        for name in ("armature", "damping"):
            table = getattr(self, name)
            if not isinstance(table, dict):
                raise ConfigError(f"robot.{name}", "must be a mapping from joint group to a number")
            unknown = sorted(set(table) - {"leg", "torso", "arm", "gripper", "head"})
            if unknown:
                raise ConfigError(f"robot.{name}.{unknown[0]}", "unknown joint group (leg, torso, arm, gripper, head)")
            for group in ("leg", "torso", "arm", "gripper", "head"):
                v = table.get(group)
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                    raise ConfigError(f"robot.{name}.{group}", f"must be a non-negative number, got {v!r}")
        for name in ("sole_length", "sole_width"):
            v = getattr(self, name)
            if not math.isfinite(v) or not 0.02 <= v <= 0.5:
                raise ConfigError(f"robot.{name}", f"must lie in [0.02, 0.5] m, got {v}")


@dataclass(frozen=True, eq=False)
class Talos:
    """The robot as both engines see it.

    model: Pinocchio model, free-flyer first (nq = 39, nv = 38); ``model.armature`` holds the
        rotor inertias so that ``crba`` matches MuJoCo's mass matrix.
    joint_names: the 32 actuated joints in Pinocchio's order (= MuJoCo's dof order after the free joint)
    effort_limit: (32,) URDF torque limits [N m]
    damping: (32,) viscous damping [N m s/rad]
    q_standing: (39,) half-sitting posture with both soles on z = 0
    mass: total mass [kg]
    """

    model: pin.Model
    config: RobotConfig
    joint_names: tuple[str, ...]
    effort_limit: np.ndarray
    damping: np.ndarray
    q_standing: np.ndarray
    mass: float  # total mass [kg]
    foot_frames: tuple[str, str] = FOOT_FRAMES

    @property
    def nu(self) -> int:
        return len(self.joint_names)

    def foot_corners(self) -> np.ndarray:
        """(4, 3) corners of the sole rectangle in the sole frame [m]."""
        a, b = self.config.sole_length / 2, self.config.sole_width / 2
        return np.array([[a, b, 0.0], [a, -b, 0.0], [-a, -b, 0.0], [-a, b, 0.0]])


def load_talos(config: RobotConfig | None = None) -> Talos:
    """Build the Pinocchio model of Talos with a free-flyer base and the actuator model of ``config``."""
    config = config or RobotConfig()
    model = pin.buildModelFromUrdf(str(urdf_path()), pin.JointModelFreeFlyer())
    names = tuple(model.names[i] for i in range(2, model.njoints))
    if model.nv != 6 + len(names):
        raise ConfigError("robot.urdf", f"expected only revolute joints after the free-flyer, nv = {model.nv}")
    armature = np.array([float(config.armature[_group(n)]) for n in names])
    damping = np.array([float(config.damping[_group(n)]) for n in names])
    model.armature[:] = np.concatenate([np.zeros(6), armature])
    effort = np.array(model.effortLimit[6:], dtype=float)
    pin.loadReferenceConfigurations(model, str(srdf_path()), False)
    q = np.array(model.referenceConfigurations["half_sitting"], dtype=float)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    sole_z = [data.oMf[model.getFrameId(f)].translation[2] for f in FOOT_FRAMES]
    q[2] -= float(np.mean(sole_z))
    return Talos(model=model, config=config, joint_names=names, effort_limit=effort, damping=damping,
                 q_standing=q, mass=float(sum(i.mass for i in model.inertias)))
