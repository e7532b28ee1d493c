"""The gait state machine: double support <-> single support over a footstep plan, then a stop.

Time-driven where the plan decides, event-driven where the robot does:

* lift-off happens at the planned time: a double support lasts its planned duration;
* touch-down is sensed: a swing ends when the swing foot carries more than ``touchdown_force``
  and lies within ``touchdown_distance`` of its target. Sensed in the last
  ``1 - early_fraction`` of the swing it ends the swing early; a swing that reaches its planned
  duration without contact is *late*: it continues (the foot keeps descending) and the next double
  support waits for contact, up to ``max_late`` seconds. The plan clock of a late swing is held at
  the swing's end, so the plan never runs ahead of the robot; :meth:`GaitStateMachine.overrun` says
  by how much the swing has overrun (the DCM reference continues the single support that long,
  :mod:`.late_swing`).

The machine is pure logic on (time, sole forces, sole poses): it can be driven by synthetic
signals (tests) or by the simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.references.footsteps import FootPose, FootstepPlan, Side


class GaitPhase(str, Enum):
    DOUBLE = "double_support"
    SINGLE = "single_support"
    STOP = "stop"  # the final double support and hold: the walk is over


@dataclass(frozen=True)
class ContactParams:
    """Touch-down detection.

    touchdown_force: vertical force on the swing sole that counts as contact [N]
    touchdown_distance: largest distance of the sole from its target at contact [m]
    early_fraction: share of the swing after which a sensed contact ends it [-]
    max_late: longest a swing may overrun its planned duration before touch-down is forced [s]
    """

    touchdown_force: float = 60.0
    touchdown_distance: float = 0.03
    early_fraction: float = 0.6
    max_late: float = 0.5

    def __post_init__(self):
        for name in ("touchdown_force", "touchdown_distance", "max_late"):
            v = getattr(self, name)
            if not math.isfinite(v) or v <= 0:
                raise ConfigError(f"contact.{name}", f"must be positive, got {v}")
        if not 0.0 < self.early_fraction < 1.0:
            raise ConfigError("contact.early_fraction", f"must lie in (0, 1), got {self.early_fraction}")


@dataclass(frozen=True)
class Transition:
    """What happened at ``time`` [s]: ``kind`` is lift_off, touchdown or stop; ``step`` the footstep;
    ``timing`` early | on_time | late | forced for touch-downs (planned time - actual time in
    ``offset`` [s], positive when early)."""

    kind: str
    time: float
    step: int
    timing: str = ""
    offset: float = 0.0


class GaitStateMachine:
    """Tracks phase, footstep and phase clock. Feet are (left, right) ankle poses on the sole."""

    def __init__(self, footsteps: FootstepPlan, params: ContactParams = ContactParams(), t0: float = 0.0):
        self.footsteps = footsteps
        self.params = params
        self.step = 0  # the footstep being executed (its double support, then its swing)
        self.phase = GaitPhase.DOUBLE if footsteps.steps else GaitPhase.STOP
        self.phase_start = t0
        self.landed: list[FootPose] = [footsteps.initial_left, footsteps.initial_right]
        self.transitions: list[Transition] = []

    # -- queries ----------------------------------------------------------------------------
    @property
    def swing_side(self) -> Side | None:
        return self.footsteps.steps[self.step].side if self.phase is GaitPhase.SINGLE else None

    @property
    def stance(self) -> tuple[bool, bool]:
        """(left, right) in contact."""
        side = self.swing_side
        return (side is not Side.LEFT, side is not Side.RIGHT)

    def phase_time(self, t: float) -> float:
        return t - self.phase_start

    def planned_duration(self) -> float:
        """Planned duration of the current phase [s] (inf once stopped)."""
        if self.phase is GaitPhase.STOP:
            return math.inf
        s = self.footsteps.steps[self.step]
        return s.ds_duration if self.phase is GaitPhase.DOUBLE else s.ss_duration

    # -- update -----------------------------------------------------------------------------
    def update(self, t: float, normal_force: np.ndarray, sole_position: np.ndarray,
               sole_yaw: np.ndarray) -> list[Transition]:
        """Advance to time t [s]. normal_force (2,) [N], sole_position (2, 3) [m], sole_yaw (2,) [rad],
        left then right. Returns the transitions that happened (in order)."""
        out: list[Transition] = []
        if self.phase is GaitPhase.DOUBLE and self.phase_time(t) >= self.planned_duration() - 1e-9:
            self.phase_start += self.planned_duration()
            self.phase = GaitPhase.SINGLE
            out.append(Transition("lift_off", self.phase_start, self.step))
        if self.phase is GaitPhase.SINGLE:
            out += self._check_touchdown(t, normal_force, sole_position, sole_yaw)
        self.transitions += out
        return out

    def _check_touchdown(self, t: float, normal_force, sole_position, sole_yaw) -> list[Transition]:
        p = self.params
        step = self.footsteps.steps[self.step]
        i = 0 if step.side is Side.LEFT else 1
        elapsed, planned = self.phase_time(t), step.ss_duration
        near = float(np.linalg.norm(np.asarray(sole_position[i]) - step.pose.position)) <= p.touchdown_distance
        contact = float(normal_force[i]) >= p.touchdown_force and near
        if contact and elapsed >= p.early_fraction * planned:
            offset = planned - elapsed
            timing = "early" if offset > 1e-9 else ("on_time" if offset > -1e-9 else "late")
        elif elapsed >= planned + p.max_late:
            timing, offset = "forced", planned - elapsed
        else:
            return []
        self.landed[i] = FootPose(*np.asarray(sole_position[i], dtype=float), float(sole_yaw[i]))  # as measured
        tr = Transition("touchdown", t, self.step, timing, offset)
        self.step += 1
        self.phase_start = t
        if self.step >= len(self.footsteps.steps):
            self.phase = GaitPhase.STOP
            return [tr, Transition("stop", t, self.step)]
        self.phase = GaitPhase.DOUBLE
        return [tr]

    def plan_time(self, t: float) -> float:
        """Time into the current phase, held at the planned end of a late swing [s]."""
        return min(self.phase_time(t), self.planned_duration())

    def overrun(self, t: float) -> float:
        """How long the current swing has run past its planned duration [s] (0 outside a late swing)."""
        if self.phase is not GaitPhase.SINGLE:
            return 0.0
        return max(self.phase_time(t) - self.planned_duration(), 0.0)
