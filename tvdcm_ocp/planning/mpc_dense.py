"""Solve the condensed MPC (eq. 19) by dense Cholesky, as the paper does (Sec. IV-C)."""

from __future__ import annotations

import numpy as np

from tvdcm_ocp.errors import SolverError
from tvdcm_ocp.planning.mpc_problem import (
    CondensedMpc,
    MpcParams,
    MpcSolution,
    MpcWindow,
    condense,
    solution_from_inputs,
)


def solve_condensed(qp: CondensedMpc) -> np.ndarray:
    """Inputs v_u (N, 3) solving A_u v_u = b_u for each axis; O(N^3)."""
    from scipy.linalg import cho_factor, cho_solve  # the dense solver only: the default Riccati needs no scipy

    try:
        factor = cho_factor(qp.hessian, lower=True, check_finite=True)
    except np.linalg.LinAlgError as exc:  # R > 0 makes this unreachable unless weights overflow
        raise SolverError("cholesky", f"Hessian not positive definite ({exc})", qp) from exc
    return cho_solve(factor, -qp.gradient)


def solve_dense(window: MpcWindow, params: MpcParams) -> MpcSolution:
    """Condense eq. 19 and solve it by Cholesky; the returned trajectories are a rollout of eq. 18."""
    u = solve_condensed(condense(window, params))
    return solution_from_inputs(window, params, u, "dense_cholesky")
