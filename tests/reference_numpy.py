"""An independent plain-numpy implementation of the reverse-time planner (test oracle)."""

import numpy as np

G = 9.81


def omega_reverse_rk2(alpha2, omega_f, dt):
    n = alpha2.size
    w = np.empty(n)
    w[-1] = omega_f
    for k in range(n - 2, -1, -1):
        f1 = w[k + 1] ** 2 - alpha2[k + 1]
        pred = w[k + 1] - dt * f1
        f0 = pred**2 - alpha2[k]
        w[k] = w[k + 1] - 0.5 * dt * (f1 + f0)
    return w, w**2 - alpha2


def dcm_com(omega, omega_dot, ecmp, xi_f, x0, mass, dt):
    n = omega.size
    lam = omega**2 - omega_dot
    vrp = ecmp.copy()
    vrp[:, 2] += G / lam
    b = omega - omega_dot / omega
    xi = np.empty((n, 3))
    xi[-1] = xi_f
    for k in range(n - 2, -1, -1):
        d1 = b[k + 1] * (xi[k + 1] - vrp[k + 1])
        pred = xi[k + 1] - dt * d1
        d0 = b[k] * (pred - vrp[k])
        xi[k] = xi[k + 1] - 0.5 * dt * (d1 + d0)
    x = np.empty((n, 3))
    x[0] = x0
    for k in range(n - 1):
        c0 = omega[k] * (xi[k] - x[k])
        pred = x[k] + dt * c0
        c1 = omega[k + 1] * (xi[k + 1] - pred)
        x[k + 1] = x[k] + 0.5 * dt * (c0 + c1)
    xdd = lam[:, None] * (x - vrp)
    return {"vrp": vrp, "dcm": xi, "dcm_dot": b[:, None] * (xi - vrp), "com": x,
            "com_dot": omega[:, None] * (xi - x), "com_ddot": xdd, "force": mass * (xdd + [0, 0, G])}
