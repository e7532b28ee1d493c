"""A :class:`RobotDescription` made into the Pinocchio model both engines share, with the quantities
that follow from it (computed here, never typed in).

The model has a free-flyer base and one revolute dof per actuated joint (a continuous joint of the
URDF is one too, an angle without limits in both engines); the description's frames
are added, its inertia floor applied and its armature set, so that the MuJoCo model generated from
it (:mod:`tvdcm_ocp.robot.mjcf`) has the same masses, inertias and kinematics. The reference
posture is turned about z so that the soles face +x and dropped so that they rest on z = 0.
"""

from __future__ import annotations

import difflib
import fnmatch
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.robot.description import Foot, RobotDescription
from tvdcm_ocp.robot.files import description_file

REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
MAX_TILT = 0.05  # [rad] a sole of the reference posture tilted more than this does not stand flat
MAX_TRUNK_TURN = 0.35  # [rad] pelvis / torso orientation vs the soles' heading in the reference posture


@dataclass(frozen=True, eq=False)
class StandingGeometry:
    """Computed from the standing posture (soles on z = 0, facing +x).

    com (3,) [m]; com_height: CoM above the soles [m]; stance_width: lateral distance of the sole
    frames [m]; leg_length: hip -> knee -> ankle along the left leg's joints (knee: the joint farthest
    off the hip-ankle line) [m]; ankle_height: ankle joint above the sole [m]; hip_from_com (2, 3):
    hip joints (left, right) from the CoM [m]; base_height: base frame above the soles [m];
    reach: horizontal distance a straight leg reaches from the hip at the standing hip height [m].
    """

    com: np.ndarray
    com_height: float
    stance_width: float
    leg_length: float
    ankle_height: float
    hip_from_com: np.ndarray
    base_height: float
    reach: float


@dataclass(frozen=True, eq=False)
class Robot:
    """The robot as both engines see it.

    model: Pinocchio model, free-flyer first; ``model.armature`` holds the rotor inertias so that
        ``crba`` matches MuJoCo's mass matrix.
    joint_names: the actuated joints in Pinocchio's order (= MuJoCo's dof order after the free joint)
    joint_groups: the group of each joint; effort_limit, damping: (nu,) [N m], [N m s/rad]
    q_standing: (nq,) the reference posture, soles on z = 0 facing +x; mass [kg]
    pelvis_frame, torso_frame: the frames the whole-body QP holds level (the description's, or the root link)
    """

    description: RobotDescription
    model: pin.Model
    joint_names: tuple[str, ...]
    joint_groups: tuple[str, ...]
    effort_limit: np.ndarray
    damping: np.ndarray
    q_standing: np.ndarray
    mass: float
    geometry: StandingGeometry
    pelvis_frame: str
    torso_frame: str

    @property
    def name(self) -> str:
        return self.description.name

    @property
    def nu(self) -> int:
        return len(self.joint_names)

    @property
    def foot_frames(self) -> tuple[str, str]:
        return self.description.feet[0].frame, self.description.feet[1].frame

    @property
    def sole(self) -> Foot:
        """The sole rectangle (both feet have the left one's; the right one must match it)."""
        return self.description.feet[0]

    def foot_corners(self) -> np.ndarray:
        """(4, 3) corners of the sole rectangle in the sole frame [m]."""
        s = self.sole
        b = s.width / 2
        return np.array([[s.toe, b, 0.0], [s.toe, -b, 0.0], [-s.heel, -b, 0.0], [-s.heel, b, 0.0]])


def _closest(name: str, candidates) -> str:
    near = difflib.get_close_matches(name, list(candidates), n=3, cutoff=0.3)
    return f"closest: {', '.join(near)}" if near else "no similar name"


def _frame_id(model: pin.Model, name: str, field: str) -> int:
    if not model.existFrame(name):
        names = [f.name for f in model.frames if f.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME)]
        raise ConfigError(field, f"frame {name!r} is not in the URDF; {_closest(name, names)}")
    return model.getFrameId(name)


def _continuous_as_revolute(urdf: Path) -> tuple[str, tuple[str, ...]] | None:
    """The URDF's text with each continuous joint made a revolute one, and those joints' names; None
    when it has none. Pinocchio models a continuous joint by (cos, sin) (nq 2, nv 1), where every
    other joint has its angle (nq 1): as a revolute joint it has an angle like the others (and like
    MuJoCo's hinge), its limits are set to +-inf after the build and it stays unlimited in both
    engines. Its effort (and velocity) limit is kept; without one its joint group must give one."""
    try:
        if b"continuous" not in urdf.read_bytes():  # most URDFs: read by Pinocchio alone
            return None
        root = ET.parse(urdf).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ConfigError("robot.urdf", f"cannot read {urdf.name} as XML: {' '.join(str(exc).split())[:200]}") from None
    joints = [j for j in root.iter("joint") if j.get("type") == "continuous"]
    if not joints:
        return None
    for j in joints:
        j.set("type", "revolute")
        limit = j.find("limit")
        if limit is None:
            limit = ET.SubElement(j, "limit", effort="0", velocity="0")
        limit.set("lower", "-3.141592653589793")  # placeholders: the model's limits become +-inf
        limit.set("upper", "3.141592653589793")
    return ET.tostring(root, encoding="unicode"), tuple(j.get("name") for j in joints)


def _build(description: RobotDescription, urdf: Path) -> pin.Model:
    continuous = _continuous_as_revolute(urdf)
    try:
        if continuous is None:
            model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
        else:
            model = pin.buildModelFromXML(continuous[0], pin.JointModelFreeFlyer())
    except (RuntimeError, ValueError) as exc:
        raise ConfigError("robot.urdf", f"Pinocchio cannot read {urdf.name}: {' '.join(str(exc).split())[:200]}") from None
    for j in range(2, model.njoints):
        jm = model.joints[j]
        if jm.nq != 1 or jm.nv != 1 or jm.shortname() not in REVOLUTE:
            raise ConfigError("robot.urdf", f"joint {model.names[j]} is a {jm.shortname()}; only revolute and "
                                            "continuous joints are supported after the floating base")
    for name in () if continuous is None else continuous[1]:
        k = model.joints[model.getJointId(name)].idx_q
        model.lowerPositionLimit[k], model.upperPositionLimit[k] = -math.inf, math.inf
    for i, f in enumerate(description.frames):
        field = f"robot.frames[{i}]"
        if model.existFrame(f.name):
            raise ConfigError(f"{field}.name", f"frame {f.name!r} is in the URDF already")
        parent = model.frames[_frame_id(model, f.parent, f"{field}.parent")]
        placement = parent.placement * pin.SE3(pin.rpy.rpyToMatrix(np.array(f.rpy)), np.array(f.xyz))
        model.addFrame(pin.Frame(f.name, parent.parentJoint, model.getFrameId(f.parent), placement,
                                 pin.FrameType.OP_FRAME))
    if description.min_inertia > 0:
        _floor_inertias(model, description.min_inertia)
    return model


def _floor_inertias(model: pin.Model, floor: float) -> None:
    """Raise every body's principal moments to ``floor`` [kg m^2], and the two smaller ones until
    they satisfy the triangle inequality A + B >= C (with a relative margin of 1e-6, which MuJoCo
    checks), keeping mass, CoM and principal axes; both engines then see the repaired body."""
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        if inertia.mass <= 0:
            continue
        I = 0.5 * (inertia.inertia + inertia.inertia.T)
        lam, axes = np.linalg.eigh(I)
        fixed = np.maximum(lam, floor)
        deficit = fixed[2] - fixed[0] - fixed[1]  # sorted ascending: the largest must not exceed the sum
        if deficit > -1e-6 * fixed[2]:  # raise the two smaller ones (a body only gets more inertia)
            fixed[:2] += 0.5 * deficit + 1e-6 * fixed[2]
        if np.allclose(fixed, lam, rtol=0, atol=1e-15):
            continue
        model.inertias[j] = pin.Inertia(inertia.mass, inertia.lever, axes @ np.diag(fixed) @ axes.T)


def _groups(description: RobotDescription, names: tuple[str, ...]) -> tuple[str, ...]:
    out = []
    for n in names:
        group = next((g for g in description.groups if any(fnmatch.fnmatchcase(n, p) for p in g.match)), None)
        if group is None:
            raise ConfigError("robot.joints", f"joint {n} matches no group's patterns "
                                              f"({'; '.join(f'{g.name}: {list(g.match)}' for g in description.groups)})")
        out.append(group.name)
    return tuple(out)


def _posture(description: RobotDescription, model: pin.Model, srdf: Path | None) -> np.ndarray:
    if srdf is None:
        q = pin.neutral(model)
    else:
        try:
            pin.loadReferenceConfigurations(model, str(srdf), False)
        except (RuntimeError, ValueError) as exc:
            raise ConfigError("robot.srdf", f"Pinocchio cannot read {srdf.name}: {' '.join(str(exc).split())[:200]}") from None
        states = [e.key() for e in model.referenceConfigurations]
        if description.srdf_state not in states:
            raise ConfigError("robot.srdf_state", f"{description.srdf_state!r} is not a state of {srdf.name}; "
                                                  f"{_closest(description.srdf_state, states)}")
        q = np.array(model.referenceConfigurations[description.srdf_state], dtype=float)
    joints = [model.names[j] for j in range(2, model.njoints)]
    for joint, angle in description.posture:
        if not model.existJointName(joint) or model.getJointId(joint) < 2:
            raise ConfigError(f"robot.posture.{joint}", f"joint {joint!r} is not in the URDF; {_closest(joint, joints)}")
        q[model.joints[model.getJointId(joint)].idx_q] = angle
    for j in range(2, model.njoints):
        k = model.joints[j].idx_q
        lo, hi = model.lowerPositionLimit[k], model.upperPositionLimit[k]
        if lo == -math.inf and hi == math.inf:  # a continuous joint: any angle
            continue
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ConfigError("robot.urdf", f"joint {model.names[j]} has no finite position limits ({lo}, {hi})")
        if not lo - 1e-9 <= q[k] <= hi + 1e-9:
            raise ConfigError(f"robot.posture.{model.names[j]}", f"{q[k]:.4g} rad is outside the joint's limits "
                                                                 f"[{lo:.4g}, {hi:.4g}]")
    return q


def _stand(description: RobotDescription, model: pin.Model, q: np.ndarray) -> np.ndarray:
    """Turn the base about z so that the soles face +x, then drop it so that they rest on z = 0."""
    data = model.createData()
    feet = [_frame_id(model, f.frame, f"robot.feet.{side}") for side, f in zip(("left", "right"), description.feet)]
    pin.framesForwardKinematics(model, data, q)
    yaws = [math.atan2(data.oMf[f].rotation[1, 0], data.oMf[f].rotation[0, 0]) for f in feet]
    yaw = math.atan2(sum(math.sin(a) for a in yaws), sum(math.cos(a) for a in yaws))
    turn = pin.rpy.rpyToMatrix(0.0, 0.0, -yaw)
    if description.level_soles:  # the smallest rotation that takes the mean sole normal to +z
        normal = turn @ sum(data.oMf[f].rotation[:, 2] for f in feet)
        normal /= np.linalg.norm(normal)
        axis = np.cross(normal, [0.0, 0.0, 1.0])
        angle = math.atan2(np.linalg.norm(axis), normal[2])
        if angle > 0.0:
            turn = pin.exp3(axis / np.linalg.norm(axis) * angle) @ turn
    if yaw != 0.0 or description.level_soles:
        base = pin.XYZQUATToSE3(q[:7])
        q[:7] = pin.SE3ToXYZQUAT(pin.SE3(turn, np.zeros(3)) * base)
        pin.framesForwardKinematics(model, data, q)
    for side, f in zip(("left", "right"), feet):
        tilt = math.acos(max(-1.0, min(1.0, data.oMf[f].rotation[2, 2])))
        if tilt > MAX_TILT:
            raise ConfigError(f"robot.feet.{side}", f"frame {model.frames[f].name!r} is tilted {tilt:.3f} rad from "
                                                    f"level in the reference posture (at most {MAX_TILT} rad): a sole "
                                                    "frame has z out of the sole, and the posture stands flat")
    q[2] -= float(np.mean([data.oMf[f].translation[2] for f in feet]))
    return q


def _trunk(description: RobotDescription, model: pin.Model, q: np.ndarray) -> tuple[str, str]:
    """The pelvis and torso frame names, checked to face the soles' heading when standing."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    root = next(f.name for f in model.frames if f.parentJoint == 1 and f.type == pin.FrameType.BODY)
    pelvis = description.pelvis or root
    names = {"pelvis": pelvis, "torso": description.torso or pelvis}
    for key, name in names.items():
        R = data.oMf[_frame_id(model, name, f"robot.{key}")].rotation
        turn = math.acos(max(-1.0, min(1.0, 0.5 * (np.trace(R) - 1.0))))
        if turn > MAX_TRUNK_TURN:
            raise ConfigError(f"robot.{key}", f"frame {name!r} is turned {turn:.2f} rad from the soles' heading in the "
                                              f"reference posture (at most {MAX_TRUNK_TURN}); the whole-body QP holds "
                                              "it level facing the walking direction: add a frame in robot.frames "
                                              "that is")
    return names["pelvis"], names["torso"]


def _geometry(robot_model: pin.Model, q: np.ndarray, feet: tuple[int, int]) -> StandingGeometry:
    model, data = robot_model, robot_model.createData()
    pin.framesForwardKinematics(model, data, q)
    com = np.array(pin.centerOfMass(model, data, q), dtype=float)
    sole = [data.oMf[f].translation for f in feet]
    chains = []
    for f in feet:
        chain, j = [], model.frames[f].parentJoint
        while j > 1:
            chain.append(j)
            j = model.parents[j]
        if not chain:
            raise ConfigError("robot.feet", f"sole frame {model.frames[f].name!r} is on the floating base, not a leg")
        chains.append(chain[::-1])  # hip first
    pos = lambda j: data.oMi[j].translation  # noqa: E731
    hips = np.array([pos(c[0]) for c in chains])
    chain = chains[0]
    hip, ankle = pos(chain[0]), pos(chain[-1])
    knee = max(chain, key=lambda j: np.linalg.norm(pos(j) - hip) + np.linalg.norm(ankle - pos(j)))
    length = float(np.linalg.norm(pos(knee) - hip) + np.linalg.norm(ankle - pos(knee)))
    if length < 0.05:
        raise ConfigError("robot.feet.left", f"the leg from {model.names[chain[0]]} to {model.names[chain[-1]]} is "
                                             f"{length:.3f} m long: the sole frame is not at the end of a leg")
    ankle_height = float(ankle[2] - sole[0][2])
    drop = float(hip[2] - ankle[2])
    return StandingGeometry(com=com, com_height=float(com[2] - 0.5 * (sole[0][2] + sole[1][2])),
                            stance_width=float(sole[0][1] - sole[1][1]), leg_length=length,
                            ankle_height=ankle_height, hip_from_com=hips - com,
                            base_height=float(q[2] - 0.5 * (sole[0][2] + sole[1][2])),
                            reach=math.sqrt(max(length**2 - drop**2, 0.0)))


def load_robot(description: RobotDescription) -> Robot:
    """Build the Pinocchio model of ``description``; ConfigError names the first field the URDF contradicts."""
    urdf = description_file(description.urdf, description.package, "robot.urdf")
    srdf = None if description.srdf is None else description_file(description.srdf, description.package, "robot.srdf")
    model = _build(description, urdf)
    for side, f in zip(("left", "right"), description.feet):  # the names users get wrong most, first
        _frame_id(model, f.frame, f"robot.feet.{side}")
    for key in ("pelvis", "torso"):
        if getattr(description, key) is not None:
            _frame_id(model, getattr(description, key), f"robot.{key}")
    names = tuple(model.names[j] for j in range(2, model.njoints))
    groups = _groups(description, names)
    by_name = {g.name: g for g in description.groups}
    model.armature[:] = np.concatenate([np.zeros(6), [float(by_name[g].armature) for g in groups]])
    damping = np.array([float(by_name[g].damping) for g in groups])
    effort = np.array(model.effortLimit[6:], dtype=float)
    for k, (n, g) in enumerate(zip(names, groups)):
        if by_name[g].effort is not None:
            effort[k] = by_name[g].effort
        elif not (math.isfinite(effort[k]) and effort[k] > 0):
            raise ConfigError(f"robot.joints.{g}.effort", f"the URDF gives joint {n} no torque limit: give its group one")
    model.effortLimit[6:] = effort
    q = _stand(description, model, _posture(description, model, srdf))
    pelvis, torso = _trunk(description, model, q)
    feet = tuple(model.getFrameId(f.frame) for f in description.feet)
    right = description.feet[1]
    left = description.feet[0]
    if (left.heel, left.toe, left.width) != (right.heel, right.toe, right.width):
        raise ConfigError("robot.feet.right", "the two soles must have the same rectangle (heel, toe, width)")
    return Robot(description=description, model=model, joint_names=names, joint_groups=groups,
                 effort_limit=effort, damping=damping, q_standing=q,
                 mass=float(sum(i.mass for i in model.inertias)), geometry=_geometry(model, q, feet),
                 pelvis_frame=pelvis, torso_frame=torso)
