"""The step adjustment's QP, posed once in CasADi: its data (:func:`step_qp_function`) and the search
over every step-time candidate of one surface with DAQP mapped inside (:func:`step_search_function`).
The cost and rows are described in :mod:`.step_adjustment`."""

from __future__ import annotations

import casadi as ca

N_ROWS = 20  # reach of foot 1 (2) and 2 (2), 4 sole corners x 2 axes on a surface, per foot (16)


def step_qp_function() -> ca.Function:
    """The adjustment QP's data as a CasADi Function of the walk's numbers.

    Inputs: b (2,) sensitivities of the touch-down DCM to feet 1 and 2 [-]; e (2,) offset to absorb
    [m]; w (3,) = (dcm, step, next_step) weights; prior (4,) offsets already applied to feet 1, 2
    [m]; stance, foot1, foot2 (3,) = (x, y, yaw) of the stance foot and the current footholds;
    side: +1 when foot 1 is the left foot; reach (4,) = (max_forward, max_backward, min_width,
    max_width); box1, box2 (5,) = (cx, cy, yaw, half_length, half_width) of each foothold's surface
    (shrunk); sole (3,) = (heel, toe, width).
    Outputs: H (4, 4), g (4,), A (N_ROWS, 4), lba, uba (N_ROWS,), c0 (1,) the cost's constant.
    Rows: [reach 1 forward, outward], [reach 2 forward, outward], then 8 surface rows per foot.
    """
    x = ca.SX.sym("x", 4)
    b, e, w, prior = ca.SX.sym("b", 2), ca.SX.sym("e", 2), ca.SX.sym("w", 3), ca.SX.sym("prior", 4)
    stance, f1, f2 = ca.SX.sym("stance", 3), ca.SX.sym("foot1", 3), ca.SX.sym("foot2", 3)
    side, reach = ca.SX.sym("side"), ca.SX.sym("reach", 4)
    box1, box2, sole = ca.SX.sym("box1", 5), ca.SX.sym("box2", 5), ca.SX.sym("sole", 3)

    def rot_t(yaw, v):  # R(yaw)^T v
        return ca.vertcat(ca.cos(yaw) * v[0] + ca.sin(yaw) * v[1], -ca.sin(yaw) * v[0] + ca.cos(yaw) * v[1])

    def rot(yaw, v):
        return ca.vertcat(ca.cos(yaw) * v[0] - ca.sin(yaw) * v[1], ca.sin(yaw) * v[0] + ca.cos(yaw) * v[1])

    p1, p2 = f1[:2] + x[:2], f2[:2] + x[2:]
    capture = b[0] * x[:2] + b[1] * x[2:] - e
    cost = (w[0] * ca.sumsqr(capture) + w[1] * ca.sumsqr(prior[:2] + x[:2])
            + w[2] * ca.sumsqr(prior[2:] + x[2:]))
    u1, u2 = rot_t(stance[2], p1 - stance[:2]), rot_t(f1[2], p2 - p1)
    rows, low, high = [u1[0], side * u1[1], u2[0], -side * u2[1]], [], []
    for _ in range(2):
        low += [-reach[1], reach[2]]
        high += [reach[0], reach[3]]
    for p, yaw, box in ((p1, f1[2], box1), (p2, f2[2], box2)):
        for fwd, lat in ((-sole[0], -sole[2] / 2), (sole[1], -sole[2] / 2), (sole[1], sole[2] / 2),
                         (-sole[0], sole[2] / 2)):
            q = rot_t(box[2], p + rot(yaw, ca.vertcat(fwd, lat)) - box[:2])
            rows += [q[0], q[1]]
            low += [-box[3], -box[4]]
            high += [box[3], box[4]]
    r = ca.vertcat(*rows)
    zero = ca.DM.zeros(4)
    r0 = ca.substitute(r, x, zero)
    hess, grad = ca.hessian(cost, x)
    return ca.Function(
        "step_adjustment_qp", [b, e, w, prior, stance, f1, f2, side, reach, box1, box2, sole],
        [hess, ca.substitute(grad, x, zero), ca.jacobian(r, x), ca.vertcat(*low) - r0, ca.vertcat(*high) - r0,
         ca.substitute(cost, x, zero)],
        ["b", "e", "w", "prior", "stance", "foot1", "foot2", "side", "reach", "box1", "box2", "sole"],
        ["H", "g", "A", "lba", "uba", "c0"])


def step_search_function(k: int) -> ca.Function:
    """Every step-time candidate of one surface in one call: the QP of :func:`step_qp_function`
    for k offsets E (2, k), each solved by DAQP (the conic mapped over the candidates), with its
    cost and row violation, so that an adjusting tick pays one compiled call, not k solver calls.

    Inputs: those of :func:`step_qp_function` without ``e``, then E (2, k) [m], time_cost (1, k),
    rows_on (N_ROWS,) 1 where a row applies (else unbounded), second: 1 when foot 2 moves (else
    fixed). Outputs: X (4, k) [m], cost (1, k) (the full objective, constants included) and
    violation (1, k) = max(0, lba - A x, A x - uba) [m]: a solver failure shows there (or as a
    non-finite X), which the caller checks.
    """
    qp = step_qp_function()
    names = [n for n in qp.name_in() if n != "e"]
    sym = {n: ca.MX.sym(n, qp.sparsity_in(n).shape) for n in names}
    E, time_cost = ca.MX.sym("E", 2, k), ca.MX.sym("time_cost", 1, k)
    rows_on, second = ca.MX.sym("rows_on", N_ROWS), ca.MX.sym("second")
    out = qp(**sym, e=ca.DM.zeros(2))
    H, g0, A, c0 = out["H"], out["g"], out["A"], out["c0"]
    v, on = ca.SX.sym("v", N_ROWS), ca.SX.sym("on", N_ROWS)
    unbounded = ca.Function("unbounded", [v, on], [ca.vertcat(*[ca.if_else(on[i], v[i], ca.inf) for i in range(N_ROWS)])])
    lba, uba = -unbounded(-out["lba"], rows_on), unbounded(out["uba"], rows_on)
    b, w = sym["b"], sym["w"]
    G = ca.repmat(g0, 1, k) - 2.0 * w[0] * ca.vertcat(b[0] * E, b[1] * E)  # (4, k)
    fixed2 = ca.if_else(second, -ca.inf, 0.0)
    lbx = ca.vertcat(-ca.inf, -ca.inf, fixed2, fixed2)
    solver = ca.conic("step_adjustment", "daqp", {"h": ca.Sparsity.dense(4, 4), "a": ca.Sparsity.dense(N_ROWS, 4)},
                      {"error_on_fail": False})
    X = solver.map(k)(h=ca.repmat(H, 1, k), g=G, a=ca.repmat(A, 1, k), lba=ca.repmat(lba, 1, k),
                      uba=ca.repmat(uba, 1, k), lbx=ca.repmat(lbx, 1, k), ubx=ca.repmat(-lbx, 1, k))["x"]
    R = A @ X
    violation = ca.horzcat(*[ca.mmax(ca.vertcat(0.0, lba - R[:, j], R[:, j] - uba)) for j in range(k)])
    cost = (0.5 * ca.sum1(X * (H @ X)) + ca.sum1(G * X) + c0 + w[0] * ca.sum1(E * E) + time_cost)
    return ca.Function("step_adjustment_search", [*sym.values(), E, time_cost, rows_on, second], [X, cost, violation],
                       [*names, "E", "time_cost", "rows_on", "second"], ["X", "cost", "violation"])
