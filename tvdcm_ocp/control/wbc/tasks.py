"""Weighted tasks of the whole-body QP; each returns an :class:`Objective` over x = [a; f]."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from tvdcm_ocp.control.wbc.problem import N_CORNERS, Objective, RobotTerms, skew_row
from tvdcm_ocp.dynamics.symbolic import GRAVITY


@dataclass
class LinearMomentumTask:
    """Track the commanded linear momentum rate l_dot_d [N] (the DCM controller's output).

    Newton: l_dot = sum f - m g e_z, linear in the corner forces only; exact because the
    floating-base dynamics are a hard constraint.
    """

    weight: float
    target: np.ndarray = field(default_factory=lambda: np.zeros(3))

    _J = np.tile(np.eye(3), 2 * N_CORNERS)  # (3, nf): sum of all corner forces
    _JtJ = _J.T @ _J

    def objective(self, terms: RobotTerms) -> Objective:
        r = self.target + np.array([0.0, 0.0, terms.robot.mass * GRAVITY])
        return Objective(self.weight * self._JtJ, -self.weight * (self._J.T @ r), terms.nv)


@dataclass
class AngularMomentumTask:
    """Damp the centroidal angular momentum: k_dot_d = -gain * k_G [N m]."""

    weight: float
    gain: float

    block = "f"  # acts on the force block x[nv:]

    def residual(self, terms: RobotTerms) -> tuple[np.ndarray, np.ndarray]:
        """(J (3, nf), r (3,)) with k_dot = J f and target r."""
        levers = np.vstack([terms.foot_pose[i].translation - terms.com + terms.corner_offsets[i]
                            for i in range(2)])  # (8, 3) corner positions relative to the CoM
        return skew_row(levers), -self.gain * terms.hg[3:6]

    def objective(self, terms: RobotTerms) -> Objective:
        J, r = self.residual(terms)
        return Objective.least_squares(J, r, self.weight, terms.nv)


@dataclass
class FrameTask:
    """PD tracking of a frame pose: J a + drift = a_ff + kp * err + kd * (v_d - v), world-aligned.

    frame: 'left_foot', 'right_foot', 'pelvis' or 'torso'; orientation_only drops the linear rows.
    """

    frame: str
    weight: float
    kp: float
    kd: float
    orientation_only: bool = False
    target: pin.SE3 = field(default_factory=pin.SE3.Identity)
    target_velocity: np.ndarray = field(default_factory=lambda: np.zeros(6))
    target_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def _state(self, terms: RobotTerms):
        if self.frame in ("left_foot", "right_foot"):
            i = 0 if self.frame == "left_foot" else 1
            return terms.foot_pose[i], terms.foot_jacobian[i], terms.foot_drift[i]
        return terms.frame[self.frame]

    block = "a"  # acts on the acceleration block x[:nv]

    def residual(self, terms: RobotTerms) -> tuple[np.ndarray, np.ndarray]:
        """(J (k, nv), r (k,)): the task is J a = r, k = 3 (orientation only) or 6."""
        pose, Jf, drift = self._state(terms)
        rot_err = pin.log3(self.target.rotation @ pose.rotation.T)  # world-frame rotation error
        if self.orientation_only:
            Jw = Jf[3:6]
            a_des = (self.target_acceleration[3:] + self.kp * rot_err
                     + self.kd * (self.target_velocity[3:] - Jw @ terms.v))
            return Jw, a_des - drift[3:]
        err = np.concatenate([self.target.translation - pose.translation, rot_err])
        a_des = self.target_acceleration + self.kp * err + self.kd * (self.target_velocity - Jf @ terms.v)
        return Jf, a_des - drift

    def objective(self, terms: RobotTerms) -> Objective:
        J, r = self.residual(terms)
        return Objective.least_squares(J, r, self.weight, 0)


@dataclass
class PostureTask:
    """Joint-space PD towards a reference posture: a_j = kp (q_ref - q) - kd qd (actuated joints)."""

    weight: float
    kp: float
    kd: float
    reference: np.ndarray  # (nu,) joint angles [rad]

    def target_acceleration(self, terms: RobotTerms) -> np.ndarray:
        """(nu,) desired joint accelerations [rad/s^2]."""
        return self.kp * (self.reference - terms.q[7:]) - self.kd * terms.v[6:]

    def objective(self, terms: RobotTerms) -> Objective:
        nu = terms.nv - 6
        r = self.target_acceleration(terms)
        return Objective(self.weight * np.eye(nu), -self.weight * r, 6)  # J = [0 I 0] on the joints


@dataclass
class RegularizationTask:
    """Small Tikhonov terms on accelerations and forces, so H is positive definite."""

    acceleration_weight: float
    force_weight: float

    def objective(self, terms: RobotTerms) -> Objective:
        n = terms.nv + terms.nf
        key = (terms.nv, terms.nf, self.acceleration_weight, self.force_weight)
        if getattr(self, "_key", None) != key:  # constant: build once
            d = np.concatenate([np.full(terms.nv, self.acceleration_weight), np.full(terms.nf, self.force_weight)])
            self._H, self._key = np.diag(d), key
        return Objective(self._H, np.zeros(n), 0)
