"""What the whole-body QP is configured with, asked for each tick, and answers: plain data."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tvdcm_ocp.control.wbc.qp import BACKENDS
from tvdcm_ocp.errors import ConfigError


@dataclass(frozen=True)
class WbcConfig:
    """Weights and gains of the whole-body QP (weights are relative; gains in 1/s^2 and 1/s).

    friction: the Coulomb coefficient of the QP's friction pyramids [-] (experiments default it to
    ``wbc.friction_margin`` x ``terrain.friction``, :func:`tvdcm_ocp.experiments.robot_config.wbc_config`).
    joint_limits: bound each joint's acceleration so that it stays inside its position range less
    ``joint_limit_margin`` [rad] over ``joint_limit_horizon`` [s], braking at most
    ``joint_limit_deceleration`` [rad/s^2] (:class:`~tvdcm_ocp.control.wbc.constraints.JointRanges`).
    """

    backend: str = "daqp"
    friction: float = 0.7
    w_linear_momentum: float = 1.0
    w_angular_momentum: float = 0.05
    k_angular_momentum: float = 5.0
    w_swing_foot: float = 100.0
    kp_swing_foot: float = 400.0
    kd_swing_foot: float = 40.0
    w_pelvis: float = 50.0
    w_torso: float = 20.0
    kp_orientation: float = 100.0
    kd_orientation: float = 20.0
    w_posture: float = 1.0
    kp_posture: float = 50.0
    kd_posture: float = 14.0
    w_acceleration: float = 1e-4
    w_force: float = 1e-4
    contact_kd: float = 10.0
    min_normal_force: float = 1.0
    # joint-range rows of the QP (constraints.JointRanges); off by default: on iCub's random courses they
    # move its falls 0.15 s earlier (the ankle's range, not the controller, is what limits it there)
    joint_limits: bool = False
    joint_limit_horizon: float = 0.1  # [s] T of the joint-range bound (constraints.JointRanges)
    joint_limit_margin: float = 0.02  # [rad] kept from each end of a joint's range
    joint_limit_deceleration: float = 100.0  # [rad/s^2] the strongest braking the bound asks for
    fallback_hold_ticks: int = 50  # reuse the last good torques this long, then hold the posture

    def __post_init__(self):
        if self.backend not in BACKENDS:
            raise ConfigError("wbc.backend", f"must be one of {', '.join(BACKENDS)}; got {self.backend!r}")
        for name, value in self.__dict__.items():
            if name in ("backend", "joint_limits"):
                continue
            if not np.isfinite(value) or value < 0:
                raise ConfigError(f"wbc.{name}", f"must be a non-negative finite number, got {value}")
        if self.friction <= 0:
            raise ConfigError("wbc.friction", f"must be positive, got {self.friction}")
        if not isinstance(self.joint_limits, bool):
            raise ConfigError("wbc.joint_limits", f"must be true or false, got {self.joint_limits!r}")
        for name in ("joint_limit_horizon", "joint_limit_deceleration"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"wbc.{name}", f"must be positive, got {getattr(self, name)}")
        if self.w_force <= 0 or self.w_acceleration <= 0:
            raise ConfigError("wbc.w_force", "regularization weights must be positive")


@dataclass
class WbcCommand:
    """What the balance/walking layer asks for in one tick.

    linear_momentum_rate: l_dot_d (3,) [N] (e.g. from :class:`DcmController`)
    stance: (left, right) feet in contact
    foot_targets: per swing foot, (pose SE3, velocity (6,), acceleration (6,)), world-aligned;
        a swing foot without a target holds its current pose
    pelvis_rotation, torso_rotation: (3, 3) desired world orientations; None: level (the identity)
    posture: (nu,) joint reference [rad] or None for the robot's standing posture
    normal_force_limit: (left, right) bound on each foot's total normal force [N]; ramp it to zero
        before lift-off and up after touch-down
    """

    linear_momentum_rate: np.ndarray
    stance: tuple[bool, bool] = (True, True)
    foot_targets: dict = field(default_factory=dict)
    pelvis_rotation: np.ndarray | None = None
    torso_rotation: np.ndarray | None = None
    posture: np.ndarray | None = None
    normal_force_limit: tuple[float, float] = (np.inf, np.inf)


@dataclass(frozen=True)
class WbcOutput:
    """tau (nu,) [N m] always finite and within limits; forces (2, 4, 3) commanded corner forces [N];
    qdd (nv,) planned accelerations; success of the QP, status string, fallback flag;
    timings [s]: terms (Pinocchio), build (matrix assembly), qp (solver call)."""

    tau: np.ndarray
    forces: np.ndarray
    qdd: np.ndarray
    success: bool
    status: str
    fallback: bool
    time_terms: float
    time_build: float
    time_qp: float
