"""MPC blending of a reverse-time plan (Sec. IV-C): Plan -> Plan.

The reverse-time plan has no initial boundary condition. The MPC window (N steps, plan samples
0 .. N) starts from the measured DCM state and is driven onto the plan; the final plan is the MPC
solution on samples 0 .. N, then the reverse-time plan. Plan file keys added by :func:`blend`:

=================  ======  ==================================================================
dcm_rk2            (K, 3)  DCM of the reverse-time plan alone [m]
dcm_dot_rk2        (K, 3)  its velocity [m/s]
vrp_rk2            (K, 3)  its VRP [m]
mpc_samples        ()      number of leading samples taken from the MPC (N + 1: samples 0 .. N)
=================  ======  ==================================================================

``dcm``, ``dcm_dot`` and ``vrp`` become the blended plan; ``ecmp`` (eq. 11), ``zmp`` (eq. 14 with
the plan's moment offset), ``com``, ``com_dot``, ``com_ddot`` and ``force`` are recomputed from it so
that every relation the plan satisfied still holds (CoM by forward RK2 of eq. 7 from the plan's
initial CoM).
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from tvdcm_ocp.dynamics.symbolic import GRAVITY, com_rk2_forward_step
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.planning.mpc_dense import solve_dense
from tvdcm_ocp.planning.mpc_problem import MpcParams, MpcSolution, MpcWindow
from tvdcm_ocp.planning.plan import Plan
from tvdcm_ocp.planning.riccati import solve_riccati, solve_riccati_casadi
from tvdcm_ocp.planning.support_polygon import phase_polygons
from tvdcm_ocp.planning.zmp_qp import ZmpConstraints, ZmpQpParams, ZmpQpResult, solve_zmp_qp

SOLVERS = {"riccati": solve_riccati, "dense": solve_dense, "riccati_casadi": solve_riccati_casadi}
BLEND_KEYS = ("dcm_rk2", "dcm_dot_rk2", "vrp_rk2", "mpc_samples")


def mpc_window(plan: Plan, params: MpcParams, xi0=None, xi_dot0=None) -> MpcWindow:
    """Window over plan samples 0 .. N; initial state defaults to the plan's own sample 0.

    xi0, xi_dot0: (3,) measured DCM [m] and DCM velocity [m/s].
    Raises ConfigError(``horizon``) when N + 1 exceeds the plan's samples.
    """
    xi0 = plan.dcm[0] if xi0 is None else xi0
    xi_dot0 = plan.dcm_dot[0] if xi_dot0 is None else xi_dot0
    return MpcWindow.from_plan_arrays(params.horizon, plan.omega, plan.omega_dot, plan.dcm, plan.dcm_dot,
                                      plan.vrp, xi0, xi_dot0, plan.dt)


def solve_mpc(window: MpcWindow, params: MpcParams, solver: str = "riccati") -> MpcSolution:
    """Unconstrained MPC of eq. 19; solver: "riccati" (O(N), default), "dense" (paper), "riccati_casadi"."""
    if solver not in SOLVERS:
        raise ConfigError("mpc.solver", f"must be one of {', '.join(SOLVERS)}; got {solver!r}")
    return SOLVERS[solver](window, params)


@lru_cache(maxsize=None)
def _com_forward(n: int) -> ca.Function:
    return com_rk2_forward_step.mapaccum("com_fwd", n - 1)


def blend(plan: Plan, solution: MpcSolution) -> Plan:
    """The plan with samples 0 .. N replaced by the MPC solution (pure function, see module doc)."""
    rows = solution.dcm.shape[0]
    if rows > plan.n:
        raise ConfigError("horizon", f"MPC solution has {rows} samples, the plan {plan.n}")
    if any(k in plan.extra for k in BLEND_KEYS):
        raise ConfigError("plan", "is already blended with an MPC solution; blend the reverse-time plan")
    dcm, dcm_dot, vrp = plan.dcm.copy(), plan.dcm_dot.copy(), plan.vrp.copy()
    dcm[:rows], dcm_dot[:rows], vrp[:rows] = solution.dcm, solution.dcm_dot, solution.vrp
    lam = plan.omega**2 - plan.omega_dot
    ecmp = vrp.copy()
    ecmp[:, 2] -= GRAVITY / lam  # eq. 11
    zmp = ecmp - (plan.ecmp - plan.zmp)  # eq. 14: the moment offset of the plan is kept
    tail = _com_forward(plan.n)(plan.com[0], dcm[:-1].T, plan.omega[None, :-1], dcm[1:].T,
                                plan.omega[None, 1:], plan.dt)
    com = np.vstack([plan.com[0], np.asarray(tail).T])
    com_dot = plan.omega[:, None] * (dcm - com)  # eq. 7
    com_ddot = lam[:, None] * (com - vrp)  # eq. 9
    force = plan.mass * (com_ddot + np.array([0.0, 0.0, GRAVITY]))
    extra = {**plan.extra, "dcm_rk2": plan.dcm, "dcm_dot_rk2": plan.dcm_dot, "vrp_rk2": plan.vrp,
             "mpc_samples": np.int64(rows)}
    return plan.replace(dcm=dcm, dcm_dot=dcm_dot, vrp=vrp, ecmp=ecmp, zmp=zmp, com=com, com_dot=com_dot,
                        com_ddot=com_ddot, force=force, extra=extra)


def unblended(plan: Plan) -> Plan:
    """The reverse-time plan under a blended one: DCM, VRP and everything derived from them back on
    the RK2 solution (the inverse of :func:`blend`, up to the CoM, integrated from the same start)."""
    if "dcm_rk2" not in plan.extra:
        return plan
    n = plan.n
    extra = {k: v for k, v in plan.extra.items() if k not in BLEND_KEYS}
    lam = plan.omega**2 - plan.omega_dot
    dcm, dcm_dot, vrp = plan.extra["dcm_rk2"], plan.extra["dcm_dot_rk2"], plan.extra["vrp_rk2"]
    ecmp = vrp.copy()
    ecmp[:, 2] -= GRAVITY / lam  # eq. 11
    zmp = ecmp - (plan.ecmp - plan.zmp)  # eq. 14, the same moment offset
    tail = _com_forward(n)(plan.com[0], dcm[:-1].T, plan.omega[None, :-1], dcm[1:].T, plan.omega[None, 1:], plan.dt)
    com = np.vstack([plan.com[0], np.asarray(tail).T])
    com_dot = plan.omega[:, None] * (dcm - com)  # eq. 7
    com_ddot = lam[:, None] * (com - vrp)  # eq. 9
    force = plan.mass * (com_ddot + np.array([0.0, 0.0, GRAVITY]))
    return plan.replace(dcm=dcm, dcm_dot=dcm_dot, vrp=vrp, ecmp=ecmp, zmp=zmp, com=com, com_dot=com_dot,
                        com_ddot=com_ddot, force=force, extra=extra)


def plan_with_mpc(plan: Plan, params: MpcParams = MpcParams(), xi0=None, xi_dot0=None,
                  solver: str = "riccati") -> tuple[Plan, MpcSolution]:
    """Solve the MPC window from the measured state and blend it into the plan."""
    solution = solve_mpc(mpc_window(plan, params, xi0, xi_dot0), params, solver)
    return blend(plan, solution), solution


def zmp_constraints(plan: Plan, footsteps, params: MpcParams, margin: float = 0.01) -> ZmpConstraints:
    """Support polygons of window samples 1 .. N from the footstep plan (shrunk by margin [m]) and the
    plan's moment offset of eq. 14 (eCMP - ZMP, zero for zero planned moments)."""
    if params.horizon + 1 > plan.n:
        raise ConfigError("horizon", f"window of N = {params.horizon} steps needs {params.horizon + 1} "
                                     f"plan samples, the plan has {plan.n}")
    polygons = phase_polygons(footsteps, plan.t[1:params.horizon + 1], margin)
    return ZmpConstraints.from_polygons(polygons, (plan.ecmp - plan.zmp)[: params.horizon + 1, :2])


def plan_with_constrained_mpc(plan: Plan, footsteps, params: MpcParams = MpcParams(), xi0=None, xi_dot0=None,
                              margin: float = 0.01, options: ZmpQpParams = ZmpQpParams(),
                              warm: ZmpQpResult | None = None) -> tuple[Plan, ZmpQpResult]:
    """Like :func:`plan_with_mpc` with the ZMP kept in the support polygon (x-y QP, z unconstrained)."""
    result = solve_zmp_qp(mpc_window(plan, params, xi0, xi_dot0), params,
                          zmp_constraints(plan, footsteps, params, margin), options, warm)
    return blend(plan, result.solution), result
