"""The walking controller's parameters (config sections ``walking``, ``mpc`` variant, ``swing``...)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from tvdcm_ocp.codegen import CodegenOptions
from tvdcm_ocp.control.walking.gait import ContactParams
from tvdcm_ocp.control.walking.swing import SwingParams
from tvdcm_ocp.control.wbc.qp import BACKENDS
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.planning.baselines import CART_TABLE_METHODS, PlannerMethod
from tvdcm_ocp.planning.mpc_problem import MpcParams
from tvdcm_ocp.planning.omega_nlp import OmegaBounds, OmegaNlpParams
from tvdcm_ocp.planning.planner import PlannerParams
from tvdcm_ocp.planning.zmp_qp import ZmpQpParams

REPLAN_MODES = ("double_support", "every_tick")
VARIANTS = ("unconstrained", "zmp_polygon", "omega_bounds")


@dataclass(frozen=True)
class StepAdjustmentParams:
    """Config section ``walking.step_adjustment``.

    enabled: adjust at all; steps: footholds adjusted, 1 (the swinging foot) or 2 (and the next);
    trigger: DCM offset at touch-down the stance foot cannot absorb that starts an adjustment [m];
    cop_share: share of the way from the planned ZMP to the sole's edges that the DCM feedback is
    counted on to use [-]; max_forward, max_backward, min_width, max_width: foothold range from the
    stance foot, along its heading and outward from it [m]; min_swing: shortest single support [s];
    min_remaining: shortest time from now to the adjusted touch-down [s]; freeze: no change in the
    last seconds of a swing [s]; timings: step-time candidates [-]; dcm_weight [1/m^2],
    step_weight, next_step_weight [1/m^2], time_weight [1/s^2]: the QP's cost; surface_margin: how
    far a sole stays inside a block's top [m]; reach: blocks farther from the stance foot are not
    candidates [m]; min_change: smaller changes are not applied [m, and s / 10]; capture_margin: how
    far outside the next double-support polygon (stance and adjusted soles) the predicted DCM at
    touch-down may lie for a candidate to count as capturing [m]; across: an offset pointing toward
    the stance foot's side with a lateral share beyond this (0.5: within 60 degrees of the lateral
    axis) is not stepped for: the swing foot cannot get under it without crossing, and landing it
    sooner would only take support away from the DCM [-]; backend: QP solver.
    """

    enabled: bool = False
    steps: int = 2
    trigger: float = 0.02
    cop_share: float = 0.5
    max_forward: float = 0.5
    max_backward: float = 0.35
    min_width: float = 0.15
    max_width: float = 0.45
    min_swing: float = 0.5
    min_remaining: float = 0.2
    freeze: float = 0.12
    timings: int = 5
    dcm_weight: float = 1000.0
    step_weight: float = 1.0
    next_step_weight: float = 1.0
    time_weight: float = 1.0
    surface_margin: float = 0.02
    reach: float = 0.9
    min_change: float = 0.005
    capture_margin: float = 0.0
    across: float = 0.5
    backend: str = "daqp"

    def __post_init__(self):
        f = "walking.step_adjustment"
        if self.steps not in (1, 2) or isinstance(self.steps, bool):
            raise ConfigError(f"{f}.steps", f"must be 1 or 2, got {self.steps!r}")
        if isinstance(self.timings, bool) or int(self.timings) != self.timings or not 1 <= self.timings <= 20:
            raise ConfigError(f"{f}.timings", f"must be an integer in [1, 20], got {self.timings!r}")
        for name in ("trigger", "max_forward", "max_backward", "min_width", "max_width", "min_swing",
                     "min_remaining", "dcm_weight", "step_weight", "next_step_weight", "reach", "min_change"):
            v = getattr(self, name)
            if not math.isfinite(v) or v <= 0:
                raise ConfigError(f"{f}.{name}", f"must be positive, got {v}")
        for name in ("freeze", "time_weight", "surface_margin", "capture_margin"):
            v = getattr(self, name)
            if not math.isfinite(v) or v < 0:
                raise ConfigError(f"{f}.{name}", f"must be non-negative, got {v}")
        if not 0.0 <= self.across <= 1.0:
            raise ConfigError(f"{f}.across", f"must lie in [0, 1], got {self.across}")
        if not 0.0 <= self.cop_share <= 1.0:
            raise ConfigError(f"{f}.cop_share", f"must lie in [0, 1], got {self.cop_share}")
        if self.min_width >= self.max_width:
            raise ConfigError(f"{f}.min_width", f"must be below max_width ({self.max_width}), got {self.min_width}")
        if self.backend not in BACKENDS:
            raise ConfigError(f"{f}.backend", f"must be one of {', '.join(BACKENDS)}; got {self.backend!r}")


@dataclass(frozen=True)
class ZmpLimit:
    """The ``zmp_polygon`` variant: the MPC window keeps the ZMP (eq. 14) inside the support
    polygon of the preview's contacts, shrunk by ``margin`` [m]. ``step_change_gap`` [m]: a
    horizontal DCM gap to the plan at the end of the window beyond which the solve is flagged:
    no ZMP inside the polygon brings the DCM back, only a different step would."""

    margin: float = 0.0  # pushed mid-swing at 0.3 m/s, 1 cm made the robot fall where 0 did not
    options: ZmpQpParams = ZmpQpParams(backend="daqp")
    step_change_gap: float = 0.01

    def __post_init__(self):
        if not 0.0 <= self.margin <= 0.05:
            raise ConfigError("mpc.margin", f"must lie in [0, 0.05] m, got {self.margin}")
        if not self.step_change_gap > 0.0:
            raise ConfigError("mpc.step_change_gap", f"must be positive, got {self.step_change_gap}")


@dataclass(frozen=True)
class OmegaLimit:
    """The ``omega_bounds`` variant: at every replan whose nominal CoM height breaks omega > rho or
    omega^2 - omega_dot > beta (or is inadmissible, alpha^2 <= 0), the CoM height and omega of the
    preview are re-planned by the NLP of :mod:`tvdcm_ocp.planning.omega_nlp` within ``bounds``."""

    bounds: OmegaBounds = OmegaBounds(rho=2.5, beta=2.0)
    nlp: OmegaNlpParams = OmegaNlpParams()


@dataclass(frozen=True)
class WalkingParams:
    """planner: the reverse-time planner; mpc: the blending MPC (eqs. 18-19);
    replan: "double_support" (plan + MPC at each touch-down) or "every_tick" (MPC re-solved from
    the measured DCM at every control tick on top of that); variant: "unconstrained" (eqs. 18-19)
    or "zmp_polygon" (the ZMP kept in the support polygon, see :class:`ZmpLimit`) or "omega_bounds"
    (omega > rho, omega^2 - omega_dot > beta, see :class:`OmegaLimit`); preview_steps: footsteps per plan;
    load_fraction: share of a double support over which the landed foot's normal-force bound ramps
    up [-]; full_load: that bound once loaded, in body weights [-]; step_adjustment: moving the next
    footholds and shortening the swing after a push (see :mod:`.step_adjustment`); method: the
    planner of every preview (``planner.method``: the compiled planner for tvdcm and constant_dcm, a
    cart-table planner of :mod:`tvdcm_ocp.planning.baselines` for preview and lmpc)."""

    planner: PlannerParams
    mpc: MpcParams = MpcParams()
    replan: str = "double_support"
    variant: str = "unconstrained"
    zmp: ZmpLimit = ZmpLimit()
    omega: OmegaLimit = OmegaLimit()
    preview_steps: int = 3
    swing: SwingParams = SwingParams()
    contact: ContactParams = ContactParams()
    load_fraction: float = 0.4
    full_load: float = 1.5
    codegen: CodegenOptions = CodegenOptions()
    step_adjustment: StepAdjustmentParams = StepAdjustmentParams()
    method: PlannerMethod = PlannerMethod()

    def __post_init__(self):
        if self.method.name in CART_TABLE_METHODS and self.variant != "unconstrained":
            raise ConfigError("mpc.variant", f"{self.variant} re-plans the DCM; planner.method {self.method.name} "
                                             "plans the CoM itself: use the unconstrained variant")
        if self.replan not in REPLAN_MODES:
            raise ConfigError("walking.replan", f"must be one of {', '.join(REPLAN_MODES)}; got {self.replan!r}")
        if self.variant not in VARIANTS:
            raise ConfigError("mpc.variant", f"must be one of {', '.join(VARIANTS)}; got {self.variant!r}")
        if isinstance(self.preview_steps, bool) or int(self.preview_steps) != self.preview_steps \
                or not 1 <= self.preview_steps <= 10:
            raise ConfigError("walking.preview_steps", f"must be an integer in [1, 10], got {self.preview_steps!r}")
        if not 0.0 < self.load_fraction <= 1.0:
            raise ConfigError("walking.load_fraction", f"must lie in (0, 1], got {self.load_fraction}")
        if not 1.0 <= self.full_load <= 5.0:
            raise ConfigError("walking.full_load", f"must lie in [1, 5] body weights, got {self.full_load}")
