"""Pushes during a walk, placed by gait phase and aimed relative to the stance foot.

A push is ``{time: 2.1, delta_velocity: [0.3, 0, 0]}`` as in balance, or placed in the footstep
plan and aimed like a push test on a walking robot::

    {at: {step: 2, phase: single, fraction: 0.5}, direction: inward, speed: 0.3}

``at``: the double support before footstep ``step`` (``phase: double``) or its single support
(``single``), ``fraction`` of the way through it [0, 1). ``direction``: forward, backward (along the
stance foot's heading), inward (toward the swing leg's side), outward (away from it), in the
horizontal plane; ``speed`` [m/s] is the base velocity change.
"""

from __future__ import annotations

import math

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.robot_config import MAX_PUSH, pushes as timed_pushes
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.references.footsteps import FootstepPlan, Side
from tvdcm_ocp.sim.loop import Push

DIRECTIONS = ("forward", "backward", "inward", "outward")
PHASES = ("double", "single")


def phase_start(footsteps: FootstepPlan, step: int, phase: str) -> tuple[float, float]:
    """(start [s], duration [s]) of the double or single support of footstep ``step``."""
    t = sum(s.ds_duration + s.ss_duration for s in footsteps.steps[:step])
    s = footsteps.steps[step]
    return (t, s.ds_duration) if phase == "double" else (t + s.ds_duration, s.ss_duration)


def stance_heading(footsteps: FootstepPlan, step: int) -> float:
    """Yaw [rad] of the foot that stands while footstep ``step`` swings."""
    swing = footsteps.steps[step].side
    stance = footsteps.initial_right if swing is Side.LEFT else footsteps.initial_left
    for s in footsteps.steps[:step]:
        if s.side is not swing:
            stance = s.pose
    return stance.yaw


def aimed(direction: str, speed: float, yaw: float, swing: Side) -> tuple[float, float, float]:
    """World-frame velocity change (3,) [m/s] of a push aimed relative to the stance foot."""
    left = 1.0 if swing is Side.LEFT else -1.0  # inward points toward the swing leg
    local = {"forward": (1.0, 0.0), "backward": (-1.0, 0.0), "inward": (0.0, left), "outward": (0.0, -left)}
    x, y = local[direction]
    c, s = math.cos(yaw), math.sin(yaw)
    return (speed * (c * x - s * y), speed * (s * x + c * y), 0.0)


def _placed(sec: Section, footsteps: FootstepPlan) -> Push:
    at = sec.section("at", required=True)
    n = len(footsteps.steps)
    step = at.integer("step", minimum=0)
    if step >= n:
        raise ConfigError(at._field("step"), f"the plan has {n} footsteps (0 .. {n - 1}), got {step}")
    phase = at.string("phase", "single", choices=PHASES)
    fraction = at.number("fraction", 0.5, minimum=0.0)
    if fraction >= 1.0:
        raise ConfigError(at._field("fraction"), f"must lie in [0, 1), got {fraction:g}")
    at.done()
    direction = sec.string("direction", choices=DIRECTIONS)
    speed = sec.number("speed", nonnegative=True, maximum=MAX_PUSH)
    sec.done()
    start, length = phase_start(footsteps, step, phase)
    swing = footsteps.steps[step].side
    return Push(start + fraction * length, aimed(direction, speed, stance_heading(footsteps, step), swing))


def walk_pushes(secs: list[Section], footsteps: FootstepPlan, duration: float) -> tuple[Push, ...]:
    """Every push of a walk config, by time or placed in the plan (see the module docstring)."""
    out = []
    for sec in secs:
        if sec.has("at") or sec.has("direction") or sec.has("speed"):
            out.append(_placed(sec, footsteps))
        else:
            out.extend(timed_pushes([sec], duration))
    return tuple(sorted(out, key=lambda p: p.time))
