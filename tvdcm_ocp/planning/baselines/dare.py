"""The discrete algebraic Riccati equation by the structured doubling algorithm.

    P = A' P A - A' P B (R + B' P B)^{-1} B' P A + Q

Doubling (Chu, Fan, Lin 2005, "A structure-preserving doubling algorithm for discrete-time algebraic
Riccati equations"): with A_0 = A, G_0 = B R^{-1} B', H_0 = Q and W_k = I + G_k H_k,

    A_{k+1} = A_k W_k^{-1} A_k,  G_{k+1} = G_k + A_k W_k^{-1} G_k A_k',  H_{k+1} = H_k + A_k' H_k W_k^{-1} A_k,

H_k converges quadratically to the stabilising P when (A, B) is stabilisable and (A, Q^{1/2})
detectable. A few 4 x 4 solves: no Schur decomposition, so scipy's (QZ-based) solver is an
independent check of it in the tests.
"""

from __future__ import annotations

import numpy as np

from tvdcm_ocp.errors import SolverError

MAX_DOUBLINGS = 100  # quadratic convergence: 2^100 Riccati steps
RELATIVE_TOLERANCE = 1e-15


def solve_dare(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The stabilising solution P (n, n) of the DARE for A (n, n), B (n, m), Q (n, n) >= 0, R (m, m) > 0."""
    a, b, q, r = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (a, b, q, r))
    n = a.shape[0]
    ak, gk, hk = a.copy(), b @ np.linalg.solve(r, b.T), q.copy()
    eye = np.eye(n)
    for _ in range(MAX_DOUBLINGS):
        w = eye + gk @ hk
        w_a = np.linalg.solve(w, ak)  # W^{-1} A_k
        w_g = np.linalg.solve(w, gk)  # W^{-1} G_k
        h_next = hk + ak.T @ hk @ w_a
        gk = gk + ak @ w_g @ ak.T
        ak = ak @ w_a
        if not np.all(np.isfinite(h_next)):
            break
        change = np.max(np.abs(h_next - hk))
        hk = 0.5 * (h_next + h_next.T)
        if change <= RELATIVE_TOLERANCE * max(1.0, np.max(np.abs(hk))):
            return hk
    raise SolverError("doubling", "the DARE did not converge: (A, B) not stabilisable or (A, Q) not detectable")
