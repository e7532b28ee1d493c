"""The reverse-time planner of Sec. IV-A to IV-C (without MPC): footsteps -> Plan."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.dynamics.horizon import dcm_com_horizon, omega_horizon
from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import ConfigError, InadmissiblePlanError
from tvdcm_ocp.planning.plan import Plan
from tvdcm_ocp.references.com_height import NO_DESCENT, ComHeightDescent, initial_com_height
from tvdcm_ocp.references.footsteps import FootstepPlan
from tvdcm_ocp.references.polynomials import PiecewisePolynomial
from tvdcm_ocp.references.sampled import References, sample_references
from tvdcm_ocp.references.zmp import ZmpParams

OMEGA_MODES = ("time_varying", "constant")


@dataclass(frozen=True)
class PlannerParams:
    """dt: sample period [s]; com_height: CoM height above the stance foot [m]; mass [kg];
    omega_mode: "time_varying" (eqs. 15-16) or "constant" (omega = sqrt(g / com_height), Fig. 5);
    zmp: where the ZMP travels on each sole; moments: desired (tau_x, tau_y)(t) [N m] or None;
    com_height_descent: the CoM height's early descent onto lower footholds (default none)."""

    dt: float = 0.005
    com_height: float = 0.85
    mass: float = 90.0
    omega_mode: str = "time_varying"
    zmp: ZmpParams = ZmpParams()
    moments: PiecewisePolynomial | None = None
    com_height_descent: ComHeightDescent = NO_DESCENT

    def __post_init__(self):
        for name in ("dt", "com_height", "mass"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise ConfigError(f"planner.{name}", f"must be a positive number, got {value!r}")
        if self.omega_mode not in OMEGA_MODES:
            raise ConfigError("planner.omega_mode", f"must be one of {', '.join(OMEGA_MODES)}; got {self.omega_mode!r}")
        if self.moments is not None and self.moments.dim != 2:
            raise ConfigError("planner.moments", "must be a 2-D (tau_x, tau_y) trajectory")
        if not isinstance(self.com_height_descent, ComHeightDescent):
            raise ConfigError("planner.com_height_descent", f"must be a ComHeightDescent, got {self.com_height_descent!r}")


def terminal_dcm(footsteps: FootstepPlan, ecmp_final: np.ndarray, lam_final: float) -> np.ndarray:
    """DCM at rest above the centre of the final double-support polygon (3,) [m].

    lam_final: omega^2 - omega_dot at t_f; at rest the DCM coincides with the VRP (eq. 11).
    """
    left, right = footsteps.final_feet()
    centre = 0.5 * (left.sole_center(footsteps.sole) + right.sole_center(footsteps.sole))
    return np.array([centre[0], centre[1], ecmp_final[2] + GRAVITY / lam_final])


def initial_com(footsteps: FootstepPlan, com_height: float) -> np.ndarray:
    """CoM at t = 0: above the middle of the initial soles, at the nominal height (3,) [m].

    com_height: the planner's CoM height above the stance foot [m]."""
    centre = 0.5 * (footsteps.initial_left.sole_center(footsteps.sole)
                    + footsteps.initial_right.sole_center(footsteps.sole))
    return np.array([centre[0], centre[1], initial_com_height(footsteps, com_height)])


def plan_omega(refs: References, mode: str, com_height: float) -> tuple[np.ndarray, np.ndarray]:
    """omega, omega_dot (N,) by reverse-time RK2 of eq. 16 from omega_f = alpha(t_f), or constant."""
    n = refs.t.size
    if mode == "constant":
        return np.full(n, math.sqrt(GRAVITY / com_height)), np.zeros(n)
    omega_f = math.sqrt(refs.alpha2[-1])
    res = omega_horizon(n)(refs.alpha2[None, :], omega_f, refs.dt)
    omega, omega_dot = (np.asarray(r).ravel() for r in res)
    bad = np.flatnonzero(~np.isfinite(omega) | (omega <= 0))
    if bad.size:
        k = bad[0]
        raise InadmissiblePlanError("planner.dt", f"reverse-time omega integration left omega > 0 (omega = {omega[k]:.3g}); "
                                    "reduce dt", float(refs.t[k]))
    return omega, omega_dot


def plan_from_references(footsteps: FootstepPlan, refs: References, params: PlannerParams) -> Plan:
    """Sec. IV-B and IV-C: omega, then VRP (eq. 11), DCM (eq. 17, reverse) and CoM (eq. 7, forward)."""
    omega, omega_dot = plan_omega(refs, params.omega_mode, params.com_height)
    n = refs.t.size
    lam_f = omega[-1] ** 2 - omega_dot[-1]
    xi_f = terminal_dcm(footsteps, refs.ecmp[-1], lam_f)
    x0 = initial_com(footsteps, params.com_height)
    out = dcm_com_horizon(n)(omega[None, :], omega_dot[None, :], refs.ecmp.T, xi_f, x0, params.mass, refs.dt)
    vrp, dcm, dcm_dot, com, com_dot, com_ddot, force = (np.asarray(o).T for o in out)
    return Plan(
        t=refs.t, omega=omega, omega_dot=omega_dot, alpha=np.sqrt(refs.alpha2), zmp=refs.zmp, ecmp=refs.ecmp,
        vrp=vrp, dcm=dcm, dcm_dot=dcm_dot, com=com, com_dot=com_dot, com_ddot=com_ddot, force=force,
        com_height_ref=refs.com_height, phase=refs.phase, step_index=refs.step_index,
        dt=refs.dt, mass=params.mass, omega_mode=params.omega_mode,
    )


def plan_walk(footsteps: FootstepPlan, params: PlannerParams = PlannerParams()) -> Plan:
    """Footsteps -> references -> reverse-time plan (no MPC)."""
    refs = sample_references(footsteps, dt=params.dt, com_height=params.com_height, mass=params.mass,
                             zmp=params.zmp, moments=params.moments, descent=params.com_height_descent)
    return plan_from_references(footsteps, refs, params)
