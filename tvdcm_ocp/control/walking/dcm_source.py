"""Where a walking tick's DCM reference comes from, chosen once by ``walking.replan``:

* :class:`SampledPlan` (``double_support``): the current preview plan sampled at the plan clock,
  and past the planned end of a late swing its single support extended by eq. 10
  (:func:`~.late_swing.extended_single_support`);
* :class:`EveryTickMpc` (``every_tick``): eq. 19 re-solved on the window that starts now, from the
  measured DCM; its solution one control tick ahead (from the measured DCM: a late swing does not
  freeze it). The whole step (plan sampling, measured DCM, window, Riccati solve, reference, ZMP
  diagnostic) is one compiled call of :func:`~tvdcm_ocp.planning.mpc_tick.every_tick_mpc_function`.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from tvdcm_ocp.codegen import DEFAULT_FLAGS, CompiledKernel
from tvdcm_ocp.compiled.planner import PLANNER_FLAGS
from tvdcm_ocp.control.dcm_controller import DcmReference
from tvdcm_ocp.control.reference import Measurement
from tvdcm_ocp.control.walking.params import WalkingParams
from tvdcm_ocp.control.walking.late_swing import extended_single_support
from tvdcm_ocp.control.walking.records import WalkLog
from tvdcm_ocp.control.walking.replanner import PreviewReplanner
from tvdcm_ocp.control.walking.variants import PreviewVariant, SupportRows
from tvdcm_ocp.planning.mpc_tick import dcm_ahead_function, every_tick_mpc_function, zmp_outside_function

EDGES = 8  # support polygon rows the tick kernel is first built for (two rectangular soles' hull)
CAPACITY_STEP = 128  # plan samples the kernel's capacity is rounded up to: walks of similar length share one


def _rounded(samples: int) -> int:
    return -(-int(samples) // CAPACITY_STEP) * CAPACITY_STEP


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
    polygons of the touch-down's plan (the variant's own, where it keeps them).

    The whole step is one compiled call of :func:`~tvdcm_ocp.planning.mpc_tick.every_tick_mpc_function`
    on buffers this object owns: the plan's samples and polygons are packed into them once per
    plan, a tick writes tau and the measurement. The kernel is built for ``capacity`` samples
    (the re-planner's largest preview, rounded up to CAPACITY_STEP) and rebuilt larger if a plan
    ever exceeds it."""

    def __init__(self, params: WalkingParams, variant: PreviewVariant, log: WalkLog, control_period: float,
                 capacity: int):
        self.variant, self.log, self.control_period = variant, log, control_period
        self.params, self.horizon = params, params.mpc.horizon
        self.support: SupportRows | None = None  # the touch-down plan's polygons (12 ms to build)
        self.mpc_zmp_outside = math.nan
        self._version = -1  # the re-planner's plan the buffers were packed from
        self._build(_rounded(max(capacity, self.horizon + 1, 2)), EDGES)

    def _build(self, capacity: int, edges: int) -> None:
        p, m = self.params, self.params.mpc
        self.capacity, self.edges = capacity, edges
        options = p.codegen
        if options.flags == DEFAULT_FLAGS:  # the planner library's (same numbers, 1.5x faster here)
            options = dataclasses.replace(options, flags=PLANNER_FLAGS)
        self.kernel = k = CompiledKernel.build(every_tick_mpc_function(self.horizon, capacity, edges), options)
        k(q=m.vrp_weight, r=m.input_weight, f_pos=m.terminal_dcm_weight, f_vel=m.terminal_dcm_velocity_weight,
          h=self.control_period, dt=p.planner.dt)  # the weights stay in the kernel's input buffers
        named = dict(zip(k.names_in, k.inputs))  # views of the buffers the compiled call reads
        self._tau, self._n = named["tau"][0], named["n"][0]
        self._com, self._com_velocity = named["com"][:, 0], named["com_velocity"][:, 0]
        self._vrp_command = named["vrp_command"][:, 0]
        self._t = named["t"][:, 0]
        self._plan = named["plan"].T  # (capacity, WINDOW_ROWS), C-contiguous: a row per sample
        self._support = named["support"].T  # (capacity, support_rows(edges))
        out = k.as_dict()
        self._reference, self._outside = out["reference"][:, 0], out["zmp_outside"]
        self._xi, self._xi_dot, self._vrp = out["xi"][:, 0], out["xi_dot"][:, 0], out["vrp"]
        w = out["window"]
        self._window_args = (out["s"][0], w[0:1], w[1:2], (w[2:5], w[5:8], w[8:11]))

    def installed(self, replanner: PreviewReplanner) -> None:
        if self.variant.support is None:
            self.support = SupportRows(replanner.plan, replanner.preview, 0.0)

    def _pack(self, replanner: PreviewReplanner) -> None:
        """The current plan's samples and polygons into the kernel's buffers (once per plan)."""
        p = replanner.plan
        rows = (self.variant.support or self.support)
        edges = rows.g.shape[1]
        if p.n > self.capacity or edges > self.edges:  # a moved or longer preview than planned for
            self._build(_rounded(max(p.n, self.capacity)), max(edges, self.edges))
        plan, support, e = self._plan, self._support, self.edges
        self._t[:] = math.inf  # past the plan: never at or before tau
        self._t[:p.n], plan[:p.n, 0], plan[:p.n, 1] = p.t, p.omega, p.omega_dot
        plan[:p.n, 2:5], plan[:p.n, 5:8], plan[:p.n, 8:11] = p.extra["dcm_rk2"], p.extra["dcm_dot_rk2"], p.extra["vrp_rk2"]
        support[:, :2 * e], support[:, 2 * e:3 * e] = 0.0, 1.0  # padding rows 0 p <= 1, as Polygon.padded
        support[:p.n, :2 * edges] = rows.g.reshape(p.n, 2 * edges)
        support[:p.n, 2 * e:2 * e + edges] = rows.h
        support[:p.n, 3 * e:3 * e + 2] = rows.moment
        self._n[0] = p.n
        self._version = replanner.version

    def reference(self, replanner: PreviewReplanner, tau: float, m: Measurement, overrun: float = 0.0) -> DcmReference:
        start = time.perf_counter()
        if self._version != replanner.version:
            self._pack(replanner)
        self._tau[0] = tau
        self._com[:], self._com_velocity[:], self._vrp_command[:] = m.com, m.com_velocity, m.vrp_command
        self.kernel.evaluate()
        ref = self._reference.copy()  # the kernel's outputs are overwritten by the next tick
        s, omega, omega_dot, rk2 = self._window_args
        constrained = self.variant.window_input(replanner.plan_start + tau, replanner.plan, s, omega, omega_dot, rk2,
                                                self._xi, self._xi_dot, self._vrp)
        if constrained is None:
            self.mpc_zmp_outside = float(self._outside[0, 0])
        else:
            ref[:6], self.mpc_zmp_outside = self._constrained(constrained)
        self.log.mpc_wall_time.append(time.perf_counter() - start)  # window, measurement and solve
        return DcmReference(ref[0:3], ref[3:6], float(ref[6]), float(ref[7]))

    def _constrained(self, constrained) -> tuple[np.ndarray, float]:
        """The reference and ZMP distance of the variant's constrained window (first input, VRP
        (3, N+1)), by the same Functions the kernel calls."""
        u0, vrp = constrained
        dcm, rate = dcm_ahead_function()(self._xi, self._xi_dot, u0, self.control_period)
        k = min(int(np.rint(self._window_args[0][1])), int(self._n[0]) - 1)
        outside = zmp_outside_function(self.edges)(vrp[:2, 1], self._support[k])
        return np.concatenate([np.asarray(dcm).ravel(), np.asarray(rate).ravel()]), float(outside)


def dcm_source(params: WalkingParams, variant: PreviewVariant, log: WalkLog, control_period: float,
               capacity: int) -> SampledPlan | EveryTickMpc:
    """The source ``params.replan`` names; ``capacity``: the most samples of the walk's previews."""
    if params.replan == "every_tick":
        return EveryTickMpc(params, variant, log, control_period, capacity)
    return SampledPlan()
