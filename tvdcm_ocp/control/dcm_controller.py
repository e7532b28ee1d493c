"""Time-varying PI DCM tracking (Sec. IV-D): DCM reference -> commanded VRP -> momentum rate.

    r_vrp = xi - (xi_dot_r + k_xi (xi_r - xi) + k_Xi int (xi_r - xi) dt) / (omega - omega_dot / omega)
    l_dot_d = m (omega^2 - omega_dot) (x - r_vrp)          (VRP definition, eq. 9)

with the measured DCM xi = x + x_dot / omega (eq. 6).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.errors import ConfigError


@dataclass(frozen=True)
class DcmGains:
    """k_xi: proportional gain [1/s]; k_Xi: integral gain [1/s^2]; integral_limit: anti-windup
    bound on each component of int (xi_r - xi) dt [m s]."""

    k_xi: float = 2.0
    k_Xi: float = 0.3
    integral_limit: float = 0.05

    def __post_init__(self):
        for name in ("k_xi", "k_Xi", "integral_limit"):
            v = getattr(self, name)
            if not math.isfinite(v) or v < 0:
                raise ConfigError(f"dcm.{name}", f"must be a non-negative finite number, got {v}")


@dataclass(frozen=True)
class DcmReference:
    """One reference sample: dcm xi_r (3,) [m], dcm_rate (3,) [m/s], omega [1/s], omega_rate [1/s^2]."""

    dcm: np.ndarray
    dcm_rate: np.ndarray
    omega: float
    omega_rate: float = 0.0


@dataclass(frozen=True)
class DcmCommand:
    """vrp (3,) commanded VRP [m]; momentum_rate (3,) l_dot_d [N]; dcm (3,) measured DCM [m];
    error (3,) xi_r - xi [m]."""

    vrp: np.ndarray
    momentum_rate: np.ndarray
    dcm: np.ndarray
    error: np.ndarray


class DcmController:
    """The PI law with its integral state. ``mass``: total robot mass [kg]."""

    def __init__(self, mass: float, gains: DcmGains | None = None):
        if not math.isfinite(mass) or mass <= 0:
            raise ConfigError("robot.mass", f"must be positive, got {mass}")
        self.mass = mass
        self.gains = gains or DcmGains()
        self.integral = np.zeros(3)

    def reset(self) -> None:
        self.integral[:] = 0.0

    def step(self, com: np.ndarray, com_velocity: np.ndarray, ref: DcmReference, dt: float) -> DcmCommand:
        """Advance the integral by dt [s] and return the command for the measured CoM state [m, m/s]."""
        omega, omega_dot = float(ref.omega), float(ref.omega_rate)
        rate = omega - omega_dot / omega  # (omega - omega_dot/omega) of eq. 10
        if omega <= 0 or rate <= 0:
            raise ConfigError("dcm.reference.omega", f"needs omega > 0 and omega - omega_dot/omega > 0, "
                                                     f"got omega = {omega}, omega_dot = {omega_dot}")
        c = np.asarray(com, dtype=float)
        cv = np.asarray(com_velocity, dtype=float)
        rd = np.asarray(ref.dcm_rate, dtype=float)
        xi = c + cv / omega  # eq. 6
        err = np.asarray(ref.dcm, dtype=float) - xi
        if not (np.isfinite(err).all() and np.isfinite(rd).all()):
            # a bad measurement must not poison the integral; the non-finite command makes the
            # whole-body controller fall back
            nan = np.full(3, np.nan)
            return DcmCommand(nan, nan.copy(), xi, err)
        g = self.gains
        self.integral = np.clip(self.integral + err * dt, -g.integral_limit, g.integral_limit)
        vrp = xi - (rd + g.k_xi * err + g.k_Xi * self.integral) / rate
        momentum_rate = self.mass * (omega**2 - omega_dot) * (c - vrp)  # eq. 9 solved for m x_ddot
        return DcmCommand(vrp, momentum_rate, xi, err)
