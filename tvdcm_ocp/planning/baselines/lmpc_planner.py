"""Footsteps -> Plan by Wieber's linear MPC (:mod:`.lmpc`) in receding horizon.

Every period T (a multiple of planner.dt) the QP is solved from the current cart-table state with
the eCMP references as Z_ref and the support polygons of :func:`~tvdcm_ocp.planning.support_polygon.phase_rows`
(shrunk by the margin) at t + j T; its first jerk is held for T, integrated exactly on the plan grid.
"""

from __future__ import annotations

import numpy as np

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.planning.baselines.cart_table import (CartTable, constant_height_base, hold_jerk, initial_state,
                                                      plan_from_cart_table)
from tvdcm_ocp.planning.baselines.lmpc import LinearMpc, LmpcParams
from tvdcm_ocp.planning.plan import Plan
from tvdcm_ocp.planning.planner import PlannerParams
from tvdcm_ocp.planning.support_polygon import phase_rows
from tvdcm_ocp.references.footsteps import FootstepPlan


def samples_per_period(params: LmpcParams, dt: float) -> int:
    """T / dt, refused unless an integer >= 1."""
    ratio = params.period / dt
    stride = int(round(ratio))
    if stride < 1 or abs(ratio - stride) > 1e-9 * max(1.0, ratio):
        raise ConfigError("planner.lmpc.period", f"{params.period:g} s must be a whole multiple of planner.dt = {dt:g} s")
    return stride


class LmpcPlanner:
    """The receding-horizon plan of the module docstring; owns one :class:`LinearMpc` per
    (dt, com_height, polygon rows)."""

    def __init__(self, params: LmpcParams = LmpcParams()):
        self.params = params
        self._mpcs: dict[tuple[float, float, int], LinearMpc] = {}
        self.solve_times: list[float] = []  # [s] of every QP of the last plan

    def _mpc(self, period: float, com_height: float, rows: int) -> LinearMpc:
        key = (period, com_height, rows)
        if key not in self._mpcs:
            self._mpcs[key] = LinearMpc(CartTable(period, com_height), self.params, rows)
        return self._mpcs[key]

    def plan(self, footsteps: FootstepPlan, params: PlannerParams, com0=None, dcm0=None, dcm_dot0=None) -> Plan:
        p = self.params
        stride = samples_per_period(p, params.dt)
        base = constant_height_base(footsteps, params, com0, dcm0, dcm_dot0)
        n_fine, n = base.n, p.steps
        extended = params.dt * np.arange(n_fine + (n + 1) * stride)
        normals, offsets = phase_rows(footsteps, extended, p.margin)
        last = np.minimum(np.arange(extended.size), n_fine - 1)  # references held beyond the end
        zref = base.ecmp[last, :2]
        moment = (base.ecmp - base.zmp)[last, :2]
        mpc = self._mpc(p.period, params.com_height, normals.shape[1])
        states = np.empty((n_fine, 2, 3))
        x = initial_state(base, com0, dcm0, dcm_dot0)
        tau = params.dt * np.arange(stride + 1)
        self.solve_times = []
        for k in range(0, n_fine, stride):
            j = k + stride * np.arange(1, n + 1)
            sol = mpc.solve(x, zref[j], normals[j], offsets[j], moment[j])
            self.solve_times.append(sol.solve_time)
            held = hold_jerk(x, sol.jerk[0], tau)  # (2, stride + 1, 3)
            m = min(stride, n_fine - k)
            states[k:k + m] = held[:, :m].transpose(1, 0, 2)
            x = held[:, -1]
        return plan_from_cart_table(base, states, "lmpc")
