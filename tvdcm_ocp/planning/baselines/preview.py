"""Kajita's ZMP preview control (Kajita et al. 2003, "Biped walking pattern generation by using
preview control of zero-moment point", ICRA), on the cart-table of :mod:`.cart_table`.

Per axis, with the tracking error e_k = C x_k - p_ref,k and the increments dx_k = x_k - x_{k-1},
du_k = u_k - u_{k-1}, the augmented system (Katayama et al. 1985) is

    [e; dx]_{k+1} = At [e; dx]_k + Bt du_k - It dp_ref,k+1,
    At = [[1, C A], [0, A]],  Bt = [C B; B],  It = [1; 0; 0; 0],

and the cost sum Qe e_k^2 + dx_k' Qx dx_k + R du_k^2. With P the stabilising DARE solution
(:func:`~.dare.solve_dare`) and S = R + Bt' P Bt, the optimal increment previewing N_L samples is

    du_k = -Gi e_k - Gx dx_k - sum_{j=1..N_L} Gp(j) (p_ref,k+j - p_ref,k+j-1),
    [Gi, Gx] = S^{-1} Bt' P At,  Gp(j) = -S^{-1} Bt' (Ac')^{j-1} P It,  Ac = At - Bt [Gi, Gx],

so Gp(1) = -Gi; summed over k this is Kajita's eq. u_k = -Gi sum e - Gx x_k - sum Gp(j) p_ref,k+j.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.planning.baselines.cart_table import (CartTable, constant_height_base, initial_state,
                                                      plan_from_cart_table)
from tvdcm_ocp.planning.baselines.dare import solve_dare
from tvdcm_ocp.planning.plan import Plan
from tvdcm_ocp.planning.planner import PlannerParams
from tvdcm_ocp.references.footsteps import FootstepPlan


@dataclass(frozen=True)
class PreviewParams:
    """preview_time: how far the reference is previewed [s] (Kajita et al. 2003: 1.6 s);
    zmp_weight Qe [1/m^2], jerk_weight R [s^6/m^2] (Kajita et al.: Qe = 1, R = 1e-6),
    state_weight Qx on the state increments (0 in Kajita et al.)."""

    preview_time: float = 1.6
    zmp_weight: float = 1.0
    jerk_weight: float = 1e-6
    state_weight: float = 0.0

    def __post_init__(self):
        for name in ("preview_time", "zmp_weight", "jerk_weight"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
                raise ConfigError(f"planner.preview.{name}", f"must be a positive number, got {v!r}")
        v = self.state_weight
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v < 0:
            raise ConfigError("planner.preview.state_weight", f"must be a non-negative number, got {v!r}")


@dataclass(frozen=True)
class PreviewGains:
    """Gi [m/s^3 per m], Gx (3,), Gp (N_L,) and the DARE solution P (4, 4) of the augmented system."""

    gi: float
    gx: np.ndarray
    gp: np.ndarray
    p: np.ndarray


def augmented_system(model: CartTable) -> tuple[np.ndarray, np.ndarray]:
    """(At (4, 4), Bt (4, 1)) of the module docstring."""
    a, b, c = model.a, model.b, model.c
    at = np.zeros((4, 4))
    at[0, 0] = 1.0
    at[0, 1:] = (c @ a)[0]
    at[1:, 1:] = a
    bt = np.vstack([c @ b, b])
    return at, bt


def preview_gains(model: CartTable, params: PreviewParams) -> PreviewGains:
    """The gains of the module docstring for N_L = round(preview_time / period) samples."""
    n_preview = int(round(params.preview_time / model.period))
    if n_preview < 1:
        raise ConfigError("planner.preview.preview_time", f"{params.preview_time:g} s previews no sample of "
                                                          f"{model.period:g} s; at least one period")
    at, bt = augmented_system(model)
    q = np.diag([params.zmp_weight, params.state_weight, params.state_weight, params.state_weight])
    r = np.array([[params.jerk_weight]])
    p = solve_dare(at, bt, q, r)
    s = r + bt.T @ p @ bt
    k = np.linalg.solve(s, bt.T @ p @ at)[0]
    ac = at - bt @ k[None, :]
    gp = np.empty(n_preview)
    x = p[:, 0].copy()  # (Ac')^{j-1} P It
    for j in range(n_preview):
        gp[j] = -(bt[:, 0] @ x) / s[0, 0]
        x = ac.T @ x
    return PreviewGains(float(k[0]), k[1:].copy(), gp, p)


class PreviewController:
    """The preview law of the module docstring on both horizontal axes, state kept between ticks.

    ``step(x, p_ref)``: x (2, 3) the measured (c, c_dot, c_ddot) per axis, p_ref (N_L + 1, 2) the
    reference ZMP at samples k .. k + N_L [m]; returns the jerk u_k (2,) [m/s^3] to hold for one period.
    """

    def __init__(self, model: CartTable, gains: PreviewGains):
        self.model, self.gains = model, gains
        self.n_preview = gains.gp.size
        self._x_prev: np.ndarray | None = None
        self._u_prev = np.zeros(2)
        self._c = model.c[0]

    def step(self, x: np.ndarray, p_ref: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        p_ref = np.asarray(p_ref, dtype=float)
        if p_ref.shape != (self.n_preview + 1, 2):
            raise ConfigError("p_ref", f"must have shape ({self.n_preview + 1}, 2), got {p_ref.shape}")
        if self._x_prev is None:  # starting at rest on a constant reference: no increments yet
            self._x_prev = x.copy()
        g = self.gains
        e = x @ self._c - p_ref[0]
        dx = x - self._x_prev
        du = -g.gi * e - dx @ g.gx - g.gp @ np.diff(p_ref, axis=0)
        u = self._u_prev + du
        self._x_prev, self._u_prev = x.copy(), u
        return u


def preview_trajectory(model: CartTable, gains: PreviewGains, x0: np.ndarray, p_ref: np.ndarray) -> np.ndarray:
    """States (K, 2, 3) of the cart-table under the preview law from x0 (2, 3) over the references
    p_ref (K, 2) [m], held at their last value beyond the end."""
    p_ref = np.asarray(p_ref, dtype=float)
    k_total = p_ref.shape[0]
    padded = np.vstack([p_ref, np.repeat(p_ref[-1:], gains.gp.size, axis=0)])
    controller = PreviewController(model, gains)
    a, b = model.a, model.b[:, 0]
    out = np.empty((k_total, 2, 3))
    x = np.asarray(x0, dtype=float).copy()
    for k in range(k_total):
        out[k] = x
        u = controller.step(x, padded[k:k + gains.gp.size + 1])
        x = x @ a.T + u[:, None] * b[None, :]
    return out


class PreviewPlanner:
    """Footsteps -> Plan by preview control of the references' eCMP (the cart-table's ZMP) on the
    plan grid: one period = planner.dt, z_c = planner.com_height."""

    def __init__(self, params: PreviewParams = PreviewParams()):
        self.params = params
        self._gains: dict[tuple[float, float], PreviewGains] = {}  # (dt, z_c) -> gains: the DARE once

    def gains(self, model: CartTable) -> PreviewGains:
        key = (model.period, model.com_height)
        if key not in self._gains:
            self._gains[key] = preview_gains(model, self.params)
        return self._gains[key]

    def plan(self, footsteps: FootstepPlan, params: PlannerParams, com0=None, dcm0=None, dcm_dot0=None) -> Plan:
        base = constant_height_base(footsteps, params, com0, dcm0, dcm_dot0)
        model = CartTable(params.dt, params.com_height)
        states = preview_trajectory(model, self.gains(model), initial_state(base, com0, dcm0, dcm_dot0),
                                    base.ecmp[:, :2])
        return plan_from_cart_table(base, states, "preview")
