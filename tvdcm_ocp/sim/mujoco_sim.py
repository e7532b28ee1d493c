"""MuJoCo simulation of the robot: state in Pinocchio's convention, torques in, contact forces out."""

from __future__ import annotations

import collections
import math
import time

import mujoco
import numpy as np

from tvdcm_ocp.errors import SimulationError, SimulationUnstable
from tvdcm_ocp.robot.state_map import pinocchio_to_mujoco
from tvdcm_ocp.robot.model import Robot

# MuJoCo's own warning handler prints and appends to MUJOCO_LOG.TXT in the working directory; ours
# keeps the last messages for the error that reports them (data.warning counts them per data).
_MESSAGES: collections.deque[str] = collections.deque(maxlen=8)
_WARNINGS = tuple(mujoco.mjtWarning(i).name.removeprefix("mjWARN_") for i in range(int(mujoco.mjtWarning.mjNWARNING)))


def _keep_warning(message: str) -> None:
    _MESSAGES.append(" ".join(str(message).split()))


def install_warning_handler() -> None:
    """Route MuJoCo's warnings to memory instead of stdout and MUJOCO_LOG.TXT (process-wide)."""
    if mujoco.get_mju_user_warning() is not _keep_warning:
        mujoco.set_mju_user_warning(_keep_warning)


class Simulator:
    """Wraps (MjModel, MjData). Torques are applied through the motor actuators only."""

    def __init__(self, robot: Robot, model: mujoco.MjModel):
        install_warning_handler()
        self.robot = robot
        self.model = model
        self.data = mujoco.MjData(model)
        self._warned = self._warning_counts()
        self.sole_geoms = (model.geom("left_sole").id, model.geom("right_sole").id)
        self._f6 = np.zeros(6)
        self._weights: dict = {}
        self._forces = np.zeros((16, 6))  # per contact [force; torque] in its frame, grown as needed
        # Pinocchio's q from MuJoCo's qpos: quaternion (w, x, y, z) -> (x, y, z, w)
        self._q_index = np.r_[0:3, 4:7, 3, 7:model.nq]
        self._R = np.zeros(9)
        self.physics_time = 0.0  # accumulated wall time inside mj_step [s]

    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def dt(self) -> float:
        return float(self.model.opt.timestep)

    def reset(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """Set the state from Pinocchio's q (39,), v (38,) and recompute derived quantities."""
        mujoco.mj_resetData(self.model, self.data)
        v = np.zeros(self.model.nv) if v is None else v
        self.data.qpos[:], self.data.qvel[:] = pinocchio_to_mujoco(q, v)
        self._warned = self._warning_counts()  # mj_resetData cleared the counts
        mujoco.mj_forward(self.model, self.data)
        self._raise_on_warning(self.time)

    def _warning_counts(self) -> list[int]:
        return self.data.warning.number[: len(_WARNINGS)].tolist()

    def _raise_on_warning(self, t: float) -> None:
        """SimulationUnstable if MuJoCo counted a new warning (e.g. BADQACC: it then reset the state,
        time included, so the run cannot go on from here)."""
        counts = self._warning_counts()
        if counts != self._warned:
            new = next(i for i, (a, b) in enumerate(zip(counts, self._warned)) if a != b)
            self._warned = counts
            raise SimulationUnstable(_WARNINGS[new], t, _MESSAGES[-1] if _MESSAGES else "")

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) in Pinocchio's convention (new arrays; the same numbers as
        :func:`~tvdcm_ocp.robot.state_map.mujoco_to_pinocchio`, in fewer calls)."""
        qpos, qvel = self.data.qpos, self.data.qvel
        q = qpos[self._q_index]
        quat = qpos[3:7]
        mujoco.mju_quat2Mat(self._R, quat / math.sqrt(quat.dot(quat)))
        v = qvel.copy()
        v[0:3] = self._R.reshape(3, 3).T @ qvel[0:3]
        return q, v

    def step(self, tau: np.ndarray, n_steps: int = 1) -> None:
        """Hold the torques tau (nu,) [N m] for n_steps physics steps. Non-finite torques are refused."""
        self.set_torques(tau)
        self.advance(n_steps)

    def set_torques(self, tau: np.ndarray) -> None:
        """Write the torques tau (nu,) [N m] to the motors; non-finite torques are refused."""
        tau = np.asarray(tau, dtype=float)
        if tau.shape != (self.model.nu,) or not np.isfinite(tau).all():
            raise SimulationError(f"refusing torque command of shape {tau.shape} with non-finite entries")
        self.data.ctrl[:] = tau

    def advance(self, n_steps: int = 1) -> None:
        """n_steps physics steps with the torques last written."""
        start = time.perf_counter()
        try:
            for _ in range(n_steps):
                t = self.time
                mujoco.mj_step(self.model, self.data)
                self._raise_on_warning(t + self.dt)
        finally:
            self.physics_time += time.perf_counter() - start
        if not np.isfinite(self.data.qpos).all() or not np.isfinite(self.data.qvel).all():
            raise SimulationError(f"MuJoCo state became non-finite at t = {self.time:.3f} s")

    def push(self, delta_velocity: np.ndarray) -> None:
        """Add a world-frame velocity change (3,) [m/s] to the base (the whole robot moves with it)."""
        self.data.qvel[0:3] += np.asarray(delta_velocity, dtype=float)
        mujoco.mj_forward(self.model, self.data)
        self._raise_on_warning(self.time)

    def sole_contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """One pass over MuJoCo's contacts: the (2, 3) world-frame force on each sole [N] (left,
        right), and the (2,) horizontal centre of pressure of all sole contacts [m]: the contact
        points weighted by their normal (world z) force, NaN without contact. On level ground it is
        the ZMP; on blocks at two heights, the force-weighted mean of the two soles' pressure centres."""
        d = self.data
        n = d.ncon
        if n == 0:
            return np.zeros((2, 3)), np.full(2, np.nan)
        if n > self._forces.shape[0]:
            self._forces = np.zeros((n, 6))
        f6 = self._forces
        for i in range(n):
            mujoco.mj_contactForce(self.model, d, i, f6[i])
        con = d.contact
        W, on_sole = self._sole_weights(con.geom)
        # contact frame rows: normal first; the force on geom2, along the normal 1 -> 2
        world = np.matmul(f6[:n, None, :3], con.frame.reshape(n, 3, 3))[:, 0, :]
        forces = W @ world
        fz = np.abs(world[:, 2]) * on_sole
        total = fz.sum()
        if total <= 1e-6:
            return forces, np.full(2, np.nan)
        return forces, fz @ con.pos[:, :2] / total

    def _sole_weights(self, geom: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For the contacts' geom pairs (n, 2): W (2, n) with +-1 where contact i is on sole j (the
        sign makes it the force on the sole) and (n,) 1 on a sole, 0 elsewhere. Cached per list of
        pairs (the same contacts persist from tick to tick)."""
        key = geom.tobytes()
        cached = self._weights.get(key)
        if cached is None:
            left, right = self.sole_geoms
            W = np.zeros((2, len(geom)))
            for i, (g1, g2) in enumerate(geom.tolist()):
                side = 0 if left in (g1, g2) else 1 if right in (g1, g2) else -1
                if side >= 0:
                    W[side, i] = 1.0 if g2 == self.sole_geoms[side] else -1.0
            if len(self._weights) >= 256:
                self._weights.clear()
            cached = self._weights[key] = (W, np.abs(W).sum(axis=0))
        return cached

    def foot_forces(self) -> np.ndarray:
        """(2, 3) world-frame contact force on each sole [N] (left, right), measured by MuJoCo."""
        return self.sole_contacts()[0]

    def com(self) -> np.ndarray:
        return self.data.subtree_com[1].copy()
