"""State conversion between MuJoCo and Pinocchio for a free-floating robot.

Configuration: MuJoCo qpos = [p (3), quaternion w x y z, joints]; Pinocchio q = [p (3),
quaternion x y z w, joints].  Velocity: MuJoCo's free-joint qvel = [linear velocity of the body
origin in the WORLD frame, angular velocity in the BODY frame, joints]; Pinocchio's free-flyer
v = [linear and angular velocity both in the BODY (local) frame, joints].  Joint order is the same
(the MuJoCo model is generated in Pinocchio's order, see :mod:`tvdcm_ocp.robot.mjcf`).
"""

from __future__ import annotations

import mujoco
import numpy as np


def quat_wxyz_to_rotation(quat: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a quaternion (w, x, y, z) (normalized first)."""
    q = np.asarray(quat, dtype=float)
    q = q / np.linalg.norm(q)
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, q)
    return R.reshape(3, 3)


def mujoco_to_pinocchio(qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) for Pinocchio from MuJoCo's (qpos, qvel); shapes (nq,), (nv,)."""
    qpos = np.asarray(qpos, dtype=float)
    qvel = np.asarray(qvel, dtype=float)
    q = qpos.copy()
    q[3:6] = qpos[4:7]
    q[6] = qpos[3]
    v = qvel.copy()
    v[0:3] = quat_wxyz_to_rotation(qpos[3:7]).T @ qvel[0:3]
    return q, v


def pinocchio_to_mujoco(q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(qpos, qvel) for MuJoCo from Pinocchio's (q, v); shapes (nq,), (nv,)."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    qpos = q.copy()
    qpos[3] = q[6]
    qpos[4:7] = q[3:6]
    qvel = v.copy()
    qvel[0:3] = quat_wxyz_to_rotation(qpos[3:7]) @ v[0:3]
    return qpos, qvel


def velocity_map(qpos: np.ndarray, nv: int) -> np.ndarray:
    """T (nv, nv) with qvel = T v; generalized forces map as tau_pin = T^T tau_mj."""
    T = np.eye(nv)
    T[0:3, 0:3] = quat_wxyz_to_rotation(np.asarray(qpos)[3:7])
    return T
