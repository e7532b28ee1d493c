"""Where a walking tick's DCM reference comes from, chosen once by ``walking.replan``:

* :class:`SampledPlan` (``double_support``): the current preview plan sampled at the plan clock;
* :class:`EveryTickMpc` (``every_tick``): eq. 19 re-solved on the window that starts now, from the
  measured DCM, by the compiled Riccati kernel; its solution one control tick ahead.
"""

from __future__ import annotations

import math
import time

import numpy as np

from tvdcm_ocp.codegen import CompiledKernel
from tvdcm_ocp.control.dcm_controller import DcmReference
from tvdcm_ocp.control.reference import Measurement
from tvdcm_ocp.control.walking.params import WalkingParams
from tvdcm_ocp.control.walking.records import WalkLog
from tvdcm_ocp.control.walking.replanner import PreviewReplanner
from tvdcm_ocp.control.walking.variants import PreviewVariant, SupportRows
from tvdcm_ocp.planning.riccati import riccati_function


class SampledPlan:
    """The plan's own DCM reference (linear between its samples)."""

    mpc_zmp_outside = math.nan  # [m] no MPC: nothing measured

    def installed(self, replanner: PreviewReplanner) -> None:
        """A touch-down's plan is in place."""

    def reference(self, replanner: PreviewReplanner, tau: float, m: Measurement) -> DcmReference:
        """The reference at plan time tau [s]."""
        return replanner.sampler.reference(tau)


class EveryTickMpc:
    """Eq. 19 re-solved every tick on the window starting at plan time tau, from the measured DCM;
    the reference is its solution ``control_period`` [s] ahead (the first input held that long).
    ``mpc_zmp_outside`` [m]: how far the window's ZMP at its sample 1 lies outside the support
    polygons of the touch-down's plan (the variant's own, where it keeps them)."""

    def __init__(self, params: WalkingParams, variant: PreviewVariant, log: WalkLog, control_period: float):
        self.variant, self.log, self.control_period = variant, log, control_period
        self.horizon = params.mpc.horizon
        self.kernel = CompiledKernel.build(riccati_function(params.mpc.horizon), params.codegen)
        m = params.mpc
        self.weights = np.array([m.vrp_weight, m.input_weight, m.terminal_dcm_weight, m.terminal_dcm_velocity_weight])
        self.support: SupportRows | None = None  # the touch-down plan's polygons (12 ms to build)
        self.mpc_zmp_outside = math.nan

    def installed(self, replanner: PreviewReplanner) -> None:
        if self.variant.support is None:
            self.support = SupportRows(replanner.plan, replanner.preview, 0.0)

    def reference(self, replanner: PreviewReplanner, tau: float, m: Measurement) -> DcmReference:
        start = time.perf_counter()
        p, n = replanner.plan, self.horizon
        s = np.minimum(tau / p.dt + np.arange(n + 1), p.n - 1.0)
        i = np.minimum(s.astype(int), p.n - 2)
        w = (s - i)[:, None]

        def window(a):
            a = a if a.ndim == 2 else a[:, None]
            return ((1 - w) * a[i] + w * a[i + 1]).T

        omega, omega_dot = window(p.omega), window(p.omega_dot)
        xi, xi_dot = replanner.measured_dcm(m, tau)
        rk2 = window(p.extra["dcm_rk2"]), window(p.extra["dcm_dot_rk2"]), window(p.extra["vrp_rk2"])
        u, _, _, vrp = self.kernel(omega, omega_dot, *rk2, xi, xi_dot, p.dt, *self.weights)
        u0, vrp = u[:, 0], np.asarray(vrp)
        constrained = self.variant.window_input(replanner.plan_start + tau, p, s, omega, omega_dot, rk2, xi, xi_dot,
                                                vrp)
        if constrained is not None:
            u0, vrp = constrained
        k = np.minimum(np.rint(s[:2]).astype(int), p.n - 1)  # the window's sample 1 leaves the support?
        true = (self.variant.support or self.support).window(k)
        self.mpc_zmp_outside = float(true.violation(vrp[:2, :2].T - true.moment_offset)[0])
        h = self.control_period
        ref = DcmReference(xi + xi_dot * h + 0.5 * u0 * h * h, xi_dot + u0 * h,
                           float(omega[0, 0]), float(omega_dot[0, 0]))
        self.log.mpc_wall_time.append(time.perf_counter() - start)  # window, measurement and solve
        return ref


def dcm_source(params: WalkingParams, variant: PreviewVariant, log: WalkLog,
               control_period: float) -> SampledPlan | EveryTickMpc:
    """The source ``params.replan`` names."""
    if params.replan == "every_tick":
        return EveryTickMpc(params, variant, log, control_period)
    return SampledPlan()
