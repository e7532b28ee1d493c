"""References sampled on the planning grid, with the admissibility check alpha^2 > 0 (eq. 13)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import ConfigError, InadmissiblePlanError
from tvdcm_ocp.references.com_height import NO_DESCENT, ComHeightDescent, com_height_trajectory
from tvdcm_ocp.references.footsteps import FootstepPlan
from tvdcm_ocp.references.polynomials import PiecewisePolynomial
from tvdcm_ocp.references.zmp import ZmpParams, ecmp_from_zmp, zmp_trajectory


@dataclass(frozen=True)
class References:
    """Everything the planner needs, on the grid t_k = k dt.

    t: (N,) [s]; zmp, ecmp: (N, 3) [m]; com_height: (N, 3) nominal z, zd, zdd of the CoM
    [m, m/s, m/s^2]; moments: (N, 2) desired tau_x, tau_y about the CoM [N m];
    alpha2: (N,) squared LIPM frequency (eq. 13) [1/s^2]; phase: (N,) 0 double, 1 single support;
    step_index: (N,) footstep of each sample, -1 in the final double support.
    """

    t: np.ndarray
    zmp: np.ndarray
    ecmp: np.ndarray
    com_height: np.ndarray
    moments: np.ndarray
    alpha2: np.ndarray
    phase: np.ndarray
    step_index: np.ndarray

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])


def time_grid(duration: float, dt: float) -> np.ndarray:
    """Samples k dt, k = 0..N-1, covering [0, duration] (the last one at or just before duration)."""
    if not math.isfinite(dt) or dt <= 0:
        raise ConfigError("planner.dt", f"must be positive, got {dt}")
    n = int(math.floor(duration / dt + 1e-9)) + 1
    if n < 2:
        raise ConfigError("planner.dt", f"{dt:g} s is longer than the whole plan ({duration:g} s)")
    return dt * np.arange(n)


def _field_for(plan: FootstepPlan, step_index: int) -> str:
    return "footsteps.final" if step_index < 0 else f"footsteps.steps[{step_index}]"


def references_from_height(
    plan: FootstepPlan,
    t: np.ndarray,
    com_height: np.ndarray,
    *,
    mass: float,
    zmp: ZmpParams = ZmpParams(),
    moments: PiecewisePolynomial | None = None,
    check: bool = True,
) -> References:
    """References on the grid t (N,) for a given CoM height z, zd, zdd (N, 3).

    check: raise InadmissiblePlanError naming the footstep where the CoM is not above the eCMP or
    descends faster than free fall (alpha^2 <= 0 makes the DCM uncontrollable); False leaves such
    samples in (alpha2 <= 0 or non-finite there) for a solver that repairs the height.
    """
    if not math.isfinite(mass) or mass <= 0:
        raise ConfigError("planner.mass", f"must be positive, got {mass}")
    phases = plan.phases()
    ends = np.array([p.t1 for p in phases])
    which = np.minimum(np.searchsorted(ends, t, side="right"), len(phases) - 1)
    phase = np.array([int(phases[i].kind) for i in which], dtype=np.int8)
    step_index = np.array([phases[i].step_index for i in which], dtype=np.int32)

    zmp_xyz = zmp_trajectory(plan, zmp)(t)
    z, zd, zdd = com_height.T
    tau = np.zeros((t.size, 2)) if moments is None else moments(t)
    if tau.shape != (t.size, 2) or not np.all(np.isfinite(tau)):
        raise ConfigError("planner.moments", "must give finite (tau_x, tau_y) at every sample")
    ecmp = ecmp_from_zmp(zmp_xyz, tau if moments is not None else None, mass, zdd)

    gap = z - ecmp[:, 2]
    if check:
        bad = np.flatnonzero(gap <= 0)
        if bad.size:
            k = bad[0]
            raise InadmissiblePlanError(
                _field_for(plan, int(step_index[k])),
                f"CoM height {z[k]:.3f} m is not above the eCMP ({ecmp[k, 2]:.3f} m)", float(t[k]))
        bad = np.flatnonzero(zdd + GRAVITY <= 0)
        if bad.size:
            k = bad[0]
            raise InadmissiblePlanError(
                f"{_field_for(plan, int(step_index[k]))}.ss_duration",
                f"CoM descends faster than free fall (zdd = {zdd[k]:.2f} m/s^2 <= -g); "
                "lengthen the single support or lower the step", float(t[k]))
    with np.errstate(divide="ignore", invalid="ignore"):
        alpha2 = (zdd + GRAVITY) / gap  # eq. 13
    return References(t, zmp_xyz, ecmp, np.array(com_height, dtype=float), tau, alpha2, phase, step_index)


def sample_references(
    plan: FootstepPlan,
    *,
    dt: float,
    com_height: float,
    mass: float,
    zmp: ZmpParams = ZmpParams(),
    moments: PiecewisePolynomial | None = None,
    check: bool = True,
    descent: ComHeightDescent = NO_DESCENT,
) -> References:
    """Sample ZMP, eCMP (eq. 14), the nominal quintic CoM height and alpha^2 (eq. 13) on the
    planning grid; ``check`` as in :func:`references_from_height`; ``descent``: the CoM height's
    early descent onto lower footholds (:class:`~tvdcm_ocp.references.com_height.ComHeightDescent`)."""
    if not math.isfinite(com_height) or com_height <= 0:
        raise ConfigError("planner.com_height", f"must be positive, got {com_height}")
    t = time_grid(plan.duration, dt)
    height = com_height_trajectory(plan, com_height, descent)
    z = np.column_stack([height(t, d)[:, 0] for d in range(3)])
    return references_from_height(plan, t, z, mass=mass, zmp=zmp, moments=moments, check=check)
