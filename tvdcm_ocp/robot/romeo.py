"""Romeo (Aldebaran; ``romeo_small.urdf`` of example-robot-data): about 40 kg, 31 revolute joints (legs
2x6, trunk 1, arms 2x7, neck and head 4), torque limits from the URDF, posture ``half_sitting`` of
``romeo_small.srdf``.

The sole rectangle is the bounding box of the foot's collision mesh in the l_sole / r_sole frames
(the URDF's feet are meshes). One link's inertia (RShoulderYawLink) violates the triangle
inequality MuJoCo checks: the description floors the principal moments and repairs it. Armature
and damping per joint group (the URDF has none).
"""

from __future__ import annotations

from tvdcm_ocp.robot.description import Foot, JointGroup, RobotDescription

ROMEO = RobotDescription(
    name="romeo", urdf="romeo_description/urdf/romeo_small.urdf", package="example-robot-data",
    srdf="romeo_description/srdf/romeo_small.srdf", srdf_state="half_sitting",
    feet=(Foot("l_sole", 0.085, 0.15, 0.11), Foot("r_sole", 0.085, 0.15, 0.11)),
    pelvis="base_link", torso="torso",
    groups=(JointGroup("leg", ("?Hip*", "?Knee*", "?Ankle*"), armature=0.03, damping=0.3),
            JointGroup("trunk", ("Trunk*",), armature=0.03, damping=0.3),
            JointGroup("arm", ("?Shoulder*", "?Elbow*", "?Wrist*"), armature=0.005, damping=0.05),
            JointGroup("head", ("Neck*", "Head*"), armature=0.005, damping=0.05)),
    min_inertia=1e-6,
    notes=("RShoulderYawLink's inertia violates the triangle inequality MuJoCo checks: every body's "
           "principal moments floored at 1e-6 kg m^2 and made to satisfy it",
           "sole rectangle from the bounding box of the foot's collision mesh (the URDF's feet are meshes)",
           "armature and damping per joint group: the URDF has none"))
