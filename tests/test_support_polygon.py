"""Support polygons: halfspaces of soles of any yaw, hulls in double support, margins, degeneracy."""

from __future__ import annotations

import numpy as np
import pytest

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.planning.support_polygon import SoleRectangle, convex_hull, polygon_from_vertices, support_polygon


def _in_rotated_rectangle(sole, p, margin=0.0):
    c, s = np.cos(sole.yaw), np.sin(sole.yaw)
    local = (p - sole.center) @ np.array([[c, -s], [s, c]])  # world -> sole frame
    return (np.abs(local[:, 0]) <= sole.half_length - margin) & (np.abs(local[:, 1]) <= sole.half_width - margin)


@pytest.mark.parametrize("yaw", [0.0, 0.3, -1.2, np.pi / 2, 2.9])
def test_single_support_polygon_is_the_rotated_sole_shrunk_by_the_margin(yaw):
    sole = SoleRectangle((0.3, -0.1), yaw, 0.11, 0.065)
    poly = support_polygon([sole], margin=0.02)
    assert poly.rows == 4
    assert np.allclose(np.linalg.norm(poly.normals, axis=1), 1.0, atol=1e-15)
    pts = np.random.default_rng(0).uniform(-0.2, 0.2, (4000, 2)) + sole.center
    assert np.array_equal(poly.signed_distance(pts) <= 0, _in_rotated_rectangle(sole, pts, 0.02))


def test_double_support_polygon_is_the_hull_of_both_soles():
    left, right = SoleRectangle((0.0, 0.1), 0.2, 0.1, 0.05), SoleRectangle((0.25, -0.1), -0.1, 0.1, 0.05)
    poly = support_polygon([left, right])
    verts = np.vstack([left.vertices(), right.vertices()])
    assert np.all(poly.signed_distance(verts) <= 1e-12)  # every corner inside the hull
    # independent truth: a point is in the hull iff it is a convex combination of the corners (LP)
    from scipy.optimize import linprog
    rng = np.random.default_rng(1)
    for p in rng.uniform([-0.2, -0.3], [0.45, 0.3], (200, 2)):
        feasible = linprog(np.zeros(8), A_eq=np.vstack([verts.T, np.ones(8)]), b_eq=[*p, 1],
                           bounds=(0, None), method="highs").status == 0
        assert feasible == bool(poly.signed_distance(p)[0] <= 1e-12)


def test_distance_outside_is_euclidean_and_zero_inside():
    poly = support_polygon([SoleRectangle((0.0, 0.0), 0.0, 0.1, 0.05)])
    assert poly.distance_outside([[0.0, 0.0]])[0] == 0.0
    assert poly.distance_outside([[0.2, 0.0]])[0] == pytest.approx(0.1, abs=1e-15)
    assert poly.distance_outside([[0.13, 0.09]])[0] == pytest.approx(np.hypot(0.03, 0.04), abs=1e-15)


def test_margin_shrinks_every_edge_of_a_hull_with_short_edges():
    # two soles side by side: the hull has short connecting edges that vanish under the margin
    soles = [SoleRectangle((0.0, 0.1), 0.0, 0.1, 0.05), SoleRectangle((0.005, -0.1), 0.0, 0.1, 0.05)]
    poly = support_polygon(soles, margin=0.03)
    hull = support_polygon(soles)
    assert np.all(poly.signed_distance(poly.vertices) <= 1e-12)
    # every vertex of the shrunk polygon is at least the margin inside the unshrunk hull
    assert np.all(hull.signed_distance(poly.vertices) <= -0.03 + 1e-12)


def test_padding_adds_rows_that_are_always_satisfied():
    poly = support_polygon([SoleRectangle((0.0, 0.0), 0.4, 0.1, 0.05)])
    g, h = poly.padded(8)
    assert g.shape == (8, 2) and np.all(g[4:] == 0) and np.all(h[4:] == 1)


@pytest.mark.parametrize("make,field", [
    (lambda: SoleRectangle((0, 0), 0, 0.0, 0.05), "sole.half_length"),
    (lambda: SoleRectangle((0, 0), 0, 0.1, -0.05), "sole.half_width"),
    (lambda: polygon_from_vertices(np.array([[0, 0], [1, 1], [2, 2.0]])), "support_polygon"),
    (lambda: polygon_from_vertices(np.array([[0, 0], [1, 0], [0.5, 1e-6]])), "support_polygon"),
    (lambda: support_polygon([SoleRectangle((0, 0), 0, 0.1, 0.05)], margin=0.05), "margin"),
    (lambda: support_polygon([SoleRectangle((0, 0), 0, 0.1, 0.05)], margin=-0.01), "margin"),
    (lambda: support_polygon([]), "soles"),
])
def test_degenerate_polygons_are_rejected_naming_the_field(make, field):
    with pytest.raises(ConfigError) as err:
        make()
    assert err.value.field == field


def test_convex_hull_drops_interior_and_collinear_points():
    pts = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [0, 1], [1, 0.5]], dtype=float)
    hull = convex_hull(pts)
    start = int(np.flatnonzero((hull == [0.0, 0.0]).all(axis=1))[0])
    # the four corners counter-clockwise from the origin: (1, 0) lies on an edge, (1, 0.5) inside
    assert np.array_equal(np.roll(hull, -start, axis=0), [[0, 0], [2, 0], [2, 1], [0, 1]])
    x, y = hull.T
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) == 2.0  # shoelace: CCW, area 2 x 1


def test_a_hull_of_soles_has_at_least_the_inradius_of_its_widest_sole_so_its_lp_check_can_be_skipped():
    from tvdcm_ocp.planning.support_polygon import inradius

    rng = np.random.default_rng(3)
    for _ in range(20):
        soles = [SoleRectangle(tuple(rng.uniform(-0.3, 0.3, 2)), rng.uniform(-np.pi, np.pi), rng.uniform(0.02, 0.15),
                               rng.uniform(0.02, 0.1)) for _ in range(rng.integers(1, 3))]
        poly = support_polygon(soles)  # the bound, no LP
        bound = max(min(s.half_length, s.half_width) for s in soles)
        assert inradius(poly.normals, poly.offsets) >= bound - 1e-12  # the Chebyshev LP agrees
        with_lp = polygon_from_vertices(np.vstack([s.vertices() for s in soles]))  # the same polygon
        np.testing.assert_array_equal(poly.normals, with_lp.normals)
        np.testing.assert_array_equal(poly.offsets, with_lp.offsets)


def test_a_margin_the_sole_bound_cannot_prove_falls_back_to_the_lp():
    long_thin = [SoleRectangle((0.0, 0.0), 0.0, 0.1, 0.02), SoleRectangle((0.0, 0.2), 0.0, 0.1, 0.02)]
    poly = support_polygon(long_thin, margin=0.05)  # > the soles' 0.02 m, < the hull's 0.1 m: the LP says so
    np.testing.assert_allclose(np.sort(poly.vertices, axis=0)[[0, -1]], [[-0.05, 0.03], [0.05, 0.17]], atol=1e-12)
    with pytest.raises(ConfigError) as err:
        support_polygon(long_thin, margin=0.2)
    assert err.value.field == "margin"
