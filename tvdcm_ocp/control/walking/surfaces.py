"""Candidate foothold surfaces of a step adjustment: the ground and the tops of the terrain's blocks."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.references.footsteps import FootPose, SoleGeometry
from tvdcm_ocp.references.generators import sole_heights
from tvdcm_ocp.references.terrain import Box, Terrain


@dataclass(frozen=True)
class Surface:
    """A candidate foothold surface: the ground (``box`` None) or a block's top."""

    name: str
    height: float
    box: Box | None = None

    def rows(self, margin: float) -> tuple[float, float, float, float, float]:
        """(cx, cy, yaw, half_length, half_width) shrunk by ``margin`` [m]; unbounded for the ground."""
        if self.box is None:
            return _GROUND_ROWS
        b = self.box
        return (float(b.center[0]), float(b.center[1]), float(b.yaw), b.size[0] / 2 - margin, b.size[1] / 2 - margin)


_GROUND_ROWS = (0.0, 0.0, 0.0, 1e6, 1e6)
GROUND = Surface("ground", 0.0)


def near_boxes(terrain: Terrain | None, x: float, y: float, reach: float) -> list[int]:
    """Indices of the blocks whose centre lies within ``reach`` [m] of (x, y), plus their half
    diagonal."""
    if terrain is None:
        return []
    return [i for i, b in enumerate(terrain.boxes)
            if math.hypot(b.center[0] - x, b.center[1] - y) <= reach + 0.5 * math.hypot(*b.size)]


def surfaces_near(terrain: Terrain | None, x: float, y: float, reach: float) -> list[Surface]:
    """The ground and every block of :func:`near_boxes`."""
    return [GROUND] + [_block(terrain, i) for i in near_boxes(terrain, x, y, reach)]


def _block(terrain: Terrain, i: int) -> Surface:
    b = terrain.boxes[i]
    return Surface(f"{b.name}[{i}]", b.height, b)


def surface_of(terrain: Terrain | None, pose: FootPose, sole: SoleGeometry) -> Surface:
    """The surface a foothold stands on: the highest block containing its sole centre, or the ground."""
    if terrain is None:
        return GROUND
    c = pose.sole_center(sole)
    best = GROUND
    for i, b in enumerate(terrain.boxes):
        if b.contains(c[0], c[1]) and b.height > best.height:
            best = Surface(f"{b.name}[{i}]", b.height, b)
    return best


def flat_on(terrain: Terrain | None, pose: FootPose, sole: SoleGeometry, height: float, margin: float) -> bool:
    """True when the sole, enlarged by ``margin`` [m], lies on one surface at ``height`` [m]."""
    if terrain is None or not terrain.boxes:
        return abs(height) < 1e-9
    big = SoleGeometry(sole.heel + margin, sole.toe + margin, sole.width + 2 * margin)  # same centre
    return bool(np.all(np.abs(sole_heights(pose, big, terrain) - height) < 1e-9))
