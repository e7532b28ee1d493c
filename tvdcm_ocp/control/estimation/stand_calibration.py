"""Mass and horizontal CoM of the real robot from the contact forces it stands on.

Over a window [t_a, t_b] of a still stand (T = t_b - t_a) Newton's law for the whole robot, with the
measured sole forces f_L, f_R (world frame, on the soles) and its true mass m,

    d/dt (m c_dot) = f_L + f_R - m g e_z,

integrates (impulse = change of momentum) to the mass

    m = int (f_L,z + f_R,z) dt / (g T + c_dot_z(t_b) - c_dot_z(t_a))                        (1)

exact for any motion of the CoM. About the world origin O the angular momentum L_O = m c x c_dot + k_G
(k_G: about the CoM) changes by the moment of the contact forces and of gravity; with every contact at
the sole height z_0, the total normal force F_z and the centre of pressure p of all sole contacts,

    dL_O,x/dt = F_z p_y - z_0 F_y - m g c_y,     dL_O,y/dt = z_0 F_x - F_z p_x + m g c_x,

so the time-mean of the true CoM over the window is, again exactly for any motion,

    c_x_mean = (int (F_z p_x - z_0 F_x) dt + Delta L_O,y) / (m g T)
    c_y_mean = (int (F_z p_y - z_0 F_y) dt - Delta L_O,x) / (m g T)                          (2)

(still: c_xy = p_xy). c_dot and k_G are the model's, the true ones up to the model's mass distribution
and ~0 on a still stand; the integrals are sums over the control ticks (rectangles). The model's
error is the measured minus the model's CoM averaged over the same ticks. The CoM height is not
observable from one posture (every vertical line through the CoM gives the same forces): not estimated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import ConfigError, TvdcmError


@dataclass(frozen=True)
class StandCalibration:
    """``enabled``: stand still before the walk and correct the controller's model by what the contact
    forces measure (off: the model as given, the walk unchanged); ``duration``: the stand [s]
    (0.2 .. 10); ``window``: its last part averaged [s] (0.05 .. duration), after the robot settled."""

    enabled: bool = False
    duration: float = 1.5
    window: float = 0.75

    def __post_init__(self):
        if not isinstance(self.enabled, bool):
            raise ConfigError("estimation.calibrate", f"must be true or false, got {self.enabled!r}")
        if not math.isfinite(self.duration) or not 0.2 <= self.duration <= 10.0:
            raise ConfigError("estimation.stand_time", f"must lie in [0.2, 10] s, got {self.duration}")
        if not math.isfinite(self.window) or not 0.05 <= self.window <= self.duration:
            raise ConfigError("estimation.window", f"must lie in [0.05, stand_time = {self.duration:g}] s, "
                                                   f"got {self.window}; shorten it or stand longer")


@dataclass(frozen=True)
class MassEstimate:
    """mass [kg] (eq. 1); com_xy (2,) [m] the measured horizontal CoM (eq. 2); model_mass [kg] and
    model_com_xy (2,) [m] the controller's model over the same window; samples: ticks averaged."""

    mass: float
    com_xy: np.ndarray
    model_mass: float
    model_com_xy: np.ndarray
    samples: int

    @property
    def mass_ratio(self) -> float:
        """measured / model mass [-]."""
        return self.mass / self.model_mass

    @property
    def com_offset(self) -> np.ndarray:
        """(3,) measured minus model CoM [m], world frame; z = 0 (not observable)."""
        return np.array([*(self.com_xy - self.model_com_xy), 0.0])

    def as_dict(self) -> dict:
        return {"mass_kg": self.mass, "model_mass_kg": self.model_mass, "mass_ratio": self.mass_ratio,
                "com_offset_m": self.com_offset.tolist(), "samples": self.samples}


def estimate_from_stand(forces: np.ndarray, cop: np.ndarray, sole_height: np.ndarray, com: np.ndarray,
                        com_velocity: np.ndarray, angular_momentum: np.ndarray, dt: float,
                        model_mass: float) -> MassEstimate:
    """The estimate from n ticks of a stand, one every dt [s]: forces (n, 2, 3) the measured force on
    each sole [N]; cop (n, 2) the centre of pressure of all sole contacts [m]; sole_height (n,) z_0 [m];
    com, com_velocity, angular_momentum (n + 1, 3): the model's CoM [m], its velocity [m/s] and k_G
    [kg m^2/s] at the ticks' starts and after the last one (eqs. 1-2 take their changes over the n
    periods); model_mass [kg]."""
    forces, cop = np.asarray(forces, dtype=float), np.asarray(cop, dtype=float)
    z0 = np.asarray(sole_height, dtype=float)
    com, velocity = np.asarray(com, dtype=float), np.asarray(com_velocity, dtype=float)
    k_g = np.asarray(angular_momentum, dtype=float)
    n = forces.shape[0]
    shapes = (forces.shape, cop.shape, z0.shape, com.shape, velocity.shape, k_g.shape)
    if shapes != ((n, 2, 3), (n, 2), (n,), (n + 1, 3), (n + 1, 3), (n + 1, 3)):
        raise TvdcmError(f"stand calibration: forces (n, 2, 3), cop (n, 2), sole_height (n,) and the CoM, its "
                         f"velocity and k_G (n + 1, 3) expected, got {', '.join(map(str, shapes))}")
    arrays = (forces, cop, z0, com, velocity, k_g)
    if n < 10 or not all(np.isfinite(a).all() for a in arrays):
        raise TvdcmError(f"stand calibration: {n} ticks with finite forces and a centre of pressure are needed "
                         "(at least 10): the robot did not stand on its soles through the window")
    total = forces.sum(axis=1)  # (n, 3)
    fz = total[:, 2]
    T = n * dt
    mass = float(fz.sum() * dt / (GRAVITY * T + velocity[-1, 2] - velocity[0, 2]))  # eq. 1
    if not (math.isfinite(mass) and mass > 0):
        raise TvdcmError(f"stand calibration: the contact forces give a mass of {mass} kg; the robot was not standing")
    L_O = mass * np.cross(com, velocity) + k_g
    dL = L_O[-1] - L_O[0]
    moment = ((fz[:, None] * cop - z0[:, None] * total[:, :2]).sum(axis=0)) * dt
    com_xy = np.array([moment[0] + dL[1], moment[1] - dL[0]]) / (mass * GRAVITY * T)  # eq. 2
    return MassEstimate(mass, com_xy, float(model_mass), com[:-1, :2].mean(axis=0), n)
