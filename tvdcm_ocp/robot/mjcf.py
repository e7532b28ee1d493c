"""The MuJoCo model of a robot, generated from the same Pinocchio model the controller uses.

Each Pinocchio joint becomes one MuJoCo body (fixed URDF links are already merged into their
parent joint's inertia by Pinocchio), emitted in Pinocchio's depth-first order, so the dof order,
masses, inertias and kinematics agree by construction.  The base is a free joint; nothing holds
the robot up; every actuated joint has a torque motor limited to its effort.  Only the two sole
boxes collide (with the terrain); the URDF meshes are visual only.  Whatever a URDF lacks that
MuJoCo needs is made up in the robot's description (:mod:`tvdcm_ocp.robot.description`), not here.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.references.terrain import Terrain
from tvdcm_ocp.robot.files import description_file, package_share
from tvdcm_ocp.robot.model import Robot

SOLE_THICKNESS = 0.02  # [m] the box's bottom face is the sole frame's xy-plane
_AXES = {"RX": "1 0 0", "RY": "0 1 0", "RZ": "0 0 1"}
MESH_FORMATS = (".stl", ".obj", ".msh")  # the mesh files MuJoCo reads (.dae meshes are skipped)


@dataclass(frozen=True)
class SimConfig:
    """Physics settings.

    timestep: physics step [s], at most 1 ms (physics at 1 kHz or finer)
    integrator: MuJoCo integrator name
    contact_timeconst: contact solref time constant [s] (>= 2 timesteps)
    contact_dampratio: contact solref damping ratio [-]
    visual_meshes: attach the URDF's meshes as non-colliding visual geoms
    cone: friction cone of MuJoCo's contacts, "pyramidal" or "elliptic"
    impratio: frictional-to-normal impedance ratio (> 1 makes friction stiffer: less creep of a
        loaded sole; MuJoCo recommends it with elliptic cones)
    """

    timestep: float = 0.001
    integrator: str = "implicitfast"
    contact_timeconst: float = 0.005
    contact_dampratio: float = 1.0
    visual_meshes: bool = True
    cone: str = "pyramidal"
    impratio: float = 1.0

    def __post_init__(self):
        if self.cone not in ("pyramidal", "elliptic"):
            raise ConfigError("sim.cone", f"must be pyramidal or elliptic; got {self.cone!r}")
        if not math.isfinite(self.impratio) or not 1.0 <= self.impratio <= 100.0:
            raise ConfigError("sim.impratio", f"must lie in [1, 100], got {self.impratio}")
        if not math.isfinite(self.timestep) or not 1e-4 <= self.timestep <= 1e-3:
            raise ConfigError("sim.timestep", f"must lie in [1e-4, 1e-3] s (physics >= 1 kHz), got {self.timestep}")
        if self.integrator not in ("Euler", "RK4", "implicit", "implicitfast"):
            raise ConfigError("sim.integrator", f"must be Euler, RK4, implicit or implicitfast; got {self.integrator!r}")
        if not math.isfinite(self.contact_timeconst) or self.contact_timeconst < 2 * self.timestep:
            raise ConfigError("sim.contact_timeconst",
                              f"must be >= 2 timesteps ({2 * self.timestep:g} s), got {self.contact_timeconst}")
        if not math.isfinite(self.contact_dampratio) or self.contact_dampratio <= 0:
            raise ConfigError("sim.contact_dampratio", f"must be positive, got {self.contact_dampratio}")


def body_name(model: pin.Model, joint_id: int) -> str:
    """The URDF link carried by joint ``joint_id`` (the first body frame on it)."""
    for f in model.frames:
        if f.parentJoint == joint_id and f.type == pin.FrameType.BODY:
            return f.name
    return model.names[joint_id]


def _axis(jm) -> str:
    axis = _AXES.get(jm.shortname()[-2:])
    if axis is not None:
        return axis
    if jm.shortname() == "JointModelRevoluteUnaligned":
        return _f(jm.extract().axis)
    raise ConfigError("robot.urdf", f"joint type {jm.shortname()} is not supported")


def _f(values) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.ravel(values))


def _quat_wxyz(rotation: np.ndarray) -> np.ndarray:
    x, y, z, w = pin.Quaternion(np.asarray(rotation)).normalized().coeffs()
    return np.array([w, x, y, z])


def _visual_meshes(robot: Robot) -> tuple[dict[str, tuple[str, str]], dict[int, list[tuple[str, pin.SE3]]]]:
    """URDF visual meshes as (asset -> (file, scale), joint id -> [(asset, placement in joint frame)])."""
    model = robot.model
    urdf = description_file(robot.description.urdf, robot.description.package, "robot.urdf")
    share = package_share(urdf)
    assets: dict[str, str] = {}
    per_joint: dict[int, list] = {}
    for link in ET.parse(urdf).getroot().iter("link"):
        name = link.get("name")
        if not model.existFrame(name):
            continue
        frame = model.frames[model.getFrameId(name)]
        for visual in link.iter("visual"):
            mesh = visual.find("geometry/mesh")
            if mesh is None:
                continue
            name = mesh.get("filename", "")
            if name.startswith("package://"):
                if share is None:
                    continue
                path = share / name.removeprefix("package://")
            else:
                path = urdf.parent / name.removeprefix("file://")
            scale = " ".join(mesh.get("scale", "1 1 1").split())
            if not path.is_file() or path.suffix.lower() not in MESH_FORMATS:
                continue  # visual only: a missing mesh costs looks, not physics
            origin = visual.find("origin")
            xyz = np.array([float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()])
            rpy = np.array([float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()])
            asset = path.stem + f"_{len(assets)}"
            assets[asset] = (str(path), scale)
            per_joint.setdefault(frame.parentJoint, []).append(
                (asset, frame.placement * pin.SE3(pin.rpy.rpyToMatrix(rpy), xyz)))
    return assets, per_joint


def build_mjcf(robot: Robot, terrain: Terrain, sim: SimConfig | None = None) -> str:
    """MJCF text of the robot on ``terrain`` (ground plane z = 0 plus the terrain's boxes)."""
    sim = sim or SimConfig()
    model = robot.model
    assets, meshes = _visual_meshes(robot) if sim.visual_meshes else ({}, {})
    children: dict[int, list[int]] = {}
    for j in range(2, model.njoints):
        children.setdefault(model.parents[j], []).append(j)
    sole_parent = {model.frames[model.getFrameId(f)].parentJoint: (side, model.frames[model.getFrameId(f)])
                   for side, f in zip(("left", "right"), robot.foot_frames)}
    sole = robot.sole
    mu = terrain.friction
    lines: list[str] = []

    def emit(j: int, indent: str) -> None:
        placement = model.jointPlacements[j]
        inertia = model.inertias[j]
        I = inertia.inertia
        lines.append(f'{indent}<body name="{body_name(model, j)}" pos="{_f(placement.translation)}" '
                     f'quat="{_f(_quat_wxyz(placement.rotation))}">')
        lines.append(f'{indent}  <inertial pos="{_f(inertia.lever)}" mass="{inertia.mass:.17g}" '
                     f'fullinertia="{_f([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])}"/>')
        if j == 1:
            lines.append(f'{indent}  <freejoint name="root_joint"/>')
        else:
            k = j - 2
            jm = model.joints[j]
            axis = _axis(jm)
            lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
            # a continuous joint has infinite limits in the Pinocchio model: a hinge without a range
            limits = (f'range="{lo:.17g} {hi:.17g}" limited="true"' if math.isfinite(lo) and math.isfinite(hi)
                      else 'limited="false"')
            lines.append(f'{indent}  <joint name="{model.names[j]}" type="hinge" axis="{axis}" '
                         f'{limits} damping="{robot.damping[k]:.17g}" armature="{model.armature[6 + k]:.17g}"/>')
        for asset, pl in meshes.get(j, []):
            lines.append(f'{indent}  <geom type="mesh" mesh="{asset}" pos="{_f(pl.translation)}" '
                         f'quat="{_f(_quat_wxyz(pl.rotation))}" class="visual"/>')
        if not meshes:
            for c in children.get(j, []):
                tip = model.jointPlacements[c].translation
                if np.linalg.norm(tip) > 1e-3:
                    lines.append(f'{indent}  <geom type="capsule" fromto="0 0 0 {_f(tip)}" size="0.03" class="visual"/>')
        if j in sole_parent:
            side, frame = sole_parent[j]
            centre = frame.placement * pin.SE3(np.eye(3), np.array([(sole.toe - sole.heel) / 2, 0.0,
                                                                    SOLE_THICKNESS / 2]))
            size = [(sole.toe + sole.heel) / 2, sole.width / 2, SOLE_THICKNESS / 2]
            lines.append(f'{indent}  <geom name="{side}_sole" type="box" size="{_f(size)}" '
                         f'pos="{_f(centre.translation)}" quat="{_f(_quat_wxyz(centre.rotation))}" class="sole"/>')
            lines.append(f'{indent}  <site name="{frame.name}" pos="{_f(frame.placement.translation)}" '
                         f'quat="{_f(_quat_wxyz(frame.placement.rotation))}" size="0.01"/>')
        for c in children.get(j, []):
            emit(c, indent + "  ")
        lines.append(f"{indent}</body>")

    emit(1, "    ")
    boxes = []
    for i, b in enumerate(terrain.boxes):
        boxes.append(f'    <geom name="terrain_{i}_{b.name}" type="box" class="terrain" '
                     f'size="{b.size[0] / 2:.17g} {b.size[1] / 2:.17g} {b.height / 2:.17g}" '
                     f'pos="{b.center[0]:.17g} {b.center[1]:.17g} {b.height / 2:.17g}" '
                     f'euler="0 0 {b.yaw:.17g}" rgba="0.6 0.55 0.5 1"/>')
    actuators = [f'    <motor name="{n}" joint="{n}" gear="1" ctrllimited="true" '
                 f'ctrlrange="{-e:.17g} {e:.17g}"/>' for n, e in zip(robot.joint_names, robot.effort_limit)]
    mesh_assets = [f'    <mesh name="{a}" file="{p}" scale="{s}"/>' for a, (p, s) in assets.items()]
    solref = f"{sim.contact_timeconst:.17g} {sim.contact_dampratio:.17g}"
    return "\n".join([
        f'<mujoco model="{robot.name}">',
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true" balanceinertia="false"/>',
        f'  <option timestep="{sim.timestep:.17g}" integrator="{sim.integrator}" cone="{sim.cone}" '
        f'impratio="{sim.impratio:.17g}"/>',
        '  <visual><global offwidth="960" offheight="720"/><quality shadowsize="2048"/></visual>',
        '  <default>',
        '    <default class="visual"><geom contype="0" conaffinity="0" group="1" rgba="0.75 0.75 0.8 1"/></default>',
        f'    <default class="sole"><geom contype="2" conaffinity="1" condim="3" friction="{mu:.17g} 0.005 0.0001" '
        f'solref="{solref}" rgba="0.2 0.2 0.25 1"/></default>',
        f'    <default class="terrain"><geom contype="1" conaffinity="1" condim="3" friction="{mu:.17g} 0.005 0.0001" '
        f'solref="{solref}"/></default>',
        '  </default>',
        '  <asset>',
        '    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.3 0.35" rgb2="0.35 0.4 0.45" width="512" height="512"/>',
        '    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0.1"/>',
        *mesh_assets,
        '  </asset>',
        '  <worldbody>',
        '    <light pos="0 0 4" dir="0 0 -1" directional="true"/>',
        '    <geom name="floor" type="plane" size="0 0 0.05" material="grid" class="terrain"/>',
        *boxes,
        *lines,
        '  </worldbody>',
        '  <actuator>',
        *actuators,
        '  </actuator>',
        '</mujoco>',
    ])


def build_mujoco_model(robot: Robot, terrain: Terrain, sim: SimConfig | None = None) -> mujoco.MjModel:
    """Compile :func:`build_mjcf`; MuJoCo compile errors become :class:`ConfigError`."""
    xml = build_mjcf(robot, terrain, sim)
    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise ConfigError("robot", f"MuJoCo rejected the generated model: {exc}") from None
