"""O(N) solver of the MPC of eq. 19: backward Riccati recursion with a time-varying output cost.

Same QP as :mod:`tvdcm_ocp.planning.mpc_dense`, written as an LQR over states x_k = (xi_k, xi_dot_k):

    min  sum_{k=1}^{N} q/2 (C_k x_k - y_ref_k)^2 + sum_{k=0}^{N-1} r/2 u_k^2
         + 1/2 (x_N - x_ref_N)^T diag(f_pos, f_vel) (x_N - x_ref_N)
    s.t. x_{k+1} = A x_k + B u_k (eq. 18),  x_0 given.

The value function V_k(x) = 1/2 x^T P_k x + p_k^T x is propagated backward; P_k and the feedback
gain K_k depend only on omega, omega_dot and the weights, so the three axes share them and only the
linear term p_k (2, 3) is per axis. Cost O(N) instead of the O(N^3) Cholesky of the condensed QP.

Two implementations: :func:`solve_riccati` (numpy) and :func:`riccati_function` (a CasADi Function
built from ``mapaccum`` loops over a fixed window N, ready for C code generation, issue 4).
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from tvdcm_ocp.planning.mpc_problem import (
    MpcParams,
    MpcSolution,
    MpcWindow,
    output_rows,
    solution_from_inputs,
    transition,
)


def riccati_gains(window: MpcWindow, params: MpcParams) -> tuple[np.ndarray, np.ndarray]:
    """Feedback u_k = -K_k x_k - k_k: K (N, 2) shared by all axes, k (N, 3) per axis."""
    n = window.n
    a, b = transition(window.dt)
    c = output_rows(window.omega, window.omega_dot)  # (N+1, 2)
    q, r = params.vrp_weight, params.input_weight
    f = np.diag([params.terminal_dcm_weight, params.terminal_dcm_velocity_weight])
    x_ref = np.stack([window.dcm[n], window.dcm_dot[n]])  # (2, 3)
    big_p = q * np.outer(c[n], c[n]) + f
    small_p = -q * np.outer(c[n], window.vrp[n]) - f @ x_ref  # (2, 3)
    gains = np.zeros((n, 2))
    offsets = np.zeros((n, 3))
    for k in range(n - 1, -1, -1):
        pb = big_p @ b
        h = r + b @ pb  # scalar Hessian of u_k
        gain = (pb @ a) / h  # (2,)
        btp = b @ small_p  # (3,)
        gains[k], offsets[k] = gain, btp / h
        big_p = a.T @ big_p @ a - h * np.outer(gain, gain)
        small_p = a.T @ small_p - np.outer(gain, btp)
        if k > 0:  # stage cost of x_k; x_0 is fixed so its cost is irrelevant
            big_p += q * np.outer(c[k], c[k])
            small_p -= q * np.outer(c[k], window.vrp[k])
        big_p = 0.5 * (big_p + big_p.T)
    return gains, offsets


def solve_riccati(window: MpcWindow, params: MpcParams) -> MpcSolution:
    """Solve eq. 19 by the Riccati recursion; same optimum as :func:`solve_dense` in O(N)."""
    gains, offsets = riccati_gains(window, params)
    a, b = transition(window.dt)
    x = np.stack([window.xi0, window.xi_dot0])  # (2, 3)
    u = np.zeros((window.n, 3))
    for k in range(window.n):
        u[k] = -gains[k] @ x - offsets[k]
        x = a @ x + np.outer(b, u[k])
    return solution_from_inputs(window, params, u, "riccati")


def _backward_step() -> ca.Function:
    # State packs P (p11, p12, p22) and p (2 x 3, column-major) into a 9-vector.
    s = ca.SX.sym("s", 9)
    c1, y = ca.SX.sym("c1"), ca.SX.sym("y", 3)  # C_k = [1, c1]; y: reference VRP at k (1 x 3)
    stage = ca.SX.sym("stage")  # 1 for k >= 1, 0 for k = 0
    dt, q, r = ca.SX.sym("dt"), ca.SX.sym("q"), ca.SX.sym("r")
    big_p = ca.vertcat(ca.horzcat(s[0], s[1]), ca.horzcat(s[1], s[2]))
    small_p = ca.reshape(s[3:9], 2, 3)
    a = ca.vertcat(ca.horzcat(1, dt), ca.horzcat(0, 1))
    b = ca.vertcat(0.5 * dt * dt, dt)
    c = ca.vertcat(1, c1)
    pb = ca.mtimes(big_p, b)
    h = r + ca.dot(b, pb)
    gain = ca.mtimes(pb.T, a) / h  # (1, 2)
    btp = ca.mtimes(b.T, small_p)  # (1, 3)
    new_p = ca.mtimes([a.T, big_p, a]) - h * ca.mtimes(gain.T, gain) + stage * q * ca.mtimes(c, c.T)
    new_sp = ca.mtimes(a.T, small_p) - ca.mtimes(gain.T, btp) - stage * q * ca.mtimes(c, y.T)
    s_next = ca.vertcat(new_p[0, 0], 0.5 * (new_p[0, 1] + new_p[1, 0]), new_p[1, 1], ca.reshape(new_sp, 6, 1))
    return ca.Function("riccati_backward_step", [s, c1, y, stage, dt, q, r],
                       [s_next, ca.vertcat(gain.T, btp.T / h)],
                       ["s_next", "c1", "y", "stage", "dt", "q", "r"], ["s", "gains"])


def _forward_step() -> ca.Function:
    x = ca.SX.sym("x", 6)  # (xi, xi_dot) for x, y, z: column-major reshape of (2, 3)
    g = ca.SX.sym("g", 5)  # K (2) and k (3)
    c1, dt = ca.SX.sym("c1"), ca.SX.sym("dt")
    xm = ca.reshape(x, 2, 3)
    a = ca.vertcat(ca.horzcat(1, dt), ca.horzcat(0, 1))
    b = ca.vertcat(0.5 * dt * dt, dt)
    u = -ca.mtimes(g[0:2].T, xm) - g[2:5].T  # (1, 3)
    x_next = ca.mtimes(a, xm) + ca.mtimes(b, u)
    vrp = ca.mtimes(ca.horzcat(1, c1), x_next)
    return ca.Function("riccati_forward_step", [x, g, c1, dt],
                       [ca.reshape(x_next, 6, 1), ca.vertcat(u.T, x_next[0, :].T, x_next[1, :].T, vrp.T)],
                       ["x", "gains", "c1_next", "dt"], ["x_next", "out"])


@lru_cache(maxsize=None)
def riccati_function(n: int) -> ca.Function:
    """CasADi Function of the O(N) MPC solve over a fixed window of n steps.

    Inputs:  omega, omega_dot (1, n+1) [1/s], [1/s^2]; dcm_ref, dcm_dot_ref, vrp_ref (3, n+1);
             xi0, xi_dot0 (3, 1); dt [s]; q, r, f_pos, f_vel (weights of eq. 19).
    Outputs: u (3, n); dcm, dcm_dot, vrp (3, n+1) with column 0 the measured state.
    Two ``mapaccum`` loops (backward Riccati, forward rollout): generated C holds loops, not n copies.
    """
    if int(n) != n or n < 1:
        raise ValueError(f"window length must be an integer >= 1, got {n}")
    n = int(n)
    omega, omega_dot = ca.MX.sym("omega", 1, n + 1), ca.MX.sym("omega_dot", 1, n + 1)
    dcm_ref, dcm_dot_ref, vrp_ref = (ca.MX.sym(s, 3, n + 1) for s in ("dcm_ref", "dcm_dot_ref", "vrp_ref"))
    xi0, xi_dot0 = ca.MX.sym("xi0", 3), ca.MX.sym("xi_dot0", 3)
    dt, q, r, f_pos, f_vel = (ca.MX.sym(s) for s in ("dt", "q", "r", "f_pos", "f_vel"))

    c1 = -omega / (omega**2 - omega_dot)  # second entry of C_k (eq. 18), (1, n+1)
    cn = ca.vertcat(1, c1[0, n])
    f = ca.diag(ca.vertcat(f_pos, f_vel))
    x_ref = ca.vertcat(dcm_ref[:, n].T, dcm_dot_ref[:, n].T)  # (2, 3)
    p_n = q * ca.mtimes(cn, cn.T) + f
    sp_n = -q * ca.mtimes(cn, vrp_ref[:, n].T) - ca.mtimes(f, x_ref)
    s_n = ca.vertcat(p_n[0, 0], p_n[0, 1], p_n[1, 1], ca.reshape(sp_n, 6, 1))

    # Backward over k = n-1 .. 0: stage data of sample k updates P_{k+1} -> P_k.
    ks = list(range(n - 1, -1, -1))
    stage = ca.DM([[1.0 if k > 0 else 0.0 for k in ks]])
    back = _backward_step().mapaccum("riccati_backward", n)
    _, gains_rev = back(s_n, c1[:, ks], vrp_ref[:, ks], stage, dt, q, r)
    gains = gains_rev[:, ::-1]  # column k: gains of step k

    fwd = _forward_step().mapaccum("riccati_forward", n)
    x0 = ca.reshape(ca.horzcat(xi0, xi_dot0).T, 6, 1)
    _, out = fwd(x0, gains, c1[:, 1:], dt)
    u = out[0:3, :]
    c0 = c1[0, 0]
    dcm = ca.horzcat(xi0, out[3:6, :])
    dcm_dot = ca.horzcat(xi_dot0, out[6:9, :])
    vrp = ca.horzcat(xi0 + c0 * xi_dot0, out[9:12, :])
    return ca.Function(
        "dcm_mpc_riccati",
        [omega, omega_dot, dcm_ref, dcm_dot_ref, vrp_ref, xi0, xi_dot0, dt, q, r, f_pos, f_vel],
        [u, dcm, dcm_dot, vrp],
        ["omega", "omega_dot", "dcm_ref", "dcm_dot_ref", "vrp_ref", "xi0", "xi_dot0", "dt",
         "q", "r", "f_pos", "f_vel"],
        ["u", "dcm", "dcm_dot", "vrp"],
    )


def solve_riccati_casadi(window: MpcWindow, params: MpcParams) -> MpcSolution:
    """Evaluate :func:`riccati_function` numerically; same result as :func:`solve_riccati`."""
    fn = riccati_function(window.n)
    out = fn(window.omega[None, :], window.omega_dot[None, :], window.dcm.T, window.dcm_dot.T,
             window.vrp.T, window.xi0, window.xi_dot0, window.dt, params.vrp_weight,
             params.input_weight, params.terminal_dcm_weight, params.terminal_dcm_velocity_weight)
    u = np.asarray(out[0]).T
    return solution_from_inputs(window, params, u, "riccati_casadi")
