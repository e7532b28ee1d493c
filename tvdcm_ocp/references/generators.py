"""Footstep generators for the paper's scenarios: flat walking, stairs, cinder blocks, turning.

All of them walk a centre line that is straight or a circular arc; foot i lands at arc length
``(i + 1) * stride`` (optionally the trailing foot closes beside the leading one at the end), offset
by ``±step_width / 2`` perpendicular to the path, with yaw tangent to it.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Sequence

import numpy as np

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.references.footsteps import FootPose, Footstep, FootstepPlan, Side, SoleGeometry
from tvdcm_ocp.references.terrain import Box, Terrain


def _centerline(s: float, radius: float | None) -> tuple[float, float, float]:
    """Pose (x, y, heading) at arc length s of a path starting at the origin heading +x.
    radius > 0 turns left, < 0 turns right, None walks straight."""
    if radius is None:
        return s, 0.0, 0.0
    heading = s / radius
    return radius * math.sin(heading), radius * (1.0 - math.cos(heading)), heading


def _foot_on_path(s: float, side: Side, step_width: float, radius: float | None, z: float) -> FootPose:
    x, y, heading = _centerline(s, radius)
    lateral = 0.5 * step_width if side is Side.LEFT else -0.5 * step_width
    return FootPose(x - math.sin(heading) * lateral, y + math.cos(heading) * lateral, z, heading)


def walk_footsteps(
    n_steps: int,
    stride: float,
    step_width: float = 0.2,
    *,
    heights: Sequence[float] | None = None,
    turn_radius: float | None = None,
    ds_duration: float = 0.33,
    ss_duration: float = 0.67,
    first_side: Side = Side.RIGHT,
    close_feet: bool = False,
    sole: SoleGeometry = SoleGeometry(),
    final_ds_duration: float = 0.33,
    final_hold: float = 0.0,
) -> FootstepPlan:
    """Footsteps along a straight line or an arc.

    n_steps: number of forward steps; stride: arc length between consecutive footholds [m];
    heights: foothold height of each step [m] (default flat); turn_radius [m] (None: straight);
    close_feet: append a step bringing the trailing foot beside the leading one.
    """
    if int(n_steps) != n_steps or n_steps < 0:
        raise ConfigError("footsteps.generator.n_steps", f"must be a non-negative integer, got {n_steps}")
    if not math.isfinite(stride):
        raise ConfigError("footsteps.generator.stride", f"must be finite, got {stride}")
    if not math.isfinite(step_width) or step_width <= 0:
        raise ConfigError("footsteps.generator.step_width", f"must be positive, got {step_width}")
    if turn_radius is not None and (not math.isfinite(turn_radius) or turn_radius == 0):
        raise ConfigError("footsteps.generator.turn_radius", f"must be finite and non-zero, got {turn_radius}")
    heights = [0.0] * n_steps if heights is None else [float(h) for h in heights]
    if len(heights) != n_steps:
        raise ConfigError("footsteps.generator.heights", f"needs one height per step ({n_steps}), got {len(heights)}")
    left = _foot_on_path(0.0, Side.LEFT, step_width, turn_radius, 0.0)
    right = _foot_on_path(0.0, Side.RIGHT, step_width, turn_radius, 0.0)
    steps: list[Footstep] = []
    side = first_side
    for i in range(n_steps):
        pose = _foot_on_path((i + 1) * stride, side, step_width, turn_radius, heights[i])
        steps.append(Footstep(side, pose, ds_duration, ss_duration))
        side = side.other
    if close_feet and n_steps > 0:
        pose = _foot_on_path(n_steps * stride, side, step_width, turn_radius, heights[-1])
        steps.append(Footstep(side, pose, ds_duration, ss_duration))
    return FootstepPlan(left, right, tuple(steps), sole, final_ds_duration, final_hold)


def stairs(n_steps: int, rise: float, stride: float, **kw) -> FootstepPlan:
    """Stairs: step i lands at height (i + 1) * rise (negative rise walks down)."""
    return walk_footsteps(n_steps, stride, heights=[(i + 1) * rise for i in range(n_steps)], **kw)


def cinder_blocks(heights: Sequence[float], stride: float, **kw) -> FootstepPlan:
    """One foothold per block, at the given heights [m]."""
    return walk_footsteps(len(heights), stride, heights=list(heights), **kw)


def terrain_for(plan: FootstepPlan, margin: float = 0.05, friction: float = 1.0) -> Terrain:
    """Boxes under every raised foothold (its sole enlarged by ``margin`` [m] on each side)."""
    boxes = []
    for i, step in enumerate(plan.steps):
        if step.pose.z > 1e-9:
            c = step.pose.sole_center(plan.sole)
            boxes.append(Box(center=(c[0], c[1]), yaw=step.pose.yaw, height=step.pose.z, name=f"terrain.block{i}",
                             size=(2 * plan.sole.half_length + 2 * margin, plan.sole.width + 2 * margin)))
    return Terrain(tuple(boxes), friction)


def translated(plan: FootstepPlan, dx: float, dy: float) -> FootstepPlan:
    """The plan moved by (dx, dy) [m] in the horizontal plane (initial feet and every footstep)."""
    def moved(p: FootPose) -> FootPose:
        return replace(p, x=p.x + dx, y=p.y + dy)

    return replace(plan, initial_left=moved(plan.initial_left), initial_right=moved(plan.initial_right),
                   steps=tuple(replace(s, pose=moved(s.pose)) for s in plan.steps))


def sole_heights(pose: FootPose, sole: SoleGeometry, terrain: Terrain) -> np.ndarray:
    """Terrain height under the sole's corners and centre (5,) [m]."""
    c = pose.sole_center(sole)
    return np.array([terrain.height_at(x, y) for x, y in pose.sole_xy(sole)] + [terrain.height_at(c[0], c[1])])


def surface_under(pose: FootPose, sole: SoleGeometry, terrain: Terrain, tolerance: float = 1e-9) -> float | None:
    """Height of the one surface under the whole sole [m]; None when it straddles an edge."""
    heights = sole_heights(pose, sole, terrain)
    return float(heights.max()) if heights.max() - heights.min() <= tolerance else None


def _surface_under(pose: FootPose, sole: SoleGeometry, terrain: Terrain, field: str, tolerance: float) -> float:
    """Height of the one surface under the whole sole (corners and centre) [m], else ConfigError."""
    heights = sole_heights(pose, sole, terrain)
    if heights.max() - heights.min() > tolerance:
        raise ConfigError(field, f"sole at ({pose.x:.3f}, {pose.y:.3f}) straddles a block edge: the terrain under "
                                 f"it ranges from {heights.min():.3f} to {heights.max():.3f} m")
    return float(heights.max())


def on_terrain(plan: FootstepPlan, terrain: Terrain) -> FootstepPlan:
    """The plan with every foothold's z set to the surface under its sole (the initial feet too).
    A sole that straddles a block edge is a ConfigError naming the footstep."""
    def placed(pose: FootPose, field: str) -> FootPose:
        return replace(pose, z=_surface_under(pose, plan.sole, terrain, field, 1e-9))

    steps = tuple(replace(s, pose=placed(s.pose, f"footsteps.steps[{i}]")) for i, s in enumerate(plan.steps))
    return replace(plan, initial_left=placed(plan.initial_left, "footsteps.initial.left"),
                   initial_right=placed(plan.initial_right, "footsteps.initial.right"), steps=steps)


def check_on_terrain(plan: FootstepPlan, terrain: Terrain, tolerance: float = 1e-3) -> None:
    """ConfigError naming the first footstep whose sole is not flat on one terrain surface at its z
    (straddling a block edge, in the air above a surface, or inside a block), within tolerance [m]."""
    poses = [("footsteps.initial.left", plan.initial_left), ("footsteps.initial.right", plan.initial_right)]
    poses += [(f"footsteps.steps[{i}]", s.pose) for i, s in enumerate(plan.steps)]
    for field, pose in poses:
        h = _surface_under(pose, plan.sole, terrain, field, tolerance)
        if abs(h - pose.z) > tolerance:
            where = "in the air" if pose.z > h else "inside the terrain"
            raise ConfigError(f"{field}.z", f"foothold at z = {pose.z:.3f} m is {where}: the surface under the sole "
                                            f"is at {h:.3f} m")
