"""Unitree G1 (``g1_29dof_rev_1_0.urdf`` of example-robot-data): about 33 kg, 29 revolute joints (legs
2x6, waist 3, arms 2x7), torque limits from the URDF.

The URDF has no sole frames and no SRDF: the soles are added under the ankle roll links in the plane
of the four contact spheres of each foot (z = -0.035 m), their rectangle spanned by those spheres'
centres, and the posture is the bent-knee stance of Unitree's controllers. Armature per motor type
as in Unitree's MuJoCo model (the URDF has none).
"""

from __future__ import annotations

from tvdcm_ocp.robot.description import AddedFrame, Foot, JointGroup, RobotDescription

_LEG = {"hip_pitch": -0.312, "knee": 0.669, "ankle_pitch": -0.363}

G1 = RobotDescription(
    name="g1", urdf="g1_description/urdf/g1_29dof_rev_1_0.urdf", package="example-robot-data",
    feet=(Foot("left_sole", 0.05, 0.12, 0.06), Foot("right_sole", 0.05, 0.12, 0.06)),
    frames=(AddedFrame("left_sole", "left_ankle_roll_link", (0.0, 0.0, -0.035)),
            AddedFrame("right_sole", "right_ankle_roll_link", (0.0, 0.0, -0.035))),
    pelvis="pelvis", torso="torso_link",
    posture=tuple((f"{side}_{j}_joint", a) for side in ("left", "right") for j, a in _LEG.items())
    + (("left_hip_roll_joint", -0.07), ("right_hip_roll_joint", 0.07),
       ("left_ankle_roll_joint", 0.07), ("right_ankle_roll_joint", -0.07),
       ("left_shoulder_roll_joint", 0.2), ("right_shoulder_roll_joint", -0.2),
       ("left_elbow_joint", 0.6), ("right_elbow_joint", 0.6)),
    groups=(JointGroup("knee", ("*_knee_joint",), armature=0.0251, damping=0.2),
            JointGroup("hip", ("*_hip_*",), armature=0.0102, damping=0.2),
            JointGroup("ankle", ("*_ankle_*",), armature=0.0072, damping=0.2),
            JointGroup("waist", ("waist_*",), armature=0.0072, damping=0.2),
            JointGroup("wrist", ("*_wrist_*",), armature=0.0036, damping=0.05),
            JointGroup("arm", ("*_shoulder_*", "*_elbow_*"), armature=0.0072, damping=0.05)),
    notes=("no sole frames in the URDF: left_sole / right_sole added 0.035 m under the ankle roll links "
           "(the plane of the feet's contact spheres); rectangle from the spheres' centres",
           "no SRDF: posture from joint angles (knees bent 0.669 rad, as Unitree's stance; legs rolled "
           "0.07 rad inwards: at zero roll the feet stand 0.237 m apart, and the ankle roll range, "
           "+-0.26 rad, then stops the CoM short of a foot in double support)",
           "armature per motor type (Unitree's MuJoCo model); the URDF has none"))
