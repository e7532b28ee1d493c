"""The planner as one compiled library: footsteps -> :class:`~tvdcm_ocp.planning.plan.Plan`.

Layer 3.5. Joins layer 2 (the planner's CasADi Functions, :mod:`tvdcm_ocp.planning.pipeline_casadi`)
and layer 3 (:mod:`tvdcm_ocp.codegen`, which compiles them), so it lives here. The numbers are those
of :func:`tvdcm_ocp.planning.planner.plan_walk` and, with an MPC window, of
:func:`tvdcm_ocp.planning.mpc.plan_with_mpc` (Riccati solver); desired moments (eq. 14) included.

A planner is built for S footsteps, plans of up to ``capacity`` samples and an MPC window N; a
request may have any sample count in [max(3, N + 1), capacity].

Compiled mode calls the C planner that ``tvdcm export-c`` writes (the stages of
:func:`~tvdcm_ocp.planning.pipeline_casadi.c_stages` and the driver ``tvdcm_planner.c``: the
same floating-point operations as ``plan_function`` but for the compiler's freedom in the outputs)
through ctypes: the request goes in packed (:class:`~tvdcm_ocp.compiled.request.PlanRequest`), the
C writes every plan array once into :class:`~tvdcm_ocp.compiled.buffers.PlanBuffers`, and the Plan
views them. :meth:`CompiledPlanner.plan` plans into fresh buffers (every Plan owns its memory);
:meth:`CompiledPlanner.plan_into` into the caller's (no allocation). The library is cached under a
key of the planner's own inputs (steps, capacity, window, block size, the generator's source
digest, CasADi version, compiler, flags): a process that finds it builds no CasADi graph and
generates no C. VM mode (or no C compiler) evaluates ``plan_function`` on CasADi's virtual machine.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import tvdcm_ocp
from tvdcm_ocp.codegen import DEFAULT_FLAGS, BuildInfo, CodegenOptions, build_library, sources_digest
from tvdcm_ocp.compiled.buffers import PlanBuffers
from tvdcm_ocp.compiled.c_library import CPlannerLibrary
from tvdcm_ocp.compiled.request import PlanRequest, mpc_weight_vector
from tvdcm_ocp.compiled.vm import VmPlanner
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.planning.mpc_problem import MpcParams
from tvdcm_ocp.planning.pipeline_casadi import C_BLOCK
from tvdcm_ocp.planning.plan import Plan
from tvdcm_ocp.planning.planner import PlannerParams
from tvdcm_ocp.planning.references_casadi import n_samples
from tvdcm_ocp.references.com_height import NO_DESCENT, ComHeightDescent
from tvdcm_ocp.references.footsteps import FootstepPlan

_PACKAGE = Path(tvdcm_ocp.__file__).parent
# The code that generates the C planner: its digest is part of the library's cache key.
GENERATOR_SOURCES = tuple(_PACKAGE / p for p in (
    "planning/pipeline_casadi.py", "planning/references_casadi.py", "planning/riccati.py", "dynamics/symbolic.py",
    "compiled/c_sources.py", "compiled/c_planner/tvdcm_planner.c", "compiled/c_planner/tvdcm_planner.h"))
# With the default flags the planner library is built as the exported Makefile builds it (-O3,
# -fno-math-errno: sqrt is one instruction); same numbers as -O2.
PLANNER_FLAGS: tuple[str, ...] = ("-O3", "-fno-math-errno", "-fPIC", "-shared", "-fno-semantic-interposition")


def mpc_horizon(mpc: MpcParams | None) -> int:
    """The MPC window N, 0 without MPC."""
    return 0 if mpc is None else mpc.horizon


def c_planner_key(n_steps: int, capacity: int, horizon: int, descent: float = 0.0) -> dict:
    """What the compiled planner library is made from (without compiler, flags and CasADi version,
    which :func:`~tvdcm_ocp.codegen.build_library` adds): the cache key's own inputs. The CoM
    height's early descent (a build-time constant) enters only when there is one."""
    key = {"kind": "tvdcm_c_planner", "n_steps": int(n_steps), "capacity": int(capacity), "mpc_horizon": int(horizon),
           "block": C_BLOCK, "generator": sources_digest(GENERATOR_SOURCES)}
    if descent:
        key["com_height_descent"] = float(descent)
    return key


def _write_c_planner(n_steps: int, capacity: int, horizon: int, folder: Path, descent: float = 0.0) -> list[Path]:
    from tvdcm_ocp.compiled.c_sources import write_c_planner  # CasADi code generation: only on a cache miss

    write_c_planner(folder, n_steps, capacity, horizon, descent)
    return [folder / "tvdcm_planner.c"]  # the generated stages are in its translation unit


class CompiledPlanner:
    """``plan(footsteps, params) -> Plan`` by the compiled C planner (or CasADi's VM).

    Example::

        planner = CompiledPlanner.for_footsteps(footsteps, params, MpcParams(horizon=100))
        plan = planner.plan(footsteps, params, dcm0=measured_dcm, dcm_dot0=measured_dcm_dot)
        buffers = planner.buffers()                   # or reuse memory explicitly:
        plan = planner.plan_into(buffers, footsteps, params)   # valid until buffers are reused

    Attributes:
        n_steps: footsteps per plan; capacity: the most samples of a plan; horizon: the MPC window N;
        mpc: its weights (None: no MPC); descent: the CoM height's early descent (build-time).
    """

    def __init__(self, n_steps: int, capacity: int, mpc: MpcParams | None = None,
                 options: CodegenOptions = CodegenOptions(), descent: ComHeightDescent = NO_DESCENT):
        if not isinstance(descent, ComHeightDescent):
            raise ConfigError("planner.com_height_descent", f"must be a ComHeightDescent, got {descent!r}")
        horizon = mpc_horizon(mpc)
        if int(capacity) != capacity or capacity < 3:
            raise ConfigError("capacity", f"must be an integer >= 3 samples, got {capacity!r}")
        if horizon > capacity - 1:
            raise ConfigError("mpc.horizon", f"window of {horizon} steps needs {horizon + 1} samples, "
                                             f"the plan has {capacity}")
        self.n_steps, self.capacity, self.mpc, self.horizon = int(n_steps), int(capacity), mpc, horizon
        self.descent = descent
        if options.flags == DEFAULT_FLAGS:
            options = dataclasses.replace(options, flags=PLANNER_FLAGS)
        f = descent.fraction
        info = build_library("tvdcm_c_planner", c_planner_key(self.n_steps, self.capacity, horizon, f),
                             lambda folder: _write_c_planner(self.n_steps, self.capacity, horizon, folder, f), options)
        if info.mode == "compiled":
            self._backend = CPlannerLibrary(info.library, self.n_steps, self.capacity, max(3, horizon + 1))
        else:
            self._backend = VmPlanner(self.n_steps, self.capacity, horizon, f)
            info = BuildInfo("tvdcm_plan", "vm")
        self._info = info

    @classmethod
    def for_footsteps(cls, footsteps: FootstepPlan, params: PlannerParams, mpc: MpcParams | None = None,
                      options: CodegenOptions = CodegenOptions()) -> "CompiledPlanner":
        """A planner sized for this footstep plan (number of steps, its sample count as capacity)."""
        return cls(len(footsteps.steps), n_samples(footsteps.duration, params.dt), mpc, options,
                   params.com_height_descent)

    @property
    def info(self) -> BuildInfo:
        """How the planner was built: mode "compiled" (library, cache hit or built) or "vm"."""
        return self._info

    @property
    def n(self) -> int:
        """The capacity (the most samples of a plan)."""
        return self.capacity

    def buffers(self) -> PlanBuffers:
        """Fresh memory for one plan of this planner (see :class:`PlanBuffers`)."""
        return PlanBuffers(self.capacity)

    def _request(self, footsteps: FootstepPlan, params: PlannerParams, com0, dcm0, dcm_dot0) -> PlanRequest:
        if len(footsteps.steps) != self.n_steps:
            raise ConfigError("footsteps.steps",
                              f"this compiled planner takes {self.n_steps} steps, got {len(footsteps.steps)}")
        if params.com_height_descent != self.descent:
            raise ConfigError("planner.com_height_descent",
                              f"this compiled planner was built for {self.descent}, got {params.com_height_descent}")
        n = n_samples(footsteps.duration, params.dt) if params.moments is not None else None
        return PlanRequest.build(footsteps, params, self.mpc, com0, dcm0, dcm_dot0, n)

    def plan_into(self, buffers: PlanBuffers, footsteps: FootstepPlan, params: PlannerParams, com0=None,
                  dcm0=None, dcm_dot0=None) -> Plan:
        """The plan (and, with an MPC window, the blended plan) of ``footsteps``, written into
        ``buffers`` (of this planner's capacity): the Plan's arrays are views of them.

        com0: initial CoM (3,) [m], default above the middle of the initial soles at the nominal
        height; dcm0, dcm_dot0: measured DCM state (3,) for the MPC, default the reverse-time
        plan's own sample 0 (then the MPC returns the plan). Raises ConfigError for a request the
        planner refuses (naming the field), InadmissiblePlanError for an inadmissible plan.
        """
        self._backend.plan_into(buffers, self._request(footsteps, params, com0, dcm0, dcm_dot0))
        return buffers.plan(params.dt, params.mass, params.omega_mode, self.horizon)

    def plan(self, footsteps: FootstepPlan, params: PlannerParams, com0=None, dcm0=None, dcm_dot0=None) -> Plan:
        """:meth:`plan_into` fresh buffers: the Plan owns its memory."""
        return self.plan_into(PlanBuffers(self.capacity), footsteps, params, com0, dcm0, dcm_dot0)


_PLANNERS: dict[tuple, CompiledPlanner] = {}


def plan_with_backend(footsteps: FootstepPlan, params: PlannerParams, backend: str = "numpy",
                      options: CodegenOptions = CodegenOptions(), mpc: MpcParams | None = None,
                      dcm0=None, dcm_dot0=None) -> Plan:
    """The plan by the backend ``planner.backend`` names (see ``experiments/codegen_config.py``).

    "numpy": :func:`~tvdcm_ocp.planning.planner.plan_walk` (+ :func:`~tvdcm_ocp.planning.mpc.plan_with_mpc`
    with the Riccati solver when ``mpc`` is given); "vm" / "compiled": one
    :class:`CompiledPlanner`, built once per (steps, samples, window, options, descent) and reused.
    All three give the same plan (to 1e-12 without MPC, ~1e-11 with it: eq. 19 is ill-conditioned).
    """
    if backend == "numpy":
        from tvdcm_ocp.planning.mpc import plan_with_mpc
        from tvdcm_ocp.planning.planner import plan_walk

        plan = plan_walk(footsteps, params)
        return plan if mpc is None else plan_with_mpc(plan, mpc, dcm0, dcm_dot0)[0]
    if backend not in ("vm", "compiled"):
        raise ConfigError("planner.backend", f"must be one of numpy, vm, compiled; got {backend!r}")
    options = options if backend == "compiled" else CodegenOptions(mode="vm")
    key = (len(footsteps.steps), n_samples(footsteps.duration, params.dt), mpc, options, params.com_height_descent)
    if key not in _PLANNERS:
        _PLANNERS[key] = CompiledPlanner(key[0], key[1], mpc, options, params.com_height_descent)
    return _PLANNERS[key].plan(footsteps, params, dcm0=dcm0, dcm_dot0=dcm_dot0)


__all__ = ["CompiledPlanner", "PlanBuffers", "c_planner_key", "mpc_horizon", "mpc_weight_vector", "plan_with_backend"]
