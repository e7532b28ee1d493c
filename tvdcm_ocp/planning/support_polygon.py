"""Support polygons as halfspaces G p <= h in the ground plane, from rectangular soles of any yaw.

Single support: the stance sole. Double support: the convex hull of both soles. Either can be
shrunk by a margin (every edge moved inward by ``margin`` metres), which keeps the ZMP that far
from the boundary. Rows of G are unit outward normals, so G p - h is a signed edge distance.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from tvdcm_ocp.errors import ConfigError

MIN_INRADIUS = 1e-4  # [m] a polygon thinner than this is degenerate


@dataclass(frozen=True)
class SoleRectangle:
    """A rectangular sole: centre (2,) [m] in the world xy plane, yaw [rad], half sizes [m]."""

    center: tuple[float, float]
    yaw: float
    half_length: float
    half_width: float

    def __post_init__(self):
        c = tuple(float(v) for v in np.reshape(self.center, -1))
        if len(c) != 2 or not all(np.isfinite(c)):
            raise ConfigError("sole.center", f"must be 2 finite numbers, got {self.center!r}")
        object.__setattr__(self, "center", c)
        if not np.isfinite(self.yaw):
            raise ConfigError("sole.yaw", f"must be finite, got {self.yaw!r}")
        for name in ("half_length", "half_width"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v <= 0:
                raise ConfigError(f"sole.{name}", f"must be positive, got {v:g}")
            object.__setattr__(self, name, v)

    def vertices(self) -> np.ndarray:
        """Corners (4, 2), counter-clockwise."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        rot = np.array([[c, -s], [s, c]])
        local = np.array([[1, -1], [1, 1], [-1, 1], [-1, -1]]) * [self.half_length, self.half_width]
        return np.asarray(self.center) + local @ rot.T


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Vertices (K, 2) of the convex hull, counter-clockwise, collinear points dropped (monotone chain)."""
    pts = sorted(set(map(tuple, np.round(np.asarray(points, dtype=float), 12))))
    if len(pts) < 3:
        return np.asarray(pts, dtype=float)
    return np.asarray(hull_of_sorted(pts), dtype=float)


def hull_of_sorted(pts: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Andrew's monotone chain over at least 3 points sorted by (x, y): the hull's vertices,
    counter-clockwise, collinear (and repeated) points dropped. Float arithmetic, no numpy: the
    step adjustment calls it on every candidate of a control tick."""
    def chain(points):  # the cross product inline: no call per point
        out = []
        for p in points:
            px, py = p
            while len(out) >= 2:
                (ox, oy), (ax, ay) = out[-2], out[-1]
                if (ax - ox) * (py - oy) - (ay - oy) * (px - ox) > 1e-15:
                    break
                out.pop()
            out.append(p)
        return out

    return chain(pts)[:-1] + chain(reversed(pts))[:-1]


def distance_outside_hulls(points: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Euclidean distance (K,) [m] from each point (K, 2) to the convex hull of its own corners
    (K, V, 2), V >= 3 (repeated corners allowed); 0 inside and on the boundary. Closed form,
    vectorised over K, no hull built and no LP solved.

    Outside a convex hull the nearest point lies on an edge, every edge joins two corners and every
    other segment between corners lies inside the hull: the distance is the least distance to the
    V (V - 1) / 2 segments between corners. A point lies outside exactly when the directions from
    it to the corners leave an angular gap wider than pi (a separating line through it).
    """
    p = np.asarray(points, dtype=float)
    c = np.asarray(corners, dtype=float)
    i, j = np.triu_indices(c.shape[1], k=1)
    a, ab = c[:, i], c[:, j] - c[:, i]  # (K, S, 2) segments
    ap = p[:, None, :] - a
    length2 = np.einsum("ksi,ksi->ks", ab, ab)
    u = np.clip(np.einsum("ksi,ksi->ks", ap, ab) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    gap = ap - u[..., None] * ab
    d = np.sqrt(np.min(np.einsum("ksi,ksi->ks", gap, gap), axis=1))
    rel = c - p[:, None, :]
    angle = np.sort(np.arctan2(rel[..., 1], rel[..., 0]), axis=1)  # (K, V) in [-pi, pi]
    widest = np.maximum(np.max(np.diff(angle, axis=1), axis=1), angle[:, 0] + 2 * np.pi - angle[:, -1])
    return np.where(widest > np.pi, d, 0.0)


@dataclass(frozen=True)
class Polygon:
    """Convex polygon {p : G p <= h}; G (M, 2) unit outward normals, h (M,) [m]; vertices (M, 2) CCW."""

    normals: np.ndarray
    offsets: np.ndarray
    vertices: np.ndarray

    @property
    def rows(self) -> int:
        return self.normals.shape[0]

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """max_i (G_i p - h_i) for points (K, 2) -> (K,): <= 0 inside; a lower bound of the distance outside."""
        p = np.atleast_2d(points)
        return np.max(p @ self.normals.T - self.offsets, axis=1)

    def distance_outside(self, points: np.ndarray) -> np.ndarray:
        """Euclidean distance (K,) [m] from each point to the polygon; 0 inside."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        return distance_outside_hulls(p, np.broadcast_to(self.vertices, (len(p),) + self.vertices.shape))

    def padded(self, rows: int) -> tuple[np.ndarray, np.ndarray]:
        """(G, h) with ``rows`` rows: extra rows 0 p <= 1 are always satisfied (fixed QP sparsity)."""
        if rows < self.rows:
            raise ConfigError("rows", f"polygon has {self.rows} edges, cannot pad to {rows}")
        g = np.zeros((rows, 2))
        h = np.ones(rows)
        g[: self.rows], h[: self.rows] = self.normals, self.offsets
        return g, h


def inradius(normals: np.ndarray, offsets: np.ndarray) -> float:
    """Radius of the largest disc inside {G p <= h} (Chebyshev centre LP) [m]."""
    from scipy.optimize import linprog  # here, not at import: a plan without polygons never pays for scipy

    m = normals.shape[0]
    res = linprog(c=[0, 0, -1], A_ub=np.hstack([normals, np.ones((m, 1))]), b_ub=offsets,
                  bounds=[(None, None), (None, None), (0, None)], method="highs")
    return float(res.x[2]) if res.status == 0 else 0.0


def polygon_from_vertices(vertices: np.ndarray, margin: float = 0.0, inradius_at_least: float = 0.0) -> Polygon:
    """Halfspaces of the convex hull of vertices, each edge moved inward by margin [m].

    Raises ConfigError(``support_polygon``) when the hull is degenerate (a segment or a point) and
    ConfigError(``margin``) when the margin leaves nothing of it. ``inradius_at_least`` [m]: a lower
    bound of the hull's inradius the caller knows (a sole inside it); when it already passes both
    checks the Chebyshev LP is skipped (a walking tick that re-plans pays milliseconds for it).
    """
    if not np.isfinite(margin) or margin < 0:
        raise ConfigError("margin", f"must be a non-negative distance, got {margin:g}")
    hull = convex_hull(vertices)
    if hull.shape[0] < 3:
        raise ConfigError("support_polygon", f"degenerate: its hull has {hull.shape[0]} vertices")
    edges = np.roll(hull, -1, axis=0) - hull
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)  # outward for a CCW hull
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    offsets = np.sum(normals * hull, axis=1)
    known = inradius_at_least >= MIN_INRADIUS and margin < inradius_at_least - MIN_INRADIUS
    radius = inradius_at_least if known else inradius(normals, offsets)
    if radius < MIN_INRADIUS:
        raise ConfigError("support_polygon", f"degenerate: inradius {radius:.2e} m < {MIN_INRADIUS:g} m")
    if margin >= radius - MIN_INRADIUS:
        raise ConfigError("margin", f"{margin:g} m leaves no polygon (inradius {radius:.4f} m)")
    offsets = offsets - margin
    # Vertices of the shrunk polygon: feasible pairwise edge-line intersections (an edge shorter
    # than the margin can vanish, so consecutive intersections are not enough).
    pts = []
    for i in range(len(offsets)):
        for j in range(i + 1, len(offsets)):
            m = np.stack([normals[i], normals[j]])
            if abs(np.linalg.det(m)) > 1e-12:
                p = np.linalg.solve(m, [offsets[i], offsets[j]])
                if np.all(normals @ p - offsets <= 1e-10):
                    pts.append(p)
    verts = convex_hull(np.array(pts))
    for arr in (normals, offsets, verts):
        arr.setflags(write=False)
    return Polygon(normals, offsets, verts)


def support_polygon(soles: Sequence[SoleRectangle], margin: float = 0.0) -> Polygon:
    """Stance sole (one sole) or convex hull of both soles (double support), shrunk by margin [m]."""
    if len(soles) not in (1, 2):
        raise ConfigError("soles", f"need 1 (single support) or 2 (double support) soles, got {len(soles)}")
    inside = max(min(s.half_length, s.half_width) for s in soles)  # a sole's inradius: the hull holds it
    return polygon_from_vertices(np.vstack([s.vertices() for s in soles]), margin, inside)


# --- adapter to the footstep plan (tvdcm_ocp.references.footsteps) --------------------------------

def sole_rectangle(pose, sole) -> SoleRectangle:
    """The sole of a :class:`~tvdcm_ocp.references.footsteps.FootPose` with a ``SoleGeometry``."""
    centre = pose.sole_center(sole)
    return SoleRectangle((centre[0], centre[1]), pose.yaw, sole.half_length, 0.5 * sole.width)


def phase_polygons(footsteps, times: np.ndarray, margin: float = 0.0) -> list[Polygon]:
    """Support polygon at each time (K,) [s] of a ``FootstepPlan``: the stance sole in single
    support, the hull of both soles in double support, shrunk by margin [m]. A sample on a phase
    boundary belongs to the phase that starts there; times past the end use the last phase."""
    index, polygons = _phase_polygons(footsteps, times, margin)
    return [polygons[i] for i in index]


def _phase_polygons(footsteps, times: np.ndarray, margin: float) -> tuple[np.ndarray, list[Polygon]]:
    """(phase index of each time (K,), the support polygon of each phase)."""
    from tvdcm_ocp.references.footsteps import PhaseKind

    phases = footsteps.phases()
    starts = np.array([p.t0 for p in phases])
    index = np.clip(np.searchsorted(starts, np.asarray(times, dtype=float) + 1e-9, side="right") - 1,
                    0, len(phases) - 1)
    polygons = []
    for ph in phases:
        feet = [ph.foot(ph.stance)] if ph.kind is PhaseKind.SINGLE else [ph.left, ph.right]
        polygons.append(support_polygon([sole_rectangle(f, footsteps.sole) for f in feet], margin))
    return index, polygons


def phase_rows(footsteps, times: np.ndarray, margin: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The polygons of :func:`phase_polygons` as padded rows G p <= h: G (K, M, 2), h (K, M), with M
    the most edges of any phase; one polygon per phase, then indexed (no per-sample work)."""
    index, polygons = _phase_polygons(footsteps, times, margin)
    rows = max(p.rows for p in polygons)
    padded = [p.padded(rows) for p in polygons]
    g, h = np.stack([a for a, _ in padded]), np.stack([b for _, b in padded])
    return g[index], h[index]
