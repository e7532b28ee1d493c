"""Dynamic similarity: carrying defaults tuned on one robot to another.

Two walkers under the same gravity are dynamically similar when lengths scale by the ratio of
their legs, lambda = L / L_ref, and times by the ratio of their pendulum time constants 1/omega,
omega = sqrt(g / z) with z the standing CoM height (eq. 7 with omega constant): then speeds scale
by lambda * omega_ref / omega, accelerations by lambda (omega / omega_ref)^2, stiffness gains
[1/s^2] by (omega / omega_ref)^2, damping and DCM gains [1/s] by omega / omega_ref, and forces by
the mass ratio mu = m / m_ref (a force threshold is a fraction of m g; a least-squares weight on
a force residual by 1 / mu^2, so that the whole-body QP trades forces against accelerations as it
does for the reference robot). For the reference robot
itself every ratio is exactly 1, so its defaults are its own numbers, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.robot.model import Robot


def natural_frequency(com_height: float) -> float:
    """omega = sqrt(g / z) [1/s] of a CoM ``com_height`` [m] above its support (eq. 7, omega_dot = 0)."""
    return math.sqrt(GRAVITY / com_height)


@dataclass(frozen=True)
class Similarity:
    """length: L / L_ref (leg lengths) [-]; rate: omega / omega_ref (standing CoM heights) [-];
    mass: m / m_ref [-]."""

    length: float
    rate: float
    mass: float

    @classmethod
    def between(cls, robot: Robot, reference: Robot) -> "Similarity":
        g, r = robot.geometry, reference.geometry
        return cls(length=g.leg_length / r.leg_length,
                   rate=natural_frequency(g.com_height) / natural_frequency(r.com_height),
                   mass=robot.mass / reference.mass)

    def distance(self, value: float) -> float:
        """A length [m]."""
        return value * self.length

    def duration(self, value: float) -> float:
        """A time [s]."""
        return value / self.rate

    def speed(self, value: float) -> float:
        """A velocity [m/s]."""
        return value * self.length * self.rate

    def acceleration(self, value: float) -> float:
        """An acceleration [m/s^2]."""
        return value * self.length * self.rate**2

    def stiffness(self, value: float) -> float:
        """A gain in 1/s^2 (a PD's kp on an acceleration task)."""
        return value * self.rate**2

    def damping(self, value: float) -> float:
        """A gain in 1/s (a PD's kd, the DCM's k_xi)."""
        return value * self.rate

    def force(self, value: float) -> float:
        """A force [N] (equivalently: the same fraction of m g)."""
        return value * self.mass

    def force_weight(self, value: float) -> float:
        """A least-squares weight on a force residual [1/N^2]: the cost keeps its share against the
        acceleration tasks'."""
        return value / self.mass**2

    def moment_weight(self, value: float) -> float:
        """A least-squares weight on a moment residual [1/(N m)^2]."""
        return value / (self.mass * self.length) ** 2
