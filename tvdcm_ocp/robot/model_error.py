"""Model error: the simulated robot and world differ from the controller's model.

The controller keeps its Pinocchio model (masses, CoM) and its friction coefficient; only the
MuJoCo model changes, as a real robot differs from its URDF and a real floor from its nominal
friction. Applied to a built MjModel, in place.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from tvdcm_ocp.errors import ConfigError


@dataclass(frozen=True)
class ModelError:
    """mass_scale: every body's mass and inertia times this [-] (0.5 .. 2); com_offset: (3,) world-frame
    shift [m] of every body's centre of mass in the posture the model is given in (so the robot's CoM
    moves by it there, |offset| <= 0.1 m); friction: MuJoCo's sliding friction of every geom (None:
    the terrain's, which the controller assumes too)."""

    mass_scale: float = 1.0
    com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    friction: float | None = None

    def __post_init__(self):
        if not math.isfinite(self.mass_scale) or not 0.5 <= self.mass_scale <= 2.0:
            raise ConfigError("model_error.mass_scale", f"must lie in [0.5, 2], got {self.mass_scale}")
        offset = tuple(float(v) for v in self.com_offset)
        if len(offset) != 3 or not all(math.isfinite(v) for v in offset) or math.hypot(*offset) > 0.1:
            raise ConfigError("model_error.com_offset", f"must be 3 finite numbers of norm <= 0.1 m, got {offset}")
        object.__setattr__(self, "com_offset", offset)
        if self.friction is not None and (not math.isfinite(self.friction) or not 0.05 <= self.friction <= 2.0):
            raise ConfigError("model_error.friction", f"must lie in [0.05, 2], got {self.friction}")

    @property
    def is_none(self) -> bool:
        return self.mass_scale == 1.0 and not any(self.com_offset) and self.friction is None


def apply_model_error(model: mujoco.MjModel, error: ModelError, qpos: np.ndarray | None = None) -> mujoco.MjModel:
    """Change the robot's bodies (every body but the world) and the friction of every geom. The CoM
    offset is a world-frame shift in the posture ``qpos`` (MuJoCo's order; default: the model's own)."""
    if error.is_none:
        return model
    robot = np.arange(1, model.nbody)
    model.body_mass[robot] *= error.mass_scale
    model.body_inertia[robot] *= error.mass_scale
    if any(error.com_offset):
        data = mujoco.MjData(model)
        if qpos is not None:
            data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        offset = np.asarray(error.com_offset)
        for b in robot:  # body frame <- world: R^T offset
            model.body_ipos[b] += data.xmat[b].reshape(3, 3).T @ offset
    if error.friction is not None:
        model.geom_friction[:, 0] = error.friction
    mujoco.mj_setConst(model, mujoco.MjData(model))  # subtree masses are compiled constants: recompute
    return model
