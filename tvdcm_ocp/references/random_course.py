"""Seeded random cinder-block courses: footholds on blocks of random height and yaw, random
strides and turns, the terrain built with them so every foothold is flat on one surface.

The same seed gives the same course on every machine (numpy's PCG64 through ``default_rng``).
Each foothold is drawn in turn: stride, heading change, block height (0: the ground) and block
yaw relative to the foot. A block is the sole enlarged by a margin; a draw whose block would put
an earlier foothold, or its own, across an edge is redrawn (up to ``MAX_DRAWS`` times, then the
foothold goes on the ground), so the course is walkable by construction, not by luck.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.references.footsteps import FootPose, Footstep, FootstepPlan, Side, SoleGeometry
from tvdcm_ocp.references.generators import surface_under
from tvdcm_ocp.references.terrain import Box, Terrain

MAX_DRAWS = 50


def _interval(name: str, value: tuple[float, float], low: float, high: float) -> tuple[float, float]:
    a, b = (float(v) for v in value)
    if not (math.isfinite(a) and math.isfinite(b)) or a > b or a < low or b > high:
        raise ConfigError(name, f"must be [min, max] with {low:g} <= min <= max <= {high:g}, got [{a:g}, {b:g}]")
    return a, b


@dataclass(frozen=True)
class CourseParams:
    """stride [m] and height [m]: ranges drawn uniformly; block_yaw, turn: largest |angle| [rad] of
    a block about its foothold and of the heading change per step; ground_share: probability of a
    foothold on the ground [-]; margin: block overhang around the sole [m]; step_width: lateral
    distance of the footholds [m] (None: the robot's own, the distance of the initial feet given
    to :func:`random_course`); ds, ss: double and single support durations [s]. The stride and
    height defaults are the reference robot's (Talos, leg 0.705 m): scale them for another robot."""

    n_steps: int = 8
    stride: tuple[float, float] = (0.20, 0.35)
    height: tuple[float, float] = (0.0, 0.15)
    block_yaw: float = math.radians(15.0)
    turn: float = math.radians(10.0)
    ground_share: float = 0.2
    margin: float = 0.02  # blocks of neighbouring footholds (step_width apart) then just touch
    step_width: float | None = None
    ds: float = 0.32
    ss: float = 1.28

    def __post_init__(self):
        f = "footsteps.generator"
        if isinstance(self.n_steps, bool) or int(self.n_steps) != self.n_steps or not 1 <= self.n_steps <= 100:
            raise ConfigError(f"{f}.n_steps", f"must be an integer in [1, 100], got {self.n_steps!r}")
        object.__setattr__(self, "stride", _interval(f"{f}.stride", self.stride, 0.0, 0.6))
        object.__setattr__(self, "height", _interval(f"{f}.heights", self.height, 0.0, 0.4))
        for name, top in (("block_yaw", math.pi / 4), ("turn", math.pi / 4)):
            v = float(getattr(self, name))
            if not 0.0 <= v <= top:
                raise ConfigError(f"{f}.{name}_deg", f"must lie in [0, {math.degrees(top):g}] degrees, "
                                                     f"got {math.degrees(v):g}")
        if not 0.0 <= self.ground_share <= 1.0:
            raise ConfigError(f"{f}.ground_share", f"must lie in [0, 1], got {self.ground_share}")
        if not 0.0 < self.margin <= 0.2:
            raise ConfigError(f"{f}.margin", f"must lie in (0, 0.2] m, got {self.margin}")
        if self.step_width is not None and not (math.isfinite(self.step_width) and 0.0 < self.step_width <= 1.0):
            raise ConfigError(f"{f}.step_width", f"must lie in (0, 1] m, got {self.step_width}")


def _block(pose: FootPose, sole: SoleGeometry, yaw: float, height: float, margin: float, name: str) -> Box:
    centre = pose.sole_center(sole)
    return Box((float(centre[0]), float(centre[1])), (2 * sole.half_length + 2 * margin, sole.width + 2 * margin),
               height, pose.yaw + yaw, name)


def random_course(seed: int, params: CourseParams = CourseParams(), sole: SoleGeometry = SoleGeometry(),
                  left: FootPose | None = None, right: FootPose | None = None, friction: float = 0.8,
                  final_hold: float = 0.5) -> tuple[FootstepPlan, Terrain]:
    """A course of ``params.n_steps`` footholds from the feet (left, right) (default: standing at the
    origin, step_width apart), right foot first; it ends in double support on the last two. The
    footholds are ``params.step_width`` apart across the path, or as far apart as the initial feet
    where it is None (the robot's stance)."""
    if isinstance(seed, bool) or int(seed) != seed or seed < 0:
        raise ConfigError("footsteps.generator.seed", f"must be a non-negative integer, got {seed!r}")
    if params.step_width is not None:
        w = params.step_width / 2
    elif left is not None and right is not None:
        w = 0.5 * math.hypot(left.x - right.x, left.y - right.y)
    else:
        raise ConfigError("footsteps.generator.step_width", "give the step width [m], or the initial feet (left, "
                                                           "right) whose distance it then is")
    rng = np.random.default_rng(int(seed))
    left = left or FootPose(0.0, w, 0.0, 0.0)
    right = right or FootPose(0.0, -w, 0.0, 0.0)
    x, y, heading = 0.5 * (left.x + right.x), 0.5 * (left.y + right.y), 0.5 * (left.yaw + right.yaw)
    boxes: list[Box] = []
    poses: list[tuple[Side, FootPose]] = []
    side = Side.RIGHT
    for i in range(params.n_steps):
        heading += rng.uniform(-params.turn, params.turn)
        stride = rng.uniform(*params.stride)
        x, y = x + stride * math.cos(heading), y + stride * math.sin(heading)
        sign = 1.0 if side is Side.LEFT else -1.0
        px, py = x - sign * w * math.sin(heading), y + sign * w * math.cos(heading)
        pose = FootPose(px, py, 0.0, heading)
        placed = None
        for _ in range(MAX_DRAWS):
            on_ground = rng.uniform() < params.ground_share
            height = 0.0 if on_ground else rng.uniform(max(params.height[0], 0.01), max(params.height[1], 0.01))
            yaw = rng.uniform(-params.block_yaw, params.block_yaw)
            trial = boxes if on_ground or height <= 0.0 else [*boxes, _block(pose, sole, yaw, height, params.margin,
                                                                             f"block{i}")]
            terrain = Terrain(tuple(trial), friction)
            z = surface_under(pose, sole, terrain)
            if z is None or any(surface_under(p, sole, terrain) != p.z for _, p in poses):
                continue
            if any(surface_under(f, sole, terrain) != 0.0 for f in (left, right)):
                continue
            boxes, placed = trial, FootPose(px, py, z, heading)
            break
        if placed is None:  # on the ground if the ground there is free
            z = surface_under(pose, sole, Terrain(tuple(boxes), friction))
            if z is None:
                raise ConfigError("footsteps.generator.seed", f"course {seed}: foothold {i} finds no flat surface")
            placed = FootPose(px, py, z, heading)
        poses.append((side, placed))
        side = side.other
    steps = tuple(Footstep(s, p, params.ds, params.ss) for s, p in poses)
    return FootstepPlan(left, right, steps, sole, params.ds, final_hold), Terrain(tuple(boxes), friction)
