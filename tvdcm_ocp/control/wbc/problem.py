"""The pieces of the whole-body QP: objectives, constraints and the per-tick robot terms.

Decision variables x = [a (nv), f (nf)]: generalized accelerations (Pinocchio's v-derivative)
and the world-frame corner forces of the two soles (4 corners x 3 components per foot, left then
right).  Torques are eliminated: tau = M_a a + h_a + D qd_a - (J_c^T f)_a.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from tvdcm_ocp.robot.model import Robot

N_CORNERS = 4


@dataclass(slots=True)
class Objective:
    """Quadratic cost 1/2 y^T H y + c^T y on the block y = x[start:start + k]. H: (k, k), c: (k,)."""

    H: np.ndarray
    c: np.ndarray
    start: int = 0

    @staticmethod
    def least_squares(J: np.ndarray, r: np.ndarray, weight: float, start: int = 0) -> "Objective":
        """weight/2 * ||J y - r||^2 without the constant; J: (rows, k), r: (rows,)."""
        return Objective(weight * (J.T @ J), -weight * (J.T @ r), start)

    def add_to(self, H: np.ndarray, c: np.ndarray) -> None:
        """Accumulate into the full (n, n) Hessian and (n,) gradient."""
        k = self.c.shape[0]
        H[self.start:self.start + k, self.start:self.start + k] += self.H
        c[self.start:self.start + k] += self.c

    def full(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """(H, c) over all n decision variables."""
        H, c = np.zeros((n, n)), np.zeros(n)
        self.add_to(H, c)
        return H, c


@dataclass(slots=True)
class Constraint:
    """lower <= G x <= upper (lower == upper for equalities). G: (k, n), bounds: (k,)."""

    G: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


class RobotTerms:
    """Pinocchio quantities of one tick, computed once and shared by all tasks and constraints.

    After :meth:`update` (q: (nq,), v: (nv,)):
    M (nv, nv) incl. armature, h (nv,) Coriolis + gravity, com (3,), hg (6,) centroidal momentum
    [linear; angular about the CoM], foot_pose[i] (SE3), foot_jacobian[i] (6, nv) and
    foot_drift[i] (6,) (classical acceleration at a = 0), LOCAL_WORLD_ALIGNED, i = 0 left, 1 right;
    corner_offsets[i] (4, 3) world-frame vectors from sole origin to its corners.

    Every array lives in a buffer allocated once and overwritten by each update (the compiled QP
    assembly reads them in place): J (4, 6, nv) the Jacobians of the left sole, right sole, pelvis
    and torso, drift (4, 6) their classical accelerations at a = 0, foot_R (2, 3, 3), foot_p (2, 3);
    foot_jacobian, foot_drift and the Jacobians in ``frame`` are views of them. Copy what you keep.
    """

    def __init__(self, robot: Robot):
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.nv = robot.model.nv
        self.nf = 2 * N_CORNERS * 3
        self.foot_ids = [self.model.getFrameId(f) for f in robot.foot_frames]
        self.pelvis_id = self.model.getFrameId(robot.pelvis_frame)
        self.torso_id = self.model.getFrameId(robot.torso_frame)
        self.frame_ids = (*self.foot_ids, self.pelvis_id, self.torso_id)  # rows of J and drift
        self.corners_local = robot.foot_corners()
        self._force_sum = np.tile(np.eye(3), N_CORNERS)
        nv = self.nv
        self.q = robot.q_standing.copy()
        self.v = np.zeros(nv)
        self.M = np.zeros((nv, nv), order="F")  # column-major, as Pinocchio and CasADi store it
        self.h = np.zeros(nv)
        self.com = np.zeros(3)
        self.hg = np.zeros(6)
        self.J = np.zeros((4, 6, nv))
        self.drift = np.zeros((4, 6))
        self.foot_R = np.zeros((2, 3, 3))
        self.foot_p = np.zeros((2, 3))
        self.foot_jacobian = [self.J[0], self.J[1]]
        self.foot_drift = [self.drift[0], self.drift[1]]
        self.foot_pose = [pin.SE3.Identity(), pin.SE3.Identity()]
        self.frame = {}

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        model, data = self.model, self.data
        self.q[:] = q
        self.v[:] = v
        q, v = self.q, self.v
        # computeAllTerms leaves the forward kinematics of (q, v, a = 0) in data: the frames'
        # classical accelerations below are the drifts J_dot v (tested against forwardKinematics)
        pin.computeAllTerms(model, data, q, v)
        self.M[:] = data.M  # Pinocchio >= 3 fills both triangles (checked in tests)
        self.h[:] = data.nle
        self.com[:] = data.com[0]
        self.hg[:] = pin.computeCentroidalMomentum(model, data).np
        pin.updateFramePlacements(model, data)
        rf = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        J, drift = self.J, self.drift
        for k, fid in enumerate(self.frame_ids):
            J[k] = pin.getFrameJacobian(model, data, fid, rf)
            drift[k] = pin.getFrameClassicalAcceleration(model, data, fid, rf).np
        oMf = data.oMf
        for i, fid in enumerate(self.foot_ids):
            pose = oMf[fid].copy()
            self.foot_pose[i] = pose
            self.foot_R[i] = pose.rotation
            self.foot_p[i] = pose.translation
        self.frame = {"pelvis": (oMf[self.pelvis_id].copy(), J[2], drift[2]),
                      "torso": (oMf[self.torso_id].copy(), J[3], drift[3])}

    @property
    def corner_offsets(self) -> list[np.ndarray]:
        """Per foot, (4, 3) world-frame vectors from the sole origin to its corners."""
        return [self.corners_local @ self.foot_R[i].T for i in range(2)]

    def contact_wrench_map(self, i: int) -> np.ndarray:
        """W (6, 12): foot i's corner forces -> wrench [force; torque about the sole origin] (world)."""
        return np.vstack([self._force_sum, skew_row(self.corner_offsets[i])])

    def contact_jacobian_transpose(self) -> np.ndarray:
        """(nv, nf): generalized force of the corner forces, J_c^T f = sum_i J_i^T W_i f_i."""
        JcT = np.empty((self.nv, self.nf))
        half = self.nf // 2
        for i in range(2):
            J = self.foot_jacobian[i]
            # corner k: J_lin^T + J_ang^T skew(r_k)
            block = (J[3:].T @ skew_row(self.corner_offsets[i])).reshape(self.nv, N_CORNERS, 3)
            block += J[:3].T[:, None, :]
            JcT[:, half * i:half * (i + 1)] = block.reshape(self.nv, half)
        return JcT


# p -> skew(p) flattened row-major: skew(p).ravel() = p @ _SKEW
_SKEW = np.zeros((3, 9))
for _k, (_i, _j, _sign) in enumerate([(0, 1, -1), (0, 2, 1), (1, 0, 1), (1, 2, -1), (2, 0, -1), (2, 1, 1)]):
    _SKEW[(2, 1, 2, 0, 1, 0)[_k], 3 * _i + _j] = _sign


def skew_row(points: np.ndarray) -> np.ndarray:
    """(3, 3k) = [skew(p_1) ... skew(p_k)] for points (k, 3): maps stacked forces to sum p_i x f_i."""
    k = points.shape[0]
    return (points @ _SKEW).reshape(k, 3, 3).transpose(1, 0, 2).reshape(3, 3 * k)
