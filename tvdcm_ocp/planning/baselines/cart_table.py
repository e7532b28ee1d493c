"""Kajita's cart-table model (constant CoM height z_c): per horizontal axis the state
x = (c, c_dot, c_ddot) [m, m/s, m/s^2], the input the CoM jerk u [m/s^3], the output the ZMP
p = c - (z_c / g) c_ddot [m]. Exact zero-order-hold discretisation of the jerk over a period T:

    x_{k+1} = A x_k + B u_k,  A = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]],  B = [T^3/6, T^2/2, T],
    p_k = C x_k,  C = [1, 0, -z_c/g].

:func:`plan_from_cart_table` turns the CoM of such a model into a :class:`Plan` whose omega is the
constant sqrt(g / z_c) and whose VRP, DCM and CoM satisfy the LIPM identities at every sample:
xi = c + c_dot / omega (eq. 6), VRP = c - c_ddot / omega^2 (eq. 9 with omega_dot = 0),
xi_dot = omega (xi - VRP) (eq. 10). The vertical axis is the constant-height DCM plan's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import ConfigError, InadmissiblePlanError
from tvdcm_ocp.planning.plan import Plan
from tvdcm_ocp.planning.baselines.constant_dcm import DcmPlanner
from tvdcm_ocp.planning.planner import PlannerParams
from tvdcm_ocp.references.footsteps import FootstepPlan


@dataclass(frozen=True)
class CartTable:
    """The discretised cart-table of one axis: period [s] and CoM height z_c [m] (module docstring)."""

    period: float
    com_height: float

    def __post_init__(self):
        for name in ("period", "com_height"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ConfigError(name, f"must be a positive number, got {value!r}")

    @property
    def a(self) -> np.ndarray:
        t = self.period
        return np.array([[1.0, t, t * t / 2], [0.0, 1.0, t], [0.0, 0.0, 1.0]])

    @property
    def b(self) -> np.ndarray:
        t = self.period
        return np.array([[t**3 / 6], [t * t / 2], [t]])

    @property
    def c(self) -> np.ndarray:
        return np.array([[1.0, 0.0, -self.com_height / GRAVITY]])

    @property
    def omega(self) -> float:
        return float(np.sqrt(GRAVITY / self.com_height))

    def prediction(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(P_xs (3n, 3), P_xu (3n, n), P_zs (n, 3), P_zu (n, n)): states x_1..x_n and outputs
        p_1..p_n as P_s x_0 + P_u u, u = (u_0 .. u_{n-1}) (Wieber 2006, eq. 8)."""
        a, b, c = self.a, self.b, self.c
        pxs = np.zeros((3 * n, 3))
        pxu = np.zeros((3 * n, n))
        power = np.eye(3)
        columns = [b]
        for k in range(n):
            power = a @ power
            pxs[3 * k:3 * k + 3] = power
            for j in range(k + 1):
                pxu[3 * k:3 * k + 3, j] = columns[k - j][:, 0]
            columns.append(a @ columns[-1])
        pzs = np.stack([(c @ pxs[3 * k:3 * k + 3])[0] for k in range(n)])
        pzu = np.stack([(c @ pxu[3 * k:3 * k + 3])[0] for k in range(n)])
        return pxs, pxu, pzs, pzu


def hold_jerk(state: np.ndarray, jerk: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """States (..., len(tau), 3) after holding ``jerk`` (...,) for times tau (K,) [s] from ``state`` (..., 3)."""
    tau = np.asarray(tau, dtype=float)
    c, v, a = (state[..., None, i] for i in range(3))
    j = np.asarray(jerk)[..., None]
    return np.stack([c + v * tau + a * tau**2 / 2 + j * tau**3 / 6, v + a * tau + j * tau**2 / 2, a + j * tau],
                    axis=-1)


def plan_from_cart_table(base: Plan, com_xy: np.ndarray, method: str, extra: dict | None = None) -> Plan:
    """A Plan from the horizontal CoM states com_xy (N, 2, 3) [c, c_dot, c_ddot per axis] on the grid
    of ``base``, the constant-omega plan of the same footsteps (its omega, vertical axis and references).

    The planned ZMP is eq. 14 applied to the planned eCMP (= horizontal VRP, eq. 11): the moment
    offset of the references is kept. ``extra`` gains the rk2 keys the walking controller reads
    (dcm_rk2, dcm_dot_rk2, vrp_rk2: the plan itself) and zmp_reference; the base's own extra keys
    (its MPC blend's) are dropped.
    """
    if base.omega_mode != "constant" or np.ptp(base.omega) != 0.0:
        raise ConfigError("planner.method", "a cart-table plan needs the constant-omega plan as its base")
    com_xy = np.asarray(com_xy, dtype=float)
    if com_xy.shape != (base.n, 2, 3):
        raise ConfigError("com_xy", f"must have shape ({base.n}, 2, 3), got {com_xy.shape}")
    # a diverging planner is refused here, so a Plan is always finite and near its footholds (the walk
    # relies on it): the CoM farther than z_c (a leg's length) from the box of the reference ZMP
    reach = GRAVITY / float(base.omega[0]) ** 2
    lo, hi = base.zmp[:, :2].min(axis=0) - reach, base.zmp[:, :2].max(axis=0) + reach
    c = com_xy[:, :, 0]
    bad = np.flatnonzero(~np.isfinite(com_xy).all(axis=(1, 2)) | (c < lo).any(axis=1) | (c > hi).any(axis=1))
    if bad.size:
        raise InadmissiblePlanError("planner.method", f"the {method} plan diverges: its CoM leaves the footholds by "
                                                      f"more than the CoM height ({reach:.3g} m); change its weights "
                                                      "or horizon", float(base.t[bad[0]]))
    omega = float(base.omega[0])
    com, com_dot, com_ddot = base.com.copy(), base.com_dot.copy(), base.com_ddot.copy()
    com[:, :2], com_dot[:, :2], com_ddot[:, :2] = com_xy[:, :, 0], com_xy[:, :, 1], com_xy[:, :, 2]
    vrp = base.vrp.copy()
    vrp[:, :2] = com[:, :2] - com_ddot[:, :2] / omega**2
    dcm = base.dcm.copy()
    dcm[:, :2] = com[:, :2] + com_dot[:, :2] / omega
    dcm_dot = base.dcm_dot.copy()
    dcm_dot[:, :2] = com_dot[:, :2] + com_ddot[:, :2] / omega
    ecmp = base.ecmp.copy()
    ecmp[:, :2] = vrp[:, :2]
    zmp = ecmp - (base.ecmp - base.zmp)  # eq. 14: the references' moment offset
    force = base.mass * (com_ddot + np.array([0.0, 0.0, GRAVITY]))
    keys = {"dcm_rk2": dcm, "dcm_dot_rk2": dcm_dot, "vrp_rk2": vrp, "zmp_reference": base.zmp,
            **(extra or {})}
    return base.replace(zmp=zmp, ecmp=ecmp, vrp=vrp, dcm=dcm, dcm_dot=dcm_dot, com=com, com_dot=com_dot,
                        com_ddot=com_ddot, force=force, extra={**keys, "method": np.str_(method)})


def initial_state(base: Plan, com0=None, dcm0=None, dcm_dot0=None) -> np.ndarray:
    """The horizontal cart-table state (2, 3) a plan starts from: the measured CoM and DCM state
    (c_dot = omega (xi - c), eq. 6; c_ddot = omega (xi_dot - c_dot)), or the base plan's CoM at rest."""
    omega = float(base.omega[0])
    c = (base.com[0] if com0 is None else np.asarray(com0, dtype=float))[:2]
    if dcm0 is None:
        return np.stack([c, np.zeros(2), np.zeros(2)], axis=1)
    v = omega * (np.asarray(dcm0, dtype=float)[:2] - c)
    a = omega * (np.asarray(dcm_dot0, dtype=float)[:2] - v)
    return np.stack([c, v, a], axis=1)


def constant_height_base(footsteps: FootstepPlan, params: PlannerParams, com0=None, dcm0=None,
                         dcm_dot0=None) -> Plan:
    """The constant-omega plan of the footsteps (:class:`~.constant_dcm.DcmPlanner`): the references,
    omega = sqrt(g / com_height) and the vertical axis every cart-table plan keeps, blended by the
    MPC of eqs. 18-19 onto a measured DCM state when one is given (the horizontal axes are replaced)."""
    return DcmPlanner("constant").plan(footsteps, params, com0, dcm0, dcm_dot0)
