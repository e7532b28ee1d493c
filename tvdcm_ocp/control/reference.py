"""What the controller tracks each tick: a :class:`ControlTarget` from any
``(t, measurement) -> ControlTarget`` (open-loop references ignore the :class:`Measurement`).

Balance uses :class:`~tvdcm_ocp.control.balance_reference.CoMWaypointReference`; walking samples a
planned trajectory with :class:`PlanSampler` (arrays t, dcm, dcm_dot, omega, omega_dot of the plan).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tvdcm_ocp.control.dcm_controller import DcmReference
from tvdcm_ocp.errors import ConfigError




@dataclass(frozen=True)
class Measurement:
    """What a reactive reference sees each tick (world frame, SI units).

    com, com_velocity: (3,) [m], [m/s]; sole_positions: (2, 3) sole-frame origins, left then
    right [m]; sole_yaws: (2,) [rad]; sole_forces: (2, 3) contact force measured on each sole [N];
    vrp_command: (3,) VRP the DCM law commanded at the previous tick [m] (NaN before the first).
    """

    com: np.ndarray
    com_velocity: np.ndarray
    sole_positions: np.ndarray
    sole_yaws: np.ndarray
    sole_forces: np.ndarray
    vrp_command: np.ndarray


@dataclass(frozen=True)
class ControlTarget:
    """One instant: the DCM sample, the contact state (left, right), swing-foot targets
    ({"left"|"right": (pin.SE3 pose, velocity (6,), acceleration (6,))}, world-aligned) and the
    desired pelvis and torso orientations (3, 3) (e.g. the walking direction's yaw) and a bound
    on each foot's total normal force [N] (for smooth unloading and loading of a foot)."""

    dcm: DcmReference
    stance: tuple[bool, bool] = (True, True)
    foot_targets: dict = field(default_factory=dict)
    pelvis_rotation: np.ndarray | None = None  # None: level, world-aligned
    torso_rotation: np.ndarray | None = None
    normal_force_limit: tuple[float, float] = (np.inf, np.inf)
    info: dict = field(default_factory=dict)  # scalars/arrays the loop logs as "ref_<key>"


class PlanSampler:
    """Linear interpolation of a DCM plan; held constant outside [t[0], t[-1]].

    t: (N,) strictly increasing [s]; dcm, dcm_dot: (N, 3) [m], [m/s]; omega, omega_dot: (N,)
    [1/s], [1/s^2]; stance: optional (N, 2) booleans (sampled, not interpolated: the value of the
    last sample at or before t). The plan is validated once: omega > 0 and omega - omega_dot/omega > 0,
    every number finite; ``checked``: its planner has already refused any plan that is not (the
    compiled planner does), so only the shapes are checked (a re-plan mid-step installs a sampler on
    a control tick).
    """

    def __init__(self, t, dcm, dcm_dot, omega, omega_dot, stance=None, checked: bool = False):
        self.t = np.asarray(t, dtype=float)
        self.dcm = np.asarray(dcm, dtype=float)
        self.dcm_dot = np.asarray(dcm_dot, dtype=float)
        self.omega = np.asarray(omega, dtype=float)
        self.omega_dot = np.asarray(omega_dot, dtype=float)
        n = self.t.shape[0]
        if self.t.ndim != 1 or n < 2 or (not checked and (self.t[1:] <= self.t[:-1]).any()):
            raise ConfigError("plan.t", "must be a strictly increasing array of at least 2 times")
        named = (("dcm", self.dcm, (n, 3)), ("dcm_dot", self.dcm_dot, (n, 3)), ("omega", self.omega, (n,)),
                 ("omega_dot", self.omega_dot, (n,)))
        for name, arr, shape in named:
            if arr.shape != shape:
                raise ConfigError(f"plan.{name}", f"must have shape {shape}, got {arr.shape}")
        for name, arr, _ in () if checked else named:
            if not np.isfinite(arr).all():
                raise ConfigError(f"plan.{name}", "must be finite")
        self._rows = None  # (N, 8) packed on the first reference(): a controller that only asks omega_at never needs them
        if not checked and (self.omega.min() <= 0 or (self.omega * self.omega - self.omega_dot).min() <= 0):  # omega^2 - omega_dot = alpha^2
            bad = np.flatnonzero((self.omega <= 0) | (self.omega - self.omega_dot / np.where(self.omega > 0, self.omega, 1) <= 0))
            raise ConfigError("plan.omega", f"uncontrollable DCM (omega <= 0 or omega - omega_dot/omega <= 0) "
                                            f"at t = {self.t[bad[0]]:.3f} s")
        self.stance = None if stance is None else np.asarray(stance, dtype=bool)
        if self.stance is not None and self.stance.shape != (n, 2):
            raise ConfigError("plan.stance", f"must have shape {(n, 2)}, got {self.stance.shape}")

    def _segment(self, t: float) -> tuple[int, float]:
        tt = self.t
        if t <= tt[0]:
            return 0, 0.0
        if t >= tt[-1]:
            return len(tt) - 2, 1.0
        i = int(np.searchsorted(tt, t, side="right") - 1)
        return i, (t - tt[i]) / (tt[i + 1] - tt[i])

    def reference(self, t: float) -> DcmReference:
        """The DCM sample at t [s] (one interpolation of the packed rows)."""
        if self._rows is None:
            rows = self._rows = np.empty((self.t.shape[0], 8))  # one interpolation per reference
            rows[:, 0:3], rows[:, 3:6], rows[:, 6], rows[:, 7] = self.dcm, self.dcm_dot, self.omega, self.omega_dot
        i, s = self._segment(t)
        row = (1 - s) * self._rows[i] + s * self._rows[i + 1]
        return DcmReference(row[0:3], row[3:6], float(row[6]), float(row[7]))

    def omega_at(self, t: float) -> tuple[float, float]:
        """(omega [1/s], omega_dot [1/s^2]) at t [s], interpolated as :meth:`reference` does."""
        i, s = self._segment(t)
        w, wd = self.omega, self.omega_dot
        return float((1 - s) * w[i] + s * w[i + 1]), float((1 - s) * wd[i] + s * wd[i + 1])

    def __call__(self, t: float, measurement: Measurement | None = None) -> ControlTarget:
        ref = self.reference(t)
        if self.stance is None:
            return ControlTarget(ref)
        i, s = self._segment(t)
        k = i + 1 if s >= 1.0 else i
        return ControlTarget(ref, (bool(self.stance[k, 0]), bool(self.stance[k, 1])))
