"""Whole-horizon plans as CasADi Functions over a fixed grid of N samples.

The recursions are ``mapaccum`` loops over the point-wise RK2 steps of
:mod:`tvdcm_ocp.dynamics.symbolic`, so generated C contains one loop per
recursion instead of N unrolled copies. Row layout: scalars are (1, N),
3D quantities are (3, N) with columns ordered by time.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca

from tvdcm_ocp.dynamics.symbolic import (
    GRAVITY,
    com_rk2_forward_step,
    dcm_rk2_reverse_step,
    omega_rk2_reverse_step,
)


def _check_n(n: int) -> None:
    if int(n) != n or n < 2:
        raise ValueError(f"horizon length n must be an integer >= 2, got {n}")


@lru_cache(maxsize=None)
def omega_horizon(n: int) -> ca.Function:
    """omega(t) by reverse-time RK2 of eq. 16 from omega_f (eqs. 15-16).

    Inputs:  alpha2 (1, n) [1/s^2], omega_f (1, 1) [1/s], dt (1, 1) [s].
    Outputs: omega (1, n) [1/s], omega_dot (1, n) [1/s^2] with omega_dot = omega^2 - alpha2 (eq. 15).
    """
    _check_n(n)
    alpha2 = ca.MX.sym("alpha2", 1, n)
    omega_f = ca.MX.sym("omega_f")
    dt = ca.MX.sym("dt")
    rev = alpha2[:, ::-1]  # rev[j] = alpha2[n-1-j]
    loop = omega_rk2_reverse_step.mapaccum("omega_rev", n - 1)
    omega_rev = loop(omega_f, rev[:, :-1], rev[:, 1:], dt)  # samples n-2 ... 0
    omega = ca.horzcat(omega_rev[:, ::-1], omega_f)
    omega_dot = omega**2 - alpha2
    return ca.Function(
        "omega_horizon", [alpha2, omega_f, dt], [omega, omega_dot],
        ["alpha2", "omega_f", "dt"], ["omega", "omega_dot"],
    )


@lru_cache(maxsize=None)
def dcm_com_horizon(n: int) -> ca.Function:
    """VRP (eq. 11), DCM by reverse-time RK2 (eq. 17) and CoM by forward RK2 (eq. 7).

    Inputs:  omega, omega_dot (1, n); ecmp (3, n) [m]; xi_f, x0 (3, 1) [m]; mass [kg]; dt [s].
    Outputs: vrp, dcm, dcm_dot, com, com_dot, com_ddot (3, n); force (3, n) [N] = m (xdd + g).
    """
    _check_n(n)
    omega = ca.MX.sym("omega", 1, n)
    omega_dot = ca.MX.sym("omega_dot", 1, n)
    ecmp = ca.MX.sym("ecmp", 3, n)
    xi_f = ca.MX.sym("xi_f", 3)
    x0 = ca.MX.sym("x0", 3)
    mass = ca.MX.sym("mass")
    dt = ca.MX.sym("dt")

    lam = omega**2 - omega_dot  # alpha^2 along an admissible plan
    e_z = ca.DM([[0.0], [0.0], [1.0]])
    vrp = ecmp + ca.mtimes(e_z, GRAVITY / lam)  # eq. 11
    b = omega - omega_dot / omega  # rate of eq. 10

    vrp_r, b_r = vrp[:, ::-1], b[:, ::-1]
    dcm_loop = dcm_rk2_reverse_step.mapaccum("dcm_rev", n - 1)
    dcm_rev = dcm_loop(xi_f, vrp_r[:, :-1], b_r[:, :-1], vrp_r[:, 1:], b_r[:, 1:], dt)
    dcm = ca.horzcat(dcm_rev[:, ::-1], xi_f)
    dcm_dot = ca.repmat(b, 3, 1) * (dcm - vrp)  # eq. 10

    com_loop = com_rk2_forward_step.mapaccum("com_fwd", n - 1)
    com_tail = com_loop(x0, dcm[:, :-1], omega[:, :-1], dcm[:, 1:], omega[:, 1:], dt)
    com = ca.horzcat(x0, com_tail)
    com_dot = ca.repmat(omega, 3, 1) * (dcm - com)  # eq. 7
    com_ddot = ca.repmat(lam, 3, 1) * (com - vrp)  # eq. 9 solved for xdd
    force = mass * (com_ddot + ca.repmat(GRAVITY * e_z, 1, n))
    return ca.Function(
        "dcm_com_horizon",
        [omega, omega_dot, ecmp, xi_f, x0, mass, dt],
        [vrp, dcm, dcm_dot, com, com_dot, com_ddot, force],
        ["omega", "omega_dot", "ecmp", "xi_f", "x0", "mass", "dt"],
        ["vrp", "dcm", "dcm_dot", "com", "com_dot", "com_ddot", "force"],
    )


@lru_cache(maxsize=None)
def plan_horizon(n: int) -> ca.Function:
    """The full reverse-time plan: omega from alpha^2, then VRP, DCM and CoM.

    Inputs:  alpha2 (1, n); ecmp (3, n); omega_f; xi_f, x0 (3, 1); mass; dt.
    Outputs: omega, omega_dot (1, n); vrp, dcm, dcm_dot, com, com_dot, com_ddot, force (3, n).
    """
    alpha2 = ca.MX.sym("alpha2", 1, n)
    ecmp = ca.MX.sym("ecmp", 3, n)
    omega_f = ca.MX.sym("omega_f")
    xi_f = ca.MX.sym("xi_f", 3)
    x0 = ca.MX.sym("x0", 3)
    mass = ca.MX.sym("mass")
    dt = ca.MX.sym("dt")
    omega, omega_dot = omega_horizon(n)(alpha2, omega_f, dt)
    outs = dcm_com_horizon(n)(omega, omega_dot, ecmp, xi_f, x0, mass, dt)
    return ca.Function(
        "plan_horizon",
        [alpha2, ecmp, omega_f, xi_f, x0, mass, dt],
        [omega, omega_dot, *outs],
        ["alpha2", "ecmp", "omega_f", "xi_f", "x0", "mass", "dt"],
        ["omega", "omega_dot", "vrp", "dcm", "dcm_dot", "com", "com_dot", "com_ddot", "force"],
    )
