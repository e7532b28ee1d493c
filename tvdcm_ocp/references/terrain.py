"""Terrain as a ground plane plus axis-aligned-in-yaw boxes (cinder blocks, stairs).

The same :class:`Terrain` feeds the footstep generators (foothold heights) and the
simulator (MuJoCo box geoms), so the planned footholds and the physical world agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from tvdcm_ocp.errors import ConfigError


def _finite(name: str, values) -> tuple[float, ...]:
    out = tuple(float(v) for v in values)
    for i, v in enumerate(out):
        if not math.isfinite(v):
            raise ConfigError(f"{name}[{i}]", f"must be finite, got {v}")
    return out


@dataclass(frozen=True)
class Box:
    """A rigid box resting on the ground.

    center: (x, y) of the box centre in the world [m]
    size: (length along its x, width along its y) [m]
    height: top surface height above the ground plane z = 0 [m]
    yaw: rotation about world z [rad]
    """

    center: tuple[float, float]
    size: tuple[float, float]
    height: float
    yaw: float = 0.0
    name: str = "box"

    def __post_init__(self):
        object.__setattr__(self, "center", _finite(f"{self.name}.center", self.center))
        object.__setattr__(self, "size", _finite(f"{self.name}.size", self.size))
        if len(self.center) != 2:
            raise ConfigError(f"{self.name}.center", f"needs 2 values (x, y), got {len(self.center)}")
        if len(self.size) != 2:
            raise ConfigError(f"{self.name}.size", f"needs 2 values (length, width), got {len(self.size)}")
        if min(self.size) <= 0:
            raise ConfigError(f"{self.name}.size", f"must be positive, got {self.size}")
        if not math.isfinite(self.height) or self.height <= 0:
            raise ConfigError(f"{self.name}.height", f"must be a positive finite number, got {self.height}")
        if not math.isfinite(self.yaw):
            raise ConfigError(f"{self.name}.yaw", f"must be finite, got {self.yaw}")

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        """True if the point (x, y) lies on the top face, shrunk by margin [m]."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = x - self.center[0], y - self.center[1]
        u, v = c * dx + s * dy, -s * dx + c * dy
        return abs(u) <= self.size[0] / 2 - margin and abs(v) <= self.size[1] / 2 - margin


@dataclass(frozen=True)
class Terrain:
    """Flat ground at z = 0 plus boxes. ``height_at`` is the highest surface under a point."""

    boxes: tuple[Box, ...] = field(default_factory=tuple)
    friction: float = 1.0

    def __post_init__(self):
        object.__setattr__(self, "boxes", tuple(self.boxes))
        if not math.isfinite(self.friction) or self.friction <= 0:
            raise ConfigError("terrain.friction", f"must be positive, got {self.friction}")

    def height_at(self, x: float, y: float) -> float:
        """Ground height under (x, y) [m]."""
        return max((b.height for b in self.boxes if b.contains(x, y)), default=0.0)
