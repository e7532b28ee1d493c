"""Point-wise time-varying DCM dynamics as CasADi SX Functions.

Every function here is a ``casadi.Function`` built once at import time; they
accept numeric (numpy/DM) or symbolic (SX/MX) arguments. Vectors are column
vectors: positions are (3, 1), scalars (1, 1).

Sign conventions follow the paper: reverse-time integration steps from sample
k+1 back to sample k with the explicit trapezoidal (Heun) RK2 scheme, which needs
the inputs only at grid points.
"""

from __future__ import annotations

import casadi as ca

GRAVITY = 9.81  # [m/s^2]

_E_Z = ca.DM([0.0, 0.0, 1.0])


def _sx(name: str, n: int = 1) -> ca.SX:
    return ca.SX.sym(name, n, 1)


def _build():
    omega, omega_dot, alpha2, dt = _sx("omega"), _sx("omega_dot"), _sx("alpha2"), _sx("dt")
    x, xdd, xi, vrp, ecmp, force = (_sx(n, 3) for n in ("x", "xdd", "xi", "vrp", "ecmp", "force"))
    mass, z, zdd, z_ecmp = _sx("mass"), _sx("z"), _sx("zdd"), _sx("z_ecmp")
    zmp, tau = _sx("zmp", 3), _sx("tau", 2)

    fns = {}
    # eq. 15: omega_dot = omega^2 - alpha^2
    fns["omega_rate"] = ca.Function(
        "omega_rate", [omega, alpha2], [omega**2 - alpha2], ["omega", "alpha2"], ["omega_dot"]
    )
    # eq. 13: alpha^2 = (zdd + g) / (z - z_ecmp)
    fns["alpha_squared"] = ca.Function(
        "alpha_squared", [z, zdd, z_ecmp], [(zdd + GRAVITY) / (z - z_ecmp)],
        ["z", "zdd", "z_ecmp"], ["alpha2"],
    )
    # eq. 10: xi_dot = (omega - omega_dot/omega) (xi - r_vrp)
    fns["dcm_rate"] = ca.Function(
        "dcm_rate", [xi, vrp, omega, omega_dot], [(omega - omega_dot / omega) * (xi - vrp)],
        ["xi", "vrp", "omega", "omega_dot"], ["xi_dot"],
    )
    # eq. 7: x_dot = omega (xi - x)
    fns["com_rate"] = ca.Function(
        "com_rate", [x, xi, omega], [omega * (xi - x)], ["x", "xi", "omega"], ["x_dot"]
    )
    # eq. 9: r_vrp = x - xdd / (omega^2 - omega_dot)
    fns["vrp_from_com"] = ca.Function(
        "vrp_from_com", [x, xdd, omega, omega_dot], [x - xdd / (omega**2 - omega_dot)],
        ["x", "xdd", "omega", "omega_dot"], ["vrp"],
    )
    # eq. 11: r_vrp = r_ecmp + g / (omega^2 - omega_dot) e_z
    fns["vrp_from_ecmp"] = ca.Function(
        "vrp_from_ecmp", [ecmp, omega, omega_dot], [ecmp + GRAVITY / (omega**2 - omega_dot) * _E_Z],
        ["ecmp", "omega", "omega_dot"], ["vrp"],
    )
    # eq. 12: r_ecmp = x - sum(f) / (m (omega^2 - omega_dot))
    fns["ecmp_from_force"] = ca.Function(
        "ecmp_from_force", [x, force, mass, omega, omega_dot],
        [x - force / (mass * (omega**2 - omega_dot))],
        ["x", "force", "mass", "omega", "omega_dot"], ["ecmp"],
    )
    # eq. 14: r_ecmp = r_zmp + [tau_y, -tau_x, 0] / (m (g + zdd))
    fns["ecmp_from_zmp"] = ca.Function(
        "ecmp_from_zmp", [zmp, tau, mass, zdd],
        [zmp + ca.vertcat(tau[1], -tau[0], 0) / (mass * (GRAVITY + zdd))],
        ["zmp", "tau", "mass", "zdd"], ["ecmp"],
    )

    # Reverse-time Heun step of eq. 16: omega_r' = alpha^2 - omega^2, from k+1 to k.
    w1, a_next, a_k = _sx("omega_next"), _sx("alpha2_next"), _sx("alpha2_k")
    k1 = w1**2 - a_next
    w_pred = w1 - dt * k1
    k2 = w_pred**2 - a_k
    fns["omega_rk2_reverse_step"] = ca.Function(
        "omega_rk2_reverse_step", [w1, a_next, a_k, dt], [w1 - 0.5 * dt * (k1 + k2)],
        ["omega_next", "alpha2_next", "alpha2_k", "dt"], ["omega_k"],
    )

    # Reverse-time Heun step of eq. 17 with b = omega - omega_dot/omega, from k+1 to k.
    xi1, v1, b1, v0, b0 = _sx("xi_next", 3), _sx("vrp_next", 3), _sx("b_next"), _sx("vrp_k", 3), _sx("b_k")
    d1 = b1 * (xi1 - v1)
    xi_pred = xi1 - dt * d1
    d0 = b0 * (xi_pred - v0)
    fns["dcm_rk2_reverse_step"] = ca.Function(
        "dcm_rk2_reverse_step", [xi1, v1, b1, v0, b0, dt], [xi1 - 0.5 * dt * (d1 + d0)],
        ["xi_next", "vrp_next", "b_next", "vrp_k", "b_k", "dt"], ["xi_k"],
    )

    # Forward Heun step of eq. 7, from k to k+1.
    x0, xi0, om0, xi_n, om_n = _sx("x_k", 3), _sx("xi_k", 3), _sx("omega_k"), _sx("xi_next", 3), _sx("omega_next")
    c0 = om0 * (xi0 - x0)
    x_pred = x0 + dt * c0
    c1 = om_n * (xi_n - x_pred)
    fns["com_rk2_forward_step"] = ca.Function(
        "com_rk2_forward_step", [x0, xi0, om0, xi_n, om_n, dt], [x0 + 0.5 * dt * (c0 + c1)],
        ["x_k", "xi_k", "omega_k", "xi_next", "omega_next", "dt"], ["x_next"],
    )
    return fns


_FNS = _build()

omega_rate: ca.Function = _FNS["omega_rate"]
alpha_squared: ca.Function = _FNS["alpha_squared"]
dcm_rate: ca.Function = _FNS["dcm_rate"]
com_rate: ca.Function = _FNS["com_rate"]
vrp_from_com: ca.Function = _FNS["vrp_from_com"]
vrp_from_ecmp: ca.Function = _FNS["vrp_from_ecmp"]
ecmp_from_force: ca.Function = _FNS["ecmp_from_force"]
ecmp_from_zmp: ca.Function = _FNS["ecmp_from_zmp"]
omega_rk2_reverse_step: ca.Function = _FNS["omega_rk2_reverse_step"]
dcm_rk2_reverse_step: ca.Function = _FNS["dcm_rk2_reverse_step"]
com_rk2_forward_step: ca.Function = _FNS["com_rk2_forward_step"]
