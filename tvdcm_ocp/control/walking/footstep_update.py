"""The footsteps a walk goes on with: the preview a re-plan sees from a double support, and the walk's
footsteps after a step adjustment moved the next footholds."""

from __future__ import annotations

import math

import numpy as np

from tvdcm_ocp.control.walking.surfaces import flat_on
from tvdcm_ocp.references.footsteps import FootPose, Footstep, FootstepPlan, Side
from tvdcm_ocp.references.terrain import Terrain


def preview(footsteps: FootstepPlan, step: int, feet: tuple[FootPose, FootPose], n_steps: int,
            duration: float | None = None) -> FootstepPlan:
    """The footstep plan seen from the start of step ``step``'s double support: the landed
    ``feet`` (left, right) and the next ``n_steps`` footsteps, then the final double support and hold
    (lengthened to make the preview last ``duration`` [s], if given: the same grid)."""
    steps = footsteps.steps[step:step + n_steps]
    hold = footsteps.final_hold
    if duration is not None:
        hold += duration - (sum(s.ds_duration + s.ss_duration for s in steps) + footsteps.final_ds_duration + hold)
    return footsteps.ahead(step, feet[0], feet[1], n_steps, hold)


def adjusted_plan(footsteps: FootstepPlan, step: int, poses: tuple[FootPose, ...], ss_duration: float,
                  shift: dict[Side, np.ndarray], terrain: Terrain | None) -> FootstepPlan:
    """The walk's footsteps with footstep ``step`` (and ``step + 1``) at ``poses``, ``step``'s single
    support lasting ``ss_duration`` [s], and every later footstep translated along its own heading by
    that component of ``shift[side]`` (2,) [m], and sideways by the mean sideways shift of the
    adjusted feet (the walk goes on from where the feet are, at the nominal step width), where it
    then still stands flat on a surface at its height (else it stays). ConfigError when the soles
    would overlap."""
    steps = list(footsteps.steps)
    for i, pose in enumerate(poses):
        s = steps[step + i]
        steps[step + i] = Footstep(s.side, pose, s.ds_duration, ss_duration if i == 0 else s.ss_duration)
    if shift:
        lateral = (sum(float(d[0]) for d in shift.values()) / len(shift),
                   sum(float(d[1]) for d in shift.values()) / len(shift))
        for j in range(step + len(poses), len(steps)):
            s = steps[j]
            d = shift.get(s.side, (0.0, 0.0))
            pose = s.pose
            c, sn = math.cos(pose.yaw), math.sin(pose.yaw)
            along = c * d[0] + sn * d[1]
            side = -sn * lateral[0] + c * lateral[1]  # the same sideways shift for both feet: nominal width
            moved = FootPose(pose.x + along * c - side * sn, pose.y + along * sn + side * c, pose.z, pose.yaw)
            if flat_on(terrain, moved, footsteps.sole, pose.z, 0.0):
                steps[j] = Footstep(s.side, moved, s.ds_duration, s.ss_duration)
    return footsteps.replaced_from(step, steps[step:])
