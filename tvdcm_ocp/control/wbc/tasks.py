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

    def objective(self, terms: RobotTerms) -> Objective:
        nv, nf = terms.nv, terms.nf
        J = np.tile(np.eye(3), 2 * N_CORNERS)
        r = self.target + np.array([0.0, 0.0, terms.robot.mass * GRAVITY])
        return Objective.least_squares(J, r, self.weight, nv + nf, nv)


@dataclass
class AngularMomentumTask:
    """Damp the centroidal angular momentum: k_dot_d = -gain * k_G [N m]."""

    weight: float
    gain: float

    def objective(self, terms: RobotTerms) -> Objective:
        levers = np.vstack([terms.foot_pose[i].translation - terms.com + terms.corner_offsets[i]
                            for i in range(2)])  # (8, 3) corner positions relative to the CoM
        J = skew_row(levers)
        return Objective.least_squares(J, -self.gain * terms.hg[3:6], self.weight, terms.nv + terms.nf, terms.nv)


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

    def objective(self, terms: RobotTerms) -> Objective:
        pose, Jf, drift = self._state(terms)
        err = np.concatenate([self.target.translation - pose.translation,
                              pin.log3(self.target.rotation @ pose.rotation.T)])
        vel = Jf @ terms.v
        a_des = self.target_acceleration + self.kp * err + self.kd * (self.target_velocity - vel)
        rows = slice(3, 6) if self.orientation_only else slice(0, 6)
        return Objective.least_squares(Jf[rows], (a_des - drift)[rows], self.weight, terms.nv + terms.nf)


@dataclass
class PostureTask:
    """Joint-space PD towards a reference posture: a_j = kp (q_ref - q) - kd qd (actuated joints)."""

    weight: float
    kp: float
    kd: float
    reference: np.ndarray  # (nu,) joint angles [rad]

    def objective(self, terms: RobotTerms) -> Objective:
        nv = terms.nv
        n = nv + terms.nf
        H = np.zeros((n, n))
        c = np.zeros(n)
        H[range(6, nv), range(6, nv)] = self.weight  # J = [0 I 0]: J^T J is a diagonal block
        c[6:nv] = -self.weight * (self.kp * (self.reference - terms.q[7:]) - self.kd * terms.v[6:])
        return Objective(H, c)


@dataclass
class RegularizationTask:
    """Small Tikhonov terms on accelerations and forces, so H is positive definite."""

    acceleration_weight: float
    force_weight: float

    def objective(self, terms: RobotTerms) -> Objective:
        n = terms.nv + terms.nf
        d = np.concatenate([np.full(terms.nv, self.acceleration_weight), np.full(terms.nf, self.force_weight)])
        return Objective(np.diag(d), np.zeros(n))
