"""Model error: the simulated robot and world differ from the controller's model.

The controller keeps its Pinocchio model (masses, CoM) and its friction coefficient; only the
MuJoCo model changes, as a real robot differs from its URDF and a real floor from its nominal
friction. Applied to a built MjModel, in place.

Two kinds of mass error: ``mass_scale`` scales every body alike (the URDF's masses off by one factor);
a ``payload`` changes one body only (a battery, a backpack or a tool the model lacks: mass > 0; a part
the model has and the robot lacks: mass < 0), so the error is not uniform over the bodies.
"""

from __future__ import annotations

import difflib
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
    the terrain's, which the controller assumes too); payload_mass [kg] added to the body named
    ``payload_body`` at ``payload_position`` (3,) [m] in that body's frame (|mass| <= 50 kg, |position|
    <= 1 m; negative: removed, leaving the body at least a tenth of its mass), after the scaling."""

    mass_scale: float = 1.0
    com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    friction: float | None = None
    payload_mass: float = 0.0
    payload_body: str = ""
    payload_position: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self):
        if not math.isfinite(self.mass_scale) or not 0.5 <= self.mass_scale <= 2.0:
            raise ConfigError("model_error.mass_scale", f"must lie in [0.5, 2], got {self.mass_scale}")
        offset = tuple(float(v) for v in self.com_offset)
        if len(offset) != 3 or not all(math.isfinite(v) for v in offset) or math.hypot(*offset) > 0.1:
            raise ConfigError("model_error.com_offset", f"must be 3 finite numbers of norm <= 0.1 m, got {offset}")
        object.__setattr__(self, "com_offset", offset)
        if self.friction is not None and (not math.isfinite(self.friction) or not 0.05 <= self.friction <= 2.0):
            raise ConfigError("model_error.friction", f"must lie in [0.05, 2], got {self.friction}")
        if not math.isfinite(self.payload_mass) or abs(self.payload_mass) > 50.0:
            raise ConfigError("model_error.payload.mass", f"must lie in [-50, 50] kg, got {self.payload_mass}")
        position = tuple(float(v) for v in self.payload_position)
        if len(position) != 3 or not all(math.isfinite(v) for v in position) or math.hypot(*position) > 1.0:
            raise ConfigError("model_error.payload.position", f"must be 3 finite numbers of norm <= 1 m (the "
                                                              f"payload's body frame), got {position}")
        object.__setattr__(self, "payload_position", position)
        if self.payload_mass != 0.0 and not self.payload_body:
            raise ConfigError("model_error.payload.body", "a payload needs the name of the body that carries it")

    @property
    def is_none(self) -> bool:
        return (self.mass_scale == 1.0 and not any(self.com_offset) and self.friction is None
                and self.payload_mass == 0.0)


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
    if error.payload_mass != 0.0:
        _add_point_mass(model, error)
    mujoco.mj_setConst(model, mujoco.MjData(model))  # subtree masses are compiled constants: recompute
    return model


def _add_point_mass(model: mujoco.MjModel, error: ModelError) -> None:
    """Add the payload, a point mass p at r (body frame), to its body (mass m, CoM c, inertia I about c):
    M = m + p, c' = (m c + p r) / M, I' = I + m (|d|^2 1 - d d^T) (d = c - c') + p (|e|^2 1 - e e^T)
    (e = r - c'), stored as MuJoCo's principal moments and axes."""
    names = [model.body(b).name for b in range(1, model.nbody)]
    if error.payload_body not in names:
        near = difflib.get_close_matches(error.payload_body, names, n=3, cutoff=0.3)
        raise ConfigError("model_error.payload.body", f"no body {error.payload_body!r} in the robot; "
                                                      f"closest: {', '.join(near) or 'none'}")
    b = names.index(error.payload_body) + 1
    m, p = float(model.body_mass[b]), error.payload_mass
    if m + p < 0.1 * m:
        raise ConfigError("model_error.payload.mass", f"removes {-p:g} kg from {error.payload_body} ({m:.3f} kg): "
                                                      f"at most {0.9 * m:.3f} kg may be removed")
    c, r = model.body_ipos[b].copy(), np.asarray(error.payload_position)
    axes = np.zeros(9)
    mujoco.mju_quat2Mat(axes, model.body_iquat[b])
    axes = axes.reshape(3, 3)
    total = m + p
    com = (m * c + p * r) / total
    I = axes @ np.diag(model.body_inertia[b]) @ axes.T
    for mass, d in ((m, c - com), (p, r - com)):
        I += mass * (d @ d * np.eye(3) - np.outer(d, d))
    moments, vectors = np.linalg.eigh(I)
    if moments.min() <= 0 or moments.sum() - 2 * moments.max() < -1e-12 * moments.sum():
        raise ConfigError("model_error.payload.mass", f"leaves {error.payload_body} with principal moments "
                                                      f"{moments} kg m^2, not a rigid body: remove less mass")
    if np.linalg.det(vectors) < 0:
        vectors[:, 0] = -vectors[:, 0]
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, vectors.ravel())
    model.body_mass[b], model.body_ipos[b], model.body_inertia[b], model.body_iquat[b] = total, com, moments, quat
