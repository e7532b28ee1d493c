"""Joint encoders with noise, and the Kalman filter on the joint velocities (paper, Sec. V).

The simulator's joint positions and velocities reach the controller through :class:`JointSensing`:
white Gaussian noise of ``q_std`` [rad] and ``v_std`` [rad/s] is added (seeded, reproducible), and
a Kalman filter per joint estimates (q, q_dot) from both measurements with a constant-velocity model
driven by white acceleration of ``accel_std`` [rad/s^2]:

    x_{k+1} = A x_k + w,  A = [[1, dt], [0, 1]],  Q = accel_std^2 [[dt^4/4, dt^3/2], [dt^3/2, dt^2]]
    y_k = x_k + e,        R = diag(q_std^2, v_std^2)

Every joint has the same model, so the gain is the steady-state one of the discrete Riccati
equation, computed once (:func:`steady_state_gain`, by iterating it to convergence). The floating
base (pelvis pose and twist, an IMU/estimator's job) reaches the controller unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.errors import ConfigError


@dataclass(frozen=True)
class SensorNoise:
    """q_std [rad], v_std [rad/s]: encoder noise; accel_std [rad/s^2]: the filter's process noise;
    filter: estimate with the Kalman filter (False: the raw noisy measurement); seed."""

    q_std: float = 0.0
    v_std: float = 0.0
    accel_std: float = 50.0
    filter: bool = True
    seed: int = 0

    def __post_init__(self):
        for name, top in (("q_std", 0.1), ("v_std", 10.0), ("accel_std", 1e4)):
            v = float(getattr(self, name))
            if not math.isfinite(v) or not 0.0 <= v <= top:
                raise ConfigError(f"sensing.{name}", f"must lie in [0, {top:g}], got {v:g}")
        if self.accel_std <= 0:
            raise ConfigError("sensing.accel_std", f"must be positive, got {self.accel_std:g}")
        if isinstance(self.seed, bool) or int(self.seed) != self.seed or self.seed < 0:
            raise ConfigError("sensing.seed", f"must be a non-negative integer, got {self.seed!r}")

    @property
    def is_exact(self) -> bool:
        return self.q_std == 0.0 and self.v_std == 0.0


def steady_state_gain(dt: float, q_std: float, v_std: float, accel_std: float,
                      tol: float = 1e-14, max_iter: int = 100_000) -> np.ndarray:
    """(2, 2) Kalman gain of the model above at its steady state (discrete Riccati iteration)."""
    a = np.array([[1.0, dt], [0.0, 1.0]])
    q = accel_std**2 * np.array([[dt**4 / 4, dt**3 / 2], [dt**3 / 2, dt**2]])
    r = np.diag([max(q_std, 1e-9) ** 2, max(v_std, 1e-9) ** 2])  # a noiseless channel: nearly trusted
    p = q.copy()
    for _ in range(max_iter):
        prior = a @ p @ a.T + q
        gain = prior @ np.linalg.inv(prior + r)
        post = (np.eye(2) - gain) @ prior
        if np.abs(post - p).max() <= tol * max(1.0, np.abs(p).max()):
            return gain
        p = post
    raise ConfigError("sensing", "the Kalman filter's Riccati iteration did not converge")


class JointSensing:
    """``(q, v) -> (q_est, v_est)``: noisy joints, filtered; base coordinates passed through.

    q (nq,), v (nv,) in Pinocchio's order with a free-flyer: joints are q[7:], v[6:]."""

    def __init__(self, noise: SensorNoise, dt: float, n_joints: int):
        self.noise = noise
        self.rng = np.random.default_rng(noise.seed)
        self.gain = None if noise.is_exact else steady_state_gain(dt, noise.q_std, noise.v_std, noise.accel_std)
        self.dt = dt
        self.n = n_joints
        self.state: np.ndarray | None = None  # (2, n): filtered q and q_dot of the joints

    def __call__(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.noise.is_exact:
            return q, v
        n = self.n
        y = np.vstack([q[7:] + self.noise.q_std * self.rng.standard_normal(n),
                       v[6:] + self.noise.v_std * self.rng.standard_normal(n)])
        if not self.noise.filter:
            est = y
        elif self.state is None:
            est = y  # first tick: the measurement is the estimate
        else:
            prior = np.vstack([self.state[0] + self.dt * self.state[1], self.state[1]])
            est = prior + self.gain @ (y - prior)
        self.state = est
        q_out, v_out = q.copy(), v.copy()
        q_out[7:], v_out[6:] = est[0], est[1]
        return q_out, v_out
