"""Talos (PAL Robotics; ``talos_reduced.urdf`` of example-robot-data): about 90 kg, 32 revolute joints
(legs 2x6, torso 2, arms 2x7, grippers 2, head 2), torque limits from the URDF, posture ``half_sitting``
of ``talos.srdf``.

The sole box is the 0.21 m x 0.13 m of ``talos_reduced_box.urdf``, centred under the ankle. The rotor
inertias and damping are per joint group (the URDF has none). The toolbox's default gains were tuned
on this robot: :mod:`tvdcm_ocp.robot.scaling` scales them to others from it.
"""

from __future__ import annotations

from pathlib import Path

from tvdcm_ocp.robot.description import Foot, JointGroup, RobotDescription
from tvdcm_ocp.robot.files import installed_file
from tvdcm_ocp.robot.model import Robot, load_robot

PACKAGE = "example-robot-data"
URDF = "talos_data/robots/talos_reduced.urdf"
SRDF = "talos_data/srdf/talos.srdf"
_HALF = 0.21 / 2  # [m] the sole box is 0.21 m long, centred under the ankle

TALOS = RobotDescription(
    name="talos", urdf=URDF, package=PACKAGE, srdf=SRDF, srdf_state="half_sitting",
    feet=(Foot("left_sole_link", _HALF, _HALF, 0.13), Foot("right_sole_link", _HALF, _HALF, 0.13)),
    pelvis="base_link", torso="torso_2_link",
    groups=(JointGroup("leg", ("leg_*",), armature=0.08, damping=0.5),
            JointGroup("torso", ("torso_*",), armature=0.08, damping=0.5),
            JointGroup("arm", ("arm_*",), armature=0.02, damping=0.3),
            JointGroup("gripper", ("gripper_*",), armature=0.005, damping=0.1),
            JointGroup("head", ("head_*",), armature=0.005, damping=0.1)),
    notes=("sole rectangle from talos_reduced_box.urdf (the reduced URDF's feet are meshes)",
           "armature and damping per joint group: the URDF has none"))

Talos = Robot  # the class's former name, kept for code written before other robots existed


def urdf_path() -> Path:
    """Path of ``talos_reduced.urdf`` inside the installed example-robot-data."""
    return installed_file(PACKAGE, URDF, "robot.urdf")


def srdf_path() -> Path:
    """Path of ``talos.srdf`` (reference posture ``half_sitting``)."""
    return installed_file(PACKAGE, SRDF, "robot.srdf")


def load_talos(description: RobotDescription = TALOS) -> Robot:
    """The Pinocchio model of Talos (or of a variant of its description)."""
    return load_robot(description)
