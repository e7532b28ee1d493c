"""Hard constraints of the whole-body QP; each returns a :class:`Constraint` over x = [a; f].

Row counts never change between ticks (a foot leaving contact relaxes its rows instead of
removing them), so the QP keeps one sparsity pattern and can be warm-started.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.control.wbc.problem import N_CORNERS, Constraint, RobotTerms

_INF = np.inf


@dataclass
class FloatingBaseDynamics:
    """The six unactuated rows of M a + h = S^T tau + J_c^T f (no torque acts on the base)."""

    def constraint(self, terms: RobotTerms, JcT: np.ndarray) -> Constraint:
        G = np.hstack([terms.M[:6], -JcT[:6]])
        return Constraint(G, -terms.h[:6], -terms.h[:6])


@dataclass
class StanceFeetFixed:
    """J_foot a + drift = -kd * v_foot for each foot in contact (6 rows per foot, relaxed in swing).

    kd: velocity damping [1/s] that removes drift of a numerically integrated contact.
    """

    kd: float = 0.0

    def constraint(self, terms: RobotTerms, stance: tuple[bool, bool]) -> Constraint:
        nv, nx = terms.nv, terms.nv + terms.nf
        G = np.zeros((12, nx))
        lo = np.full(12, -_INF)
        hi = np.full(12, _INF)
        for i in range(2):
            rows = slice(6 * i, 6 * i + 6)
            G[rows, :nv] = terms.foot_jacobian[i]
            if stance[i]:
                target = -terms.foot_drift[i] - self.kd * (terms.foot_jacobian[i] @ terms.v)
                lo[rows] = target
                hi[rows] = target
        return Constraint(G, lo, hi)


@dataclass
class FrictionPyramids:
    """Inner linearized friction cone per corner in the sole frame, and normal force bounds.

    |f_t| <= mu/sqrt(2) f_n along both sole axes (4 rows), f_min <= f_n <= f_max (1 row);
    a swing foot gets f_n in [0, 0], hence zero force. Two more rows bound each foot's total
    normal force by ``foot_limit`` (smooth unloading before lift-off and loading after touch-down).
    mu: Coulomb friction coefficient of the terrain [-]; forces in [N].
    """

    mu: float
    min_normal_force: float = 0.0
    max_normal_force: float = 2000.0

    def __post_init__(self):
        self._set_mu()

    def _set_mu(self) -> None:
        self._mu = self.mu
        m = self.mu / np.sqrt(2.0)
        self._local = np.array([[1, 0, -m], [-1, 0, -m], [0, 1, -m], [0, -1, -m], [0, 0, 1.0]])
        self._diag = np.zeros((N_CORNERS, 5, N_CORNERS, 3))
        self._corner = np.arange(N_CORNERS)

    def constraint(self, terms: RobotTerms, stance: tuple[bool, bool],
                   foot_limit: tuple[float, float] = (np.inf, np.inf)) -> Constraint:
        """foot_limit: upper bound on each foot's total normal force [N] (inf: none)."""
        nv = terms.nv
        rows = 5 * N_CORNERS * 2 + 2
        G = np.zeros((rows, nv + terms.nf))
        lo = np.full(rows, -_INF)
        hi = np.zeros(rows)
        if self._mu != self.mu:
            self._set_mu()
        per = 5 * N_CORNERS
        for i in range(2):
            # rows act on the sole-frame force R^T f: [f_x - m f_z, -f_x - m f_z, f_y - m f_z, -f_y - m f_z, f_z]
            block = self._local @ terms.foot_pose[i].rotation.T  # (5, 3)
            # the same (5, 3) block on the diagonal of a (4 x 5, 4 x 3) block matrix, one per corner
            self._diag[self._corner, :, self._corner, :] = block
            col = nv + 3 * N_CORNERS * i
            G[per * i:per * (i + 1), col:col + 3 * N_CORNERS] = self._diag.reshape(per, 3 * N_CORNERS)
            normal_rows = slice(per * i + 4, per * (i + 1), 5)
            limit = float(foot_limit[i])
            # the per-corner floor must not contradict a foot limit close to zero
            lo[normal_rows] = min(self.min_normal_force, limit / N_CORNERS) if stance[i] else 0.0
            hi[normal_rows] = self.max_normal_force if stance[i] else 0.0
            G[2 * per + i, col:col + 3 * N_CORNERS] = np.tile(block[4], N_CORNERS)
            hi[2 * per + i] = limit
        return Constraint(G, lo, hi)

    @staticmethod
    def rows() -> int:
        return 5 * N_CORNERS * 2 + 2


@dataclass
class TorqueLimits:
    """|tau| <= tau_max with tau = M_a a + h_a + D qd - (J_c^T f)_a (eliminated torques).

    limit: (nu,) [N m]; damping: (nu,) [N m s/rad], compensated because MuJoCo applies it.
    """

    limit: np.ndarray
    damping: np.ndarray

    def torque_map(self, terms: RobotTerms, JcT: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(G, b) with tau = G x + b."""
        return np.hstack([terms.M[6:], -JcT[6:]]), terms.h[6:] + self.damping * terms.v[6:]

    def constraint(self, terms: RobotTerms, JcT: np.ndarray, torque_map=None) -> Constraint:
        G, b = self.torque_map(terms, JcT) if torque_map is None else torque_map
        return Constraint(G, -self.limit - b, self.limit - b)
