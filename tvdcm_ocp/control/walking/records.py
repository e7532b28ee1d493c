"""What a walk records: re-plans, landings, step adjustments, constrained solves, and the log that
holds them (the walking controller's logging collaborator)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tvdcm_ocp.references.footsteps import FootPose


@dataclass(frozen=True)
class HeightReplan:
    """One NLP re-plan of the CoM height: walk time [s], samples at each bound (rho, beta, dz_min,
    dz_max), largest height change from the nominal quintic [m], NLP solve time [s], IPOPT status."""

    time: float
    active: dict
    max_height_change: float
    solve_time: float
    status: str


@dataclass(frozen=True)
class ConstrainedSolve:
    """One solve of the ZMP-constrained window: walk time [s], horizontal DCM gap to the plan at the
    window's end [m], largest ZMP distance outside the shrunk polygon [m], backend status, wall
    time [s], and whether the unconstrained solution was used instead (the QP failed)."""

    time: float
    dcm_gap_end: float
    max_violation: float
    status: str
    wall_time: float
    fallback: bool = False


@dataclass(frozen=True)
class Replan:
    """One preview plan: walk time [s], first footstep, footsteps planned, wall time [s], the DCM
    the MPC started from and the reverse-time plan's own DCM at that instant (3,) [m]."""

    time: float
    step: int
    n_steps: int
    wall_time: float
    dcm_measured: np.ndarray
    dcm_planned: np.ndarray


@dataclass(frozen=True)
class Landing:
    """A touch-down: footstep, walk time [s], timing (early | on_time | late | forced), the planned
    and the measured (landed) sole pose."""

    step: int
    time: float
    timing: str
    target: FootPose
    landed: FootPose

    @property
    def error(self) -> float:
        """Horizontal landing error [m]."""
        return math.hypot(self.landed.x - self.target.x, self.landed.y - self.target.y)


@dataclass(frozen=True)
class StepAdjustment:
    """One adjustment (or refusal): walk time [s]; footstep adjusted first; the DCM offset to absorb
    at the nominal touch-down (2,) [m]; the new footholds; the new single-support duration [s];
    the capture residual |b d - e| [m]; the first foothold's surface; QPs solved; wall time of the
    whole adjustment [s]; status: "adjusted" or "refused: <why>"; of which the QP search and the
    re-plan (compiled planner, plan installed) [s]."""

    time: float
    step: int
    offset: np.ndarray
    poses: tuple[FootPose, ...]
    ss_duration: float
    residual: float
    surface: str
    candidates: int
    solve_time: float
    status: str
    qp_time: float = 0.0
    replan_time: float = 0.0


@dataclass
class WalkLog:
    """Everything a walk records, appended tick by tick: ``replans`` (one per preview plan),
    ``landings``, ``adjustments`` (each adjustment and the first refusal of each footstep; later
    refusals counted in ``refused_ticks``), ``capture_log`` ((t, |DCM error| now, |offset at
    touch-down|, the same by the constant-omega capture point) [s, m] per single-support tick),
    ``constrained`` and ``constraint_checks`` (the zmp_polygon variant), ``height_replans`` (the
    omega_bounds variant), ``mpc_wall_time`` (the every-tick MPC, per tick [s])."""

    replans: list[Replan] = field(default_factory=list)
    landings: list[Landing] = field(default_factory=list)
    adjustments: list[StepAdjustment] = field(default_factory=list)
    capture_log: list[tuple[float, float, float, float]] = field(default_factory=list)
    constrained: list[ConstrainedSolve] = field(default_factory=list)
    height_replans: list[HeightReplan] = field(default_factory=list)
    mpc_wall_time: list[float] = field(default_factory=list)
    constraint_checks: int = 0
    refused_ticks: int = 0
    refused_steps: set[int] = field(default_factory=set)

    def adjustment(self, record: StepAdjustment) -> None:
        """Record an adjustment; of a footstep's refusals only the first, the others counted."""
        if record.status.startswith("refused"):
            self.refused_ticks += 1
            if record.step in self.refused_steps:
                return
            self.refused_steps.add(record.step)
        self.adjustments.append(record)

    def constrained_solve(self, t: float, result, target: np.ndarray, wall: float, status: str = "") -> None:
        """One solve of the ZMP-constrained window (result None: it failed, the unconstrained one stands)."""
        if result is None:
            self.constrained.append(ConstrainedSolve(t, math.nan, math.nan, status, wall, fallback=True))
            return
        gap = float(np.linalg.norm(result.solution.dcm[-1, :2] - target[:2]))
        self.constrained.append(ConstrainedSolve(t, gap, result.max_violation, result.status, wall))
