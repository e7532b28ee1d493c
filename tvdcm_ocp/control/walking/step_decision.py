"""The step adjustment's decision path as compiled C (``step_decision.c``), in one library with the
search's generated code (DAQP linked in):

* the touch-down prediction of every single-support tick (the Python reference:
  :func:`~.step_adjustment.predict_touchdown`);
* past the trigger, the search over surfaces and step times with its ranking and each candidate's
  checks (:meth:`~.step_adjustment.StepAdjuster.solve`);
* the touch-down DCM's sensitivity b to the footholds (:func:`~tvdcm_ocp.planning.capture.foot_sensitivity`);
* the adjusted footsteps and their preview, validated (:func:`~.step_adjustment.adjusted_plan` and
  the controller's ``preview``).

Each computes what its Python reference computes, operation for operation in doubles (built with
``-ffp-contract=off``), so both paths choose the same footholds to the bit (tested). It exists for
the control tick's time: an adjusting tick made some 740 Python calls with the decision in Python,
about 215 with it here (cProfile over the recovery walks' adjusting ticks).
"""

from __future__ import annotations

import ctypes
import math
import struct
import weakref
from dataclasses import replace
from pathlib import Path

import numpy as np

from tvdcm_ocp.codegen import CodegenOptions, build_library, bundled_solver_flags, generate_c, packed_inputs
from tvdcm_ocp.codegen import sources_digest
from tvdcm_ocp.control.walking.footstep_update import adjusted_plan, preview
from tvdcm_ocp.control.walking.step_qp import step_search_function
from tvdcm_ocp.errors import CodegenError, ConfigError
from tvdcm_ocp.references.footsteps import FootPose, FootstepPlan, Side, footstep_of, pose_of
from tvdcm_ocp.references.terrain import Terrain

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "step_decision.c"
P_SIZE, S_SIZE, F_SIZE, A_SIZE = 22, 31, 12, 35  # step_decision.c's layouts: prediction in, search in and out,
# adjusted footsteps in
O_CAND, CAND = 7, 6  # prediction out: error, now, constant-omega offset, k, then (d, e, cost, dcm) each
E_OK, E_STEP, E_LANDED, E_PREVIEW_STEP, E_HOLD, E_NOT_FINITE = range(6)  # tvdcm_step_footsteps
R_NO_SURFACE, R_INFEASIBLE, R_EDGE, R_OUTSIDE = 1, 2, 3, 4  # tvdcm_step_search's last reason to refuse
MAX_SURFACES = 64  # candidate surfaces tvdcm_step_search takes (more: the Python path)


def _write_sources(timings: int, folder: Path) -> list[Path]:
    search = folder / "step_adjustment_search.c"
    search.write_text(generate_c(packed_inputs(step_search_function(timings))))
    decision = folder / "step_decision.c"
    decision.write_bytes(SOURCE.read_bytes())
    return [decision, search]


class CompiledStepDecision:
    """The C decision path of one walk's step adjustment (``timings`` step-time candidates).

    Build with :meth:`build` (None where there is no C compiler: the caller keeps the Python path).
    """

    def __init__(self, library: Path, timings: int):
        lib = ctypes.CDLL(str(library))
        vp, lg = ctypes.c_void_p, ctypes.c_long
        lib.tvdcm_step_predict.restype = ctypes.c_int
        lib.tvdcm_step_predict.argtypes = [vp, vp, vp, lg, vp, vp, vp, vp, lg, vp]
        lib.tvdcm_step_search.restype = ctypes.c_int
        lib.tvdcm_step_search.argtypes = [vp, vp, vp, lg, vp, lg, vp, vp, ctypes.c_int, vp]
        lib.tvdcm_step_footsteps.restype = ctypes.c_int
        lib.tvdcm_step_footsteps.argtypes = [vp, vp, lg, vp, lg, vp, vp]
        lib.tvdcm_foot_sensitivity.restype = ctypes.c_int
        lib.tvdcm_foot_sensitivity.argtypes = [vp, vp, vp, lg, ctypes.c_double, lg, vp, lg, ctypes.c_double,
                                               ctypes.c_double, vp]
        lib.tvdcm_step_search_work.argtypes = [ctypes.POINTER(lg), ctypes.POINTER(lg)]
        lib.tvdcm_step_search_checkout.restype = ctypes.c_int
        lib.tvdcm_step_search_release.argtypes = [ctypes.c_int]
        n_iw, n_w = lg(), lg()
        lib.tvdcm_step_search_work(ctypes.byref(n_iw), ctypes.byref(n_w))
        if n_iw.value < 0:
            raise CodegenError(f"{library}: the search takes more arguments than step_decision.c passes")
        self._iw = np.zeros(max(n_iw.value, 1), dtype=np.int64)
        self._w = np.zeros(max(n_w.value, 1))
        self._mem = lib.tvdcm_step_search_checkout()
        if self._mem < 0:
            raise CodegenError(f"{library}: no memory for the step adjustment search (checkout)")
        self._finalizer = weakref.finalize(self, lib.tvdcm_step_search_release, self._mem)
        self.lib, self.timings = lib, timings
        self._predict, self._search = lib.tvdcm_step_predict, lib.tvdcm_step_search
        self._pin = (ctypes.c_double * P_SIZE)()
        self._sin = (ctypes.c_double * S_SIZE)()
        self._pout = (ctypes.c_double * (O_CAND + CAND * timings))()
        self._sout = (ctypes.c_double * F_SIZE)()
        self._ptrs = tuple(ctypes.addressof(b) for b in (self._pin, self._sin, self._pout, self._sout))
        self._iw_ptr, self._w_ptr = self._iw.ctypes.data, self._w.ctypes.data
        self._pack_p, self._pack_s = struct.Struct(f"{P_SIZE}d").pack_into, struct.Struct(f"{S_SIZE}d").pack_into
        self._head = struct.Struct(f"{O_CAND}d").unpack_from
        self._result = struct.Struct(f"{F_SIZE}d").unpack_from
        self._candidates = [struct.Struct(f"{CAND * k}d").unpack_from for k in range(timings + 1)]
        self._plan = None  # (plan, rk2, vrp (n, 3) C-contiguous, pointers)
        self._rate = None  # (RateIntegral, pointers to its t, s, slope, cumulative, their size, those arrays)
        self._terrain = None  # (terrain, boxes (B, 6), pointer)
        self._footsteps = lib.tvdcm_step_footsteps
        self._ain = (ctypes.c_double * A_SIZE)()
        self._pack_a = struct.Struct(f"{A_SIZE}d").pack_into
        self._where = ctypes.c_long()
        self._where_ptr = ctypes.addressof(self._where)
        self._steps_buffers = {}  # m -> (steps in (m, 7), out (1 + 5 m), pack, unpack, pointers)
        self._sensitivity_buffers = {}  # S -> (steps (S, 3), b (2 + S), pack, unpack, pointers)
        self._sensitivity = lib.tvdcm_foot_sensitivity
        self._grid = None  # (plan, pointers to its t, omega, omega_dot and their size, those arrays)

    @classmethod
    def build(cls, timings: int, options: CodegenOptions = CodegenOptions()) -> "CompiledStepDecision | None":
        """The library for ``timings`` candidates (cached like every kernel), None in VM mode or
        without a C compiler. CodegenError when the compiler fails."""
        parts = {"kind": "tvdcm_step_decision", "timings": int(timings),
                 "generator": sources_digest([SOURCE, HERE / "step_qp.py", Path(__file__)])}
        flags = tuple(f for f in options.flags if f != "-ffast-math") + ("-ffp-contract=off",)
        opts = replace(options, flags=flags, link_flags=options.link_flags + bundled_solver_flags("daqp"))
        info = build_library("tvdcm_step_decision", parts, lambda folder: _write_sources(timings, folder), opts)
        return cls(info.library, timings) if info.mode == "compiled" else None

    def _plan_arrays(self, plan) -> tuple[int, int, int]:
        cached = self._plan
        if cached is None or cached[0] is not plan:
            rk2 = np.ascontiguousarray(plan.extra["dcm_rk2"], dtype=float)
            vrp = np.ascontiguousarray(plan.extra["vrp_rk2"], dtype=float)
            self._plan = cached = (plan, rk2, vrp, (rk2.ctypes.data, vrp.ctypes.data, int(rk2.shape[0])))
        return cached[3]

    def predict(self, plan, rate, values: tuple) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """((error x, y, offset now x, y, constant-omega offset x, y, k), candidates flat) with
        ``values`` the prediction's P_SIZE inputs in step_decision.c's order and ``rate`` the
        :class:`~tvdcm_ocp.planning.capture.RateIntegral` of the plan."""
        rk2, vrp, n = self._plan_arrays(plan)
        if self._rate is None or self._rate[0] is not rate:
            arrays = tuple(np.ascontiguousarray(a, dtype=float) for a in (rate.t, rate.s, rate.slope, rate.cumulative))
            self._rate = (rate, tuple(a.ctypes.data for a in arrays), int(rate.t.size), arrays)
        (t, s, slope, cumulative), nr = self._rate[1], self._rate[2]
        pin, _, pout, _ = self._ptrs
        self._pack_p(self._pin, 0, *values)
        if self._predict(pin, rk2, vrp, n, t, s, slope, cumulative, nr, pout):
            raise CodegenError(f"tvdcm_step_predict: timings {values[19]} outside 1 .. 20")
        head = self._head(self._pout)
        return head, self._candidates[int(head[6])](self._pout, 8 * O_CAND)

    def sensitivity(self, footsteps: FootstepPlan, plan, k: int, zmp) -> tuple[float, ...]:
        """b (2 + S,) of :func:`~tvdcm_ocp.planning.capture.foot_sensitivity` for ``plan``'s DCM at
        sample k and its footsteps, in C (the same numbers)."""
        zmp.check_within(footsteps)
        n_steps = len(footsteps.steps)
        buffers = self._sensitivity_buffers.get(n_steps)
        if buffers is None:
            steps, b = (ctypes.c_double * max(3 * n_steps, 1))(), (ctypes.c_double * (2 + n_steps))()
            buffers = (steps, b, struct.Struct(f"{3 * n_steps}d").pack_into, struct.Struct(f"{2 + n_steps}d").unpack_from,
                       ctypes.addressof(steps), ctypes.addressof(b))
            self._sensitivity_buffers[n_steps] = buffers
        steps, b, pack, unpack, steps_ptr, b_ptr = buffers
        left, flat = Side.LEFT, []
        for s in footsteps.steps:
            flat += (0.0 if s.side is left else 1.0, s.ds_duration, s.ss_duration)
        pack(steps, 0, *flat)
        arrays = self._grid_arrays(plan)
        if self._sensitivity(*arrays, plan.dt, k, steps_ptr, n_steps, footsteps.final_ds_duration,
                             footsteps.final_hold, b_ptr):
            raise ValueError(f"sample {k} outside the plan's 0 .. {plan.n - 1}, or more than 126 footsteps")
        return unpack(b)

    def _grid_arrays(self, plan) -> tuple[int, int, int, int]:
        cached = self._grid
        if cached is None or cached[0] is not plan:
            arrays = tuple(np.ascontiguousarray(a, dtype=float) for a in (plan.t, plan.omega, plan.omega_dot))
            self._grid = cached = (plan, (*(a.ctypes.data for a in arrays), int(arrays[0].size)), arrays)
        return cached[1]

    def _boxes(self, terrain: Terrain | None) -> tuple[int, int]:
        cached = self._terrain
        if cached is None or cached[0] is not terrain:
            rows = [(float(b.center[0]), float(b.center[1]), float(b.yaw), float(b.size[0]), float(b.size[1]),
                     float(b.height)) for b in (terrain.boxes if terrain is not None else ())]
            boxes = np.array(rows, dtype=float).reshape(-1, 6)
            self._terrain = cached = (terrain, boxes, boxes.ctypes.data if boxes.size else 0, len(rows))
        return cached[2], cached[3]

    def search(self, values: tuple, terrain: Terrain | None, near: tuple[int, int]) -> tuple[float, ...]:
        """step_decision.c's search out (status, QPs, cost, x (4), candidate, surface, reason, its
        surface, its value) for the S_SIZE inputs ``values`` and the candidates of the last
        :meth:`predict`; ``near``: (address, size) of the candidate surfaces' box indices (int64, -1
        the ground), kept alive by the caller."""
        boxes, n_boxes = self._boxes(terrain)
        pin, sin, pout, sout = self._ptrs
        self._pack_s(self._sin, 0, *values)
        status = self._search(sin, pout, boxes, n_boxes, near[0], near[1], self._iw_ptr, self._w_ptr, self._mem, sout)
        if status < -1:
            raise CodegenError("tvdcm_step_search: candidates or surfaces out of range")
        return (float(status),) + self._result(self._sout)[1:] if status < 0 else self._result(self._sout)


    def adjusted(self, footsteps: FootstepPlan, step: int, poses: tuple[FootPose, ...], ss_duration: float,
                 shift: dict, terrain: Terrain | None, landed: tuple[FootPose, FootPose], n_preview: int,
                 duration: float) -> tuple[FootstepPlan, FootstepPlan]:
        """(walk, preview): :func:`~.step_adjustment.adjusted_plan` of these arguments and the
        controller's ``preview(walk, step, landed, n_preview, duration)``, the same plans, with
        their numbers and checks in C (the same ConfigError where one fails)."""
        walk_steps = footsteps.steps
        m = len(walk_steps) - step
        buffers = self._steps_buffers.get(m)
        if buffers is None:
            steps_in, out = (ctypes.c_double * (7 * m))(), (ctypes.c_double * (1 + 5 * m))()
            buffers = (steps_in, out, struct.Struct(f"{7 * m}d").pack_into, struct.Struct(f"{1 + 5 * m}d").unpack_from,
                       ctypes.addressof(steps_in), ctypes.addressof(out))
            self._steps_buffers[m] = buffers
        steps_in, out, pack, unpack, steps_ptr, out_ptr = buffers
        flat, left = [], Side.LEFT
        for s in walk_steps[step:]:
            p = s.pose
            flat += (0.0 if s.side is left else 1.0, p.x, p.y, p.z, p.yaw, s.ds_duration, s.ss_duration)
        pack(steps_in, 0, *flat)
        feet = {Side.LEFT: footsteps.initial_left, Side.RIGHT: footsteps.initial_right}
        for s in walk_steps[:step]:
            feet[s.side] = s.pose
        (a, b) = feet[Side.LEFT], feet[Side.RIGHT]
        sole = footsteps.sole
        first = poses[0]
        second = poses[1] if len(poses) > 1 else first
        sl, sr = shift.get(Side.LEFT), shift.get(Side.RIGHT)
        self._pack_a(self._ain, 0, sole.heel, sole.toe, sole.width, a.x, a.y, a.yaw, b.x, b.y, b.yaw,
                     landed[0].x, landed[0].y, landed[0].yaw, landed[1].x, landed[1].y, landed[1].yaw, len(poses),
                     first.x, first.y, first.z, first.yaw, second.x, second.y, second.z, second.yaw,
                     0.0 if sl is None else 1.0, *((0.0, 0.0) if sl is None else (float(sl[0]), float(sl[1]))),
                     0.0 if sr is None else 1.0, *((0.0, 0.0) if sr is None else (float(sr[0]), float(sr[1]))),
                     ss_duration, n_preview, footsteps.final_ds_duration, footsteps.final_hold, duration)
        boxes, n_boxes = self._boxes(terrain)
        code = self._footsteps(ctypes.addressof(self._ain), steps_ptr, m, boxes, n_boxes, out_ptr, self._where_ptr)
        where = self._where.value
        if code == E_NOT_FINITE:  # the Python path names the field
            walk = adjusted_plan(footsteps, step, poses, ss_duration, shift, terrain)
            return walk, preview(walk, step, landed, n_preview, duration)
        values = unpack(out)
        new = list(walk_steps[step:])
        for i in range(m):
            x, y, z, yaw, changed = values[1 + 5 * i:6 + 5 * i]
            if changed:
                s = new[i]
                pose = poses[i] if i < len(poses) else pose_of(x, y, z, yaw)
                new[i] = footstep_of(s.side, pose, s.ds_duration, ss_duration if i == 0 else s.ss_duration)
        if code == E_STEP or code == E_PREVIEW_STEP:
            s = new[where]
            index = step + where if code == E_STEP else where
            raise ConfigError(f"footsteps.steps[{index}]",
                              f"{s.side.value} sole overlaps the {s.side.other.value} (stance) sole")
        if code == E_HOLD:
            raise ConfigError("footsteps.final_hold", f"must be non-negative, got {values[0]:g}")
        if code == E_LANDED:
            raise ConfigError("footsteps.initial", "left and right soles overlap")
        walk = FootstepPlan._unchecked(footsteps.initial_left, footsteps.initial_right,
                                       walk_steps[:step] + tuple(new), sole, footsteps.final_ds_duration,
                                       footsteps.final_hold)
        return walk, FootstepPlan._unchecked(landed[0], landed[1], tuple(new[:n_preview]), sole,
                                             footsteps.final_ds_duration, values[0])


def candidate_tuples(flat: tuple[float, ...]) -> list[tuple[float, tuple[float, float], float, tuple[float, float]]]:
    """The prediction's candidates as the Python path's (duration, e, time cost, predicted DCM)."""
    return [(flat[i], (flat[i + 1], flat[i + 2]), flat[i + 3], (flat[i + 4], flat[i + 5]))
            for i in range(0, len(flat), CAND)]


def residual(b: tuple[float, float], x, e) -> float:
    """|b_1 d_1 + b_2 d_2 - e| [m], as StepAdjuster.solve reports it."""
    return math.hypot(b[0] * x[0] + b[1] * x[2] - e[0], b[0] * x[1] + b[1] * x[3] - e[1])
