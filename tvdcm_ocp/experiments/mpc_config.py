"""YAML -> MpcParams / ZmpQpParams (the config edge of the MPC and its constrained variant)."""

from __future__ import annotations

from dataclasses import dataclass

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.planning.mpc import SOLVERS
from tvdcm_ocp.planning.mpc_problem import MpcParams
from tvdcm_ocp.planning.zmp_qp import BACKENDS, DEFAULT_BACKEND, FORMULATIONS, ZmpQpParams


def _named(sec: Section, cls, **kw):
    """Build a parameter dataclass; its ConfigError gets the YAML path of the field."""
    try:
        return cls(**kw)
    except ConfigError as exc:
        raise ConfigError(f"{sec.path}.{exc.field}", exc.reason) from None


@dataclass(frozen=True)
class MpcConfig:
    params: MpcParams
    solver: str


def mpc_from_config(sec: Section) -> MpcConfig:
    """``mpc:`` horizon, vrp_weight (Q), input_weight (R), terminal_dcm_weight and
    terminal_dcm_velocity_weight (F), solver (riccati | dense | riccati_casadi)."""
    d = MpcParams()
    params = _named(sec, MpcParams,
        horizon=sec.integer("horizon", d.horizon, minimum=1),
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
    options = _named(sec, ZmpQpParams,
        backend=sec.string("backend", DEFAULT_BACKEND, choices=BACKENDS),
        slack_linear_weight=sec.number("slack_linear_weight", d.slack_linear_weight, positive=True),
        slack_quadratic_weight=sec.number("slack_quadratic_weight", d.slack_quadratic_weight, positive=True),
        warm_start=sec.boolean("warm_start", d.warm_start),
        tolerance=sec.number("tolerance", d.tolerance, positive=True),
        max_iter=sec.integer("max_iter", d.max_iter, minimum=1),
        formulation=sec.string("formulation", "auto", choices=("auto", *FORMULATIONS)),
    )
    margin = sec.number("margin", 0.01, nonnegative=True)
    raw = sec.raw("timing_backends", [])
    if not isinstance(raw, list) or any(b not in BACKENDS for b in raw):
        raise ConfigError(f"{sec.path}.timing_backends", f"must be a list drawn from {', '.join(BACKENDS)}; got {raw!r}")
    sec.done()
    return ConstrainedConfig(options, margin, tuple(raw))
