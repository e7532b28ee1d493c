"""The whole-body QP assembled by one CasADi function that writes straight into the solver's buffers.

The numpy assembly (:meth:`WholeBodyController.build_numpy`, one object per task and constraint)
is the readable definition of each term; this module builds the same (H, g, A, lba, uba) and the
torque offset b (tau = A[torque rows] x + b) as one SX function of the tick's inputs, evaluated
through CasADi's zero-copy buffer interface: its arguments are the preallocated arrays that
:class:`~tvdcm_ocp.control.wbc.problem.RobotTerms` fills from Pinocchio, and its results are the
input arrays of the QP solver. A tick costs one call, no Python-side concatenation and no
allocation.

The graph uses the kinematic tree: a frame Jacobian has structural zeros outside the joints that
support the frame (a foot: the base and its leg; the pelvis: the base), so J^T J of a foot task
is a 12 x 12 block, not 38 x 38. Tasks whose presence changes with the contact state (swing feet)
are always in the graph with weight (1 - stance) * w: a stance foot adds exact zeros.

Rotation errors (log3) are computed with Pinocchio on the Python side and passed in.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from tvdcm_ocp.control.wbc.problem import N_CORNERS

# frames in the stacked Jacobian / drift inputs (rows of RobotTerms.J)
LEFT, RIGHT, PELVIS, TORSO = 0, 1, 2, 3
# scalar parameters, in the order of the "par" input
PARAMS = ("w_linear_momentum", "w_angular_momentum", "k_angular_momentum",
          "w_swing_left", "kp_swing_left", "kd_swing_left", "w_swing_right", "kp_swing_right", "kd_swing_right",
          "w_pelvis", "kp_pelvis", "kd_pelvis", "w_torso", "kp_torso", "kd_torso",
          "w_posture", "kp_posture", "kd_posture", "w_acceleration", "w_force", "contact_kd",
          "mu", "min_normal_force", "max_normal_force", "weight", "limit_horizon", "max_deceleration")
# the per-tick command vector "cmd": linear momentum rate (3), pelvis and torso rotation errors (3 + 3),
# pelvis and torso target velocity and acceleration (angular parts, 4 x 3),
# per foot [swing error (6), target velocity (6), target acceleration (6)], stance (2), force limits (2)
CMD_LMOM, CMD_ERR_PELVIS, CMD_ERR_TORSO, CMD_FRAME_VA = 0, 3, 6, 9
CMD_FOOT = 21  # + 18 i: err, vel, acc of foot i
CMD_STANCE = CMD_FOOT + 36
CMD_LIMIT = CMD_STANCE + 2
N_CMD = CMD_LIMIT + 2


def supporting_dofs(model, frame_id: int) -> list[int]:
    """Velocity indices of the joints between the root and a frame (where its Jacobian can be nonzero)."""
    dofs = []
    for j in model.supports[model.frames[frame_id].parentJoint]:
        if j == 0:
            continue
        idx, nv = model.joints[j].idx_v, model.joints[j].nv
        dofs.extend(range(idx, idx + nv))
    return sorted(dofs)


def _skew(p):
    return ca.vertcat(ca.horzcat(0, -p[2], p[1]), ca.horzcat(p[2], 0, -p[0]), ca.horzcat(-p[1], p[0], 0))


def mass_matrix_pattern(model) -> ca.Sparsity:
    """Where the joint-space inertia matrix can be nonzero: M_ij with dof i on the path from the root
    to dof j or the other way round (CRBA writes nothing else)."""
    owner = np.empty(model.nv, dtype=int)  # joint of each velocity index
    for j in range(1, model.njoints):
        owner[model.joints[j].idx_v:model.joints[j].idx_v + model.joints[j].nv] = j
    support = [set(model.supports[j]) for j in range(model.njoints)]
    rows, cols = [], []
    for c in range(model.nv):
        for r in range(model.nv):
            if owner[r] in support[owner[c]] or owner[c] in support[owner[r]]:
                rows.append(r)
                cols.append(c)
    return ca.Sparsity.triplet(model.nv, model.nv, rows, cols)


def assembly_function(nv: int, nu: int, supports: list[list[int]], corners: np.ndarray,
                      mass_pattern: ca.Sparsity | None = None, ldp: bool = False) -> ca.Function:
    """(M, h, v, qj, qref, J, drift, foot_R, foot_p, com, hg, cmd, par, damping, effort, qlo, qhi) ->
    (H, g, A, lba, uba, b) of the whole-body QP.

    M (nv, nv); h, v (nv,); qj, qref (nu,) joint angles and posture reference; qlo, qhi (nu,) the joint
    ranges less their margins (:meth:`~tvdcm_ocp.control.wbc.constraints.JointRanges.inner_limits`); J: the four frame
    Jacobians (left, right, pelvis, torso) row-major, as the (nv, 24) matrix of their transposes;
    drift (24,); foot_R (18,) the soles' rotations row-major; foot_p (6,); com (3,); hg (6,);
    cmd (N_CMD,), par (len(PARAMS),), damping and effort (nu,). supports: per frame, the velocity
    indices its Jacobian may use; corners (4, 3): sole corners in the sole frame; mass_pattern:
    where M can be nonzero (:func:`mass_matrix_pattern`; None: dense).

    H and A are returned with their structural sparsity (the same for every tick): the QP solver is
    created with these patterns, so only their nonzeros are written.

    ldp: return the least-distance form instead (:func:`ldp_transform` in :func:`elimination_order`):
    outputs (L, g = v, A = M, lba, uba, b); the QP's Hessian is then the identity.
    The last output, checksum (:func:`checksum` of the first three), is finite when they are.
    """
    x = _assembly_inputs(nv, nu, mass_pattern)
    frames = _frames(x, supports, nv)
    H, g, offsets = _objective(x, frames, corners, nv)
    A, lba, uba, b = _constraints(x, frames, offsets, nv, nu)
    names_in = ["M", "h", "v", "qj", "qref", "J", "drift", "foot_R", "foot_p", "com", "hg", "cmd", "par", "damping",
                "effort", "qlo", "qhi"]
    inputs = [x[name] for name in names_in]
    names_out = ["L" if ldp else "H", "g", "A", "lba", "uba", "b", "checksum"]
    g, lba, uba = ca.densify(g), ca.densify(lba), ca.densify(uba)
    order = elimination_order(nv, nv + 2 * N_CORNERS * 3)
    if ldp:
        H, g, A = ldp_transform(H, g, A, order)
    return ca.Function("wbc_assembly_ldp" if ldp else "wbc_assembly", inputs,
                       [H, g, A, lba, uba, b, checksum(H, g, A)], names_in, names_out)


def _assembly_inputs(nv: int, nu: int, mass_pattern: ca.Sparsity | None) -> dict:
    """The assembly's symbolic inputs by name, "Ms" the mass matrix without its structural zeros and
    "P" the parameters by name (:data:`PARAMS`)."""
    SX = ca.SX
    x = {"M": SX.sym("M", nv, nv)}
    x["Ms"] = x["M"] if mass_pattern is None else x["M"][mass_pattern]  # dense input, structural zeros dropped
    x["h"], x["v"] = SX.sym("h", nv), SX.sym("v", nv)
    x["qj"], x["qref"] = SX.sym("qj", nu), SX.sym("qref", nu)
    x["J"] = SX.sym("J", nv, 24)
    x["drift"] = SX.sym("drift", 24)
    x["foot_R"], x["foot_p"] = SX.sym("foot_R", 18), SX.sym("foot_p", 6)
    x["com"], x["hg"] = SX.sym("com", 3), SX.sym("hg", 6)
    x["cmd"] = SX.sym("cmd", N_CMD)
    x["par"] = SX.sym("par", len(PARAMS))
    x["damping"], x["effort"] = SX.sym("damping", nu), SX.sym("effort", nu)
    x["qlo"], x["qhi"] = SX.sym("qlo", nu), SX.sym("qhi", nu)
    x["P"] = {name: x["par"][i] for i, name in enumerate(PARAMS)}
    return x


def _frames(x: dict, supports: list[list[int]], nv: int) -> dict:
    """The four frames' Jacobians (6, nv) with structural zeros outside their supporting joints, their
    drifts, the soles' rotations, and the contact state and normal-force limit of each foot."""
    Jt, drift, Rflat, cmd = x["J"], x["drift"], x["foot_R"], x["cmd"]

    def jac(k):
        J = ca.SX(6, nv)
        cols = supports[k]
        J[:, cols] = Jt[cols, 6 * k:6 * k + 6].T
        return J

    return {"J": [jac(k) for k in range(4)], "drift": [drift[6 * k:6 * k + 6] for k in range(4)],
            "R": [ca.reshape(Rflat[9 * i:9 * i + 9], 3, 3).T for i in range(2)],  # row-major input
            "stance": [cmd[CMD_STANCE], cmd[CMD_STANCE + 1]], "limit": [cmd[CMD_LIMIT], cmd[CMD_LIMIT + 1]]}


def _objective(x: dict, frames: dict, corners: np.ndarray, nv: int):
    """(H (lower triangle mirrored), g, the corner offsets R c_k of each foot) of the QP's cost."""
    SX, P, cmd, v = ca.SX, x["P"], x["cmd"], x["v"]
    nf = 2 * N_CORNERS * 3
    Js, drifts, Rs, stance = frames["J"], frames["drift"], frames["R"], frames["stance"]
    # constant part: regularization, linear momentum (J = [I I ... I]), posture (J = [0 I 0])
    reg = ca.vertcat(ca.repmat(P["w_acceleration"], nv, 1), ca.repmat(P["w_force"], nf, 1))
    H = SX(ca.diag(reg))
    lm_block = ca.repmat(SX.eye(3), N_CORNERS * 2, N_CORNERS * 2)
    H[nv:, nv:] = H[nv:, nv:] + P["w_linear_momentum"] * lm_block
    H[6:nv, 6:nv] = H[6:nv, 6:nv] + P["w_posture"] * SX.eye(nv - 6)
    gravity = ca.vertcat(0, 0, P["weight"])
    lm_r = cmd[CMD_LMOM:CMD_LMOM + 3] + gravity
    g_force = -P["w_linear_momentum"] * ca.repmat(lm_r, 2 * N_CORNERS, 1)
    posture_acc = P["kp_posture"] * (x["qref"] - x["qj"]) - P["kd_posture"] * v[6:]
    g_acc = ca.vertcat(SX.zeros(6), -P["w_posture"] * posture_acc)
    # frame tasks, stacked as in the numpy build: pelvis, torso (orientation), swing feet (full pose)
    rows_J, rows_r = [], []
    for k, name, err_at in ((PELVIS, "pelvis", CMD_ERR_PELVIS), (TORSO, "torso", CMD_ERR_TORSO)):
        Jw = Js[k][3:6, :]
        va = cmd[CMD_FRAME_VA + 6 * (k - PELVIS):CMD_FRAME_VA + 6 * (k - PELVIS) + 6]
        a_des = va[3:6] + P[f"kp_{name}"] * cmd[err_at:err_at + 3] + P[f"kd_{name}"] * (va[0:3] - ca.mtimes(Jw, v))
        w = ca.sqrt(P[f"w_{name}"])
        rows_J.append(w * Jw)
        rows_r.append(w * (a_des - drifts[k][3:6]))
    for i, side in enumerate(("left", "right")):
        base = CMD_FOOT + 18 * i
        err, vel, acc = cmd[base:base + 6], cmd[base + 6:base + 12], cmd[base + 12:base + 18]
        a_des = acc + P[f"kp_swing_{side}"] * err + P[f"kd_swing_{side}"] * (vel - ca.mtimes(Js[i], v))
        w = ca.sqrt((1 - stance[i]) * P[f"w_swing_{side}"])
        rows_J.append(w * Js[i])
        rows_r.append(w * (a_des - drifts[i]))
    Jtask, rtask = ca.vertcat(*rows_J), ca.vertcat(*rows_r)
    JtJ = ca.mtimes(Jtask.T, Jtask)
    H[:nv, :nv] = H[:nv, :nv] + JtJ
    g_acc = g_acc - ca.mtimes(Jtask.T, rtask)
    # corner offsets R c_k and the angular momentum task on the forces
    offsets = [[ca.mtimes(Rs[i], ca.DM(corners[k])) for k in range(N_CORNERS)] for i in range(2)]
    pf, com = x["foot_p"], x["com"]
    lever_blocks = [_skew(pf[3 * i:3 * i + 3] - com + offsets[i][k]) for i in range(2) for k in range(N_CORNERS)]
    Jam = ca.horzcat(*lever_blocks)  # (3, nf)
    ram = -P["k_angular_momentum"] * x["hg"][3:6]
    H[nv:, nv:] = H[nv:, nv:] + P["w_angular_momentum"] * ca.mtimes(Jam.T, Jam)
    g_force = g_force - P["w_angular_momentum"] * ca.mtimes(Jam.T, ram)
    H = ca.tril(H)
    H = H + ca.tril(H, False).T  # symmetric by construction: each pair evaluated once
    return H, ca.vertcat(g_acc, g_force), offsets


def _constraints(x: dict, frames: dict, offsets, nv: int, nu: int):
    """(A, lba, uba, b): the floating base's dynamics, the feet in contact, friction pyramids and
    normal-force bounds, joint ranges (:class:`~tvdcm_ocp.control.wbc.constraints.JointRanges`),
    torque limits on the eliminated torques tau = [M_a, -JcT_a] x + b (last: the product reads them)."""
    SX, P, M, h, v = ca.SX, x["P"], x["Ms"], x["h"], x["v"]
    Js, drifts, Rs, stance, limit = frames["J"], frames["drift"], frames["R"], frames["stance"], frames["limit"]
    nf = 2 * N_CORNERS * 3
    # J_c^T: corner k of foot i -> J_lin^T + J_ang^T skew(r_k)
    JcT_blocks = []
    for i in range(2):
        for k in range(N_CORNERS):
            JcT_blocks.append(ca.mtimes(Js[i][3:6, :].T, _skew(offsets[i][k])) + Js[i][0:3, :].T)
    JcT = ca.horzcat(*JcT_blocks)  # (nv, nf)
    inf = ca.inf
    A_dyn = ca.horzcat(M[:6, :], -JcT[:6, :])  # floating base
    lo_dyn = -h[:6]
    A_con = ca.horzcat(ca.vertcat(Js[0], Js[1]), SX(12, nf))  # feet in contact
    lo_con, hi_con = [], []
    for i in range(2):
        target = -drifts[i] - P["contact_kd"] * ca.mtimes(Js[i], v)
        lo_con.append(ca.if_else(stance[i], target, -inf * ca.DM.ones(6)))
        hi_con.append(ca.if_else(stance[i], target, inf * ca.DM.ones(6)))
    A_fr, lo_fr, hi_fr = _friction(P, Rs, stance, limit, nf)
    A_fr = ca.horzcat(SX(A_fr.shape[0], nv), A_fr)
    A_tau = ca.horzcat(M[6:, :], -JcT[6:, :])  # torque limits on the eliminated torques
    b = h[6:] + x["damping"] * v[6:]
    A_lim = ca.horzcat(SX(nu, 6), SX.eye(nu), SX(nu, nf))  # joint ranges on a[6:]
    T, k = P["limit_horizon"], 2 / (P["limit_horizon"] * P["limit_horizon"])
    lo_lim = ca.fmin(k * (x["qlo"] - x["qj"] - v[6:] * T), P["max_deceleration"])
    hi_lim = ca.fmax(k * (x["qhi"] - x["qj"] - v[6:] * T), -P["max_deceleration"])
    A = ca.vertcat(A_dyn, A_con, A_fr, A_lim, A_tau)
    lba = ca.vertcat(lo_dyn, *lo_con, *lo_fr, lo_lim, -x["effort"] - b)
    uba = ca.vertcat(lo_dyn, *hi_con, *hi_fr, hi_lim, x["effort"] - b)
    assert A.shape == (6 + 12 + 10 * N_CORNERS + 2 + nu + nu, nv + nf)
    return A, lba, uba, b


def _friction(P: dict, Rs, stance, limit, nf: int):
    """Friction pyramids, normal force bounds and each foot's total normal force: (rows on the
    forces, lower, upper bounds)."""
    inf = ca.inf
    m = P["mu"] / np.sqrt(2.0)
    per = 5 * N_CORNERS
    A_fr = ca.SX(2 * per + 2, nf)
    lo_fr, hi_fr = [], []
    for i in range(2):
        local = ca.vertcat(ca.horzcat(1, 0, -m), ca.horzcat(-1, 0, -m), ca.horzcat(0, 1, -m),
                           ca.horzcat(0, -1, -m), ca.horzcat(0, 0, 1))
        block = ca.mtimes(local, Rs[i].T)  # (5, 3) on the world-frame corner force
        for k in range(N_CORNERS):
            r0, c0 = per * i + 5 * k, 12 * i + 3 * k
            A_fr[r0:r0 + 5, c0:c0 + 3] = block
            A_fr[2 * per + i, c0:c0 + 3] = block[4, :]
        floor = ca.if_else(stance[i], ca.fmin(P["min_normal_force"], limit[i] / N_CORNERS), 0)
        ceiling = ca.if_else(stance[i], P["max_normal_force"], 0)
        lo_fr.append(ca.repmat(ca.vertcat(-inf, -inf, -inf, -inf, floor), N_CORNERS, 1))
        hi_fr.append(ca.repmat(ca.vertcat(0, 0, 0, 0, ceiling), N_CORNERS, 1))
    lo_fr.append(-inf * ca.DM.ones(2))
    hi_fr.append(ca.vertcat(limit[0], limit[1]))
    return A_fr, lo_fr, hi_fr


def elimination_order(nv: int, nx: int) -> list[int]:
    """Order of the decision variables for the Cholesky factor of H: the joints first, the floating
    base after them (H couples the base with every task's joints: eliminated last, it makes no
    fill-in), then the forces (H has no acceleration-force terms)."""
    return list(range(6, nv)) + list(range(6)) + list(range(nv, nx))


def _entries(X: ca.SX) -> dict:
    rows, cols = X.sparsity().get_triplet()
    return {(r, c): X.nz[k] for k, (r, c) in enumerate(zip(rows, cols))}


def ldp_factor(H: ca.SX, order: list[int]) -> tuple[ca.SX, ca.SX]:
    """(L, L^{-1}) with H[order, order] = L L^T, lower triangular, as sparse SX: only structural
    nonzeros are computed (the order decides the fill-in)."""
    n = len(order)
    pos = {var: k for k, var in enumerate(order)}
    Hp = {(pos[r], pos[c]): e for (r, c), e in _entries(H).items()}
    L: dict = {}
    col_rows: list[list[int]] = [[] for _ in range(n)]  # rows i > j with L[i, j] != 0, per column j
    row_cols: list[list[int]] = [[] for _ in range(n)]  # columns p < i with L[i, p] != 0, per row i
    for j in range(n):
        d = Hp[(j, j)]
        for p in row_cols[j]:
            d = d - L[(j, p)] * L[(j, p)]
        L[(j, j)] = ca.sqrt(d)
        # rows below j reached through H or through fill-in from earlier columns
        reach = {i for (i, c) in Hp if c == j and i > j}
        for p in row_cols[j]:
            reach.update(i for i in col_rows[p] if i > j)
        for i in sorted(reach):
            t = Hp.get((i, j), 0)
            for p in row_cols[j]:
                if (i, p) in L:
                    t = t - L[(i, p)] * L[(j, p)]
            L[(i, j)] = t / L[(j, j)]
            col_rows[j].append(i)
            row_cols[i].append(j)

    def forward(b: dict) -> dict:  # solve L y = b for a sparse b {index: SX}
        y = {}
        for i in range(n):
            t = b.get(i)
            for p in row_cols[i]:
                if p in y:
                    t = -L[(i, p)] * y[p] if t is None else t - L[(i, p)] * y[p]
            if t is not None:
                y[i] = t / L[(i, i)]
        return y

    Lkeys = sorted(L, key=lambda rc: (rc[1], rc[0]))
    Lsp = ca.Sparsity.triplet(n, n, [r for r, _ in Lkeys], [c for _, c in Lkeys])
    Lm = ca.SX(Lsp, ca.vertcat(*[L[k] for k in Lkeys]))
    # L^{-1} column by column (the same pattern as L for this order), then v = L^{-1} g_o and
    # M = A_o L^{-T} as sparse products: fewer operations than a solve per row of A
    inv = {}
    for j in range(n):
        for i, e in forward({j: ca.SX(1)}).items():
            inv[(i, j)] = e
    ikeys = sorted(inv, key=lambda rc: (rc[1], rc[0]))
    Linv = ca.SX(ca.Sparsity.triplet(n, n, [r for r, _ in ikeys], [c for _, c in ikeys]),
                 ca.vertcat(*[inv[k] for k in ikeys]))
    return Lm, Linv


def ldp_transform(H: ca.SX, g: ca.SX, A: ca.SX, order: list[int]):
    """The QP min 1/2 x^T H x + g^T x, lba <= A x <= uba as a least-distance problem in u = L^T x_o
    (x_o = x[order], H[order, order] = L L^T): min 1/2 u^T u + v^T u, lba <= M u <= uba with
    v = L^{-1} g_o and M = A[:, order] L^{-T}. Returns (L, v, M) as sparse SX. (As sparse MX
    products the code is half the size but runs at half the speed.)"""
    Lm, Linv = ldp_factor(H, order)
    n = len(order)
    perm = ca.Sparsity.triplet(n, n, list(range(n)), list(order))  # P with P x = x[order]
    P = ca.SX(perm, ca.SX.ones(n))
    v = ca.densify(ca.mtimes(Linv, ca.mtimes(P, g)))
    M = ca.mtimes(ca.mtimes(A, P.T), Linv.T)
    return Lm, v, M


def recover_function(L_pattern: ca.Sparsity, order: list[int]) -> ca.Function:
    """(L, u) -> x: the solution of the QP from the least-distance solution u (x[order] = L^{-T} u)."""
    Lnz = ca.SX.sym("L", L_pattern.nnz())
    u = ca.SX.sym("u", L_pattern.size1())
    L = ca.SX(L_pattern, Lnz)
    n = L_pattern.size1()
    e = _entries(L)
    below: list[list[int]] = [[] for _ in range(n)]  # rows i > p of column p
    for (i, p) in e:
        if i > p:
            below[p].append(i)
    xo = [None] * n
    for i in reversed(range(n)):  # back substitution L^T x_o = u
        t = u[i]
        for k in below[i]:
            t = t - e[(k, i)] * xo[k]
        xo[i] = t / e[(i, i)]
    x = [None] * n
    for k, var in enumerate(order):
        x[var] = xo[k]
    return ca.Function("wbc_recover", [Lnz, u], [ca.vertcat(*x)], ["L", "u"], ["x"])


def product_function(pattern: ca.Sparsity, n_torques: int = 0, L_pattern: ca.Sparsity | None = None,
                     order: list[int] | None = None) -> ca.Function:
    """(a, x, lba, uba) -> (r, violation, r_max): the rows r = A x of a matrix given by its nonzeros a
    in the pattern, the largest bound violation max(0, lba - r, r - uba) and max(1, |r|).

    n_torques > 0 adds the input b and the output tau = r[-n_torques:] + b (the eliminated torques);
    with L_pattern (the least-distance form) also the input L and the output x_qp, the solution of
    the QP (:func:`recover_function`)."""
    a = ca.SX.sym("a", pattern.nnz())
    x = ca.SX.sym("x", pattern.size2())
    lba, uba = ca.SX.sym("lba", pattern.size1()), ca.SX.sym("uba", pattern.size1())
    r = ca.mtimes(ca.SX(pattern, a), x)
    viol, rmax = ca.SX(0), ca.SX(1)
    for i in range(pattern.size1()):
        viol = ca.fmax(viol, ca.fmax(lba[i] - r[i], r[i] - uba[i]))
        rmax = ca.fmax(rmax, ca.fabs(r[i]))
    args, results = [a, x, lba, uba], [r, viol, rmax]
    names_in, names_out = ["a", "x", "lba", "uba"], ["r", "violation", "r_max"]
    if n_torques:
        b = ca.SX.sym("b", n_torques)
        args.append(b)
        results.append(r[pattern.size1() - n_torques:] + b)
        names_in.append("b")
        names_out.append("tau")
    if L_pattern is not None:
        Lnz = ca.SX.sym("L", L_pattern.nnz())
        args.append(Lnz)
        results.append(recover_function(L_pattern, order)(Lnz, x))
        names_in.append("L")
        names_out.append("x_qp")
    return ca.Function("wbc_rows", args, results, names_in, names_out)


def checksum(*parts: ca.SX) -> ca.SX:
    """The sum of every nonzero of the parts, added pairwise: finite exactly when all of them are
    (an infinite or NaN entry makes it inf or NaN; finite entries could only overflow near 1e308)."""
    terms = [part.nz[k] for part in parts for k in range(part.nnz())]
    while len(terms) > 1:
        pairs = [terms[i] + terms[i + 1] for i in range(0, len(terms) - 1, 2)]
        terms = pairs + ([terms[-1]] if len(terms) % 2 else [])
    return terms[0] if terms else ca.SX(0)


class BufferCall:
    """A CasADi Function called through its zero-copy buffer: arguments and results are numpy
    arrays bound once (their memory is read and written in place by :meth:`__call__`)."""

    def __init__(self, function: ca.Function, args: dict, results: dict):
        self.function = function
        self._buffer, self._trigger = function.buffer()
        self._keep = []  # the bound arrays must outlive the buffer
        for i, name in enumerate(function.name_in()):
            self._bind(args[name], function.nnz_in(i), name, self._buffer.set_arg, i)
        for i, name in enumerate(function.name_out()):
            self._bind(results[name], function.nnz_out(i), name, self._buffer.set_res, i)

    def _bind(self, array: np.ndarray, nnz: int, name: str, setter, i: int) -> None:
        if array.dtype != np.float64 or array.size != nnz or not (array.flags.c_contiguous or array.flags.f_contiguous):
            raise ValueError(f"buffer {name!r}: need {nnz} contiguous float64, got {array.shape} {array.dtype}")
        self._keep.append(array)
        setter(i, memoryview(array.reshape(-1, order="A")))

    def __call__(self) -> None:
        self._trigger()
