"""iCub (IIT; ``icub_reduced.urdf`` of example-robot-data): about 28 kg, 29 revolute joints (legs 2x6,
torso 3, arms 2x7), torque limits from the URDF, posture ``half_sitting`` of ``icub.srdf``.

What the URDF lacks, made up here: its right-leg links have singular inertia tensors (a principal
moment of 0), so every principal moment is raised to 1e-4 kg m^2 (both engines see the repaired
bodies); its half_sitting has the soles pitched 0.063 rad when the root link is upright (the base
is turned to level them) and bends the knees 0.17 rad only, which leaves no reach for a step (the
posture bends them 0.7 rad, and unrolls the legs, which it abducts 0.087 rad of the hip roll's
0.297 rad range); its root link has x pointing backwards and its chest y forward, so
the pelvis and torso frames are those links turned to x forward, z up. The sole rectangle is the
size of iCub's foot (the URDF's feet are meshes), the l_sole / r_sole origins 0.018 m behind the ankle.
"""

from __future__ import annotations

import math

from tvdcm_ocp.robot.description import AddedFrame, Foot, JointGroup, RobotDescription

ICUB = RobotDescription(
    name="icub", urdf="icub_description/robots/icub_reduced.urdf", package="example-robot-data",
    srdf="icub_description/srdf/icub.srdf", srdf_state="half_sitting",
    posture=tuple((f"{side}_{joint}", angle) for side in "lr"
                  for joint, angle in (("hip_pitch", 0.35), ("knee", -0.7), ("ankle_pitch", -0.35), ("hip_roll", 0.0),
                                       ("ankle_roll", 0.0))),
    feet=(Foot("l_sole", 0.035, 0.105, 0.065), Foot("r_sole", 0.035, 0.105, 0.065)),
    frames=(AddedFrame("pelvis_forward", "root_link", rpy=(0.0, 0.0, math.pi)),
            AddedFrame("chest_forward", "chest", rpy=(-math.pi / 2, 0.0, 0.0))),
    pelvis="pelvis_forward", torso="chest_forward",
    groups=(JointGroup("leg", ("l_hip_*", "r_hip_*", "*_knee", "*_ankle_*"), armature=0.02, damping=0.2),
            JointGroup("torso", ("torso_*",), armature=0.02, damping=0.2),
            JointGroup("arm", ("*_shoulder_*", "*_elbow", "*_wrist_*"), armature=0.005, damping=0.05)),
    min_inertia=1e-4, level_soles=True,
    notes=("half_sitting of icub.srdf bends the knees 0.17 rad only (no reach left for a step): knees "
           "0.7 rad, hips and ankles 0.35 rad",
           "half_sitting rolls the legs 0.087 rad outwards, leaving the hip roll 0.21 rad of its range "
           "(+0.297 rad): legs unrolled (stance 0.14 m instead of 0.20 m)",
           "half_sitting of icub.srdf has the soles pitched 0.063 rad with the root upright: the base "
           "is turned to level them",
           "right-leg inertia tensors singular in the URDF: principal moments raised to 1e-4 kg m^2",
           "root_link has x backwards and chest has y forward: pelvis_forward and chest_forward are "
           "those links turned to x forward, z up",
           "sole rectangle from iCub's foot size (the URDF's feet are meshes)",
           "armature and damping per joint group: the URDF has none"))
