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
        self._G = None

    def _set_mu(self) -> None:
        self._mu = self.mu
        m = self.mu / np.sqrt(2.0)
        self._local = np.array([[1, 0, -m], [-1, 0, -m], [0, 1, -m], [0, -1, -m], [0, 0, 1.0]])

    @staticmethod
    def rows() -> int:
        return 5 * N_CORNERS * 2 + 2

    def constraint(self, terms: RobotTerms, stance: tuple[bool, bool],
                   foot_limit: tuple[float, float] = (np.inf, np.inf)) -> Constraint:
        """foot_limit: upper bound on each foot's total normal force [N] (inf: none).

        The returned G is a buffer reused by the next call (copy it to keep it)."""
        nv, nf = terms.nv, terms.nf
        per = 5 * N_CORNERS
        if self._mu != self.mu:
            self._set_mu()
        if self._G is None or self._G.shape[1] != nv + nf:
            self._G = np.zeros((self.rows(), nv + nf))
        G = self._G
        # rows act on the sole-frame force R^T f: [f_x - m f_z, -f_x - m f_z, f_y - m f_z, -f_y - m f_z, f_z]
        blocks = np.stack([self._local @ terms.foot_pose[i].rotation.T for i in range(2)])  # (2, 5, 3)
        # corner k of foot i: its (5, 3) block on the diagonal of the (2 x 4 x 5, 2 x 4 x 3) matrix
        per_corner = G[:2 * per, nv:].reshape(2, N_CORNERS, 5, 2, N_CORNERS, 3)
        i, k = np.arange(2)[:, None], np.arange(N_CORNERS)[None, :]
        per_corner[i, k, :, i, k, :] = blocks[:, None]
        totals = G[2 * per:, nv:].reshape(2, 2, N_CORNERS, 3)  # total normal force of each foot
        totals[[0, 1], [0, 1]] = blocks[:, None, 4, :]
        lo = np.full(self.rows(), -_INF)
        hi = np.zeros(self.rows())
        for f in range(2):
            normal_rows = slice(per * f + 4, per * (f + 1), 5)
            limit = float(foot_limit[f])
            # the per-corner floor must not contradict a foot limit close to zero
            lo[normal_rows] = min(self.min_normal_force, limit / N_CORNERS) if stance[f] else 0.0
            hi[normal_rows] = self.max_normal_force if stance[f] else 0.0
            hi[2 * per + f] = limit
        return Constraint(G, lo, hi)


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
