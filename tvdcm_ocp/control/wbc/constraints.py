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


@dataclass
class JointRanges:
    """Joint accelerations that keep each actuated joint inside its position range (nu rows on a[6:]).

    With d_hi = q_max - margin - q and d_lo = q_min + margin - q [rad], the position reached after a
    horizon T [s] at constant acceleration, q + v T + a T^2 / 2, stays in [q_min + margin, q_max - margin]:

        a_lo = min(2 (d_lo - v T) / T^2,  a_max)  <=  a  <=  max(2 (d_hi - v T) / T^2, -a_max) = a_hi

    [rad/s^2]. The -2 v / T part is a velocity damper: where a bound is active the distance to it obeys
    d'' + (2 / T) d' + (2 / T^2) d = 0, which settles on the margin with damping ratio 1/sqrt(2) (4.3 %
    overshoot of the remaining distance, taken by the margin). This is the horizon form of the
    position bound in acceleration control (Del Prete, "Joint position and velocity bounds in
    discrete-time acceleration/torque control of robot manipulators", IEEE RA-L 2018; TSID's
    TaskJointPosVelAccBounds) with the velocity damper of Faverjon and Tournassoud (ICRA 1987).

    Never infeasible on its own: a_hi - a_lo >= 2 (q_max - q_min - 2 margin) / T^2 > 0 before the
    clamps, and the clamps by a_max (the strongest braking the QP is asked for) keep a_lo <= a_hi from
    any state, inside the range, moving fast or already past a limit (then a_hi = -a_max: it pushes
    back no harder than that). Unlimited joints (continuous: infinite limits) get infinite bounds, so
    the rows, and the QP's sparsity pattern, are the same for every robot.

    lower, upper: (nu,) position limits [rad] (Pinocchio's, +-inf where unlimited); horizon T [s];
    max_deceleration a_max [rad/s^2]; margin [rad], per end shrunk to a quarter of the joint's range
    and to the reference posture's distance from that end (reference (nu,) [rad], None: not): a
    posture at a limit (Talos's grippers stand closed, at 0) stays reachable instead of being pushed off.
    enabled: False gives every row infinite bounds (the rows stay: one sparsity pattern either way).
    """

    lower: np.ndarray
    upper: np.ndarray
    horizon: float = 0.1
    margin: float = 0.02
    max_deceleration: float = 100.0
    reference: np.ndarray | None = None
    enabled: bool = True

    def __post_init__(self):
        self._G = None

    @classmethod
    def of(cls, model, **params) -> "JointRanges":
        """The actuated joints' limits of a Pinocchio model with a free-flyer root (q[7:] are the joints;
        a continuous joint is a revolute one with infinite limits, see :mod:`tvdcm_ocp.robot.model`)."""
        return cls(np.array(model.lowerPositionLimit[7:], dtype=float),
                   np.array(model.upperPositionLimit[7:], dtype=float), **params)

    def inner_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(q_min + margin, q_max - margin) per joint [rad]; +-inf for an unlimited joint (all, if not enabled)."""
        if not self.enabled:
            return np.full(len(self.lower), -_INF), np.full(len(self.upper), _INF)
        lo, hi = np.asarray(self.lower, dtype=float), np.asarray(self.upper, dtype=float)
        span = hi - lo  # infinite for an unlimited joint
        margin = np.where(np.isfinite(span), np.minimum(self.margin, 0.25 * span), self.margin)
        lo_margin, hi_margin = margin, margin
        if self.reference is not None:
            ref = np.asarray(self.reference, dtype=float)
            lo_margin = np.minimum(margin, np.maximum(ref - lo, 0.0))
            hi_margin = np.minimum(margin, np.maximum(hi - ref, 0.0))
        return lo + lo_margin, hi - hi_margin  # an infinite limit stays infinite

    def bounds(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(a_lo, a_hi) (nu,) [rad/s^2] at joint angles q (nu,) [rad] and rates v (nu,) [rad/s]."""
        qlo, qhi = self.inner_limits()
        T, amax = self.horizon, self.max_deceleration
        k = 2.0 / (T * T)
        return np.minimum(k * (qlo - q - v * T), amax), np.maximum(k * (qhi - q - v * T), -amax)

    def constraint(self, terms: RobotTerms) -> Constraint:
        """a_lo <= a[6:] <= a_hi at the terms' state (G is a buffer reused by the next call)."""
        nv, nx = terms.nv, terms.nv + terms.nf
        if self._G is None or self._G.shape[1] != nx:
            self._G = np.zeros((nv - 6, nx))
            self._G[:, 6:nv] = np.eye(nv - 6)
        lo, hi = self.bounds(terms.q[7:], terms.v[6:])
        return Constraint(self._G, lo, hi)
