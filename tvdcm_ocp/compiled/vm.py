"""The planner on CasADi's virtual machine: ``plan_function`` evaluated without a C compiler.

The same interface as :class:`~tvdcm_ocp.compiled.c_library.CPlannerLibrary` (``plan_into``), the
same statuses (a request number that is not finite; the first inadmissible sample), for machines
without a C compiler (or ``planner.codegen.mode: vm``).
"""

from __future__ import annotations

import numpy as np

from tvdcm_ocp.codegen import CodegenOptions, CompiledKernel
from tvdcm_ocp.compiled.buffers import BELOW_ECMP, FREE_FALL, INADMISSIBLE, MESSAGES, OMEGA, SAMPLES, PlanBuffers
from tvdcm_ocp.compiled.request import PlanRequest, field_of, packed_size
from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.planning.pipeline_casadi import plan_function
from tvdcm_ocp.planning.references_casadi import HEADER_SIZE, STEP_SIZE, n_samples, window_size

NOT_FINITE = -2


def _first_fault(d: dict) -> tuple[int, int]:
    """(status, sample) of the first inadmissible sample, pass by pass as the C planner checks
    them (the references, the reverse-time omega, the DCM, CoM and force); (0, -1) if none."""
    zdd = d["com_height_ref"][:, 2]
    references = np.where(zdd + GRAVITY > 0, np.where(np.isfinite(d["alpha"]) & (d["alpha"] > 0), 0, BELOW_ECMP),
                          FREE_FALL)
    omega = np.where(np.isfinite(d["omega"]) & (d["omega"] > 0), 0, OMEGA)
    finite = np.isfinite(d["dcm"]).all(1) & np.isfinite(d["com"]).all(1) & np.isfinite(d["force"]).all(1)
    for codes in (references, omega, np.where(finite, 0, INADMISSIBLE)):
        if codes.any():
            k = int(np.flatnonzero(codes)[0])
            return int(codes[k]), k
    return 0, -1


class VmPlanner:
    """``plan_function`` for each sample count a request gives (built once per count)."""

    def __init__(self, n_steps: int, capacity: int, horizon: int, descent: float):
        self.n_steps, self.capacity, self.horizon, self.descent = n_steps, capacity, horizon, descent
        self._kernels: dict[int, CompiledKernel] = {}

    def _samples(self, packed: np.ndarray) -> int:
        window = window_size(self.n_steps)
        steps = [packed[HEADER_SIZE + STEP_SIZE * i: HEADER_SIZE + STEP_SIZE * (i + 1)] for i in range(self.n_steps)]
        duration = sum(s[5] + s[6] for s in steps) + packed[11] + packed[12]
        n = n_samples(duration, packed[window])
        return n if max(3, self.horizon + 1) <= n <= self.capacity else -1

    def plan_into(self, buffers: PlanBuffers, request: PlanRequest) -> None:
        """Plan ``request`` into ``buffers``; raise as the C planner's statuses are raised."""
        if request.packed.shape != (packed_size(self.n_steps),):
            raise ConfigError("footsteps.steps", f"this planner takes {self.n_steps} steps")
        bad = np.flatnonzero(~np.isfinite(request.packed))
        if bad.size:
            raise buffers.status_error(NOT_FINITE, int(bad[0]), "request contains a non-finite number",
                                       lambda i: field_of(i, self.n_steps))
        n = self._samples(request.packed)
        if n < 0:
            raise buffers.status_error(SAMPLES, 0, f"the request's durations and dt give a sample count outside "
                                       f"[max(3, N + 1), capacity] = [{max(3, self.horizon + 1)}, {self.capacity}]", str)
        if n not in self._kernels:
            self._kernels[n] = CompiledKernel.build(plan_function(self.n_steps, n, self.horizon, self.descent),
                                                    CodegenOptions(mode="vm"))
        kernel, p, w = self._kernels[n], request.packed, window_size(self.n_steps)
        moments = np.zeros((2, n)) if request.moments is None else request.moments.T
        outs = kernel(p[:w], p[w:w + 5], p[w + 5:w + 8], p[w + 8], p[w + 9:w + 12], p[w + 12:w + 15], p[w + 15],
                      p[w + 16:], moments, copy=True)
        d = dict(zip(kernel.names_out, outs))
        views = buffers.arrays(n)
        for key, view in views.items():
            view[...] = np.asarray(d[key]).T.reshape(view.shape)
        buffers.array[36 * buffers.capacity:36 * buffers.capacity + 2] = (float(np.asarray(d["duration"]).ravel()[0]), n)
        status, k = _first_fault(views)
        if status:
            raise buffers.status_error(status, k, MESSAGES[status], str)
