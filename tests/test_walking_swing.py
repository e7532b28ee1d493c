"""Swing-foot trajectories: C2 continuity, end conditions, clearance over block edges, timing limits."""

import math

import numpy as np
import pytest

from tvdcm_ocp.control.walking.swing import SwingParams, SwingTrajectory
from tvdcm_ocp.references.polynomials import min_jerk
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.references.footsteps import FootPose, SoleGeometry
from tvdcm_ocp.references.terrain import Box, Terrain

SOLE = SoleGeometry(0.105, 0.105, 0.13)
STEP_UP = SwingTrajectory(FootPose(0.0, 0.085, 0.0, 0.0), FootPose(0.30, 0.085, 0.15, 0.3), 1.28)


def _state(traj, t):
    s = traj(t)
    return np.concatenate([s.position, [s.yaw]]), s.velocity[[0, 1, 2, 5]], s.acceleration[[0, 1, 2, 5]]


def test_min_jerk_integral_form_matches_its_derivatives_by_finite_differences():
    h = 1e-6
    for s in np.linspace(0.01, 0.99, 23):
        p, dp, ddp = min_jerk(s)
        assert abs((min_jerk(s + h)[0] - min_jerk(s - h)[0]) / (2 * h) - dp) < 1e-8
        assert abs((min_jerk(s + h)[1] - min_jerk(s - h)[1]) / (2 * h) - ddp) < 1e-6


def test_swing_starts_at_lift_off_and_ends_at_the_target_at_rest():
    for t, pose in ((0.0, STEP_UP.start), (STEP_UP.duration, STEP_UP.target)):
        p, v, a = _state(STEP_UP, t)
        np.testing.assert_allclose(p, [pose.x, pose.y, pose.z, pose.yaw], atol=1e-15)
        np.testing.assert_allclose(v, 0.0, atol=1e-15)
        np.testing.assert_allclose(a, 0.0, atol=1e-15)


def test_velocity_and_acceleration_are_the_derivatives_of_the_swing_everywhere():
    h = 1e-6
    for t in np.linspace(0.0, STEP_UP.duration + 0.2, 301)[1:-1]:  # includes the late descent
        p, v, a = _state(STEP_UP, t)
        pp, vp, _ = _state(STEP_UP, t + h)
        pm, vm, _ = _state(STEP_UP, t - h)
        np.testing.assert_allclose((pp - pm) / (2 * h), v, atol=1e-7)
        np.testing.assert_allclose((vp - vm) / (2 * h), a, atol=2e-4 * max(1.0, np.abs(a).max()))


def test_swing_is_c2_across_every_junction_of_its_pieces():
    p, T = STEP_UP.params, STEP_UP.duration
    junctions = [p.transfer_delay * T, p.rise_fraction * T, T - p.descent_fraction * T, T - p.transfer_delay * T, T]
    eps = 1e-9
    for tj in junctions:
        for lhs, rhs in zip(_state(STEP_UP, tj - eps), _state(STEP_UP, tj + eps)):
            np.testing.assert_allclose(lhs, rhs, atol=1e-6)


def test_late_descent_goes_below_the_target_at_the_touchdown_speed_and_stops_at_the_depth_limit():
    p = STEP_UP.params  # no measured sole height: the approach law takes the foot on its command
    s = STEP_UP(STEP_UP.duration + p.late_ramp + 0.05)
    assert s.velocity[2] == pytest.approx(-p.touchdown_speed, abs=1e-12)
    assert s.position[2] < STEP_UP.target.z
    deep = STEP_UP(STEP_UP.duration + 10.0)
    assert deep.position[2] == pytest.approx(STEP_UP.target.z - p.max_late_depth, abs=1e-12)
    assert np.all(deep.velocity == 0.0)


def _corner_clearance(traj, terrain, t):
    s = traj(t)
    pose = FootPose(*s.position, s.yaw)
    pts = np.vstack([pose.sole_corners(SOLE), pose.point(SOLE.toe), pose.point(-SOLE.heel)])
    return min(p[2] - terrain.height_at(p[0], p[1]) for p in pts)


@pytest.mark.parametrize("z0, z1", [(0.0, 0.15), (0.15, 0.0), (0.075, 0.15), (0.15, 0.075)])
def test_neither_toe_nor_heel_touches_a_block_edge_up_or_down(z0, z1):
    # a block edge half-way between the footholds: 0.045 m ahead of the toe and behind the heel
    edge = 0.15
    boxes = [Box((edge + 0.5, 0.0), (1.0, 1.0), z1, name="b1")] if z1 > 0 else []
    boxes += [Box((edge - 0.5, 0.0), (1.0, 1.0), z0, name="b0")] if z0 > 0 else []
    terrain = Terrain(tuple(boxes))
    traj = SwingTrajectory(FootPose(0.0, 0.0, z0), FootPose(0.30, 0.0, z1), 1.28)
    ts = np.linspace(0.0, traj.duration, 2001)
    clearance = np.array([_corner_clearance(traj, terrain, t) for t in ts])
    assert clearance.min() >= -1e-12  # never inside the terrain
    lifted = (ts > 0.1 * traj.duration) & (ts < 0.9 * traj.duration)
    assert clearance[lifted].min() > 0.005  # clear of both levels while it moves


def test_clearance_is_above_the_higher_foothold():
    assert STEP_UP.apex == pytest.approx(0.15 + STEP_UP.params.clearance)
    zs = [STEP_UP(t).position[2] for t in np.linspace(0, STEP_UP.duration, 500)]
    assert max(zs) == pytest.approx(STEP_UP.apex, abs=1e-12)


def test_a_swing_too_short_for_its_clearance_is_refused_naming_the_field():
    fast = SwingTrajectory(FootPose(0.0, 0.0, 0.0), FootPose(0.3, 0.0, 0.15), 0.2)
    with pytest.raises(ConfigError, match=r"footsteps.steps\[2\].ss_duration: swing of 0.200 s is too short"):
        fast.check_feasible("footsteps.steps[2].ss_duration")
    STEP_UP.check_feasible("x")  # the paper's timing is fine


def test_peak_speed_and_acceleration_bounds_are_those_of_the_sampled_swing():
    ts = np.linspace(0, STEP_UP.duration, 20001)
    v = max(abs(STEP_UP(t).velocity[2]) for t in ts)
    a = max(abs(STEP_UP(t).acceleration[2]) for t in ts)
    assert v == pytest.approx(STEP_UP.peak_vertical_speed(), rel=1e-6)
    assert a == pytest.approx(STEP_UP.peak_vertical_acceleration(), rel=1e-4)


def test_yaw_takes_the_short_way_round():
    traj = SwingTrajectory(FootPose(0, 0, 0, math.radians(170)), FootPose(0.2, 0, 0, math.radians(-170)), 1.0)
    assert abs(traj(0.5).yaw - math.pi) < math.radians(10.0001)


def test_swing_params_are_validated():
    with pytest.raises(ConfigError, match="swing.clearance"):
        SwingParams(clearance=0.0)
    with pytest.raises(ConfigError, match="swing.transfer_delay"):
        SwingParams(transfer_delay=0.45)
