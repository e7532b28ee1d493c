"""Footstep generators: walking forward or backward along a line or an arc, side steps, turning in
place, stairs up and down, cinder blocks; and the terrain each of them walks on.

``walk_footsteps`` walks a centre line that is straight or a circular arc; foot i lands at arc length
``(i + 1) * stride`` (a negative stride walks backwards; optionally the trailing foot closes beside
the leading one at the end), offset by ``±step_width / 2`` perpendicular to the path, with yaw
tangent to it. ``side_steps`` and ``turn_in_place`` move in pairs: the foot on the side of the
motion steps first (so the legs never cross), the other one closes beside it. ``stairs`` puts one
foot on each tread; :func:`stair_terrain` builds those treads (and the start platform of a
staircase walked down), :func:`terrain_for` a block under each raised foothold.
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
    start_height: float = 0.0,
) -> FootstepPlan:
    """Footsteps along a straight line or an arc.

    n_steps: number of steps; stride: arc length between consecutive footholds [m], negative to
    walk backwards; heights: foothold height of each step [m] (default flat); turn_radius [m]
    (None: straight; > 0 turns left, < 0 right); close_feet: append a step bringing the trailing
    foot beside the leading one; start_height: height of the surface the feet start on [m].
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
    if turn_radius is not None and stride == 0 and n_steps > 0:
        raise ConfigError("footsteps.generator.stride", "0 with a turn_radius steps in place without turning; "
                                                        "give a stride, or use type: turn_in_place to turn on the spot")
    left = _foot_on_path(0.0, Side.LEFT, step_width, turn_radius, start_height)
    right = _foot_on_path(0.0, Side.RIGHT, step_width, turn_radius, start_height)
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


def stairs(n_steps: int, rise: float, stride: float, down_steps: int = 0, **kw) -> FootstepPlan:
    """Stairs with one foot per tread of depth ``stride`` [m]: step i lands at height (i + 1) * rise.

    rise > 0 climbs from the ground, then ``down_steps`` treads back down (a staircase over a
    wall); rise < 0 starts on a platform n_steps * |rise| high and walks down to the ground.
    """
    if not math.isfinite(rise) or rise == 0:
        raise ConfigError("footsteps.generator.rise", f"must be a non-zero finite height [m], got {rise}")
    if int(down_steps) != down_steps or down_steps < 0:
        raise ConfigError("footsteps.generator.down_steps", f"must be a non-negative integer, got {down_steps}")
    if down_steps and rise < 0:
        raise ConfigError("footsteps.generator.down_steps", "applies to stairs climbed (rise > 0); a negative "
                                                            "rise already walks down")
    if down_steps > n_steps:
        raise ConfigError("footsteps.generator.down_steps", f"{down_steps} treads down from a top {n_steps} treads "
                                                            f"high would go below the ground; at most {n_steps}")
    n = int(n_steps)
    # integer multiples of the rise, not running sums: a tread and its foothold get the same float
    start = -n * rise if rise < 0 else 0.0
    heights = [-(n - i - 1) * rise if rise < 0 else (i + 1) * rise for i in range(n)]
    heights += [(n - j - 1) * rise for j in range(int(down_steps))]
    return walk_footsteps(n_steps + down_steps, stride, heights=heights, start_height=start, **kw)


def _paired_steps(n_steps: int, lateral: float, turn: float, step_width: float, ds_duration: float,
                  ss_duration: float, sole: SoleGeometry, final_ds_duration: float, final_hold: float) -> FootstepPlan:
    """n_steps pairs of footsteps, each pair moving the feet's mid-frame by ``lateral`` [m] to its
    left and turning it by ``turn`` [rad] (about its own centre): the foot on the side of the
    motion steps first, the other one closes beside it."""
    lead = Side.LEFT if (lateral > 0 or (lateral == 0 and turn > 0)) else Side.RIGHT
    x = y = heading = 0.0
    left = _foot_at(x, y, heading, Side.LEFT, step_width, 0.0)
    right = _foot_at(x, y, heading, Side.RIGHT, step_width, 0.0)
    steps = []
    for _ in range(int(n_steps)):
        x, y = x - lateral * math.sin(heading + 0.5 * turn), y + lateral * math.cos(heading + 0.5 * turn)
        heading += turn
        for side in (lead, lead.other):
            steps.append(Footstep(side, _foot_at(x, y, heading, side, step_width, 0.0), ds_duration, ss_duration))
    return FootstepPlan(left, right, tuple(steps), sole, final_ds_duration, final_hold)


def _foot_at(x: float, y: float, heading: float, side: Side, step_width: float, z: float) -> FootPose:
    lateral = 0.5 * step_width if side is Side.LEFT else -0.5 * step_width
    return FootPose(x - math.sin(heading) * lateral, y + math.cos(heading) * lateral, z, heading)


def side_steps(n_steps: int, lateral: float, step_width: float = 0.2, *, ds_duration: float = 0.33,
               ss_duration: float = 0.67, sole: SoleGeometry = SoleGeometry(), final_ds_duration: float = 0.33,
               final_hold: float = 0.0) -> FootstepPlan:
    """n_steps side steps of ``lateral`` [m] each (> 0 to the left), two footsteps per side step:
    the leading foot steps out, the trailing one closes to the stance width."""
    if int(n_steps) != n_steps or n_steps < 1:
        raise ConfigError("footsteps.generator.n_steps", f"must be a positive integer, got {n_steps}")
    if not math.isfinite(lateral) or lateral == 0:
        raise ConfigError("footsteps.generator.lateral", f"must be a non-zero distance [m] (> 0 steps left), "
                                                         f"got {lateral}")
    return _paired_steps(n_steps, lateral, 0.0, step_width, ds_duration, ss_duration, sole, final_ds_duration,
                         final_hold)


def turn_in_place(n_steps: int, angle: float, step_width: float = 0.2, *, ds_duration: float = 0.33,
                  ss_duration: float = 0.67, sole: SoleGeometry = SoleGeometry(), final_ds_duration: float = 0.33,
                  final_hold: float = 0.0) -> FootstepPlan:
    """Turn on the spot by ``angle`` [rad] (> 0 to the left) in n_steps equal pairs of footsteps about
    the midpoint of the feet: the outer foot of the turn opens first, the inner one closes."""
    if int(n_steps) != n_steps or n_steps < 1:
        raise ConfigError("footsteps.generator.n_steps", f"must be a positive integer, got {n_steps}")
    if not math.isfinite(angle) or angle == 0:
        raise ConfigError("footsteps.generator.angle_deg", f"must be a non-zero angle (> 0 turns left), got {angle}")
    return _paired_steps(n_steps, 0.0, angle / n_steps, step_width, ds_duration, ss_duration, sole,
                         final_ds_duration, final_hold)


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


def stair_terrain(plan: FootstepPlan, tread: float, step_width: float, margin: float = 0.05,
                  landing: float = 0.5, friction: float = 1.0) -> Terrain:
    """The treads under a stair plan (:func:`stairs`): one box per raised foothold, ``tread`` [m] deep
    along the foot and wide enough for both feet (step_width + sole width + 2 margin), centred on
    the walking line; the last tread of a plan ending up high, and the platform a plan starts on,
    extend ``landing`` [m] beyond it. A tread shallower than the sole is a ConfigError naming
    the stride."""
    if tread < 2 * plan.sole.half_length:
        raise ConfigError("footsteps.generator.stride", f"a {abs(tread):g} m tread is shorter than the sole "
                                                        f"({2 * plan.sole.half_length:g} m): the sole would "
                                                        "straddle a stair edge; at least the sole length")
    width = step_width + plan.sole.width + 2 * margin
    boxes: list[Box] = []

    def centre_line(pose: FootPose, side: Side) -> np.ndarray:
        lateral = 0.5 * step_width if side is Side.LEFT else -0.5 * step_width
        return pose.sole_center(plan.sole)[:2] - lateral * np.array([-math.sin(pose.yaw), math.cos(pose.yaw)])

    def box(c: np.ndarray, yaw: float, length: float, ahead: float, z: float, name: str) -> Box:
        shifted = c + ahead * np.array([math.cos(yaw), math.sin(yaw)])
        return Box((float(shifted[0]), float(shifted[1])), (length, width), z, yaw, name)

    start = plan.initial_left.z
    if start > 1e-9:
        c = 0.5 * (centre_line(plan.initial_left, Side.LEFT) + centre_line(plan.initial_right, Side.RIGHT))
        boxes.append(box(c, plan.initial_left.yaw, landing + tread / 2, (tread / 2 - landing) / 2, start,
                         "terrain.platform"))
    previous = (None, start)
    for i, step in enumerate(plan.steps):
        c = centre_line(step.pose, step.side)
        same = previous[0] is not None and abs(step.pose.z - previous[1]) < 1e-9 and \
            float(np.linalg.norm(c - previous[0])) < tread / 2
        previous = (c, step.pose.z)
        if step.pose.z <= 1e-9 or same:
            continue
        last = all(s.pose.z >= step.pose.z - 1e-9 for s in plan.steps[i:])
        extra = landing if last else 0.0
        boxes.append(box(c, step.pose.yaw, tread + extra, extra / 2, step.pose.z, f"terrain.tread{i}"))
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
