"""Where a walking tick's DCM reference comes from, chosen once by ``walking.replan``:

* :class:`SampledPlan` (``double_support``): the current preview plan sampled at the plan clock,
  and past the planned end of a late swing its single support extended by eq. 10
  (:func:`~.late_swing.extended_single_support`);
* :class:`EveryTickMpc` (``every_tick``): eq. 19 re-solved on the window that starts now, from the
  measured DCM, by the compiled Riccati kernel; its solution one control tick ahead (from the
  measured DCM: a late swing does not freeze it).
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from tvdcm_ocp.codegen import CompiledKernel
from tvdcm_ocp.control.dcm_controller import DcmReference
from tvdcm_ocp.control.reference import Measurement
from tvdcm_ocp.control.walking.params import WalkingParams
from tvdcm_ocp.control.walking.late_swing import extended_single_support
from tvdcm_ocp.control.walking.records import WalkLog
from tvdcm_ocp.control.walking.replanner import PreviewReplanner
from tvdcm_ocp.control.walking.variants import PreviewVariant, SupportRows
from tvdcm_ocp.planning.riccati import riccati_function


WINDOW_ROWS = 11  # omega, omega_dot, the reverse-time DCM (3), its velocity (3), its VRP (3)


def window_mpc_function(horizon: int) -> ca.Function:
    """:func:`~tvdcm_ocp.planning.riccati.riccati_function` with its reference window as one input
    ``window`` (WINDOW_ROWS, N+1): column-major, that is the (N+1, WINDOW_ROWS) array of the
    window's samples, written in one piece instead of five."""
    f = riccati_function(horizon)
    window = ca.MX.sym("window", WINDOW_ROWS, horizon + 1)
    rest = [ca.MX.sym(f.name_in(i), f.sparsity_in(i).shape) for i in range(5, f.n_in())]
    out = f(window[0, :], window[1, :], window[2:5, :], window[5:8, :], window[8:11, :], *rest)
    return ca.Function("window_mpc", [window, *rest], out, ["window", *f.name_in()[5:]], f.name_out())


class SampledPlan:
    """The plan's own DCM reference (linear between its samples)."""

    mpc_zmp_outside = math.nan  # [m] no MPC: nothing measured

    def installed(self, replanner: PreviewReplanner) -> None:
        """A touch-down's plan is in place."""

    def reference(self, replanner: PreviewReplanner, tau: float, m: Measurement, overrun: float = 0.0) -> DcmReference:
        """The reference at plan time tau [s], ``overrun`` [s] past it in a late swing."""
        return extended_single_support(replanner.sampler.reference(tau), overrun)


class EveryTickMpc:
    """Eq. 19 re-solved every tick on the window starting at plan time tau, from the measured DCM;
    the reference is its solution ``control_period`` [s] ahead (the first input held that long).
    ``mpc_zmp_outside`` [m]: how far the window's ZMP at its sample 1 lies outside the support
    polygons of the touch-down's plan (the variant's own, where it keeps them)."""

    def __init__(self, params: WalkingParams, variant: PreviewVariant, log: WalkLog, control_period: float):
        self.variant, self.log, self.control_period = variant, log, control_period
        self.horizon = params.mpc.horizon
        self.kernel = CompiledKernel.build(window_mpc_function(params.mpc.horizon), params.codegen)
        m = params.mpc
        self.kernel(q=m.vrp_weight, r=m.input_weight, f_pos=m.terminal_dcm_weight, f_vel=m.terminal_dcm_velocity_weight,
                    dt=params.planner.dt)  # the weights stay in the kernel's input buffers
        self.window = self.kernel.inputs[0]  # (WINDOW_ROWS, N+1), its transpose C-contiguous: written each tick
        self.support: SupportRows | None = None  # the touch-down plan's polygons (12 ms to build)
        self.mpc_zmp_outside = math.nan
        self._rows = None  # the plan's (omega, omega_dot, dcm_rk2, dcm_dot_rk2, vrp_rk2) per sample (n, 11)
        self._version = -1  # the re-planner's plan they were packed from

    def installed(self, replanner: PreviewReplanner) -> None:
        if self.variant.support is None:
            self.support = SupportRows(replanner.plan, replanner.preview, 0.0)

    def _window_rows(self, replanner: PreviewReplanner) -> np.ndarray:
        """The current plan's samples as one (n, 11) array, repacked when the re-planner installs
        another plan: a window is then two row gathers, not ten."""
        if self._version != replanner.version:
            p = replanner.plan
            rows = np.empty((p.n, WINDOW_ROWS))
            rows[:, 0], rows[:, 1] = p.omega, p.omega_dot
            rows[:, 2:5], rows[:, 5:8], rows[:, 8:11] = p.extra["dcm_rk2"], p.extra["dcm_dot_rk2"], p.extra["vrp_rk2"]
            self._rows, self._version = rows, replanner.version
            self.kernel.inputs[self.kernel.names_in.index("dt")][...] = p.dt
        return self._rows

    def reference(self, replanner: PreviewReplanner, tau: float, m: Measurement, overrun: float = 0.0) -> DcmReference:
        start = time.perf_counter()
        p, n, rows = replanner.plan, self.horizon, self._window_rows(replanner)
        s = np.minimum(tau / p.dt + np.arange(n + 1), p.n - 1.0)
        i = np.minimum(s.astype(int), p.n - 2)
        w = (s - i)[:, None]
        W = self.window.T  # (N+1, WINDOW_ROWS): linear between the plan's samples, in the kernel's input
        np.multiply(1 - w, rows[i], out=W)
        W += w * rows[i + 1]
        window = self.window
        omega, omega_dot, rk2 = window[0:1], window[1:2], (window[2:5], window[5:8], window[8:11])
        xi, xi_dot = replanner.measured_dcm(m, tau)
        u, _, _, vrp = self.kernel(xi0=xi, xi_dot0=xi_dot)
        u0 = u[:, 0]
        constrained = self.variant.window_input(replanner.plan_start + tau, p, s, omega, omega_dot, rk2, xi, xi_dot,
                                                vrp)
        if constrained is not None:
            u0, vrp = constrained
        k = np.minimum(np.rint(s[:2]).astype(int), p.n - 1)  # the window's sample 1 leaves the support?
        true = (self.variant.support or self.support).window(k)
        self.mpc_zmp_outside = float(true.violation(vrp[:2, :2].T - true.moment_offset)[0])
        h = self.control_period
        ref = DcmReference(xi + xi_dot * h + 0.5 * u0 * h * h, xi_dot + u0 * h, float(W[0, 0]), float(W[0, 1]))
        self.log.mpc_wall_time.append(time.perf_counter() - start)  # window, measurement and solve
        return ref


def dcm_source(params: WalkingParams, variant: PreviewVariant, log: WalkLog,
               control_period: float) -> SampledPlan | EveryTickMpc:
    """The source ``params.replan`` names."""
    if params.replan == "every_tick":
        return EveryTickMpc(params, variant, log, control_period)
    return SampledPlan()
