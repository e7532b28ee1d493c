"""The exported C planner loaded through ctypes (``tvdcm_planner_plan_packed``).

One :class:`CPlannerLibrary` owns one ``tvdcm_planner`` workspace (created once, destroyed with the
object) and writes each plan into the caller's :class:`~tvdcm_ocp.compiled.buffers.PlanBuffers`.
A status other than TVDCM_OK is raised as the library reports it: its code, message and the packed
number or sample at fault (``tvdcm_planner_error_index``).
"""

from __future__ import annotations

import ctypes
import weakref
from pathlib import Path

from tvdcm_ocp.compiled.buffers import SAMPLES, PlanBuffers, result_doubles
from tvdcm_ocp.compiled.request import PlanRequest, field_of, packed_size
from tvdcm_ocp.errors import CodegenError, ConfigError

_SIGNATURES = (
    ("tvdcm_planner_create", ctypes.c_void_p, []),
    ("tvdcm_planner_destroy", None, [ctypes.c_void_p]),
    ("tvdcm_plan_result_bytes", ctypes.c_size_t, []),
    ("tvdcm_status_string", ctypes.c_char_p, [ctypes.c_int]),
    ("tvdcm_planner_error_index", ctypes.c_int, [ctypes.c_void_p]),
    ("tvdcm_planner_plan_packed", ctypes.c_int,
     [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p]),
)


class CPlannerLibrary:
    """The C planner library for S footsteps and plans of up to ``capacity`` samples."""

    def __init__(self, library: Path, n_steps: int, capacity: int, min_samples: int):
        lib = ctypes.CDLL(str(library))
        for name, result, args in _SIGNATURES:
            getattr(lib, name).restype = result
            getattr(lib, name).argtypes = args
        if lib.tvdcm_plan_result_bytes() != 8 * result_doubles(capacity):
            raise CodegenError(f"{library}: its plan layout is not that of {capacity} samples")
        self.handle = lib.tvdcm_planner_create()
        if not self.handle:
            raise MemoryError("tvdcm_planner_create")
        self._finalizer = weakref.finalize(self, lib.tvdcm_planner_destroy, self.handle)
        self._lib, self.n_steps, self.capacity, self.min_samples = lib, int(n_steps), int(capacity), int(min_samples)
        self._call = lib.tvdcm_planner_plan_packed

    def plan_into(self, buffers: PlanBuffers, request: PlanRequest) -> None:
        """Plan ``request`` into ``buffers``; raise the library's refusal (ConfigError naming the
        field) or inadmissibility (InadmissiblePlanError naming the footstep and time)."""
        if buffers.capacity != self.capacity:
            raise ConfigError("buffers", f"hold {buffers.capacity} samples, this planner writes {self.capacity}")
        if request.packed.shape != (packed_size(self.n_steps),):
            raise ConfigError("footsteps.steps", f"this planner takes {self.n_steps} steps")
        moments = request.moments
        status = self._call(self.handle, request.packed.ctypes.data, None if moments is None else moments.ctypes.data,
                            0 if moments is None else moments.shape[0], buffers.address)
        if status:
            index = self._lib.tvdcm_planner_error_index(self.handle)
            message = self._lib.tvdcm_status_string(status).decode()
            if status == SAMPLES:
                message += f" = [{self.min_samples}, {self.capacity}]"
            raise buffers.status_error(status, index, message, lambda i: field_of(i, self.n_steps))
