"""A closed-loop walk in MuJoCo: the robot, the terrain, the walking controller, the DCM law and the QP.

:func:`simulate_walk` builds everything from a :class:`WalkSetup` and runs
:func:`~tvdcm_ocp.sim.loop.run_closed_loop`; a fall is an outcome in the result, not an exception.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import mujoco
import numpy as np
import pinocchio as pin

from tvdcm_ocp.control.dcm_controller import DcmController, DcmGains
from tvdcm_ocp.control.estimation import (MassEstimate, ObserverSettings, StandCalibration, VerticalForceObserver,
                                          corrected_robot)
from tvdcm_ocp.control.walking.controller import WalkingController, WalkingParams
from tvdcm_ocp.control.wbc.controller import WbcConfig, WholeBodyController
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.references.footsteps import FootPose, FootstepPlan
from tvdcm_ocp.references.terrain import Terrain
from tvdcm_ocp.robot.mjcf import SimConfig, build_mujoco_model
from tvdcm_ocp.robot.model_error import ModelError, apply_model_error
from tvdcm_ocp.robot.state_map import pinocchio_to_mujoco
from tvdcm_ocp.robot.description import RobotDescription
from tvdcm_ocp.robot.model import Robot, load_robot
from tvdcm_ocp.robot.named import DEFAULT_ROBOT
from tvdcm_ocp.sim.calibration_stand import stand_and_calibrate
from tvdcm_ocp.sim.fall import FallDetector
from tvdcm_ocp.sim.loop import LoopResult, Push, run_closed_loop
from tvdcm_ocp.sim.mujoco_sim import Simulator
from tvdcm_ocp.sim.sensing import JointSensing, SensorNoise


@dataclass(frozen=True)
class WalkSetup:
    """Everything a walk needs. ``settle``: time simulated after the plan's end [s]."""

    footsteps: FootstepPlan
    terrain: Terrain
    walking: WalkingParams
    robot: RobotDescription = DEFAULT_ROBOT
    sim: SimConfig = SimConfig()
    control_decimation: int = 2
    wbc: WbcConfig = WbcConfig()
    dcm: DcmGains = DcmGains()
    fall: FallDetector = FallDetector()
    pushes: tuple[Push, ...] = ()
    settle: float = 0.5
    model_error: ModelError = ModelError()  # the simulated robot and floor vs the controller's model
    sensing: SensorNoise = SensorNoise()  # encoder noise and the Kalman filter on the joints
    estimation: StandCalibration = StandCalibration()  # off: the controller keeps its model
    observer: ObserverSettings = ObserverSettings()  # off: the QP is asked the DCM law's momentum rate

    @property
    def duration(self) -> float:
        return self.footsteps.duration + self.settle


@dataclass(frozen=True)
class WalkResult:
    loop: LoopResult
    controller: WalkingController
    robot: Robot  # the controller's model as given (before any calibration)
    model: mujoco.MjModel
    calibration: MassEstimate | None = None  # what the stand before the walk measured (None: no stand)
    stand: LoopResult | None = None  # the stand's own loop (its log is not the walk's)
    observer: VerticalForceObserver | None = None  # its state at the end of the walk (None: not used)


def standing_feet(robot: Robot) -> tuple[FootPose, FootPose]:
    """(left, right) sole poses of the robot's standing posture at the origin [m, rad]."""
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, robot.q_standing)
    feet = []
    for f in robot.foot_frames:
        pose = data.oMf[model.getFrameId(f)]
        feet.append(FootPose(float(pose.translation[0]), float(pose.translation[1]), 0.0,
                             math.atan2(pose.rotation[1, 0], pose.rotation[0, 0])))
    return feet[0], feet[1]


def check_start(footsteps: FootstepPlan, robot: Robot, tolerance: float = 0.005, height: float = 0.0) -> None:
    """The footstep plan must start where the robot stands (within tolerance [m]), on a surface at
    ``height`` [m] (the ground, or a platform)."""
    for name, planned, actual in zip(("left", "right"), (footsteps.initial_left, footsteps.initial_right),
                                     standing_feet(robot)):
        d = math.hypot(planned.x - actual.x, planned.y - actual.y)
        if d > tolerance or abs(planned.z - height) > 1e-9:
            raise ConfigError(f"footsteps.initial.{name}",
                              f"the robot stands with its {name} sole at ({actual.x:.4f}, {actual.y:.4f}, "
                              f"{height:.4f}), the plan starts at ({planned.x:.4f}, {planned.y:.4f}, {planned.z:.4f})")


def start_height(footsteps: FootstepPlan, terrain: Terrain) -> float:
    """Height [m] of the one surface both initial soles stand on (the robot may start on a platform)."""
    heights = {terrain.height_at(*p.sole_center(footsteps.sole)[:2])
               for p in (footsteps.initial_left, footsteps.initial_right)}
    if len(heights) != 1:
        raise ConfigError("footsteps.initial", f"the robot must start with both soles on one surface, got "
                                               f"heights {sorted(heights)}")
    return heights.pop()


def simulate_walk(setup: WalkSetup, progress: Callable[[str], None] | None = None,
                  frame_callback: Callable[[float, mujoco.MjData], None] | None = None,
                  robot: Robot | None = None,
                  status_callback: Callable[[float, WalkingController], None] | None = None) -> WalkResult:
    """Run the walk; ``frame_callback(t, data)`` and ``status_callback(t, walker)`` (progress displays:
    the walker's landings so far) are called after every control tick; ``robot``: the model of
    ``setup.robot`` if the caller has built it already."""
    robot = robot or load_robot(setup.robot)
    height = start_height(setup.footsteps, setup.terrain)
    check_start(setup.footsteps, robot, height=height)
    q0 = robot.q_standing.copy()
    q0[2] += height
    model = build_mujoco_model(robot, setup.terrain, setup.sim)
    qpos, _ = pinocchio_to_mujoco(q0, np.zeros(robot.model.nv))
    apply_model_error(model, setup.model_error, qpos)
    sim = Simulator(robot, model)
    sim.reset(q0)
    period = setup.sim.timestep * setup.control_decimation
    walker = WalkingController(setup.footsteps, setup.walking, control_period=period, terrain=setup.terrain)
    wbc = WholeBodyController(robot, setup.wbc)
    dcm = DcmController(robot.mass, setup.dcm)
    sensing = None if setup.sensing.is_exact else JointSensing(setup.sensing, period, robot.model.nv - 6)
    estimate = stand = None
    if setup.estimation.enabled:  # stand still, measure, then walk with the corrected model
        stand, estimate = stand_and_calibrate(sim, wbc, dcm, setup.estimation, setup.control_decimation,
                                              setup.fall, sensing)
        if estimate is None:
            return WalkResult(stand, walker, robot, model, None, stand)
        controller_robot = corrected_robot(robot, estimate, wbc.terms.q)
        wbc = WholeBodyController(controller_robot, setup.wbc)
        dcm = DcmController(controller_robot.mass, setup.dcm)

    def each_tick(t: float) -> None:
        if frame_callback is not None:
            frame_callback(t, sim.data)
        if status_callback is not None:
            status_callback(t, walker)

    callback = each_tick if frame_callback is not None or status_callback is not None else None
    observer = VerticalForceObserver(dcm.mass, setup.observer.gain, period) if setup.observer.enabled else None
    loop = run_closed_loop(sim, wbc, dcm, walker, setup.duration, setup.control_decimation, setup.pushes,
                           setup.fall, progress, callback, sensing, observer)
    return WalkResult(loop, walker, robot, model, estimate, stand, observer)
