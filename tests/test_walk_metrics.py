"""The CoP's distance outside the support polygon, in closed form over all ticks of a walk: against
hand-computed points (inside, on an edge, beyond a vertex, beyond an edge, a rotated sole, the hull
of two soles at different yaws) and, for random points, against the membership LP and the
Euclidean projection QP written here."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import linprog

from tvdcm_ocp.planning.support_polygon import distance_outside_hulls
from tvdcm_ocp.sim.walk_metrics import cop_outside, sole_corners

HL, HW = 0.1, 0.05  # half length, half width of the soles below [m]


def _rot(yaw: float) -> np.ndarray:
    return np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])


def _rectangle(center, yaw, hl=HL, hw=HW) -> np.ndarray:
    """Corners (4, 2) written out in the sole frame and rotated here."""
    local = np.array([[hl, -hw], [hl, hw], [-hl, hw], [-hl, -hw]])
    return np.asarray(center, dtype=float) + local @ _rot(yaw).T


def _one(point, corners) -> float:
    return float(distance_outside_hulls(np.asarray(point, dtype=float)[None], np.asarray(corners)[None])[0])


# left sole at (0, 0.1) yaw 0, right sole at (0.25, -0.1) yaw pi/2: corners (written out by hand)
# (+-0.1, 0.05 / 0.15) and (0.2 / 0.3, 0 / -0.2); hull (0.2, -0.2), (0.3, -0.2), (0.3, 0), (0.1, 0.15),
# (-0.1, 0.15), (-0.1, 0.05)
TWO_SOLES = np.array([[0.1, 0.05], [0.1, 0.15], [-0.1, 0.15], [-0.1, 0.05],
                      [0.3, 0.0], [0.3, -0.2], [0.2, -0.2], [0.2, 0.0]])


def test_sole_corners_are_the_rotated_rectangle_counter_clockwise():
    got = sole_corners(np.array([0.25, -0.1]), np.array(np.pi / 2), HL, HW)
    np.testing.assert_allclose(got, [[0.3, 0.0], [0.2, 0.0], [0.2, -0.2], [0.3, -0.2]], atol=1e-15)


@pytest.mark.parametrize("point, expected", [
    ((0.02, -0.01), 0.0),                   # inside
    ((0.1, 0.02), 0.0),                     # on the front edge
    ((-0.1, -0.05), 0.0),                   # on a corner
    ((0.13, 0.09), np.hypot(0.03, 0.04)),   # beyond the front-left corner: 0.05
    ((0.02, -0.12), 0.07),                  # beyond the right edge
    ((-0.35, 0.0), 0.25),                   # behind the heel
])
def test_distance_to_a_sole_is_zero_inside_and_euclidean_outside(point, expected):
    assert _one(point, _rectangle((0.0, 0.0), 0.0)) == pytest.approx(expected, abs=1e-15)


@pytest.mark.parametrize("yaw", [0.7, -2.3, np.pi / 2])
def test_distance_to_a_rotated_sole_follows_its_frame(yaw):
    center, rot = np.array([0.3, -0.1]), _rot(yaw)
    corners = _rectangle(center, yaw)
    assert _one(center + rot @ [0.099, 0.049], corners) == 0.0
    assert _one(center + rot @ [HL + 0.03, HW + 0.04], corners) == pytest.approx(0.05, abs=1e-15)
    assert _one(center + rot @ [0.0, -HW - 0.02], corners) == pytest.approx(0.02, abs=1e-15)
    assert _one(center + rot @ [-HL - 0.01, 0.03], corners) == pytest.approx(0.01, abs=1e-15)


def test_distance_to_two_soles_at_different_yaws_is_to_their_hull():
    np.testing.assert_allclose(TWO_SOLES[4:], _rectangle((0.25, -0.1), np.pi / 2)[[0, 3, 2, 1]], atol=1e-15)
    # the edge (0.3, 0) -> (0.1, 0.15) joins the soles: length 0.25, outward normal (0.6, 0.8)
    assert _one(np.array([0.2, 0.075]) + 0.02 * np.array([0.6, 0.8]), TWO_SOLES) == pytest.approx(0.02, abs=1e-15)
    # the edge (-0.1, 0.05) -> (0.2, -0.2): outward normal (-0.25, -0.3) / |.|
    n = np.array([-0.25, -0.3]) / np.hypot(0.25, 0.3)
    assert _one(np.array([0.05, -0.075]) + 0.03 * n, TWO_SOLES) == pytest.approx(0.03, abs=1e-15)
    assert _one((0.33, -0.24), TWO_SOLES) == pytest.approx(0.05, abs=1e-15)  # beyond the corner (0.3, -0.2)
    assert _one((0.15, 0.05), TWO_SOLES) == 0.0  # between the soles, on neither: inside the hull
    assert _one((0.125, 0.0), TWO_SOLES) == 0.0
    assert _one((0.1, 0.15), TWO_SOLES) == 0.0  # a hull vertex


def _projection_qp(n_corners: int):
    """min |x - p|^2 over x = sum lambda_i c_i, lambda >= 0, sum lambda = 1 (qpOASES, exact active set)."""
    n = 2 + n_corners
    solver = ca.conic("projection", "qpoases", {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity.dense(3, n)},
                      {"printLevel": "none", "hessian_type": "semidef", "error_on_fail": True})
    h = np.diag([2.0, 2.0] + [0.0] * n_corners)

    def distance(p, corners):
        a = np.zeros((3, n))
        a[:2, :2], a[:2, 2:], a[2, 2:] = np.eye(2), -corners.T, 1.0
        sol = solver(h=h, g=np.concatenate([-2 * p, np.zeros(n_corners)]), a=a, lba=[0, 0, 1], uba=[0, 0, 1],
                     lbx=[-np.inf, -np.inf] + [0.0] * n_corners, ubx=[np.inf] * n)
        return float(np.linalg.norm(np.array(sol["x"]).ravel()[:2] - p))
    return distance


def _in_hull_lp(p, corners) -> bool:
    """p is a convex combination of the corners (feasibility LP, HiGHS)."""
    v = len(corners)
    return linprog(np.zeros(v), A_eq=np.vstack([corners.T, np.ones(v)]), b_eq=[*p, 1.0], bounds=(0, None),
                   method="highs").status == 0


def test_random_points_against_the_membership_lp_and_the_projection_qp():
    rng = np.random.default_rng(28)
    k = 300
    yaws = rng.uniform(-np.pi, np.pi, (k, 2))
    centers = np.stack([rng.uniform(-0.05, 0.05, k), rng.uniform(0.05, 0.15, k)], axis=1)
    other = centers + np.stack([rng.uniform(-0.3, 0.3, k), rng.uniform(-0.3, -0.15, k)], axis=1)
    corners = np.concatenate([np.array([_rectangle(c, y[0]) for c, y in zip(centers, yaws)]),
                              np.array([_rectangle(c, y[1], 0.11, 0.065) for c, y in zip(other, yaws)])], axis=1)
    points = (centers + other) / 2 + rng.uniform(-0.35, 0.35, (k, 2))
    ours = distance_outside_hulls(points, corners)
    qp = _projection_qp(8)
    inside = 0
    for p, c, d in zip(points, corners, ours):
        if _in_hull_lp(p, c):
            inside += 1
            assert d == 0.0
        else:
            assert d > 0.0
        assert d == pytest.approx(qp(p, c), abs=1e-12)
    assert 50 < inside < k - 50  # both sides exercised


def test_a_point_a_hair_outside_an_edge_is_that_far_out():
    corners = _rectangle((0.0, 0.0), 0.0)
    for eps in (1e-6, 1e-9, 1e-12):
        assert _one((HL + eps, 0.01), corners) == pytest.approx(eps, rel=1e-3)
        assert _one((HL - eps, 0.01), corners) == 0.0


def _log(rows):
    """A per-tick log of (fz_left, fz_right, cop, left (x, y, yaw), right (x, y, yaw))."""
    k = len(rows)
    log = {"t": np.arange(k) * 0.002, "force_meas": np.zeros((k, 2, 3)), "cop_meas": np.zeros((k, 2)),
           "foot_pos": np.zeros((k, 2, 3)), "foot_yaw": np.zeros((k, 2))}
    for i, (fl, fr, cop, left, right) in enumerate(rows):
        log["force_meas"][i, :, 2] = fl, fr
        log["cop_meas"][i] = cop
        log["foot_pos"][i, :, :2] = [left[:2], right[:2]]
        log["foot_yaw"][i] = left[2], right[2]
    return log


def test_cop_outside_uses_only_the_loaded_soles_and_marks_unsupported_ticks():
    weight, share = 1000.0, 0.02  # a sole counts at 20 N or more
    left, right = (0.0, 0.1, 0.0), (0.25, -0.1, np.pi / 2)
    between = (0.15, 0.05)  # inside the hull of both soles, on neither
    log = _log([
        (500, 500, between, left, right),                        # double support: inside
        (999, 19.9, between, left, right),                       # the right sole carries < 20 N: left only
        (20.0, 0.0, (0.13, 0.19), left, right),                  # exactly 20 N counts; beyond the left toe corner
        (0, 0, between, left, right),                            # no loaded sole: NaN
        (500, 500, (np.nan, np.nan), left, right),               # no CoP: NaN
        (0, 800, (0.33, -0.24), left, right),                    # right only, yawed: beyond its corner
        (500, 500, (0.212, 0.091), left, right),                 # beyond the edge joining the soles
    ])
    got = cop_outside(log, HL, HW, weight, loaded=share)
    # left only: between lies 0.05 in front of the left sole's front edge x = 0.1
    expected = [0.0, 0.05, np.hypot(0.03, 0.04), np.nan, np.nan, 0.05, 0.02]
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-15)


def test_a_sole_centred_ahead_of_its_frame_is_measured_from_its_centre():
    weight, ahead, yaw = 1000.0, 0.02, np.pi / 2  # the sole frame at the ankle, the sole's centre 2 cm ahead
    frame = (0.3, -0.1, yaw)
    # along the foot (+y in the world): the toe edge at 0.02 + HL ahead of the frame, the heel at HL - 0.02 behind
    log = _log([(500, 0, (0.3, -0.1 + ahead + HL + 0.03), frame, frame),
                (500, 0, (0.3, -0.1 - (HL - ahead) - 0.01), frame, frame),
                (500, 0, (0.3, -0.1 - (HL - ahead) + 0.001), frame, frame)])
    np.testing.assert_allclose(cop_outside(log, HL, HW, weight, ahead=ahead), [0.03, 0.01, 0.0], rtol=0, atol=1e-15)
