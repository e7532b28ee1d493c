"""YAML -> MpcParams / ZmpQpParams (the config edge of the MPC and its constrained variant)."""

from __future__ import annotations

from dataclasses import dataclass

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section, build
from tvdcm_ocp.planning.mpc import SOLVERS
from tvdcm_ocp.planning.mpc_problem import MpcParams
from tvdcm_ocp.planning.zmp_qp import BACKENDS, DEFAULT_BACKEND, FORMULATIONS, ZmpQpParams

MAX_HORIZON = 1000  # [samples] 5 s at dt = 5 ms; the dense solver's matrices grow with its square
MAX_ITERATIONS = 10_000  # of the constrained QP solvers


def _at_most(sec: Section, value: int, key: str, limit: int) -> int:
    if value > limit:
        raise ConfigError(sec._field(key), f"must be at most {limit}, got {value}")
    return value


def _horizon(sec: Section, default: int) -> int:
    return _at_most(sec, sec.integer("horizon", default, minimum=1), "horizon", MAX_HORIZON)


@dataclass(frozen=True)
class MpcConfig:
    params: MpcParams
    solver: str


def mpc_from_config(sec: Section) -> MpcConfig:
    """``mpc:`` horizon, vrp_weight (Q), input_weight (R), terminal_dcm_weight and
    terminal_dcm_velocity_weight (F), solver (riccati | dense | riccati_casadi)."""
    d = MpcParams()
    params = build(sec, MpcParams,
        horizon=_horizon(sec, d.horizon),
        vrp_weight=sec.number("vrp_weight", d.vrp_weight, nonnegative=True),
        input_weight=sec.number("input_weight", d.input_weight, positive=True),
        terminal_dcm_weight=sec.number("terminal_dcm_weight", d.terminal_dcm_weight, nonnegative=True),
        terminal_dcm_velocity_weight=sec.number("terminal_dcm_velocity_weight", d.terminal_dcm_velocity_weight,
                                                nonnegative=True),
    )
    solver = sec.string("solver", "riccati", choices=tuple(SOLVERS))
    sec.done()
    return MpcConfig(params, solver)


@dataclass(frozen=True)
class ConstrainedConfig:
    options: ZmpQpParams
    margin: float
    timing_backends: tuple[str, ...]


def constrained_from_config(sec: Section) -> ConstrainedConfig:
    """``constrained:`` backend, formulation, margin [m], slack weights, warm_start, tolerance, max_iter and
    timing_backends (backends also timed on every case, for the backend comparison)."""
    d = ZmpQpParams()
    options = build(sec, ZmpQpParams,
        backend=sec.string("backend", DEFAULT_BACKEND, choices=BACKENDS),
        slack_linear_weight=sec.number("slack_linear_weight", d.slack_linear_weight, positive=True),
        slack_quadratic_weight=sec.number("slack_quadratic_weight", d.slack_quadratic_weight, positive=True),
        warm_start=sec.boolean("warm_start", d.warm_start),
        tolerance=sec.number("tolerance", d.tolerance, positive=True),
        max_iter=_at_most(sec, sec.integer("max_iter", d.max_iter, minimum=1), "max_iter", MAX_ITERATIONS),
        formulation=sec.string("formulation", "auto", choices=("auto", *FORMULATIONS)),
    )
    margin = sec.number("margin", 0.01, nonnegative=True)
    raw = sec.raw("timing_backends", [])
    if not isinstance(raw, list) or any(b not in BACKENDS for b in raw):
        raise ConfigError(f"{sec.path}.timing_backends", f"must be a list drawn from {', '.join(BACKENDS)}; got {raw!r}")
    sec.done()
    return ConstrainedConfig(options, margin, tuple(raw))
