"""A plan request packed as the C planner reads it, and what each packed number is called.

The packed layout (``tvdcm_planner.h``, :data:`~tvdcm_ocp.planning.pipeline_casadi.PLAN_INPUTS`):
the footstep window (13 + 7 S, :mod:`~tvdcm_ocp.planning.references_casadi`), params (5), com0 (3),
constant_omega (1), dcm0 (3), dcm_dot0 (3), dcm0_from_plan (1), the MPC weights (4); the desired
moments go apart, (n, 2). :func:`field_of` names the field of a packed index (the C planner's
``tvdcm_planner_error_index`` for a refused request).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.planning.mpc_problem import MpcParams
from tvdcm_ocp.planning.planner import PlannerParams, initial_com
from tvdcm_ocp.planning.references_casadi import HEADER_SIZE, STEP_SIZE, window_size, window_values
from tvdcm_ocp.references.footsteps import FootstepPlan

_HEADER = tuple(f"footsteps.initial_{foot}.{c}" for foot in ("left", "right") for c in ("x", "y", "z", "yaw")) + (
    "footsteps.sole.heel", "footsteps.sole.toe", "footsteps.sole.width", "footsteps.final_ds_duration",
    "footsteps.final_hold")
_STEP = ("side", "x", "y", "z", "yaw", "ds_duration", "ss_duration")
_TAIL = ("planner.dt", "planner.com_height", "planner.mass", "planner.zmp.ds_end", "planner.zmp.ss_end",
         "com0[0]", "com0[1]", "com0[2]", "planner.omega_mode", "dcm0[0]", "dcm0[1]", "dcm0[2]",
         "dcm_dot0[0]", "dcm_dot0[1]", "dcm_dot0[2]", "dcm0", "mpc.vrp_weight", "mpc.input_weight",
         "mpc.terminal_dcm_weight", "mpc.terminal_dcm_velocity_weight")
TAIL_SIZE = len(_TAIL)


def packed_size(n_steps: int) -> int:
    """Doubles of a packed request for S footsteps (TVDCM_PACKED_SIZE)."""
    return window_size(n_steps) + TAIL_SIZE


def field_of(index: int, n_steps: int) -> str:
    """The config field of packed number ``index`` (beyond the packed request: the moments)."""
    window = window_size(n_steps)
    if index < 0:
        return "request"
    if index < HEADER_SIZE:
        return _HEADER[index]
    if index < window:
        step, at = divmod(index - HEADER_SIZE, STEP_SIZE)
        return f"footsteps.steps[{step}].{_STEP[at]}"
    if index < window + TAIL_SIZE:
        return _TAIL[index - window]
    sample, axis = divmod(index - window - TAIL_SIZE, 2)
    return f"planner.moments[{sample}].tau_{'xy'[axis]}"


def mpc_weight_vector(mpc: MpcParams | None) -> np.ndarray:
    """The kernel's MPC weight input [q, r, f_pos, f_vel] of eq. 19 (unused without MPC) (4,)."""
    mpc = mpc or MpcParams()
    return np.array([mpc.vrp_weight, mpc.input_weight, mpc.terminal_dcm_weight, mpc.terminal_dcm_velocity_weight])


def _vector(name: str, value) -> list[float]:
    out = np.asarray(value, dtype=float).ravel()
    if out.shape != (3,):
        raise ConfigError(name, f"must be a 3-vector (x, y, z), got {out.size} numbers")
    return out.tolist()


@dataclass(frozen=True)
class PlanRequest:
    """One plan's inputs as the planner reads them.

    packed: (TVDCM_PACKED_SIZE,) float64, the layout of the module docstring;
    moments: (n, 2) float64 desired (tau_x, tau_y) about the CoM at t_k = k dt [N m], or None.
    """

    packed: np.ndarray
    moments: np.ndarray | None

    @classmethod
    def build(cls, footsteps: FootstepPlan, params: PlannerParams, mpc: MpcParams | None,
              com0=None, dcm0=None, dcm_dot0=None, n: int | None = None) -> "PlanRequest":
        """com0 (3,) [m], default above the middle of the initial soles at the nominal height;
        dcm0, dcm_dot0 (3,) [m, m/s]: the measured DCM state the MPC window starts from, default
        the reverse-time plan's own sample 0; n: the plan's sample count (for the moments)."""
        values = window_values(footsteps)
        values += (params.dt, params.com_height, params.mass, params.zmp.ds_end, params.zmp.ss_end)
        values += _vector("com0", initial_com(footsteps, params.com_height) if com0 is None else com0)
        values.append(1.0 if params.omega_mode == "constant" else 0.0)
        if (dcm0 is None) != (dcm_dot0 is None):
            raise ConfigError("dcm_dot0", "give both the DCM and its velocity, or neither")
        if dcm0 is None:
            values += (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
        else:
            values += _vector("dcm0", dcm0) + _vector("dcm_dot0", dcm_dot0) + [0.0]
        values += mpc_weight_vector(mpc).tolist()
        packed = np.array(values, dtype=float)
        moments = None
        if params.moments is not None and n is not None:
            moments = np.ascontiguousarray(params.moments(params.dt * np.arange(n)), dtype=float)
        return cls(packed, moments)
