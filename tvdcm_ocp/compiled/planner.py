"""The planner as one compiled kernel: footsteps -> :class:`~tvdcm_ocp.planning.plan.Plan`.

Layer 3.5. Joins layer 2 (:func:`tvdcm_ocp.planning.pipeline_casadi.plan_function`, the whole planner as
a CasADi Function) and layer 3 (:mod:`tvdcm_ocp.codegen`, which compiles it), so it lives here.
The numbers are those of :func:`tvdcm_ocp.planning.planner.plan_walk` and, with an MPC window,
of :func:`tvdcm_ocp.planning.mpc.plan_with_mpc` (Riccati solver).

A kernel is built for a fixed number of footsteps S, grid size n and MPC window N; the
footstep plan's durations and dt must give exactly n samples.
"""

from __future__ import annotations

import numpy as np

from tvdcm_ocp.codegen import CodegenOptions, CompiledKernel
from tvdcm_ocp.errors import ConfigError, InadmissiblePlanError
from tvdcm_ocp.planning.pipeline_casadi import plan_function
from tvdcm_ocp.planning.mpc_problem import MpcParams
from tvdcm_ocp.planning.plan import Plan
from tvdcm_ocp.planning.planner import PlannerParams, initial_com
from tvdcm_ocp.planning.references_casadi import n_samples, pack_params, pack_window
from tvdcm_ocp.references.footsteps import FootstepPlan


def mpc_weight_vector(mpc: MpcParams | None) -> np.ndarray:
    """The kernel's MPC weight input [q, r, f_pos, f_vel] of eq. 19 (unused without MPC) (4,)."""
    mpc = mpc or MpcParams()
    return np.array([mpc.vrp_weight, mpc.input_weight, mpc.terminal_dcm_weight, mpc.terminal_dcm_velocity_weight])


def mpc_horizon(mpc: MpcParams | None) -> int:
    """The MPC window N, 0 without MPC."""
    return 0 if mpc is None else mpc.horizon


class CompiledPlanner:
    """``plan(footsteps, params) -> Plan`` evaluated by one compiled (or VM) kernel.

    Example::

        planner = CompiledPlanner.for_footsteps(footsteps, params, MpcParams(horizon=100))
        plan = planner.plan(footsteps, params, dcm0=measured_dcm, dcm_dot0=measured_dcm_dot)
    """

    def __init__(self, n_steps: int, n: int, mpc: MpcParams | None = None, options: CodegenOptions = CodegenOptions()):
        horizon = mpc_horizon(mpc)
        if horizon > n - 1:
            raise ConfigError("mpc.horizon", f"window of {horizon} steps needs {horizon + 1} samples, "
                                             f"the plan has {n}")
        self.n_steps, self.n, self.mpc, self.horizon = int(n_steps), int(n), mpc, horizon
        self._weights = mpc_weight_vector(mpc)
        self.kernel = CompiledKernel.build(plan_function(self.n_steps, self.n, horizon), options)

    @classmethod
    def for_footsteps(cls, footsteps: FootstepPlan, params: PlannerParams, mpc: MpcParams | None = None,
                      options: CodegenOptions = CodegenOptions()) -> "CompiledPlanner":
        """A planner sized for this footstep plan (number of steps, grid size)."""
        return cls(len(footsteps.steps), n_samples(footsteps.duration, params.dt), mpc, options)

    @property
    def info(self):
        return self.kernel.info

    def _check(self, footsteps: FootstepPlan, params: PlannerParams) -> None:
        if len(footsteps.steps) != self.n_steps:
            raise ConfigError("footsteps.steps",
                              f"this compiled planner takes {self.n_steps} steps, got {len(footsteps.steps)}")
        n = n_samples(footsteps.duration, params.dt)
        if n != self.n:
            raise ConfigError("planner.dt", f"the footstep plan gives {n} samples, this compiled planner {self.n}")
        if params.moments is not None:
            raise ConfigError("planner.moments", "desired moments are not supported by the compiled planner")

    def plan(self, footsteps: FootstepPlan, params: PlannerParams, com0=None, dcm0=None, dcm_dot0=None) -> Plan:
        """The plan (and, with an MPC window, the blended plan) of ``footsteps``.

        com0: initial CoM (3,) [m], default above the middle of the initial soles at the nominal
        height; dcm0, dcm_dot0: measured DCM state (3,) for the MPC, default the reverse-time
        plan's own sample 0 (then the MPC returns the plan).
        """
        self._check(footsteps, params)
        window = pack_window(footsteps)
        com0 = initial_com(footsteps, params.com_height) if com0 is None else np.asarray(com0, dtype=float)
        from_plan = 1.0 if dcm0 is None else 0.0
        if (dcm0 is None) != (dcm_dot0 is None):
            raise ConfigError("dcm_dot0", "give both the DCM and its velocity, or neither")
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
    key = (len(footsteps.steps), n_samples(footsteps.duration, params.dt), mpc, options)
    if key not in _PLANNERS:
        _PLANNERS[key] = CompiledPlanner(key[0], key[1], mpc, options)
    return _PLANNERS[key].plan(footsteps, params, dcm0=dcm0, dcm_dot0=dcm_dot0)
