"""The whole planner, footstep window -> plan, as one CasADi Function (so one C function).

Stages (each a CasADi Function, so each can also be compiled alone):

1. :func:`~tvdcm_ocp.planning.references_casadi.references_function`: ZMP/eCMP, CoM height,
   alpha^2 on the grid (Sec. IV-A, eq. 13);
2. :func:`~tvdcm_ocp.dynamics.horizon.omega_horizon`: omega by reverse-time RK2 (eqs. 15-16)
   from omega_f = alpha(t_f), or the constant omega_0 = sqrt(g / com_height) (Fig. 5);
3. :func:`~tvdcm_ocp.dynamics.horizon.dcm_com_horizon`: VRP (eq. 11), DCM by reverse-time
   RK2 (eq. 17) from the DCM at rest above the centre of the final double support, CoM forward
   (eq. 7) from the given initial CoM.

These are the numbers of :func:`tvdcm_ocp.planning.planner.plan_walk` (without desired moments).

:func:`plan_function` is the planner as one Function (the Python compiled path);
:func:`c_stages` is the same computation cut into block stages for the exported C library, whose
driver passes pointers into the caller's arrays so that nothing is copied between stages.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca

from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.planning import riccati
from tvdcm_ocp.planning.references_casadi import (PARAM_NAMES, reference_graph, reference_sample, segment_table,
                                                  window_size)

PLAN_INPUTS = ("window", "params", "com0", "constant_omega", "dcm0", "dcm_dot0", "dcm0_from_plan", "mpc_weights",
               "moments")
PLAN_OUTPUTS = ("t", "omega", "omega_dot", "alpha", "zmp", "ecmp", "vrp", "dcm", "dcm_dot", "com",
                "com_dot", "com_ddot", "force", "com_height_ref", "phase", "step_index", "duration",
                "dcm_rk2", "dcm_dot_rk2", "vrp_rk2")


def _sole_centre_middle(window: ca.MX, feet: tuple[ca.MX, ca.MX]) -> ca.MX:
    heel, toe = window[8], window[9]
    centre = 0.5 * (toe - heel)
    pts = [ca.vertcat(f[0] + ca.cos(f[3]) * centre, f[1] + ca.sin(f[3]) * centre, f[2]) for f in feet]
    return 0.5 * (pts[0] + pts[1])


def _final_feet(window: ca.MX, n_steps: int) -> tuple[ca.MX, ca.MX]:
    left, right = window[0:4], window[4:8]
    for i in range(n_steps):
        s = window[13 + 7 * i: 20 + 7 * i]
        swing_is_right = s[0] > 0.5
        left = ca.if_else(swing_is_right, left, s[1:5])
        right = ca.if_else(swing_is_right, s[1:5], right)
    return left, right


def _terminal_conditions(window, n_steps: int, a_f, e_f, constant, omega0):
    """Conditions at t_f: omega_f = alpha(t_f) (or omega_0), the DCM at rest above the centre of
    the final double support (MX or SX). Returns the reverse-recursion state (9) and the terminal
    samples [omega, omega_dot, DCM (3), VRP (3), DCM velocity (3)]."""
    w_f = ca.if_else(constant > 0.5, omega0, ca.sqrt(a_f))
    omega_dot_f = ca.if_else(constant > 0.5, 0.0, w_f**2 - a_f)
    lam_f = w_f**2 - omega_dot_f
    centre = _sole_centre_middle(window, _final_feet(window, n_steps))
    xi_f = ca.vertcat(centre[0], centre[1], e_f[2] + GRAVITY / lam_f)
    v_f = ca.vertcat(e_f[0], e_f[1], e_f[2] + GRAVITY / lam_f)
    b_f = w_f - omega_dot_f / w_f
    return ca.vertcat(w_f, a_f, xi_f, v_f, b_f), [w_f, omega_dot_f, xi_f, v_f, b_f * (xi_f - v_f)]


def heun_omega_reverse(w1, a1, a0, dt):
    """Reverse-time Heun step of eq. 16 (``omega_rk2_reverse_step``), short dependency chain.

    k1 = w1^2 - a1, wp = w1 - dt k1, k2 = wp^2 - a0, w0 = w1 - dt/2 (k1 + k2), regrouped so that
    only 7 operations depend on w1 (the recursion is latency-bound, not flop-bound).
    """
    h = 0.5 * dt
    wp = w1 * (1.0 - dt * w1) + dt * a1
    return (w1 - h * (w1 * w1) + h * (a1 + a0)) - h * (wp * wp)


def heun_affine(x1, r1, b1, r0, b0, dt):
    """Heun step of x' = -b (x - r) from k+1 to k (``dcm_rk2_reverse_step``) as x0 = A x1 + c.

    d1 = b1 (x1 - r1), xp = x1 - dt d1, d0 = b0 (xp - r0), x0 = x1 - dt/2 (d1 + d0) expands to
    A = 1 - h b1 - h b0 + h dt b0 b1, c = h (b1 r1 (1 - dt b0) + b0 r0) with h = dt / 2. The same
    form with b = omega, r = xi gives the forward CoM step of eq. 7 (``com_rk2_forward_step``). Only
    one multiply-add depends on the previous state.
    """
    h = 0.5 * dt
    a = 1.0 - h * b1 - h * b0 + h * dt * (b0 * b1)
    return a * x1 + h * (b1 * (1.0 - dt * b0) * r1 + b0 * r0)


def _reverse_step() -> ca.Function:
    """One fused reverse-time step k+1 -> k of omega (eq. 16) and the DCM (eq. 17).

    State (9): omega, alpha^2, DCM (3), VRP (3) and b = omega - omega_dot/omega at k+1.
    Input: eCMP (3) and alpha^2 at k. Computing omega_k first gives the VRP (eq. 11) and the
    rate b_k of eq. 10 at k, so one loop does what two horizon functions and the array algebra
    between them do. Outputs at k: omega, omega_dot, DCM, VRP, DCM velocity (eq. 10).
    """
    state, inp = ca.SX.sym("state_next", 9), ca.SX.sym("sample", 4)
    dt, constant, omega0 = ca.SX.sym("dt"), ca.SX.sym("constant_omega"), ca.SX.sym("omega0")
    w1, a1, xi1, v1, b1 = state[0], state[1], state[2:5], state[5:8], state[8]
    ecmp, a0 = inp[0:3], inp[3]
    w0 = ca.if_else(constant > 0.5, omega0, heun_omega_reverse(w1, a1, a0, dt))
    vrp, b, omega_dot = _vrp_and_rate(ecmp, a0, w0, constant)
    xi0 = heun_affine(xi1, v1, b1, vrp, b, dt)
    return ca.Function("plan_reverse_step", [state, inp, dt, constant, omega0],
                       [ca.vertcat(w0, a0, xi0, vrp, b), w0, omega_dot, xi0, vrp, b * (xi0 - vrp)],
                       ["state_next", "sample", "dt", "constant_omega", "omega0"],
                       ["state", "omega", "omega_dot", "dcm", "vrp", "dcm_dot"])


def _vrp_and_rate(ecmp, alpha2, omega, constant):
    """VRP (eq. 11), b = omega - omega_dot / omega (eq. 10) and omega_dot (eq. 15, or 0)."""
    omega_dot = ca.if_else(constant > 0.5, 0.0, omega**2 - alpha2)
    lam = omega**2 - omega_dot
    vrp = ca.vertcat(ecmp[0], ecmp[1], ecmp[2] + GRAVITY / lam)
    return vrp, omega - omega_dot / omega, omega_dot


def _forward_step() -> ca.Function:
    """CoM forward Heun step (eq. 7) k -> k+1; state (7): CoM (3), DCM (3), omega at k.

    With d = omega (x - xi) = -x', Heun forward x_pred = x - dt d_k, x_next = x - dt/2 (d_k + d_pred)
    is the reverse DCM step with b = omega and r = xi.
    """
    state, omega, dcm, dt = ca.SX.sym("state", 7), ca.SX.sym("omega_next"), ca.SX.sym("dcm_next", 3), ca.SX.sym("dt")
    x1 = heun_affine(state[0:3], state[3:6], state[6], dcm, omega, dt)
    return ca.Function("plan_forward_step", [state, omega, dcm, dt], [ca.vertcat(x1, dcm, omega), x1],
                       ["state", "omega_next", "dcm_next", "dt"], ["state_next", "com_next"])


def _output_sample() -> ca.Function:
    """Per sample, from the final VRP, DCM, CoM and omega: eCMP (eq. 11), the ZMP keeping the
    references' moment offset (eq. 14: zmp = ecmp - (ecmp_ref - zmp_ref), as
    :func:`tvdcm_ocp.planning.mpc.blend`), CoM rates (eqs. 7, 9).

    The force is returned per unit mass (xdd + g e_z) and scaled by the mass outside, so that
    the map reads no broadcast parameter.
    """
    vrp, xi, x = ca.SX.sym("vrp", 3), ca.SX.sym("dcm", 3), ca.SX.sym("com", 3)
    omega, omega_dot = ca.SX.sym("omega"), ca.SX.sym("omega_dot")
    zmp_ref, ecmp_ref = ca.SX.sym("zmp_ref", 3), ca.SX.sym("ecmp_ref", 3)
    lam = omega**2 - omega_dot
    ecmp = ca.vertcat(vrp[0], vrp[1], vrp[2] - GRAVITY / lam)  # eq. 11 solved for the eCMP
    xdd = lam * (x - vrp)  # eq. 9 solved for the CoM acceleration
    return ca.Function(
        "plan_output_sample", [vrp, xi, x, omega, omega_dot, zmp_ref, ecmp_ref],
        [ecmp, ecmp - (ecmp_ref - zmp_ref), omega * (xi - x), xdd, ca.vertcat(xdd[0], xdd[1], xdd[2] + GRAVITY)],
        ["vrp", "dcm", "com", "omega", "omega_dot", "zmp_ref", "ecmp_ref"],
        ["ecmp", "zmp", "com_dot", "com_ddot", "force_per_mass"],
    )


LOOP_BLOCK = 16  # samples per generated loop body: amortises call overhead, keeps C small


def _unrolled(step: ca.Function, steps: int, n_samples: int) -> ca.Function:
    """``steps`` iterations of ``step`` expanded into one SX Function (one C function body)."""
    state0 = ca.SX.sym("state0", step.size1_in(0))
    samples = [ca.SX.sym(step.name_in(1 + i), step.size1_in(1 + i) * steps) for i in range(n_samples)]
    params = [ca.SX.sym(step.name_in(1 + n_samples + i), step.sparsity_in(1 + n_samples + i))
              for i in range(step.n_in() - 1 - n_samples)]
    state, outs = state0, [[] for _ in range(step.n_out() - 1)]
    for i in range(steps):
        args = [s[step.size1_in(1 + j) * i: step.size1_in(1 + j) * (i + 1)] for j, s in enumerate(samples)]
        state, *out = step(state, *args, *params)
        for acc, o in zip(outs, out):
            acc.append(o)
    return ca.Function(f"{step.name()}_x{steps}", [state0, *samples, *params],
                       [state, *[ca.vertcat(*o) for o in outs]])


def blocked_recursion(step: ca.Function, state0: ca.MX, samples: list[ca.MX], *params: ca.MX,
                      block: int = LOOP_BLOCK) -> list[ca.MX]:
    """Iterate ``step(state, *sample_k, *params) -> (state_next, *out_k)`` over sample columns.

    samples: list of (k_i, m) -> outs: list of (o_j, m). The loop body is ``block`` steps
    expanded in SX, iterated by ``mapaccum`` over m // block blocks, plus one shorter body for
    the remainder: the C stays a loop, with one call (and one copy of its arguments) per block
    instead of per sample. The floating-point operations are exactly those of iterating ``step``.
    """
    m = samples[0].shape[1]
    blocks, rest = divmod(m, block)
    sizes = [step.size1_out(1 + j) for j in range(step.n_out() - 1)]
    pieces, state = [[] for _ in sizes], state0
    if blocks:
        # one level of blocks (no nested copies) unless that would make the C long
        opts = {"base": blocks} if blocks <= 128 else {}
        body = _unrolled(step, block, len(samples)).mapaccum(f"{step.name()}_loop", blocks, [0], [0], opts)
        states, *outs = body(state, *[ca.reshape(s[:, : blocks * block], s.shape[0] * block, blocks)
                                      for s in samples], *params)
        state = states[:, blocks - 1]
        for acc, o, size in zip(pieces, outs, sizes):
            acc.append(ca.reshape(o, size, blocks * block))
    if rest:
        _, *outs = _unrolled(step, rest, len(samples))(
            state, *[ca.reshape(s[:, blocks * block:], s.shape[0] * rest, 1) for s in samples], *params)
        for acc, o, size in zip(pieces, outs, sizes):
            acc.append(ca.reshape(o, size, rest))
    return [ca.horzcat(*acc) for acc in pieces]


@lru_cache(maxsize=None)
def plan_function(n_steps: int, n: int, mpc_horizon: int = 0, descent: float = 0.0) -> ca.Function:
    """Footstep window (S steps) -> the plan on n samples, optionally blended with the MPC.

    Inputs:  window (13 + 7 S,) and params (5,) as in :mod:`~tvdcm_ocp.planning.references_casadi`;
             com0 (3,) initial CoM [m]; constant_omega (1,): 1 for omega = sqrt(g / com_height);
             dcm0, dcm_dot0 (3,) measured DCM [m] and DCM velocity [m/s] (MPC initial state);
             dcm0_from_plan (1,): 1 to start the MPC on the reverse-time plan's own sample 0
             instead; mpc_weights (4,) q, r, f_pos, f_vel of eq. 19 (these four unused
             when ``mpc_horizon`` = 0); moments (2, n): desired (tau_x, tau_y) about the CoM [N m]
             per sample (eq. 14; default zero: eCMP = ZMP). ``descent``: the CoM height's early descent onto lower
             footholds, a build-time constant (:func:`~tvdcm_ocp.planning.references_casadi.segment_table`).
    Outputs: the keys of :data:`PLAN_OUTPUTS`: scalars per sample (1, n), 3D signals (3, n),
             ``com_height_ref`` (3, n) rows z, zd, zdd; ``duration`` (1, 1) of the window [s].

    With ``mpc_horizon`` = N > 0, samples 0 .. N of DCM, DCM velocity and VRP are the MPC
    solution (eq. 19, O(N) Riccati solver of :func:`tvdcm_ocp.planning.riccati.riccati_function`)
    and eCMP, ZMP, CoM, its rates and the force follow from the blended plan, as
    :func:`tvdcm_ocp.planning.mpc.blend` does; ``dcm_rk2``, ``dcm_dot_rk2``, ``vrp_rk2`` keep the
    reverse-time plan alone (equal to ``dcm``, ``dcm_dot``, ``vrp`` without MPC).

    Loops over the grid: reference samples (``map``), the fused reverse-time omega/DCM
    recursion and the forward CoM recursion (blocked ``mapaccum``), per-sample outputs (``map``),
    the two Riccati sweeps over the window, plus index gathers that reverse the time order.
    """
    if int(n) != n or n < 3:
        raise ValueError(f"n must be an integer >= 3, got {n}")
    if int(mpc_horizon) != mpc_horizon or not 0 <= mpc_horizon <= n - 1:
        raise ValueError(f"mpc_horizon must be an integer in [0, n - 1 = {n - 1}], got {mpc_horizon}")
    window = ca.MX.sym("window", window_size(n_steps))
    params = ca.MX.sym("params", len(PARAM_NAMES))
    com0 = ca.MX.sym("com0", 3)
    constant = ca.MX.sym("constant_omega")
    dcm0, dcm_dot0 = ca.MX.sym("dcm0", 3), ca.MX.sym("dcm_dot0", 3)
    weights = ca.MX.sym("mpc_weights", 4)
    from_plan = ca.MX.sym("dcm0_from_plan")
    moments = ca.MX.sym("moments", 2, n)
    dt, com_height, mass = params[0], params[1], params[2]
    omega0 = ca.sqrt(GRAVITY / com_height)

    t, zmp, ecmp_ref, height, alpha2, alpha, phase, step_index, duration = reference_graph(
        n_steps, n, window, params, descent, moments)

    rev = list(range(n - 2, -1, -1))
    state_f, terminal = _terminal_conditions(window, n_steps, alpha2[0, n - 1], ecmp_ref[:, n - 1], constant, omega0)
    samples_rev = ca.vertcat(ecmp_ref, alpha2)[:, rev]  # (4, n-1): eCMP (eq. 14) and alpha^2 of samples n-2 .. 0
    outs_rev = blocked_recursion(_reverse_step(), state_f, [samples_rev], dt, constant, omega0)
    omega, omega_dot, dcm_rk2, vrp_rk2, dcm_dot_rk2 = (
        ca.horzcat(o[:, ::-1], last) for o, last in zip(outs_rev, terminal))  # time order

    if mpc_horizon:
        dcm, dcm_dot, vrp = _mpc_blend(mpc_horizon, n, omega, omega_dot, dcm_rk2, dcm_dot_rk2, vrp_rk2,
                                       ca.if_else(from_plan > 0.5, dcm_rk2[:, 0], dcm0),
                                       ca.if_else(from_plan > 0.5, dcm_dot_rk2[:, 0], dcm_dot0), dt, weights)
    else:
        dcm, dcm_dot, vrp = dcm_rk2, dcm_dot_rk2, vrp_rk2

    (com_tail,) = blocked_recursion(_forward_step(), ca.vertcat(com0, dcm[:, 0], omega[0, 0]),
                                    [omega[:, 1:], dcm[:, 1:]], dt)
    com = ca.horzcat(com0, com_tail)
    ecmp_blend, zmp_blend, com_dot, com_ddot, force_per_mass = _output_sample().map(n)(
        vrp, dcm, com, omega, omega_dot, zmp, ecmp_ref)
    # without MPC the eCMP and ZMP are the references themselves
    ecmp, zmp_out = (ecmp_blend, zmp_blend) if mpc_horizon else (ecmp_ref, zmp)
    outs = [t, omega, omega_dot, alpha, zmp_out, ecmp, vrp, dcm, dcm_dot, com, com_dot, com_ddot,
            mass * force_per_mass, height, phase, step_index, duration, dcm_rk2, dcm_dot_rk2, vrp_rk2]
    return ca.Function(
        "tvdcm_plan", [window, params, com0, constant, dcm0, dcm_dot0, from_plan, weights, moments], outs,
        list(PLAN_INPUTS), list(PLAN_OUTPUTS), {"default_in": [0.0] * len(PLAN_INPUTS)})


def _mpc_blend(horizon: int, n: int, omega, omega_dot, dcm_rk2, dcm_dot_rk2, vrp_rk2, xi0, xi_dot0, dt, weights):
    """Samples 0 .. N of the DCM, its velocity and the VRP from the MPC of eq. 19 (O(N) Riccati
    solver, :func:`tvdcm_ocp.planning.riccati.riccati_function`), the reverse-time plan after."""
    w = slice(0, horizon + 1)
    _, dcm_w, dcm_dot_w, vrp_w = riccati.riccati_function(horizon)(
        omega[:, w], omega_dot[:, w], dcm_rk2[:, w], dcm_dot_rk2[:, w], vrp_rk2[:, w], xi0, xi_dot0,
        dt, weights[0], weights[1], weights[2], weights[3])
    tail = slice(horizon + 1, n)
    return (ca.horzcat(dcm_w, dcm_rk2[:, tail]), ca.horzcat(dcm_dot_w, dcm_dot_rk2[:, tail]),
            ca.horzcat(vrp_w, vrp_rk2[:, tail]))


# ---------------------------------------------------------------- the planner as C-callable stages
C_BLOCK = 8  # samples per call of a stage's block Function in the exported C planner


def _stacked(parts: list) -> ca.SX:
    return ca.vertcat(*parts)


FINITE = 1.7976931348623157e308  # |x| <= the largest double: x is finite (false for NaN too)


def _terminal_function(n_steps: int) -> ca.Function:
    """Window, params, constant_omega, alpha^2 and eCMP at t_f -> reverse state (9), omega_0 and
    the terminal samples omega, omega_dot, DCM, VRP, DCM velocity (as in :func:`plan_function`)."""
    window, params = ca.SX.sym("window", window_size(n_steps)), ca.SX.sym("params", len(PARAM_NAMES))
    constant, a_f, e_f = ca.SX.sym("constant_omega"), ca.SX.sym("alpha2_f"), ca.SX.sym("ecmp_f", 3)
    omega0 = ca.sqrt(GRAVITY / params[1])
    state_f, terminal = _terminal_conditions(window, n_steps, a_f, e_f, constant, omega0)
    return ca.Function("tvdcm_terminal", [window, params, constant, a_f, e_f], [state_f, omega0, *terminal],
                       ["window", "params", "constant_omega", "alpha2_f", "ecmp_f"],
                       ["state", "omega0", "omega", "omega_dot", "dcm", "vrp", "dcm_dot"])


def _renamed(f: ca.Function, name: str) -> ca.Function:
    """``f``'s expressions as a Function called ``name`` (its C symbol)."""
    args = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
    return ca.Function(name, args, f(*args), f.name_in(), f.name_out())


def _reverse_block(block: int) -> ca.Function:
    """``block`` reverse-time steps of :func:`_reverse_step` (omega, eq. 16, and the DCM, eq. 17).

    Inputs: the state at k0 + block (9); eCMP (3 block) and alpha^2 (block) at k0 .. k0 + block - 1
    in time order; dt, constant_omega, omega_0. Outputs in time order: the state at k0, omega,
    omega_dot, DCM, VRP, DCM velocity (each twice: the plan's and the reverse-time plan's arrays)
    and code (block): 0 where omega is positive and finite, 5 elsewhere (TVDCM_ERR_OMEGA).
    """
    step = _reverse_step()
    state = ca.SX.sym("state_next", 9)
    ecmp, alpha2, dt = ca.SX.sym("ecmp", 3 * block), ca.SX.sym("alpha2", block), ca.SX.sym("dt")
    constant, omega0 = ca.SX.sym("constant_omega"), ca.SX.sym("omega0")
    outs = [[None] * block for _ in range(5)]
    s = state
    for i in reversed(range(block)):
        s, *o = step(s, ca.vertcat(ecmp[3 * i: 3 * i + 3], alpha2[i]), dt, constant, omega0)
        for acc, v in zip(outs, o):
            acc[i] = v
    omega, omega_dot, dcm, vrp, dcm_dot = (_stacked(o) for o in outs)
    code = _stacked([ca.if_else(ca.logic_and(w > 0, w <= FINITE), 0.0, 5.0) for w in outs[0]])
    return ca.Function(f"tvdcm_reverse_b{block}", [state, ecmp, alpha2, dt, constant, omega0],
                       [s, omega, omega_dot, dcm, vrp, dcm_dot, dcm, vrp, dcm_dot, code],
                       ["state_next", "ecmp", "alpha2", "dt", "constant_omega", "omega0"],
                       ["state", "omega", "omega_dot", "dcm", "vrp", "dcm_dot", "dcm_rk2", "vrp_rk2", "dcm_dot_rk2",
                        "code"])


def _forward_block(block: int, with_ecmp: bool, with_code: bool = False) -> ca.Function:
    """``block`` forward CoM steps (eq. 7) with the per-sample outputs of the samples they leave.

    State at k0 (CoM, DCM, omega) -> state at k0 + block and the CoM at k0 + 1 .. k0 + block,
    from omega and the DCM at k0 + 1 .. k0 + block; plus the outputs of :func:`_output_block` at
    k0 .. k0 + block - 1 (the CoM chain is latency-bound, the outputs throughput-bound: one loop
    overlaps them). Inputs at k0 .. k0 + block - 1: vrp, dcm, omega, omega_dot, [with_ecmp: the
    references' zmp and ecmp]; dt, mass.
    """
    step = _forward_step()
    out = _output_block(block, with_ecmp, with_code)
    state = ca.SX.sym("state", 7)
    omega_next, dcm_next = ca.SX.sym("omega_next", block), ca.SX.sym("dcm_next", 3 * block)
    sample_in = [ca.SX.sym(out.name_in(i), out.sparsity_in(i)) for i in range(out.n_in() - 1)]
    dt, mass = ca.SX.sym("dt"), ca.SX.sym("mass")
    s, com = state, [state[0:3]]
    for i in range(block):
        s, x = step(s, omega_next[i], dcm_next[3 * i: 3 * i + 3], dt)
        com.append(x)
    sample_in[2] = _stacked(com[:block])  # the CoM: computed here, not an input
    outputs = out(*sample_in, mass)
    inputs = [v for i, v in enumerate(sample_in) if i != 2]
    names = [out.name_in(i) for i in range(out.n_in() - 1) if i != 2]
    return ca.Function(f"tvdcm_forward_b{block}", [state, omega_next, dcm_next, *inputs, dt, mass],
                       [s, _stacked(com[1:]), *outputs],
                       ["state", "omega_next", "dcm_next", *names, "dt", "mass"],
                       ["state_next", "com_next", *out.name_out()])


def _output_block(block: int, with_ecmp: bool, with_code: bool = False) -> ca.Function:
    """``block`` samples of ``_output_sample``: [with_ecmp: the eCMP and ZMP of the blended plan,
    from the references' zmp and ecmp], CoM velocity, acceleration and the force
    mass * (xdd + g e_z) [N]; [with_code: code (block), 0 where the DCM, CoM and force are finite,
    2 elsewhere (TVDCM_ERR_INADMISSIBLE)]."""
    sample = _output_sample()
    vrp, xi, x = ca.SX.sym("vrp", 3 * block), ca.SX.sym("dcm", 3 * block), ca.SX.sym("com", 3 * block)
    omega, omega_dot, mass = ca.SX.sym("omega", block), ca.SX.sym("omega_dot", block), ca.SX.sym("mass")
    zmp_ref, ecmp_ref = ca.SX.sym("zmp_ref", 3 * block), ca.SX.sym("ecmp_ref", 3 * block)
    outs = [[] for _ in range(5)]
    for i in range(block):
        j = slice(3 * i, 3 * i + 3)
        refs = (zmp_ref[j], ecmp_ref[j]) if with_ecmp else (ca.SX.zeros(3), ca.SX.zeros(3))
        for acc, v in zip(outs, sample(vrp[j], xi[j], x[j], omega[i], omega_dot[i], *refs)):
            acc.append(v)
    ecmp, zmp, com_dot, com_ddot = (_stacked(o) for o in outs[:4])
    force = [mass * f for f in outs[4]]
    res = ([ecmp, zmp] if with_ecmp else []) + [com_dot, com_ddot, _stacked(force)]
    names = (["ecmp", "zmp"] if with_ecmp else []) + ["com_dot", "com_ddot", "force"]
    if with_code:
        total = [ca.sum1(xi[3 * i: 3 * i + 3]) + ca.sum1(x[3 * i: 3 * i + 3]) + ca.sum1(force[i]) for i in range(block)]
        res.append(_stacked([ca.if_else(ca.fabs(v) <= FINITE, 0.0, 2.0) for v in total]))
        names.append("code")
    ins = [vrp, xi, x, omega, omega_dot] + ([zmp_ref, ecmp_ref] if with_ecmp else [])
    in_names = ["vrp", "dcm", "com", "omega", "omega_dot"] + (["zmp_ref", "ecmp_ref"] if with_ecmp else [])
    return ca.Function(f"tvdcm_outputs_b{block}", [*ins, mass], res, [*in_names, "mass"], names)


def _mpc_c1(omega, omega_dot):
    """Second entry of C_k (eq. 18), as :func:`~tvdcm_ocp.planning.riccati.riccati_function` computes it."""
    return -omega / (omega**2 - omega_dot)


def _mpc_ends() -> ca.Function:
    """The MPC window's two ends, as in :func:`~tvdcm_ocp.planning.riccati.riccati_function`:
    the Riccati terminal state s_N (9) from sample N of the reverse-time plan and the weights, and
    the initial state x_0 (6: xi, xi_dot per axis) with the window's sample 0 (DCM, velocity, VRP)
    from the measured state, or the plan's own sample 0 when dcm0_from_plan."""
    omega_n, omega_dot_n = ca.SX.sym("omega_n"), ca.SX.sym("omega_dot_n")
    dcm_n, dcm_dot_n, vrp_n = ca.SX.sym("dcm_n", 3), ca.SX.sym("dcm_dot_n", 3), ca.SX.sym("vrp_n", 3)
    omega_0, omega_dot_0 = ca.SX.sym("omega_0"), ca.SX.sym("omega_dot_0")
    plan_dcm0, plan_dcm_dot0 = ca.SX.sym("plan_dcm0", 3), ca.SX.sym("plan_dcm_dot0", 3)
    dcm0, dcm_dot0, from_plan = ca.SX.sym("dcm0", 3), ca.SX.sym("dcm_dot0", 3), ca.SX.sym("dcm0_from_plan")
    weights = ca.SX.sym("mpc_weights", 4)
    q, f_pos, f_vel = weights[0], weights[2], weights[3]
    cn = ca.vertcat(1, _mpc_c1(omega_n, omega_dot_n))
    f = ca.diag(ca.vertcat(f_pos, f_vel))
    x_ref = ca.vertcat(dcm_n.T, dcm_dot_n.T)
    p_n = q * ca.mtimes(cn, cn.T) + f
    sp_n = -q * ca.mtimes(cn, vrp_n.T) - ca.mtimes(f, x_ref)
    s_n = ca.vertcat(p_n[0, 0], p_n[0, 1], p_n[1, 1], ca.reshape(sp_n, 6, 1))
    use_plan = from_plan > 0.5
    xi0 = ca.if_else(use_plan, plan_dcm0, dcm0)
    xi_dot0 = ca.if_else(use_plan, plan_dcm_dot0, dcm_dot0)
    x0 = ca.reshape(ca.horzcat(xi0, xi_dot0).T, 6, 1)
    vrp0 = xi0 + _mpc_c1(omega_0, omega_dot_0) * xi_dot0
    return ca.Function("tvdcm_mpc_ends", [omega_n, omega_dot_n, dcm_n, dcm_dot_n, vrp_n, weights, omega_0, omega_dot_0,
                                          plan_dcm0, plan_dcm_dot0, dcm0, dcm_dot0, from_plan],
                       [s_n, x0, xi0, xi_dot0, vrp0],
                       ["omega_n", "omega_dot_n", "dcm_n", "dcm_dot_n", "vrp_n", "mpc_weights", "omega_0",
                        "omega_dot_0", "plan_dcm0", "plan_dcm_dot0", "dcm0", "dcm_dot0", "dcm0_from_plan"],
                       ["s_n", "x0", "dcm", "dcm_dot", "vrp"])


def _mpc_backward_block(block: int) -> ca.Function:
    """``block`` backward Riccati steps (``riccati._backward_step``) over k = k0 + block - 1 .. k0.

    Inputs: s_{k0+block} (9); omega, omega_dot (block), the reverse-time VRP (3 block) and the
    stage flags (block: 1 for k >= 1, 0 for k = 0) at k0 ..; dt; q, r. Outputs: s_{k0} (9) and the
    gains K_k (2), k_k (3) of k0 .. in time order (5 block)."""
    step = riccati._backward_step()
    state = ca.SX.sym("s_next", 9)
    omega, omega_dot, vrp = ca.SX.sym("omega", block), ca.SX.sym("omega_dot", block), ca.SX.sym("vrp", 3 * block)
    stage, dt, q, r = ca.SX.sym("stage", block), ca.SX.sym("dt"), ca.SX.sym("q"), ca.SX.sym("r")
    gains = [None] * block
    s = state
    for i in reversed(range(block)):
        s, gains[i] = step(s, _mpc_c1(omega[i], omega_dot[i]), vrp[3 * i: 3 * i + 3], stage[i], dt, q, r)
    return ca.Function(f"tvdcm_mpc_backward_b{block}", [state, omega, omega_dot, vrp, stage, dt, q, r],
                       [s, _stacked(gains)], ["s_next", "omega", "omega_dot", "vrp", "stage", "dt", "q", "r"],
                       ["s", "gains"])


def _mpc_forward_block(block: int) -> ca.Function:
    """``block`` rollout steps (``riccati._forward_step``) k0 -> k0 + block: state x (6) at k0,
    gains (5 block) of k0 .., omega and omega_dot (block) at k0 + 1 ..; dt -> state at k0 + block,
    the DCM, its velocity and the VRP (3 block each) at k0 + 1 .. k0 + block."""
    step = riccati._forward_step()
    state = ca.SX.sym("x", 6)
    gains, omega, omega_dot = ca.SX.sym("gains", 5 * block), ca.SX.sym("omega_next", block), ca.SX.sym(
        "omega_dot_next", block)
    dt = ca.SX.sym("dt")
    dcm, dcm_dot, vrp = [], [], []
    x = state
    for i in range(block):
        x, out = step(x, gains[5 * i: 5 * i + 5], _mpc_c1(omega[i], omega_dot[i]), dt)
        dcm.append(out[3:6])
        dcm_dot.append(out[6:9])
        vrp.append(out[9:12])
    return ca.Function(f"tvdcm_mpc_forward_b{block}", [state, gains, omega, omega_dot, dt],
                       [x, _stacked(dcm), _stacked(dcm_dot), _stacked(vrp)],
                       ["x", "gains", "omega_next", "omega_dot_next", "dt"], ["x_next", "dcm", "dcm_dot", "vrp"])


def c_stages(n_steps: int, mpc_horizon: int = 0, block: int = C_BLOCK, descent: float = 0.0) -> dict[str, ca.Function]:
    """The generated stages of the exported C planner, whose driver ``tvdcm_planner.c`` is loops,
    pointers and memory only: every number of the plan comes from one of these Functions, built
    from the per-sample Functions :func:`plan_function` maps and iterates (the same expressions,
    so the same floating-point operations: the C plan is the VM plan to the bit, but for the
    compiler's freedom in the per-sample outputs).

    - segments: the segment table, breaks and sample count of the footstep window;
    - reference_moments: one sample of the references (ZMP, eCMP of eq. 14 with the desired
      moments, CoM height, alpha^2 and alpha, phase, step; whether the sample lies past its
      segment; its code); reference: the same without moments (eCMP = ZMP);
    - terminal: the conditions at t_f;
    - reverse_b{block}, _b1: the reverse-time omega/DCM recursion (eqs. 10, 11, 16, 17);
    - with an MPC, mpc_ends, mpc_backward_b{block}, _b1, mpc_forward_b{block}, _b1: the Riccati
      sweeps of :func:`~tvdcm_ocp.planning.riccati.riccati_function` in blocks (the same steps);
    - forward_b{block}, _b1 and outputs_b1: the forward CoM recursion (eq. 7) and the outputs.

    ``descent`` (a build-time constant of the segment table) as in :func:`plan_function`.
    """
    if int(block) != block or block < 1:
        raise ValueError(f"block must be a positive integer, got {block}")
    window, params = ca.SX.sym("window", window_size(n_steps)), ca.SX.sym("params", len(PARAM_NAMES))
    with_mpc = bool(mpc_horizon)
    stages = {"segments": ca.Function("tvdcm_segments", [window, params], segment_table(n_steps, descent)(window, params),
                                      ["window", "params"], ["table", "breaks", "samples"]),
              "reference": _renamed(reference_sample(with_moments=False), "tvdcm_reference"),
              "reference_moments": _renamed(reference_sample(), "tvdcm_reference_moments"),
              "terminal": _terminal_function(n_steps),
              "outputs_b1": _output_block(1, with_mpc, with_code=True)}
    for b in sorted({int(block), 1}):
        stages[f"reverse_b{b}"] = _reverse_block(b)
        stages[f"forward_b{b}"] = _forward_block(b, with_mpc, with_code=True)
    if with_mpc:  # the O(N) Riccati solve of eq. 19 in blocks, the numbers of riccati_function
        stages["mpc_ends"] = _mpc_ends()
        for b in sorted({int(block), 1}):
            stages[f"mpc_backward_b{b}"] = _mpc_backward_block(b)
            stages[f"mpc_forward_b{b}"] = _mpc_forward_block(b)
    return stages


# ---------------------------------------------------------------- plan_horizon's work as C stages
def _horizon_reverse_block(block: int) -> ca.Function:
    """``block`` reverse-time steps of ``_reverse_step`` (time-varying omega) on given samples.

    Inputs: the state at k0 + block (9), eCMP (3 block) and alpha^2 (block) at k0 .. k0 + block - 1
    in time order, dt. Outputs in time order: the state at k0, omega, omega_dot, DCM, VRP, DCM
    velocity (the reverse recursion of :func:`plan_function` with the references given).
    """
    step = _reverse_step()
    state = ca.SX.sym("state_next", 9)
    ecmp, alpha2, dt = ca.SX.sym("ecmp", 3 * block), ca.SX.sym("alpha2", block), ca.SX.sym("dt")
    outs = [[None] * block for _ in range(5)]
    s = state
    for i in reversed(range(block)):
        s, *o = step(s, ca.vertcat(ecmp[3 * i: 3 * i + 3], alpha2[i]), dt, 0.0, 0.0)
        for acc, v in zip(outs, o):
            acc[i] = v
    return ca.Function(f"tvdcm_horizon_reverse_b{block}", [state, ecmp, alpha2, dt], [s, *(_stacked(o) for o in outs)],
                       ["state_next", "ecmp", "alpha2", "dt"], ["state", "omega", "omega_dot", "dcm", "vrp", "dcm_dot"])


def _horizon_terminal() -> ca.Function:
    """omega_f, alpha^2 and eCMP at t_f and the final DCM xi_f -> reverse state (9) and the last
    sample's omega_dot = omega_f^2 - alpha^2 (eq. 15), VRP (eq. 11), DCM velocity (eq. 10)."""
    w_f, a_f, e_f, xi_f = ca.SX.sym("omega_f"), ca.SX.sym("alpha2_f"), ca.SX.sym("ecmp_f", 3), ca.SX.sym("xi_f", 3)
    vrp, b, omega_dot = _vrp_and_rate(e_f, a_f, w_f, 0.0)
    return ca.Function("tvdcm_horizon_terminal", [w_f, a_f, e_f, xi_f],
                       [ca.vertcat(w_f, a_f, xi_f, vrp, b), omega_dot, vrp, b * (xi_f - vrp)],
                       ["omega_f", "alpha2_f", "ecmp_f", "xi_f"], ["state", "omega_dot", "vrp", "dcm_dot"])


def horizon_stages(block: int = C_BLOCK) -> dict[str, ca.Function]:
    """The work of :func:`tvdcm_ocp.dynamics.horizon.plan_horizon` (omega and the DCM by reverse
    RK2 from omega_f and xi_f, the VRP, the CoM by forward RK2, its rates and the force) as C
    stages for a driver: terminal, horizon_reverse_b{block} and _b1, forward_b{block} and _b1,
    outputs_b1. The steps are those of :func:`plan_function` (the regrouped Heun steps, equal to
    plan_horizon's to ~1e-14 relative)."""
    stages = {"terminal": _horizon_terminal(), "outputs_b1": _output_block(1, with_ecmp=False)}
    for b in sorted({int(block), 1}):
        stages[f"reverse_b{b}"] = _horizon_reverse_block(b)
        stages[f"forward_b{b}"] = _forward_block(b, with_ecmp=False)
    return stages
