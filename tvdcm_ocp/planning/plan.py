"""The plan: every planned signal on the grid, and its file format.

Plan file (``.npz``, written by :meth:`Plan.save`, read by :meth:`Plan.load`), SI units, N samples:

=================  ========  ==========================================================
key                shape     meaning
=================  ========  ==========================================================
t                  (N,)      sample times [s], t_k = k dt
dt, mass           ()        sample period [s], robot mass [kg]
omega, omega_dot   (N,)      natural frequency of the time-varying DCM [1/s], its rate [1/s^2]
alpha              (N,)      LIPM frequency sqrt((zdd + g)/(z - z_ecmp)) of the references [1/s]
zmp, ecmp, vrp     (N, 3)    ZMP, eCMP (eq. 14) and VRP (eq. 11) [m]
dcm, dcm_dot       (N, 3)    DCM [m] and its velocity [m/s] (eq. 10)
com, com_dot       (N, 3)    CoM [m], [m/s] integrated forward with eq. 7
com_ddot           (N, 3)    CoM acceleration [m/s^2] from eq. 9
force              (N, 3)    commanded total contact force m (xdd + g) [N]
com_height_ref     (N, 3)    nominal world-frame CoM z, zd, zdd [m, m/s, m/s^2]
phase              (N,)      0 double support, 1 single support
step_index         (N,)      footstep index of each sample, -1 in the final double support
omega_mode         ()        "time_varying" or "constant"
format_version     ()        1
=================  ========  ==========================================================
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tvdcm_ocp._atomic import atomic_write
from tvdcm_ocp.errors import ConfigError

FORMAT_VERSION = 1

_ARRAYS = ("t", "omega", "omega_dot", "alpha", "zmp", "ecmp", "vrp", "dcm", "dcm_dot", "com", "com_dot",
           "com_ddot", "force", "com_height_ref", "phase", "step_index")


@dataclass(frozen=True)
class Plan:
    """A planned trajectory (see the module docstring for every field's shape and unit)."""

    t: np.ndarray
    omega: np.ndarray
    omega_dot: np.ndarray
    alpha: np.ndarray
    zmp: np.ndarray
    ecmp: np.ndarray
    vrp: np.ndarray
    dcm: np.ndarray
    dcm_dot: np.ndarray
    com: np.ndarray
    com_dot: np.ndarray
    com_ddot: np.ndarray
    force: np.ndarray
    com_height_ref: np.ndarray
    phase: np.ndarray
    step_index: np.ndarray
    dt: float
    mass: float
    omega_mode: str = "time_varying"
    extra: dict[str, np.ndarray] = field(default_factory=dict)  # keys added by later stages (MPC, ...)

    def __post_init__(self):
        n = np.asarray(self.t).shape[0]
        for name in _ARRAYS:
            value = getattr(self, name)
            if type(value) is not np.ndarray:  # arrays are kept as given (no per-field re-wrap)
                value = np.asarray(value)
                object.__setattr__(self, name, value)
            if value.shape[0] != n:
                raise ConfigError(f"plan.{name}", f"has {value.shape[0]} samples, expected {n}")

    @property
    def n(self) -> int:
        return int(self.t.shape[0])

    def replace(self, **changes) -> "Plan":
        return dataclasses.replace(self, **changes)

    def arrays(self) -> dict[str, np.ndarray]:
        """Every key of the plan file."""
        out = {name: getattr(self, name) for name in _ARRAYS}
        out.update(dt=np.float64(self.dt), mass=np.float64(self.mass), omega_mode=np.str_(self.omega_mode),
                   format_version=np.int64(FORMAT_VERSION))
        out.update(self.extra)
        return out

    def save(self, path: Path) -> Path:
        """Write the plan file atomically."""
        arrays = self.arrays()
        return atomic_write(Path(path), lambda p: np.savez_compressed(p, **arrays), ".npz")

    @classmethod
    def load(cls, path: Path) -> "Plan":
        with np.load(Path(path), allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        version = int(arrays.pop("format_version", -1))
        if version != FORMAT_VERSION:
            raise ConfigError(str(path), f"plan format version {version}, this toolbox reads {FORMAT_VERSION}")
        kw = {name: arrays.pop(name) for name in _ARRAYS}
        return cls(**kw, dt=float(arrays.pop("dt")), mass=float(arrays.pop("mass")),
                   omega_mode=str(arrays.pop("omega_mode")), extra=arrays)
