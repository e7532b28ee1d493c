"""The memory a plan is written into: :class:`PlanBuffers`, the C planner's ``tvdcm_plan_result``.

Layout for a capacity of C samples (doubles, ``tvdcm_planner.h``): t, omega, omega_dot, alpha
(C each); zmp, ecmp, vrp, dcm, dcm_dot, com, com_dot, com_ddot, force, com_height_ref (C x 3 each);
phase, step_index (C each); duration, n_samples (1 each); dcm_rk2, dcm_dot_rk2, vrp_rk2 (C x 3
each). A plan of n <= C samples fills the first n rows of every array.
"""

from __future__ import annotations

import numpy as np

from tvdcm_ocp.errors import CodegenError, ConfigError, InadmissiblePlanError, TvdcmError
from tvdcm_ocp.planning.plan import Plan

SCALARS = ("t", "omega", "omega_dot", "alpha")
VECTORS = ("zmp", "ecmp", "vrp", "dcm", "dcm_dot", "com", "com_dot", "com_ddot", "force", "com_height_ref")
RK2 = ("dcm_rk2", "dcm_dot_rk2", "vrp_rk2")
# the C planner's status codes (tvdcm_planner.h)
SAMPLES, KERNEL, INADMISSIBLE, BELOW_ECMP, FREE_FALL, OMEGA = -5, 1, 2, 3, 4, 5
MESSAGES = {  # tvdcm_status_string's, for the planners without the C library
    INADMISSIBLE: "inadmissible plan: a DCM, CoM or force is not finite",
    BELOW_ECMP: "inadmissible plan: the CoM height is not above the eCMP (alpha^2 <= 0)",
    FREE_FALL: "inadmissible plan: the CoM descends faster than free fall (zdd <= -g); "
               "lengthen the single support or lower the step",
    OMEGA: "inadmissible plan: the reverse-time omega integration left omega > 0; reduce dt",
}


def result_doubles(capacity: int) -> int:
    """Doubles of a tvdcm_plan_result of ``capacity`` samples."""
    return 45 * int(capacity) + 2


class PlanBuffers:
    """One plan's memory, owned by the caller: the arrays of a plan of up to ``capacity`` samples.

    :meth:`tvdcm_ocp.compiled.CompiledPlanner.plan_into` writes a plan here and returns a Plan whose
    arrays view this memory (no copy): that Plan keeps its numbers until these buffers are planned
    into again. Keep one PlanBuffers per plan that must stay alive (a controller: two, the plan in
    use and the next one), or call ``CompiledPlanner.plan``, which plans into fresh buffers.

    Attributes:
        capacity: the most samples a plan may have; array: the float64 memory; address: its address.
    """

    def __init__(self, capacity: int):
        if int(capacity) != capacity or capacity < 3:
            raise ConfigError("capacity", f"must be an integer >= 3, got {capacity!r}")
        self.capacity = int(capacity)
        # not zeroed: a plan writes every row it has, and no Plan views the rows beyond
        self.array = np.empty(result_doubles(capacity))
        self.address = self.array.ctypes.data

    def arrays(self, n: int) -> dict[str, np.ndarray]:
        """Views of the first n samples of every array, by field name ((n,) or (n, 3))."""
        c, a = self.capacity, self.array
        out = dict(zip(SCALARS, a[:4 * c].reshape(4, c)[:, :n]))
        out.update(zip(VECTORS, a[4 * c:34 * c].reshape(10, c, 3)[:, :n]))
        out["phase"], out["step_index"] = a[34 * c:36 * c].reshape(2, c)[:, :n]
        out.update(zip(RK2, a[36 * c + 2:].reshape(3, c, 3)[:, :n]))
        return out

    @property
    def n_samples(self) -> int:
        """Samples of the plan last written here."""
        return int(self.array[36 * self.capacity + 1])

    @property
    def duration(self) -> float:
        """Duration of the plan last written here [s]."""
        return float(self.array[36 * self.capacity])

    def plan(self, dt: float, mass: float, omega_mode: str, horizon: int) -> Plan:
        """The Plan last written here, its arrays views of these buffers (phase and step_index
        converted to integers); with an MPC window (``horizon`` > 0) the reverse-time plan and the
        window's sample count in ``extra``."""
        d = self.arrays(self.n_samples)
        extra = {}
        if horizon:
            extra = {key: d[key] for key in RK2}
            extra["mpc_samples"] = np.int64(horizon + 1)
        return Plan(**{key: d[key] for key in SCALARS + VECTORS}, phase=d["phase"].astype(np.int8),
                    step_index=d["step_index"].astype(np.int32), dt=dt, mass=mass, omega_mode=omega_mode,
                    extra=extra)

    def status_error(self, status: int, index: int, message: str, field_of) -> TvdcmError:
        """The error of a planner status other than 0, for the packed number or the sample
        ``index``: a ConfigError naming the refused field (``field_of(index)``), an
        InadmissiblePlanError naming the footstep and time of the first inadmissible sample."""
        if status == KERNEL:
            return CodegenError(f"the C planner: {message}")
        if status < 0:
            return ConfigError("planner.dt" if status == SAMPLES else field_of(index),
                               f"the planner refuses the request: {message}")
        d = self.arrays(index + 1)
        step = int(d["step_index"][index])
        field = "footsteps.final" if step < 0 else f"footsteps.steps[{step}]"
        if status == FREE_FALL:
            field += ".ss_duration"
        elif status == OMEGA:
            field = "planner.dt"
        return InadmissiblePlanError(field, message, float(d["t"][index]))
