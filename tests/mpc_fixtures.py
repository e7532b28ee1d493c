"""Shared fixtures for the MPC tests: random admissible windows and a real reverse-time plan."""

from __future__ import annotations

import numpy as np

from tvdcm_ocp.dynamics import plan_horizon
from tvdcm_ocp.planning.mpc_problem import MpcWindow


def random_window(rng: np.random.Generator, n: int, dt: float = 0.005) -> MpcWindow:
    """Admissible omega (omega >= 2.5, omega^2 - omega_dot >= 2.25) and arbitrary references/initial state."""
    t = np.arange(n + 1) * dt
    amp = rng.uniform(0.0, 0.5)
    freq = rng.uniform(2.0, 8.0)
    phase = rng.uniform(0.0, 2 * np.pi)
    omega = rng.uniform(3.0, 4.5) + amp * np.sin(freq * t + phase)
    omega_dot = amp * freq * np.cos(freq * t + phase)
    dcm = np.cumsum(rng.normal(0, 0.002, (n + 1, 3)), axis=0)
    dcm_dot = rng.normal(0, 0.3, (n + 1, 3))
    vrp = dcm + rng.normal(0, 0.02, (n + 1, 3))
    return MpcWindow(omega, omega_dot, dcm, dcm_dot, vrp, rng.normal(0, 0.1, 3), rng.normal(0, 0.3, 3), dt)


def reverse_time_plan(n: int = 400, dt: float = 0.005):
    """A lateral weight shift with a bouncing CoM height, planned by reverse-time RK2 (eqs. 16-17).

    Returns omega, omega_dot (n,), dcm, dcm_dot, vrp (n, 3).
    """
    t = np.arange(n) * dt
    z = 0.9 + 0.05 * np.sin(2 * np.pi * t)
    zdd = -(2 * np.pi) ** 2 * 0.05 * np.sin(2 * np.pi * t)
    alpha2 = (zdd + 9.81) / z
    s = np.clip((t - 0.5) / 0.3, 0, 1)
    s = 3 * s**2 - 2 * s**3
    ecmp = np.stack([0.2 * s, 0.1 - 0.2 * s, 0 * t])
    out = plan_horizon(n)(alpha2[None], ecmp, np.sqrt(alpha2[-1]), np.array([0.2, -0.1, 0.9]),
                          np.array([0.0, 0.0, 0.9]), 80.0, dt)
    omega, omega_dot, vrp, dcm, dcm_dot = (np.asarray(o) for o in out[:5])
    return omega.ravel(), omega_dot.ravel(), dcm.T, dcm_dot.T, vrp.T
