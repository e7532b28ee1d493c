"""The omega/height NLP of :mod:`tvdcm_ocp.planning.omega_nlp` as a reverse-time optimal control
problem, and one primal-dual Newton step of it as a CasADi Function (for code generation).

Same optimum as the IPOPT formulation, written so that a Riccati recursion solves its Newton
systems in O(K):

* **Reverse-time stages.** Stage j = 0..N (N = K - 1) is the sample k = N - j. The state is
  s_j = (z_k, zd_k, a_k, omega_k) [m, m/s, m/s^2, 1/s], the control u_j = a_{k-1}. Both the exact
  integration of the piecewise-linear acceleration and the reverse RK2 step of eq. 16 run from
  k to k - 1, so every equality constraint is an explicit step s_{j+1} = F(s_j, u_j):

      zd_{k-1} = zd_k - dt (a_{k-1} + a_k) / 2
      z_{k-1}  = z_k - dt zd_{k-1} - dt^2 (2 a_{k-1} + a_k) / 6
      omega_{k-1} = Heun reverse step (omega_k, alpha2_k, alpha2_{k-1})             (eqs. 13, 16)

  s_0 (the final sample) is fixed: the nominal height, velocity, acceleration and omega_f =
  alpha_f (eq. 16's terminal value). The last stage keeps the nominal z, zd, a of t = 0: C s_N = d.
* **Linear inequalities.** Where the height is above the eCMP (dz_min > 0), alpha^2 >= beta
  (eq. 13, the paper's omega^2 - omega_dot > beta by eq. 15) is the linear
  a + g - beta (z - z_ecmp) >= 0, so with dz_min <= z - z_ecmp <= dz_max and omega >= rho every
  inequality is linear in the state of one stage: t_j = G s_j + h_j >= 0, rows
  (beta, dz_min, dz_max, rho). The feasible set is that of the IPOPT problem; at the fixed ends the
  rows are constants (checked by the caller), at the last stage only omega_0 >= rho is free.
* **Cost** (as the IPOPT problem, times a constant scale): sum (z - z_nom)^2 + w_acc dt^2 sum (a - a_nom)^2
  + w_jerk dt^2 sum (a_{k+1} - a_k)^2, split into stage costs l_j(s_j, u_j).

:func:`newton_step_function` is one Newton step of the barrier problem (condensed primal-dual
system, exact Hessian of the Lagrangian): derivatives of the stages, then the Riccati recursion
with the terminal constraint by a 3x3 Schur complement. Layer 2.5: builds Functions, compiles nothing.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca

from tvdcm_ocp.dynamics.symbolic import GRAVITY, omega_rk2_reverse_step

NX, NU, NG = 4, 1, 4  # state (z, zd, a, omega), control a_{k-1}, inequality rows (beta, dz_min, dz_max, rho)


def inequality_matrix(beta) -> ca.SX | ca.DM:
    """G (4, 4) of t = G s + h: rows a + g - beta (z - ze), z - ze - dz_min, dz_max - (z - ze), omega - rho."""
    return ca.vertcat(ca.horzcat(-beta, 0, 1, 0), ca.horzcat(1, 0, 0, 0), ca.horzcat(-1, 0, 0, 0),
                      ca.horzcat(0, 0, 0, 1))


@lru_cache(maxsize=None)
def reverse_stage() -> ca.Function:
    """F(s_j, u_j, z_ecmp_k, z_ecmp_{k-1}, dt) -> s_{j+1}: one reverse-time step (module docstring)."""
    s, u = ca.SX.sym("s", NX), ca.SX.sym("u")
    ze1, ze0, dt = ca.SX.sym("z_ecmp_k"), ca.SX.sym("z_ecmp_prev"), ca.SX.sym("dt")
    z1, zd1, a1, w1 = s[0], s[1], s[2], s[3]
    zd0 = zd1 - dt * (u + a1) / 2
    z0 = z1 - dt * zd0 - dt**2 * (2 * u + a1) / 6
    alpha2_1 = (a1 + GRAVITY) / (z1 - ze1)  # eq. 13
    alpha2_0 = (u + GRAVITY) / (z0 - ze0)
    w0 = omega_rk2_reverse_step(w1, alpha2_1, alpha2_0, dt)  # eq. 16, Heun
    return ca.Function("omega_reverse_stage", [s, u, ze1, ze0, dt], [ca.vertcat(z0, zd0, u, w0)],
                       ["s", "u", "z_ecmp_k", "z_ecmp_prev", "dt"], ["s_next"])


def _stage_derivatives() -> ca.Function:
    """Stage j < N: Hessian (5, 5) of l_j + lam_{j+1}' F, gradient of l_j (5), A (4, 4), B (4, 1), F, l_j."""
    s, u, lam = ca.SX.sym("s", NX), ca.SX.sym("u"), ca.SX.sym("lam_next", NX)
    zn, an, ze1, ze0 = ca.SX.sym("z_nom"), ca.SX.sym("a_nom"), ca.SX.sym("ze"), ca.SX.sym("ze_prev")
    glob = ca.SX.sym("glob", 4)  # dt, w_acc, w_jerk, cost scale
    dt, w_acc, w_jerk = glob[0], glob[1], glob[2]
    f = reverse_stage()(s, u, ze1, ze0, dt)
    cost = glob[3] * ((s[0] - zn) ** 2 + w_acc * dt**2 * (s[2] - an) ** 2 + w_jerk * dt**2 * (s[2] - u) ** 2)
    w = ca.vertcat(s, u)
    hess, _ = ca.hessian(cost + ca.dot(lam, f), w)
    return ca.Function("omega_stage", [s, u, lam, zn, an, ze1, ze0, glob],
                       [ca.densify(hess), ca.gradient(cost, w), ca.densify(ca.jacobian(f, s)),
                        ca.densify(ca.jacobian(f, u)), f, cost])


def _terminal_derivatives() -> ca.Function:
    """Stage N (sample 0): Hessian (4, 4) and gradient of l_N, l_N."""
    s, zn, an, glob = ca.SX.sym("s", NX), ca.SX.sym("z_nom"), ca.SX.sym("a_nom"), ca.SX.sym("glob", 4)
    cost = glob[3] * ((s[0] - zn) ** 2 + glob[1] * glob[0] ** 2 * (s[2] - an) ** 2)
    hess, grad = ca.hessian(cost, s)
    return ca.Function("omega_terminal", [s, zn, an, glob], [ca.densify(hess), grad, cost])


def _riccati_backward() -> ca.Function:
    """One backward step of the Riccati recursion with 4 right-hand sides: the Newton step and the
    three directions of the terminal multiplier nu. Returns P_j, p_j, K_j, k_j and R_hat_j."""
    pn, rn = ca.SX.sym("P_next", NX, NX), ca.SX.sym("p_next", NX, 4)
    h, g = ca.SX.sym("H", NX + NU, NX + NU), ca.SX.sym("g", NX + NU)
    a, b, gap = ca.SX.sym("A", NX, NX), ca.SX.sym("B", NX, NU), ca.SX.sym("b", NX)
    q, s, r = h[:NX, :NX], h[NX:, :NX], h[NX, NX]
    rhs = ca.horzcat(gap, ca.SX.zeros(NX, 3))
    pa = pn @ a
    q_hat = q + a.T @ pa
    s_hat = s + b.T @ pa
    r_hat = r + b.T @ pn @ b
    v = pn @ rhs + rn
    g0 = ca.horzcat(g[:NX], ca.SX.zeros(NX, 3))
    q_lin = g0 + a.T @ v
    r_lin = ca.horzcat(g[NX], ca.SX.zeros(1, 3)) + b.T @ v
    gain, ff = -s_hat / r_hat, -r_lin / r_hat
    p_new = q_hat - s_hat.T @ s_hat / r_hat
    p_new = (p_new + p_new.T) / 2
    lin_new = q_lin + s_hat.T @ ff
    return ca.Function("omega_riccati_back", [pn, rn, h, g, a, b, gap],
                       [p_new, lin_new, gain, ff, r_hat])


def _riccati_forward() -> ca.Function:
    """sigma_{j+1} = A sigma_j + B (K sigma_j + k) + [b 0 0 0]; also returns u_j = K sigma_j + k (1, 4)."""
    sig, a, b, gap = ca.SX.sym("sigma", NX, 4), ca.SX.sym("A", NX, NX), ca.SX.sym("B", NX, NU), ca.SX.sym("b", NX)
    gain, ff = ca.SX.sym("K", NU, NX), ca.SX.sym("k", NU, 4)
    u = gain @ sig + ff
    nxt = a @ sig + b @ u + ca.horzcat(gap, ca.SX.zeros(NX, 3))
    return ca.Function("omega_riccati_fwd", [sig, gain, ff, a, b, gap], [nxt, u])


def _barrier() -> ca.Function:
    """H + G' diag(sigma) G + reg I and g - G' w of one stage (the condensed inequality rows)."""
    h, g = ca.SX.sym("H", NX + NU, NX + NU), ca.SX.sym("g", NX + NU)
    sig, w, beta, reg = ca.SX.sym("sigma", NG), ca.SX.sym("w", NG), ca.SX.sym("beta"), ca.SX.sym("reg")
    gm = inequality_matrix(beta)
    hb = h + ca.diagcat(gm.T @ ca.diag(sig) @ gm, ca.SX.zeros(NU, NU)) + reg * ca.SX.eye(NX + NU)
    gb = g - ca.vertcat(gm.T @ w, ca.SX.zeros(NU))
    return ca.Function("omega_barrier", [h, g, sig, w, beta, reg], [hb, gb])


def _stage_dual() -> ca.Function:
    """Stationarity of the Lagrangian at stage j < N for s_j (4) and u_j (1)."""
    g, a, b = ca.SX.sym("g", NX + NU), ca.SX.sym("A", NX, NX), ca.SX.sym("B", NX, NU)
    lam, lam_prev, y, beta = ca.SX.sym("lam", NX), ca.SX.sym("lam_prev", NX), ca.SX.sym("y", NG), ca.SX.sym("beta")
    ds = g[:NX] + a.T @ lam - lam_prev - inequality_matrix(beta).T @ y
    du = g[NX:] + b.T @ lam
    return ca.Function("omega_stage_dual", [g, a, b, lam, lam_prev, y, beta], [ca.vertcat(ds, du)])


def _combine() -> ca.Function:
    """x = M [1; nu] and P ds + L [1; nu]: a step or multiplier from its four right-hand sides."""
    m, coef = ca.SX.sym("M", NX, 4), ca.SX.sym("coef", 4)
    return ca.Function("omega_combine", [m, coef], [m @ coef])


def _block_reverse(m: ca.MX, width: int, count: int) -> ca.MX:
    """Reverse the order of ``count`` horizontal blocks of ``width`` columns (one sparse product)."""
    size = width * count
    rows = [width * (count - 1 - i) + c for i in range(count) for c in range(width)]
    cols = [width * i + c for i in range(count) for c in range(width)]
    perm = ca.DM(ca.Sparsity.triplet(size, size, rows, cols), 1.0)
    return m @ perm


def _riccati_backward_linear() -> ca.Function:
    """The backward sweep for one more gradient (no gaps): p_j = q + A'p + S_hat' k with the pivots
    of the first sweep (S_hat = -R_hat K)."""
    pn, g, a, b = ca.SX.sym("p_next", NX), ca.SX.sym("g", NX + NU), ca.SX.sym("A", NX, NX), ca.SX.sym("B", NX, NU)
    gain, r_hat = ca.SX.sym("K", NU, NX), ca.SX.sym("R_hat")
    q_lin = g[:NX] + a.T @ pn
    ff = -(g[NX] + b.T @ pn) / r_hat
    return ca.Function("omega_riccati_back_lin", [pn, g, a, b, gain, r_hat], [q_lin - r_hat * gain.T @ ff, ff])


def _riccati_forward_linear() -> ca.Function:
    sig, gain, ff = ca.SX.sym("sigma", NX), ca.SX.sym("K", NU, NX), ca.SX.sym("k", NU)
    a, b = ca.SX.sym("A", NX, NX), ca.SX.sym("B", NX, NU)
    u = gain @ sig + ff
    return ca.Function("omega_riccati_fwd_lin", [sig, gain, ff, a, b], [a @ sig + b @ u, u])


def _fraction(v: ca.MX, dv: ca.MX) -> ca.MX:
    """The largest step in [0, 1] keeping v + step dv >= 0 (v > 0)."""
    return ca.fmin(1, ca.mmin(ca.if_else(dv < 0, -v / dv, 1)))


@lru_cache(maxsize=8)
def newton_step_function(k: int) -> ca.Function:
    """One Mehrotra predictor-corrector step of the barrier problem of a K = k sample window.

    N = k - 1 reverse stages; columns j = 0..N in reverse-stage order. One Riccati factorization
    serves the affine (predictor) step and the centred corrector (a second linear sweep), the
    centring sigma = (mu_aff / mu)^3 coming from the predictor's step to the boundary.

    Inputs:
        s (4, N+1): states, s[:, 0] the fixed final sample; u (1, N): controls;
        lam (4, N): multipliers of s_{j+1} = F(s_j, u_j) (columns j = 0..N-1); nu (3): multiplier of
        the terminal constraint; t, y (4, N+1): slacks G s + h > 0 and multipliers > 0 of the rows
        (beta, dz_min, dz_max, rho); mask (4, N+1): 1 where a row is imposed, else 0 (then t = 1, y = 0);
        ref (4, N+1): z_nom [m], a_nom [m/s^2], z_ecmp [m] of the stage, z_ecmp of the next reverse
        stage (0 at N); d (3): z, zd, a of sample 0; glob (8): dt [s], w_acc, w_jerk, beta [1/s^2],
        reg (>= 0, added to the Hessian's diagonal), mu (> 0, the mean complementarity t'y/m),
        m (the number of imposed rows), mu_min (the floor of the centring target: slacks of active
        rows stay ~mu_min/y, above the rounding of t = G s + h), cost scale (multiplies the cost;
        the outputs' cost, dual and multipliers are those of the scaled problem).
    Outputs:
        ds (4, N+1), du (1, N), dy (4, N+1): the corrector step (ds[:, 0] = 0); lam_new (4, N),
        nu_new (3): the step's equality multipliers; r_min: min_j of the Riccati pivots R_hat_j
        (> 0: the reduced Hessian is positive definite); gap (4, N) = F(s_j, u_j) - s_{j+1};
        cres (3) = d - C s_N; dual (5, N+1): stationarity of the Lagrangian l + lam'(F - s_next) +
        nu'(C s_N - d) - y'(G s + h) (rows 0-3: s, row 4: u; column 0 is 0, s_0 is fixed); cost;
        centring: sigma.
    """
    n = k - 1
    if n < 2:
        raise ValueError(f"newton_step_function needs k >= 3, got {k}")
    s, u, lam = ca.MX.sym("s", NX, n + 1), ca.MX.sym("u", NU, n), ca.MX.sym("lam", NX, n)
    t, y, mask = ca.MX.sym("t", NG, n + 1), ca.MX.sym("y", NG, n + 1), ca.MX.sym("mask", NG, n + 1)
    nu, ref, d, glob = ca.MX.sym("nu", 3), ca.MX.sym("ref", 4, n + 1), ca.MX.sym("d", 3), ca.MX.sym("glob", 9)
    g3, beta, reg, mu, m_rows, mu_min = ca.vertcat(glob[:3], glob[8]), glob[3], glob[4], glob[5], glob[6], glob[7]
    gmat = inequality_matrix(beta)
    sigma = mask * y / t

    hs, gs, as_, bs, fs, costs = _stage_derivatives().map(n)(
        s[:, :n], u, lam, ref[0, :n], ref[1, :n], ref[2, :n], ref[3, :n], g3)
    h_n, g_n, cost_n = _terminal_derivatives()(s[:, n], ref[0, n], ref[1, n], g3)
    gap = fs - s[:, 1:]
    cres = d - s[:3, n]

    # predictor: the barrier system with a zero centring target
    zero_w = ca.MX.zeros(NG, n + 1)
    hb, gb = _barrier().map(n)(hs, gs, sigma[:, :n], zero_w[:, :n], beta, reg)
    hb_n, gb_n = _barrier()(ca.diagcat(h_n, 0), ca.vertcat(g_n, 0), sigma[:, n], zero_w[:, n], beta, reg)
    p_n, lin_n = hb_n[:NX, :NX], ca.horzcat(gb_n[:NX], ca.DM.eye(NX)[:, :3])  # p_N = g_N + C' nu

    a_rev, b_rev = _block_reverse(as_, NX, n), bs[:, ::-1]
    back = _riccati_backward().mapaccum("omega_riccati_backward", n, [0, 1], [0, 1])
    p_all, lin_all, gains, ffs, r_hats = back(p_n, lin_n, _block_reverse(hb, NX + NU, n), gb[:, ::-1], a_rev,
                                              b_rev, gap[:, ::-1])
    gains_f = _block_reverse(gains, NX, n)
    fwd = _riccati_forward().mapaccum("omega_riccati_forward", n, [0], [0])
    sig_all, u_all = fwd(ca.MX.zeros(NX, 4), gains_f, _block_reverse(ffs, 4, n), as_, bs, gap)
    sig_n = sig_all[:, (n - 1) * 4:]
    m_nu = sig_n[:3, 1:]
    nu_aff = ca.solve(m_nu, cres - sig_n[:3, 0])
    ds_aff = ca.horzcat(ca.MX.zeros(NX, 1), _combine().map(n)(sig_all, ca.vertcat(1, nu_aff)))

    # centring from the predictor's step to the boundary (Mehrotra)
    dt_a = mask * (gmat @ ds_aff)
    dy_a = mask * (-y - sigma * dt_a)
    ap, ad = _fraction(t, dt_a), _fraction(y + (1 - mask), dy_a)
    mu_aff = ca.sum1(ca.sum2(mask * (t + ap * dt_a) * (y + ad * dy_a))) / m_rows
    centring = (mu_aff / mu) ** 3
    target = mask * (ca.fmax(centring * mu, mu_min) - dt_a * dy_a)
    w = target / t

    # corrector = predictor + the response to the gradient change -G' w (no gaps, C ds_N unchanged)
    dg = ca.vertcat(-(gmat.T @ w), ca.MX.zeros(NU, n + 1))
    back_lin = _riccati_backward_linear().mapaccum("omega_riccati_backward_lin", n, [0], [0])
    pd_all, ffd = back_lin(dg[:NX, n], dg[:, :n][:, ::-1], a_rev, b_rev, gains, r_hats)
    fwd_lin = _riccati_forward_linear().mapaccum("omega_riccati_forward_lin", n, [0], [0])
    sigd_all, ud_all = fwd_lin(ca.MX.zeros(NX, 1), gains_f, ffd[:, ::-1], as_, bs)
    nu_new = nu_aff - ca.solve(m_nu, sigd_all[:3, n - 1])
    coef = ca.vertcat(1, nu_new)
    ds = ca.horzcat(ca.MX.zeros(NX, 1), _combine().map(n)(sig_all, coef) + sigd_all)
    du = ca.mtimes(ca.reshape(u_all, 4, n).T, coef).T + ud_all
    dy = mask * ((target - t * y) / t - sigma * (gmat @ ds))
    # value-function gradients of stages 1..N (forward order; stage N is the terminal one)
    p_fwd = ca.horzcat(_block_reverse(p_all, NX, n)[:, NX:], p_n)
    lin_fwd = ca.horzcat(_block_reverse(lin_all, 4, n)[:, 4:], lin_n)
    pd_fwd = ca.horzcat(pd_all[:, ::-1][:, 1:], dg[:NX, n])
    lam_new = _combine().map(n)(p_fwd, ds[:, 1:]) + _combine().map(n)(lin_fwd, coef) + pd_fwd

    lam_prev = ca.horzcat(ca.MX.zeros(NX, 1), lam[:, :n - 1])
    dual = _stage_dual().map(n)(gs, as_, bs, lam, lam_prev, y[:, :n], beta)
    dual_n = g_n - lam[:, n - 1] + ca.vertcat(nu, 0) - gmat.T @ y[:, n]
    dual = ca.horzcat(ca.MX.zeros(NX + NU, 1), dual[:, 1:], ca.vertcat(dual_n, 0))
    cost = ca.sum2(costs) + cost_n
    return ca.Function(
        f"omega_newton_{k}", [s, u, lam, nu, t, y, mask, ref, d, glob],
        [ds, du, dy, lam_new, nu_new, ca.mmin(r_hats), gap, cres, dual, cost, centring],
        ["s", "u", "lam", "nu", "t", "y", "mask", "ref", "d", "glob"],
        ["ds", "du", "dy", "lam_new", "nu_new", "r_min", "gap", "cres", "dual", "cost", "centring"])
