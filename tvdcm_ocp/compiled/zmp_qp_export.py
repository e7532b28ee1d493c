"""The ZMP-constrained MPC window (:mod:`tvdcm_ocp.planning.zmp_qp`) as one fixed-structure CasADi
Function that CasADi code-generates: ``tvdcm export-c --zmp-qp daqp``.

Layer 3.5. :func:`zmp_qp_function` builds, for a window of N steps and M polygon rows per sample,
the slacked condensed QP of :func:`tvdcm_ocp.planning.zmp_qp.build_zmp_qp` from the window's
numbers and solves it with CasADi's DAQP plugin:

1. eq. 18-19 condensed per axis (x, y, z share H = q Phi'Phi + S_N'F S_N + r I);
2. H = L L' by a Cholesky factorisation unrolled into N MX steps on shrinking blocks, then
   L^{-1} [Phi', g] by forward substitution (likewise): the QP is posed in the whitened inputs
   v = L' u as the Python path poses it, so its Hessian is diagonal (identity, w2 on the slacks) and
   DAQP skips its own dense Cholesky and the product A R^{-1} (measured: the unwhitened QP, whose
   H DAQP factors itself, took 47-80 ms at N = 100 against 1-3 ms whitened);
3. DAQP on the hard QP in [v_x, v_y] (2N variables, all N M rows G_k (y_k - d_k) <= h_k), accepted
   when every row holds and w1 - sum_i lambda_ki >= 0 on every sample (the exact-penalty test of
   :func:`~tvdcm_ocp.planning.zmp_qp.solve_by_row_generation`: then (v, s = 0) is the slacked
   optimum); otherwise, in a switch whose other branch is not evaluated, DAQP on the slacked QP in
   [v_x, v_y, s] (3N variables). Solving the slacked QP directly costs DAQP one iteration per
   sample (the slacks' unconstrained optimum s = -w1/w2 violates every s >= 0: 12-24 ms at
   N = 100, measured, against 5-24 ms with the hard QP first);
4. u = L^{-T} v by back substitution, z unconstrained (u_z = -L^{-T} L^{-1} g_z), the window
   rolled out by eq. 18 (closed form), the ZMP by eq. 14.

The structure is fixed (padded rows 0 p <= 1 are always inactive), so the C has no allocation of
its own; DAQP itself allocates and frees its workspace inside every call (CasADi 3.8's plugin
does), and CasADi keeps the plugin's memory objects in a static pool. The generated file includes
``<daqp/api.h>`` and links libdaqp, which :func:`write_zmp_qp` copies from the casadi wheel into
the export folder (static archive and headers), so the library still needs no Python and no CasADi.

qrqp, CasADi's self-contained active-set QP solver, was measured and is not offered: on the same
condensed QP it took 21 s per N = 100 window (dense sparse-QR of a 700-row KKT system per
iteration), and on the banded stage-wise QP 60-150 ms with one of three pushed windows not
converged after 5000 iterations (results/bench/export_zmp_qp.json, ``qrqp``).

Layouts: every array is row-major in C, e.g. ``vrp`` is (N+1, 3) with vrp[3k + a]; in CasADi's
column-major terms the inputs are the transposes (``vrp`` is 3 x (N+1)).
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np

from tvdcm_ocp.errors import CodegenError, ConfigError

BACKENDS = ("daqp",)
NAME = "tvdcm_zmp_qp"
INPUTS = ("omega", "omega_dot", "dcm", "dcm_dot", "vrp", "xi0", "xi_dot0", "normals", "offsets", "moment_offset",
          "dt", "weights")
OUTPUTS = ("u0", "u", "dcm_out", "dcm_dot_out", "vrp_out", "zmp", "slack", "max_violation", "status")
ROW_TOLERANCE = 1e-9  # [m] a hard optimum violating a polygon row by more than this is not accepted
_DAQP_SETTINGS = {"iter_limit": 10000}
N_WEIGHTS = 6  # q, r, f, f_dot (MpcParams), w1, w2 (ZmpQpParams slack weights)


def weight_vector(mpc, options=None) -> np.ndarray:
    """[q, r, f, f_dot, w1, w2] of MpcParams and ZmpQpParams (default ZmpQpParams())."""
    from tvdcm_ocp.planning.zmp_qp import ZmpQpParams

    options = ZmpQpParams() if options is None else options
    return np.array([mpc.vrp_weight, mpc.input_weight, mpc.terminal_dcm_weight, mpc.terminal_dcm_velocity_weight,
                     options.slack_linear_weight, options.slack_quadratic_weight])


def _cholesky(hess: ca.MX, n: int) -> list[ca.MX]:
    """Columns of L, H = L L' (right-looking, unrolled: the k-th step updates the trailing
    (N-k-1)^2 block, N^3/3 multiply-adds in all); column k is [L_kk; L_k+1:N,k]."""
    cols, a = [], hess
    for k in range(n):
        d = ca.sqrt(a[0, 0])
        col = a[1:, 0] / d
        cols.append(ca.vertcat(d, col))
        if k < n - 1:
            a = a[1:, 1:] - ca.mtimes(col, col.T)
    return cols


def _forward(cols: list[ca.MX], b: ca.MX) -> ca.MX:
    """L^{-1} B (right-looking forward substitution on the columns of :func:`_cholesky`)."""
    n, rows = len(cols), []
    for k in range(n):
        x = b[0, :] / cols[k][0]
        rows.append(x)
        if k < n - 1:
            b = b[1:, :] - ca.mtimes(cols[k][1:], x)
    return ca.vertcat(*rows)


def _backward(cols: list[ca.MX], b: ca.MX) -> ca.MX:
    """L^{-T} B (back substitution from the last row: row k needs column k of L below the diagonal)."""
    n = len(cols)
    x = b[n - 1, :] / cols[n - 1][0]
    for k in range(n - 2, -1, -1):
        x = ca.vertcat((b[k, :] - ca.mtimes(cols[k][1:].T, x)) / cols[k][0], x)
    return x


@lru_cache(maxsize=8)
def zmp_qp_function(n: int, m: int, backend: str = "daqp", name: str = NAME) -> ca.Function:
    """The constrained window of N steps with M polygon rows per sample as one Function.

    Inputs (CasADi shapes; row-major C arrays of the transposed shape):
      omega, omega_dot (N+1,); dcm, dcm_dot, vrp (3, N+1): the reverse-time plan, samples 0..N;
      xi0, xi_dot0 (3,): the measured DCM state; normals (2, N M): G of window samples 1..N, row i
      of sample k in column k M + i (unit outward normals, zero for padding); offsets (M, N): h;
      moment_offset (2, N+1): d of eq. 14 (ZMP = VRP_xy - d, row 0 used only for the ZMP output);
      dt; weights (6,): [q, r, f, f_dot, w1, w2] (:func:`weight_vector`).
    Outputs: u0 (3,) the first input [m/s^2]; u (3, N); dcm_out, dcm_dot_out, vrp_out (3, N+1);
      zmp (2, N+1); slack (N,) [m]; max_violation: max over samples of the polygon violation of the
      ZMP [m] (0 when the hard polygon holds); status: 0 when the hard QP's optimum was accepted
      (every row holds, s = 0), 1 when the slacked QP was solved (the polygon cannot hold).
    The C function returns nonzero when DAQP reports no optimum of the slacked QP (``error_on_fail``).
    """
    if backend not in BACKENDS:
        raise ConfigError("zmp_qp", f"must be one of {', '.join(BACKENDS)}; got {backend!r}")
    n, m = int(n), int(m)
    if n < 1 or m < 1:
        raise ConfigError("zmp_qp", f"needs N >= 1 and M >= 1 rows, got N = {n}, M = {m}")
    sym = ca.MX.sym
    om, omd = sym("omega", n + 1), sym("omega_dot", n + 1)
    dcm, dcm_dot, vrp = sym("dcm", 3, n + 1), sym("dcm_dot", 3, n + 1), sym("vrp", 3, n + 1)
    xi0, xid0 = sym("xi0", 3), sym("xi_dot0", 3)
    normals, offsets, moment = sym("normals", 2, n * m), sym("offsets", m, n), sym("moment_offset", 2, n + 1)
    dt, w = sym("dt"), sym("weights", N_WEIGHTS)
    p1, p2, phi, y0, hess, grad = _condensed(n, om, omd, dcm, dcm_dot, vrp, xi0, xid0, dt, w)
    ell = _cholesky(hess, n)
    white = _forward(ell, ca.horzcat(phi.T, grad))  # L^{-1} [Phi', g]
    y_v = white[:, :n].T  # VRP per unit of v (N, N)
    g_v = white[:, n:]  # (N, 3)
    sel = ca.DM(ca.Sparsity.triplet(n * m, n, list(range(n * m)), [i // m for i in range(n * m)]), 1.0)  # row -> sample
    x, status = _window_qp(n, m, y_v, g_v, y0, sel, normals, offsets, moment, w, backend, name)
    v = ca.horzcat(x[:n], x[n:2 * n], -g_v[:, 2])  # z: the unconstrained optimum v = -L^{-1} g
    u = _backward(ell, v).T  # (3, N)
    k = np.arange(1, n + 1)
    xi = ca.repmat(xi0, 1, n) + ca.mtimes(xid0, dt * ca.DM(k).T) + dt * dt * ca.mtimes(u, p2.T)
    xid = ca.repmat(xid0, 1, n) + dt * ca.mtimes(u, p1.T)
    dcm_out = ca.horzcat(xi0, xi)
    dcm_dot_out = ca.horzcat(xid0, xid)
    c_all = (-om / (om ** 2 - omd)).T  # (1, N+1)
    vrp_out = dcm_out + ca.repmat(c_all, 3, 1) * dcm_dot_out
    zmp = vrp_out[:2, :] - moment
    gz = ca.sum1(normals * ca.mtimes(zmp[:, 1:], sel.T)).T - ca.vec(offsets)  # (N M,): G p - h per row
    max_violation = ca.fmax(ca.mmax(gz), 0)
    return ca.Function(name, [om, omd, dcm, dcm_dot, vrp, xi0, xid0, normals, offsets, moment, dt, w],
                       [u[:, 0], u, dcm_out, dcm_dot_out, vrp_out, zmp, x[2 * n:], max_violation, status],
                       list(INPUTS), list(OUTPUTS))


def _condensed(n: int, om, omd, dcm, dcm_dot, vrp, xi0, xid0, dt, w):
    """The condensed unconstrained window (eqs. 18-19): the input-to-state maps p1, p2, the VRP
    per input Phi, the VRP at zero input y0, the Hessian and the gradient (3 axes)."""
    q, r, f, fd = w[0], w[1], w[2], w[3]
    k = np.arange(1, n + 1)
    power = k[:, None] - 1 - np.arange(n)[None, :]  # power of A multiplying u_j in x_k (eq. 18)
    p2 = ca.sparsify(ca.DM(np.where(power >= 0, power + 0.5, 0.0)))  # xi_k per unit u_j, / dt^2
    p1 = ca.sparsify(ca.DM(np.where(power >= 0, 1.0, 0.0)))  # xi_dot_k per unit u_j, / dt
    c = -om[1:] / (om[1:] ** 2 - omd[1:])  # C_k = [1, c_k], k = 1..N
    phi = dt * dt * p2 + dt * (ca.repmat(c, 1, n) * p1)  # VRP_k per unit u_j (N, N), lower triangular
    y0 = ca.repmat(xi0, 1, n) + ca.mtimes(xid0, (dt * ca.DM(k).T + c.T))  # (3, N): VRP at u = 0
    a_last = dt * dt * p2[n - 1, :]  # xi_N per unit u (1, N)
    b_last = dt * ca.DM.ones(1, n)  # xi_dot_N per unit u
    hess = q * ca.mtimes(phi.T, phi) + f * ca.mtimes(a_last.T, a_last) + fd * ca.mtimes(b_last.T, b_last) \
        + r * ca.DM.eye(n)
    err_y = y0 - vrp[:, 1:]  # (3, N)
    err_xi = xi0 + n * dt * xid0 - dcm[:, n]  # (3,)
    err_xid = xid0 - dcm_dot[:, n]
    grad = q * ca.mtimes(phi.T, err_y.T) + f * ca.mtimes(a_last.T, err_xi.T) + fd * ca.mtimes(b_last.T, err_xid.T)
    return p1, p2, phi, y0, hess, grad


def _window_qp(n: int, m: int, y_v, g_v, y0, sel, normals, offsets, moment, w, backend: str, name: str):
    """The polygon rows on the whitened inputs v, the hard QP, and the slacked QP only where the
    hard optimum is not accepted. Returns x = (v_x, v_y, s) and status (0 hard, 1 slacked)."""
    w1, w2 = w[4], w[5]
    rows = n * m
    y_rows = ca.mtimes(sel, y_v)  # (N M, N)
    gx, gy = normals[0, :].T, normals[1, :].T  # (N M,)
    a_qp = ca.horzcat(ca.repmat(gx, 1, n) * y_rows, ca.repmat(gy, 1, n) * y_rows, -sel)
    free = y0[:2, :] - moment[:, 1:]  # ZMP xy at v = 0 (2, N)
    rhs = ca.vec(offsets) - (gx * ca.mtimes(sel, free[0, :].T) + gy * ca.mtimes(sel, free[1, :].T))
    pad = 1.0 - (gx * gx + gy * gy)  # 1 on padding rows (G = 0), 0 on unit normals
    # 1. the hard QP (no slacks; what the Python path solves first): padding rows get a nonzero
    #    row and no bound (DAQP normalises every row)
    a_hard = ca.horzcat(ca.repmat(gx, 1, n) * y_rows, ca.repmat(gy, 1, n) * y_rows)
    a_hard = ca.horzcat(a_hard[:, 0] + pad, a_hard[:, 1:])
    uba_hard = ca.if_else(pad > 0.5, ca.inf, rhs)
    hard = ca.conic(f"{name}_hard_{backend}", backend, {"h": ca.Sparsity.diag(2 * n), "a": a_hard.sparsity()},
                    {"error_on_fail": False, backend: dict(_DAQP_SETTINGS)})
    g_hard = ca.vertcat(g_v[:, 0], g_v[:, 1])
    sol_hard = hard(h=ca.DM.eye(2 * n), g=g_hard, a=a_hard, uba=uba_hard)
    x_hard, lam_hard = sol_hard["x"], sol_hard["lam_a"]
    excess = ca.mtimes(a_hard, x_hard) - uba_hard  # -inf on padding rows
    multiplier_sum = ca.sum1(ca.reshape(lam_hard * (1.0 - pad), m, n)).T  # sum_i lambda_ki per sample
    # exact penalty: (v, s = 0) is the slacked optimum iff the hard optimum holds every row and
    # w1 - sum_i lambda_ki >= 0 for every sample (see zmp_qp.solve_by_row_generation)
    accept = ca.logic_and(ca.mmax(excess) <= ROW_TOLERANCE, ca.mmin(w1 - multiplier_sum) >= 0)
    # 2. otherwise the slacked QP of build_zmp_qp (only this branch of the switch is evaluated)
    xs, gs, as_, rs, w2s = ca.MX.sym("x", 2 * n), ca.MX.sym("g", 3 * n), ca.MX.sym("a", a_qp.sparsity()), \
        ca.MX.sym("r", rows), ca.MX.sym("w2")
    h_qp = ca.diagcat(ca.DM.eye(2 * n), w2s * ca.MX.eye(n))
    lbx = ca.vertcat(-ca.inf * ca.DM.ones(2 * n), ca.DM.zeros(n))
    slacked = ca.conic(f"{name}_{backend}", backend, {"h": h_qp.sparsity(), "a": a_qp.sparsity()},
                       {"error_on_fail": True, backend: dict(_DAQP_SETTINGS)})
    branch_slacked = ca.Function(f"{name}_slacked", [xs, gs, as_, rs, w2s],
                                 [slacked(h=h_qp, g=gs, a=as_, uba=rs, lbx=lbx)["x"]])
    branch_hard = ca.Function(f"{name}_hard", [xs, gs, as_, rs, w2s], [ca.vertcat(xs, ca.DM.zeros(n))])
    switch = ca.Function.if_else(f"{name}_switch", branch_hard, branch_slacked)
    g_qp = ca.vertcat(g_v[:, 0], g_v[:, 1], w1 * ca.DM.ones(n))
    return switch(accept, x_hard, g_qp, a_qp, rhs, w2), 1 - accept


def daqp_files() -> tuple[Path, list[Path]]:
    """The DAQP static archive and headers shipped in the casadi wheel."""
    root = Path(ca.__file__).parent
    archive, headers = root / "libdaqpstat.a", sorted((root / "include" / "daqp").glob("*.h"))
    if not archive.is_file() or not headers:
        raise CodegenError(f"the casadi package at {root} ships no DAQP (libdaqpstat.a, include/daqp)")
    return archive, headers


_MAKE_FRAGMENT = """# tvdcm_zmp_qp.mk - the ZMP-constrained MPC window (generated by `tvdcm export-c --zmp-qp {backend}`),
# included by the Makefile: adds tvdcm_zmp_qp.o and DAQP (daqp/libdaqp.a, MIT licence) to the library.
ZMP_QP_OBJS = tvdcm_zmp_qp.o daqp_objs.stamp
tvdcm_zmp_qp.o: tvdcm_zmp_qp.c tvdcm_zmp_qp.h
\t$(CC) $(CFLAGS) -std=c99 -I. -c tvdcm_zmp_qp.c -o $@
daqp_objs.stamp: daqp/libdaqp.a
\tmkdir -p daqp_objs && cd daqp_objs && $(AR) x ../daqp/libdaqp.a && touch ../daqp_objs.stamp
ZMP_QP_ARCHIVE_OBJS = tvdcm_zmp_qp.o daqp_objs/*.o
"""

@dataclass(frozen=True)
class ZmpQpExport:
    """What :func:`write_zmp_qp` wrote: window N, rows M, backend, files, generated source size [bytes]."""

    n: int
    m: int
    backend: str
    source_bytes: int
    files: tuple[str, ...]


def write_zmp_qp(out_dir: Path, n: int, m: int, backend: str = "daqp") -> ZmpQpExport:
    """Write ``tvdcm_zmp_qp.c``/``.h`` (the Function of :func:`zmp_qp_function`, CasADi's calling
    convention), ``tvdcm_zmp_qp_config.h`` (N, M), ``daqp/`` (DAQP's headers and static archive from
    the casadi wheel) and ``tvdcm_zmp_qp.mk``, which the Makefile includes when present (the
    CMakeLists.txt does not build the ZMP QP yet)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    function = zmp_qp_function(n, m, backend)
    gen = ca.CodeGenerator(f"{NAME}.c", {"with_header": True, "casadi_real": "double"})
    gen.add(function)
    try:
        gen.generate(str(out_dir) + "/")
    except RuntimeError as exc:
        raise CodegenError(f"CasADi could not generate the ZMP QP: {exc}") from None
    source = out_dir / f"{NAME}.c"
    text = source.read_text().replace("#include <daqp/api.h>", '#include "daqp/api.h"')
    source.write_text(text)
    archive, headers = daqp_files()
    (out_dir / "daqp").mkdir(exist_ok=True)
    shutil.copyfile(archive, out_dir / "daqp" / "libdaqp.a")
    for h in headers:
        shutil.copyfile(h, out_dir / "daqp" / h.name)
    (out_dir / f"{NAME}.mk").write_text(_MAKE_FRAGMENT.format(backend=backend))
    config = out_dir / f"{NAME}_config.h"
    config.write_text("\n".join([
        f"/* {NAME}_config.h - sizes of the exported ZMP-constrained window (generated by `tvdcm export-c`). */",
        "#ifndef TVDCM_ZMP_QP_CONFIG_H", "#define TVDCM_ZMP_QP_CONFIG_H",
        f"#define TVDCM_ZMP_QP_HORIZON {int(n)}", f"#define TVDCM_ZMP_QP_ROWS {int(m)}",
        f'#define TVDCM_ZMP_QP_BACKEND "{backend}"', "#endif", ""]))
    files = (f"{NAME}.c", f"{NAME}.h", f"{NAME}_config.h", f"{NAME}.mk", "daqp/libdaqp.a",
             *(f"daqp/{h.name}" for h in headers))
    return ZmpQpExport(int(n), int(m), backend, len(text.encode()), files)
