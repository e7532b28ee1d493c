"""Online: the vertical force the model gets wrong, from the measured contact forces while walking.

The controller's model (mass m) says m c_ddot = F - m g e_z; the real robot obeys it up to a force d,

    d/dt p = F - m g e_z + d,      p = m c_dot (the model's linear momentum),  F = f_L + f_R (measured),

which for a robot of true mass m' is d = (m - m') (g e_z + c_ddot): the weight the model carries
that the robot lacks (and more: an unmodelled vertical push). The momentum observer (residual r,
gain K [1/s]) never differentiates the velocity:

    I_{k+1} = I_k + (F_k - m g e_z + r_k) dt,      r_{k+1} = K (p_{k+1} - p_0 - I_{k+1})      (3)

With the momentum update p_{k+1} = p_k + (F_k - m g e_z + d) dt it is r_{k+1} = r_k + K dt (d - r_k):
for a constant d, r_k = d (1 - (1 - K dt)^k), first order in continuous time, r = d (1 - exp(-K t)).
Only the vertical row is fed back (the DCM law's PI takes the horizontal): the momentum rate asked
of the whole-body QP is l_dot_d - r_z e_z, so the contact forces carry the robot's weight, not the
model's. m - r_z / g is the mass the walk measures (exact when c_ddot averages to zero).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import ConfigError


@dataclass(frozen=True)
class ObserverSettings:
    """``enabled``: feed eq. 3 back while walking (off: the momentum rate as the DCM law commands it);
    ``gain``: K [1/s] (time constant 1 / K), below 1 / dt of the control tick."""

    enabled: bool = False
    gain: float = 20.0

    def __post_init__(self):
        if not isinstance(self.enabled, bool):
            raise ConfigError("estimation.observer", f"must be true or false, got {self.enabled!r}")
        if not math.isfinite(self.gain) or self.gain <= 0:
            raise ConfigError("estimation.observer_gain", f"must be a positive number [1/s], got {self.gain}")


class VerticalForceObserver:
    """Eq. 3 on the vertical axis for a model of ``mass`` [kg] with ``gain`` K [1/s] (0 < K dt < 1),
    one update per control tick of ``dt`` [s]. :meth:`__call__` takes the tick's commanded momentum
    rate and returns it compensated."""

    def __init__(self, mass: float, gain: float, dt: float):
        if not math.isfinite(gain) or gain <= 0 or gain * dt >= 1.0:
            raise ConfigError("estimation.observer_gain", f"must lie in (0, 1 / dt = {1.0 / dt:g}) 1/s (a first-order "
                                                          f"observer of the control tick), got {gain}")
        self.mass, self.gain, self.dt = float(mass), float(gain), float(dt)
        self.residual = 0.0  # r_z [N]
        self._integral = 0.0  # I_z [N s]
        self._p0: float | None = None

    @property
    def measured_mass(self) -> float:
        """m - r_z / g [kg]."""
        return self.mass - self.residual / GRAVITY

    def update(self, contact_force_z: float, com_velocity_z: float) -> float:
        """Advance eq. 3 by one tick from the measured total normal force [N] and the model's vertical
        CoM velocity [m/s] at this tick's start; returns r_z [N] for this tick."""
        p = self.mass * com_velocity_z
        if self._p0 is None:
            self._p0 = p
        else:
            self.residual = self.gain * (p - self._p0 - self._integral)
        self._integral += (contact_force_z - self.mass * GRAVITY + self.residual) * self.dt
        return self.residual

    def __call__(self, momentum_rate: np.ndarray, contact_forces: np.ndarray, com_velocity: np.ndarray) -> np.ndarray:
        """momentum_rate (3,) [N] less r_z e_z, for the measured sole forces (2, 3) [N] and the model's
        CoM velocity (3,) [m/s]; a non-finite input leaves the state as it was and the command unchanged."""
        fz, vz = float(contact_forces[0][2] + contact_forces[1][2]), float(com_velocity[2])
        if not (math.isfinite(fz) and math.isfinite(vz)):
            return momentum_rate
        r = self.update(fz, vz)
        out = np.array(momentum_rate, dtype=float)
        out[2] -= r
        return out
