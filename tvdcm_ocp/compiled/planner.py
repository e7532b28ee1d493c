"""The planner as one compiled kernel: footsteps -> :class:`~tvdcm_ocp.planning.plan.Plan`.

Layer 3.5. Joins layer 2 (:func:`tvdcm_ocp.planning.pipeline_casadi.plan_function`, the whole planner as
a CasADi Function) and layer 3 (:mod:`tvdcm_ocp.codegen`, which compiles it), so it lives here.
The numbers are those of :func:`tvdcm_ocp.planning.planner.plan_walk` and, with an MPC window,
of :func:`tvdcm_ocp.planning.mpc.plan_with_mpc` (Riccati solver).

A kernel is built for a fixed number of footsteps S, grid size n and MPC window N; the
footstep plan's durations and dt must give exactly n samples.

Compiled mode calls the C planner that ``tvdcm export-c`` writes (the stages of
:func:`~tvdcm_ocp.planning.pipeline_casadi.c_stages` and the driver ``tvdcm_planner.c``: the
reverse-time plan and the MPC window with ``plan_function``'s floating-point operations, the same
bits; the forward CoM and the outputs within ~2e-14 relative) through ctypes: the request goes in as one
packed array, the C writes every plan array once into one numpy buffer (a fresh one, or one
whose earlier Plan is gone), and the :class:`Plan` holds views of it (no copies). The library is cached under a key of the planner's
own inputs (steps, samples, window, block size, the generator's source digest, CasADi version,
compiler, flags): a process that finds it builds no CasADi graph and generates no C. VM mode
(or no C compiler) evaluates ``plan_function`` on CasADi's virtual machine.
"""

from __future__ import annotations

import ctypes
import math
import struct
import sys
import dataclasses
import weakref
from pathlib import Path

import numpy as np

import tvdcm_ocp
from tvdcm_ocp.codegen import DEFAULT_FLAGS, BuildInfo, CodegenOptions, CompiledKernel, build_library, sources_digest
from tvdcm_ocp.errors import ConfigError, InadmissiblePlanError
from tvdcm_ocp.planning.pipeline_casadi import C_BLOCK, plan_function
from tvdcm_ocp.planning.mpc_problem import MpcParams
from tvdcm_ocp.planning.plan import Plan
from tvdcm_ocp.planning.planner import PlannerParams, initial_com
from tvdcm_ocp.planning.references_casadi import n_samples, pack_params, pack_window, window_size, window_values
from tvdcm_ocp.references.com_height import NO_DESCENT, ComHeightDescent
from tvdcm_ocp.references.footsteps import FootstepPlan


def mpc_weight_vector(mpc: MpcParams | None) -> np.ndarray:
    """The kernel's MPC weight input [q, r, f_pos, f_vel] of eq. 19 (unused without MPC) (4,)."""
    mpc = mpc or MpcParams()
    return np.array([mpc.vrp_weight, mpc.input_weight, mpc.terminal_dcm_weight, mpc.terminal_dcm_velocity_weight])


def mpc_horizon(mpc: MpcParams | None) -> int:
    """The MPC window N, 0 without MPC."""
    return 0 if mpc is None else mpc.horizon


_PACKAGE = Path(tvdcm_ocp.__file__).parent
# The code that generates the C planner: its digest is part of the library's cache key.
GENERATOR_SOURCES = tuple(_PACKAGE / p for p in (
    "planning/pipeline_casadi.py", "planning/references_casadi.py", "planning/riccati.py", "dynamics/symbolic.py",
    "compiled/c_sources.py", "compiled/c_planner/tvdcm_planner.c", "compiled/c_planner/tvdcm_planner.h"))
# With the default flags the planner library is built as the exported Makefile builds it: -O3
# vectorises the stages' stores, -fno-math-errno makes sqrt one instruction, -fno-semantic-interposition
# lets the driver call the stages directly (not through the PLT); same numbers as -O2.
PLANNER_FLAGS: tuple[str, ...] = ("-O3", "-fno-math-errno", "-fPIC", "-shared", "-fno-semantic-interposition")
RING = 4  # result buffers kept for reuse once no Plan views them (a controller holds its last plan or two)
_STATUS_CONFIG = {-3: "planner.dt", -4: "footsteps.steps", -5: "planner.dt"}


def c_planner_key(n_steps: int, n: int, horizon: int, descent: float = 0.0) -> dict:
    """What the compiled planner library is made from (without compiler, flags and CasADi version,
    which :func:`~tvdcm_ocp.codegen.build_library` adds): the cache key's own inputs. The CoM
    height's early descent (a build-time constant) enters only when there is one."""
    key = {"kind": "tvdcm_c_planner", "n_steps": int(n_steps), "n": int(n), "mpc_horizon": int(horizon),
           "block": C_BLOCK, "generator": sources_digest(GENERATOR_SOURCES)}
    if descent:
        key["com_height_descent"] = float(descent)
    return key


def _initial_com_values(footsteps: FootstepPlan, com_height: float) -> tuple[float, float, float]:
    """:func:`~tvdcm_ocp.planning.planner.initial_com` on floats (the same operations) [m]."""
    left, right = footsteps.initial_left, footsteps.initial_right
    forward = footsteps.sole.center_offset
    cl, sl, cr, sr = math.cos(left.yaw), math.sin(left.yaw), math.cos(right.yaw), math.sin(right.yaw)
    x = 0.5 * ((left.x + cl * forward - sl * 0.0) + (right.x + cr * forward - sr * 0.0))
    y = 0.5 * ((left.y + sl * forward + cl * 0.0) + (right.y + sr * forward + cr * 0.0))
    return x, y, com_height + 0.5 * (left.z + right.z)


def _write_c_planner(n_steps: int, n: int, horizon: int, folder: Path, descent: float = 0.0) -> list[Path]:
    from tvdcm_ocp.compiled.c_sources import write_c_planner  # CasADi code generation: only on a cache miss

    write_c_planner(folder, n_steps, n, horizon, descent)
    return [folder / "tvdcm_kernel.c", folder / "tvdcm_planner.c"]


class _CLibrary:
    """The loaded C planner: one tvdcm_planner workspace, the packed-input buffer, the call."""

    def __init__(self, library: Path, n_steps: int, n: int):
        lib = ctypes.CDLL(str(library))
        for name, res, args in (("tvdcm_planner_create", ctypes.c_void_p, []),
                                ("tvdcm_planner_destroy", None, [ctypes.c_void_p]),
                                ("tvdcm_plan_result_bytes", ctypes.c_size_t, []),
                                ("tvdcm_status_string", ctypes.c_char_p, [ctypes.c_int]),
                                ("tvdcm_planner_plan_packed", ctypes.c_int,
                                 [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p])):
            getattr(lib, name).restype = res
            getattr(lib, name).argtypes = args
        # tvdcm_plan_result: t, omega, omega_dot, alpha (n); zmp .. com_height_ref (10 x (n, 3));
        # phase, step_index (n); duration (1); dcm_rk2, dcm_dot_rk2, vrp_rk2 (3 x (n, 3))
        self.result_doubles = 45 * n + 1
        if lib.tvdcm_plan_result_bytes() != 8 * self.result_doubles:
            raise ConfigError("planner.backend", f"{library}: unexpected plan layout")
        self.handle = lib.tvdcm_planner_create()
        if not self.handle:
            raise MemoryError("tvdcm_planner_create")
        self._finalizer = weakref.finalize(self, lib.tvdcm_planner_destroy, self.handle)
        self.lib, self.n = lib, n
        self.status_string = lib.tvdcm_status_string
        self.call = lib.tvdcm_planner_plan_packed
        self.window = window_size(n_steps)
        self.packed = np.zeros(self.window + 20)  # window, params (5), com0, constant, dcm0, dcm_dot0, from_plan, weights
        self.packed_ptr = self.packed.ctypes.data
        self.pack = struct.Struct(f"{self.window + 16}d").pack_into  # all but the weights, set once
        self.mpc_samples = None  # np.int64(N + 1), set by the planner
        # every buffer allocated (and its pages faulted in) here, not on the control tick that first
        # needs it: a fresh 45 N-double buffer costs the C call some 100 page faults (0.2-0.3 ms)
        self._slots: list[_Slot] = [_Slot(self.result_doubles, n) for _ in range(RING)]
        self._next = 0

    def slot(self) -> "_Slot":
        """A result buffer with its views that no Plan uses any more, else a new one."""
        for slot in self._slots:
            if slot.free():
                return slot
        slot = _Slot(self.result_doubles, self.n)  # every cached buffer is held: forget one (its Plans keep theirs)
        self._slots[self._next] = slot
        self._next = (self._next + 1) % RING
        return slot


class _Slot:
    """One tvdcm_plan_result buffer, its address and its field views (N,) or (N, 3).

    A Plan's arrays are these views (or new views of the buffer, whose base numpy collapses to the
    buffer itself), so while any Plan, array or slice of this buffer lives, the buffer's or a
    view's reference count is above the one recorded here: only then is the slot handed out
    again, and the C overwrites memory nobody can read any more (warm in the cache, no allocation,
    no view construction: about 10 µs per plan)."""

    def __init__(self, doubles: int, n: int):
        self.buf = np.empty(doubles)
        self.buf.fill(0.0)  # the pages faulted in now
        self.ptr = self.buf.ctypes.data
        b = self.buf
        self.views = (*b[:4 * n].reshape(4, n), *b[4 * n:34 * n].reshape(10, n, 3), *b[34 * n:36 * n].reshape(2, n),
                      *b[36 * n + 1:].reshape(3, n, 3))
        del b
        names = ("t", "omega", "omega_dot", "alpha", "zmp", "ecmp", "vrp", "dcm", "dcm_dot", "com", "com_dot",
                 "com_ddot", "force", "com_height_ref")
        self.fields = dict(zip(names, self.views))  # a Plan's array fields that are views as they stand
        self.phase, self.step_index = self.views[14], self.views[15]
        self.rk2 = self.views[16:]  # dcm_rk2, dcm_dot_rk2, vrp_rk2
        self._objects = (self.buf, *self.views)
        self._refs = self._counts()  # the counts with nobody but this slot holding the buffer

    def _counts(self) -> list[int]:
        """Reference counts of the buffer and each view, the same expression at recording and checking
        (one map in C: the check runs on every plan)."""
        return list(map(sys.getrefcount, self._objects))

    def free(self) -> bool:
        return self._counts() == self._refs


class CompiledPlanner:
    """``plan(footsteps, params) -> Plan`` evaluated by one compiled (or VM) kernel.

    Example::

        planner = CompiledPlanner.for_footsteps(footsteps, params, MpcParams(horizon=100))
        plan = planner.plan(footsteps, params, dcm0=measured_dcm, dcm_dot0=measured_dcm_dot)
    """

    def __init__(self, n_steps: int, n: int, mpc: MpcParams | None = None, options: CodegenOptions = CodegenOptions(),
                 descent: ComHeightDescent = NO_DESCENT):
        horizon = mpc_horizon(mpc)
        if not isinstance(descent, ComHeightDescent):
            raise ConfigError("planner.com_height_descent", f"must be a ComHeightDescent, got {descent!r}")
        self.descent = descent
        f = descent.fraction
        if horizon > n - 1:
            raise ConfigError("mpc.horizon", f"window of {horizon} steps needs {horizon + 1} samples, "
                                             f"the plan has {n}")
        self.n_steps, self.n, self.mpc, self.horizon = int(n_steps), int(n), mpc, horizon
        self._weights = mpc_weight_vector(mpc)
        self.kernel: CompiledKernel | None = None  # the VM path (mode "vm", or no C compiler)
        self._c: _CLibrary | None = None
        if options.flags == DEFAULT_FLAGS:
            options = dataclasses.replace(options, flags=PLANNER_FLAGS)
        info = build_library("tvdcm_c_planner", c_planner_key(self.n_steps, self.n, horizon, f),
                             lambda folder: _write_c_planner(self.n_steps, self.n, horizon, folder, f), options)
        if info.mode == "compiled":
            self._info = info
            self._c = _CLibrary(info.library, self.n_steps, self.n)
            self._c.packed[-4:] = self._weights
            self._c.mpc_samples = np.int64(horizon + 1)
        else:
            self.kernel = CompiledKernel.build(plan_function(self.n_steps, self.n, horizon, f), CodegenOptions(mode="vm"))
            self._info = BuildInfo("tvdcm_plan", "vm")

    @classmethod
    def for_footsteps(cls, footsteps: FootstepPlan, params: PlannerParams, mpc: MpcParams | None = None,
                      options: CodegenOptions = CodegenOptions()) -> "CompiledPlanner":
        """A planner sized for this footstep plan (number of steps, grid size)."""
        return cls(len(footsteps.steps), n_samples(footsteps.duration, params.dt), mpc, options,
                   params.com_height_descent)

    @property
    def info(self) -> BuildInfo:
        """How the planner was built: mode "compiled" (library, cache hit or built) or "vm"."""
        return self._info

    def _check(self, footsteps: FootstepPlan, params: PlannerParams) -> None:
        if len(footsteps.steps) != self.n_steps:
            raise ConfigError("footsteps.steps",
                              f"this compiled planner takes {self.n_steps} steps, got {len(footsteps.steps)}")
        if params.moments is not None:
            raise ConfigError("planner.moments", "desired moments are not supported by the compiled planner")
        if params.com_height_descent is not self.descent and params.com_height_descent != self.descent:
            raise ConfigError("planner.com_height_descent",
                              f"this compiled planner was built for {self.descent}, got {params.com_height_descent}")
        if self._c is None:  # the C library checks the sample count itself (TVDCM_ERR_SAMPLES)
            self._check_samples(footsteps, params)

    def _check_samples(self, footsteps: FootstepPlan, params: PlannerParams) -> None:
        n = n_samples(footsteps.duration, params.dt)
        if n != self.n:
            raise ConfigError("planner.dt", f"the footstep plan gives {n} samples, this compiled planner {self.n}")

    def plan(self, footsteps: FootstepPlan, params: PlannerParams, com0=None, dcm0=None, dcm_dot0=None) -> Plan:
        """The plan (and, with an MPC window, the blended plan) of ``footsteps``.

        com0: initial CoM (3,) [m], default above the middle of the initial soles at the nominal
        height; dcm0, dcm_dot0: measured DCM state (3,) for the MPC, default the reverse-time
        plan's own sample 0 (then the MPC returns the plan).
        """
        self._check(footsteps, params)
        if (dcm0 is None) != (dcm_dot0 is None):
            raise ConfigError("dcm_dot0", "give both the DCM and its velocity, or neither")
        if self._c is not None:
            return self._plan_c(footsteps, params, None if com0 is None else np.asarray(com0, dtype=float).ravel(),
                                dcm0, dcm_dot0)
        com0 = initial_com(footsteps, params.com_height) if com0 is None else np.asarray(com0, dtype=float)
        window = pack_window(footsteps)
        from_plan = 1.0 if dcm0 is None else 0.0
        outs = self.kernel(
            window, pack_params(params.dt, params.com_height, params.mass, params.zmp.ds_end, params.zmp.ss_end),
            com0, 1.0 if params.omega_mode == "constant" else 0.0,
            np.zeros(3) if dcm0 is None else dcm0, np.zeros(3) if dcm_dot0 is None else dcm_dot0,
            from_plan, self._weights, copy=True)
        d = dict(zip(self.kernel.names_out, outs))
        self._raise_if_inadmissible(footsteps, params, d)
        row = lambda k: d[k].ravel()  # noqa: E731
        col = lambda k: d[k].T  # noqa: E731
        extra = {}
        if self.horizon:
            extra = {"dcm_rk2": col("dcm_rk2"), "dcm_dot_rk2": col("dcm_dot_rk2"), "vrp_rk2": col("vrp_rk2"),
                     "mpc_samples": np.int64(self.horizon + 1)}
        return Plan(
            t=row("t"), omega=row("omega"), omega_dot=row("omega_dot"), alpha=row("alpha"), zmp=col("zmp"),
            ecmp=col("ecmp"), vrp=col("vrp"), dcm=col("dcm"), dcm_dot=col("dcm_dot"), com=col("com"),
            com_dot=col("com_dot"), com_ddot=col("com_ddot"), force=col("force"),
            com_height_ref=col("com_height_ref"), phase=row("phase").astype(np.int8),
            step_index=row("step_index").astype(np.int32), dt=params.dt, mass=params.mass,
            omega_mode=params.omega_mode, extra=extra)

    def _plan_c(self, footsteps: FootstepPlan, params: PlannerParams, com0: np.ndarray, dcm0, dcm_dot0) -> Plan:
        """The C library's plan: one packed input array in, one result buffer out (one no Plan uses
        any more, :meth:`_CLibrary.slot`), the Plan views it."""
        c = self._c
        values = window_values(footsteps)
        values += (params.dt, params.com_height, params.mass, params.zmp.ds_end, params.zmp.ss_end)
        values += _initial_com_values(footsteps, params.com_height) if com0 is None else com0.tolist()
        values.append(1.0 if params.omega_mode == "constant" else 0.0)
        if dcm0 is None:
            values += (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
        else:
            values += np.asarray(dcm0, dtype=float).tolist()
            values += np.asarray(dcm_dot0, dtype=float).tolist()
            values.append(0.0)
        c.pack(c.packed.data, 0, *values)
        slot = c.slot()
        status = c.call(c.handle, c.packed_ptr, slot.ptr)
        if status != 0:
            self._raise_c_status(status, footsteps, params, slot.buf.copy())
        fields = dict(slot.fields)  # the views by field name, then what differs per plan
        fields["phase"], fields["step_index"] = slot.phase.astype(np.int8), slot.step_index.astype(np.int32)
        fields["dt"], fields["mass"], fields["omega_mode"] = params.dt, params.mass, params.omega_mode
        fields["extra"] = ({"dcm_rk2": slot.rk2[0], "dcm_dot_rk2": slot.rk2[1], "vrp_rk2": slot.rk2[2],
                            "mpc_samples": c.mpc_samples} if self.horizon else {})
        return Plan.from_checked_arrays(fields)

    def _raise_c_status(self, status: int, footsteps, params, buf: np.ndarray) -> None:
        """A C status other than TVDCM_OK as the numpy planner's error (or the request's fault)."""
        message = self._c.status_string(status).decode()
        if status == -5:
            self._check_samples(footsteps, params)  # raises the sample count's ConfigError
        if status in _STATUS_CONFIG:
            raise ConfigError(_STATUS_CONFIG[status], f"the C planner refuses the request: {message}")
        from tvdcm_ocp.planning.planner import plan_walk

        plan_walk(footsteps, params)  # raises the InadmissiblePlanError naming the footstep
        t, omega = buf[:self.n], buf[self.n:2 * self.n]
        bad = int(np.argmax(~np.isfinite(omega) | (omega <= 0))) if status == 2 else 0
        raise InadmissiblePlanError("planner.dt", f"the compiled plan is not finite or has omega <= 0 ({message})",
                                    float(t[bad]))

    @staticmethod
    def _raise_if_inadmissible(footsteps, params, d) -> None:
        """Non-finite or inadmissible numbers never leave: report them as the numpy planner does."""
        ok = all(np.all(np.isfinite(v)) for v in d.values())
        ok = ok and np.all(d["alpha"] > 0) and np.all(d["omega"] > 0)
        if ok:
            return
        from tvdcm_ocp.planning.planner import plan_walk

        plan_walk(footsteps, params)  # raises the InadmissiblePlanError naming the footstep
        bad = int(np.argmax(~np.isfinite(d["omega"].ravel()) | (d["omega"].ravel() <= 0)))
        raise InadmissiblePlanError("planner.dt", "the compiled plan is not finite or has omega <= 0",
                                    float(d["t"].ravel()[bad]))


_PLANNERS: dict[tuple, CompiledPlanner] = {}


def plan_with_backend(footsteps: FootstepPlan, params: PlannerParams, backend: str = "numpy",
                      options: CodegenOptions = CodegenOptions(), mpc: MpcParams | None = None,
                      dcm0=None, dcm_dot0=None) -> Plan:
    """The plan by the backend ``planner.backend`` names (see ``experiments/codegen_config.py``).

    "numpy": :func:`~tvdcm_ocp.planning.planner.plan_walk` (+ :func:`~tvdcm_ocp.planning.mpc.plan_with_mpc`
    with the Riccati solver when ``mpc`` is given); "vm" / "compiled": one
    :class:`CompiledPlanner` kernel, built once per (steps, samples, window, options) and reused.
    All three give the same plan (to 1e-12 without MPC, ~1e-11 with it: eq. 19 is ill-conditioned).
    """
    if backend == "numpy":
        from tvdcm_ocp.planning.planner import plan_walk

        plan = plan_walk(footsteps, params)
        if mpc is not None:
            from tvdcm_ocp.planning.mpc import plan_with_mpc

            plan, _ = plan_with_mpc(plan, mpc, dcm0, dcm_dot0)
        return plan
    if backend not in ("vm", "compiled"):
        raise ConfigError("planner.backend", f"must be one of numpy, vm, compiled; got {backend!r}")
    options = options if backend == "compiled" else CodegenOptions(mode="vm")
    key = (len(footsteps.steps), n_samples(footsteps.duration, params.dt), mpc, options, params.com_height_descent)
    if key not in _PLANNERS:
        _PLANNERS[key] = CompiledPlanner(key[0], key[1], mpc, options, params.com_height_descent)
    return _PLANNERS[key].plan(footsteps, params, dcm0=dcm0, dcm_dot0=dcm_dot0)
