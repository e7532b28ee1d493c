"""Gait timing and swing shapes against values computed here: phases that are not whole numbers of
control ticks, the touch-down proximity test at its boundary, rise and descent fractions that
differ, and a retargeted swing over terrain higher between the feet than at the target."""

import math

import numpy as np
import pytest

from tvdcm_ocp.control.walking.gait import ContactParams, GaitPhase, GaitStateMachine
from tvdcm_ocp.control.walking.swing import RetargetedSwing, SwingParams, SwingSample, SwingTrajectory, swept_height
from tvdcm_ocp.references.footsteps import FootPose, Footstep, FootstepPlan, Side, SoleGeometry
from tvdcm_ocp.references.terrain import Box, Terrain

SOLE = SoleGeometry(0.105, 0.105, 0.13)
LEFT, RIGHT = FootPose(0.0, 0.085, 0.0), FootPose(0.0, -0.085, 0.0)
TARGET = FootPose(0.3, -0.085, 0.0)


def _min_jerk(u):
    """The minimum-jerk blend 10 u^3 - 15 u^4 + 6 u^5 on [0, 1], held outside, and its derivatives."""
    u = min(max(u, 0.0), 1.0)
    return (10 * u**3 - 15 * u**4 + 6 * u**5, 30 * u**2 - 60 * u**3 + 30 * u**4, 60 * u - 180 * u**2 + 120 * u**3)


def _plan(ds, ss):
    return FootstepPlan(LEFT, RIGHT, (Footstep(Side.RIGHT, TARGET, ds, ss),
                                      Footstep(Side.LEFT, FootPose(0.6, 0.085, 0.0), ds, ss)), SOLE, 0.32, 0.5)


def _update(sm, t, right_force, right_sole):
    return sm.update(t, np.array([700.0, right_force]), np.array([LEFT.position, right_sole]), np.zeros(2))


# -- gait timing ---------------------------------------------------------------------------------

def test_a_double_support_that_is_not_a_tick_multiple_lifts_off_at_its_planned_instant_not_at_the_tick():
    ds, ss, dt = 0.105, 0.333, 0.01
    sm = GaitStateMachine(_plan(ds, ss))
    assert _update(sm, 0.10, 500.0, RIGHT.position) == [] and sm.phase is GaitPhase.DOUBLE
    out = _update(sm, 0.11, 0.0, RIGHT.position)  # the first tick past 0.105 s
    assert [tr.kind for tr in out] == ["lift_off"] and sm.phase is GaitPhase.SINGLE
    assert out[0].time == pytest.approx(ds, abs=1e-15)
    assert sm.phase_time(0.11) == pytest.approx(0.11 - ds, abs=1e-15)  # 5 ms into the swing already
    # a touch-down 0.2 s after the tick: 0.205 s into the swing, planned 0.333 -> early by 0.128 s
    td = _update(sm, 0.31, 500.0, TARGET.position)
    assert td[0].kind == "touchdown" and td[0].timing == "early"
    assert td[0].offset == pytest.approx(ss - (0.31 - ds), abs=1e-12)
    assert dt  # ticks of 10 ms: neither 0.105 nor 0.333 is a multiple


def test_a_double_support_ends_on_the_tick_whose_accumulated_time_rounds_just_below_its_end():
    sm = GaitStateMachine(_plan(1.0, 1.28))
    t = 0.0
    for _ in range(9):
        t += 0.1
        assert _update(sm, t, 500.0, RIGHT.position) == []
    t += 0.1
    assert t < 1.0  # ten additions of 0.1 give 0.9999999999999999
    assert [tr.kind for tr in _update(sm, t, 500.0, RIGHT.position)] == ["lift_off"]


def test_the_plan_clock_of_a_swing_started_between_ticks_is_held_at_its_planned_end():
    ds, ss = 0.105, 0.333
    sm = GaitStateMachine(_plan(ds, ss))
    _update(sm, 0.11, 0.0, RIGHT.position)
    assert sm.plan_time(0.3) == pytest.approx(0.3 - ds, abs=1e-15)
    assert sm.plan_time(ds + ss + 0.1) == ss  # late: held
    assert sm.planned_duration() == ss


def _in_swing(params=ContactParams()):
    sm = GaitStateMachine(_plan(0.1, 1.0), params)
    _update(sm, 0.1, 0.0, RIGHT.position)
    assert sm.phase is GaitPhase.SINGLE
    return sm


def test_a_sole_exactly_the_touchdown_distance_above_its_target_counts_as_landed():
    sm = _in_swing()
    sole = TARGET.position + [0.0, 0.0, 0.03]  # |d| = 0.03 to the bit
    assert _update(sm, 0.1 + 0.7, 500.0, sole)[0].kind == "touchdown"


def test_a_sole_just_beyond_the_touchdown_distance_only_vertically_does_not_count():
    sm = _in_swing()
    # horizontally on the target, 31 mm above it: a horizontal-only distance would call this landed
    assert _update(sm, 0.8, 500.0, TARGET.position + [0.0, 0.0, 0.031]) == []
    # 20 mm ahead and 25 mm above: |d| = 32 mm > 30 mm although each component is within it
    assert _update(sm, 0.81, 500.0, TARGET.position + [0.02, 0.0, 0.025]) == []
    assert _update(sm, 0.82, 500.0, TARGET.position + [0.018, 0.0, 0.0]) != []


def test_a_force_exactly_at_the_threshold_counts_as_contact_and_just_below_does_not():
    sm = _in_swing(ContactParams(touchdown_force=60.0))
    assert _update(sm, 0.8, np.nextafter(60.0, 0.0), TARGET.position) == []
    assert _update(sm, 0.81, 60.0, TARGET.position)[0].kind == "touchdown"


def test_contact_at_exactly_the_early_fraction_of_the_swing_ends_it_and_a_tick_before_does_not():
    sm = _in_swing(ContactParams(early_fraction=0.5))  # swing from 0.1 s, planned 1.0 s
    assert _update(sm, 0.1 + 0.49, 500.0, TARGET.position) == []
    td = _update(sm, 0.1 + 0.5, 500.0, TARGET.position)
    assert td[0].timing == "early" and td[0].offset == pytest.approx(0.5, abs=1e-12)


def test_only_the_swing_foots_force_and_position_decide_the_touchdown():
    sm = _in_swing()  # the right foot swings; the left stands loaded on its own sole
    out = sm.update(0.8, np.array([700.0, 0.0]), np.array([TARGET.position, RIGHT.position]), np.zeros(2))
    assert out == []  # the stance foot on the target's spot with force proves nothing
    out = sm.update(0.81, np.array([0.0, 500.0]), np.array([LEFT.position, TARGET.position]), np.array([0.0, 0.2]))
    assert out[0].kind == "touchdown" and sm.landed[1].yaw == 0.2 and sm.landed[0] == LEFT


def test_a_late_swing_is_forced_down_exactly_max_late_after_its_planned_end():
    sm = GaitStateMachine(_plan(0.25, 1.0), ContactParams(max_late=0.25))  # binary-exact times
    _update(sm, 0.25, 0.0, RIGHT.position)  # lift-off: swing 0.25 .. 1.25 s planned
    assert _update(sm, 1.25 + 0.24, 0.0, TARGET.position) == []
    td = _update(sm, 1.5, 0.0, TARGET.position)  # 1.25 s into the swing, to the bit
    assert td[0].timing == "forced" and td[0].offset == -0.25


# -- swing shapes --------------------------------------------------------------------------------

def test_a_swing_rising_faster_than_it_descends_follows_each_min_jerk_piece_over_its_own_fraction():
    p = SwingParams(clearance=0.06, rise_fraction=0.2, descent_fraction=0.45, transfer_delay=0.1)
    T = 1.0
    start, target = FootPose(0.0, 0.1, 0.0, 0.0), FootPose(0.4, 0.2, 0.1, 0.5)
    swing = SwingTrajectory(start, target, T, p)
    top = 0.1 + 0.06
    for t in np.linspace(0.0, T, 41):
        if t <= 0.2:
            w, dw, ddw = _min_jerk(t / 0.2)
            z, vz, az = w * top, dw / 0.2 * top, ddw / 0.04 * top
        elif t <= T - 0.45:
            z, vz, az = top, 0.0, 0.0
        else:
            w, dw, ddw = _min_jerk((t - 0.55) / 0.45)
            z, vz, az = top + w * (0.1 - top), dw / 0.45 * (0.1 - top), ddw / 0.45**2 * (0.1 - top)
        u, du, ddu = _min_jerk((t - 0.1) / 0.8)
        s = swing(t)
        np.testing.assert_allclose(s.position, [0.4 * u, 0.1 + 0.1 * u, z], atol=1e-12)
        np.testing.assert_allclose(s.velocity, [0.4 * du / 0.8, 0.1 * du / 0.8, vz, 0, 0, 0.5 * du / 0.8], atol=1e-11)
        np.testing.assert_allclose(s.acceleration, [0.4 * ddu / 0.64, 0.1 * ddu / 0.64, az, 0, 0, 0.5 * ddu / 0.64],
                                   atol=1e-10)
        assert s.yaw == pytest.approx(0.5 * u, abs=1e-12)
    # the peak speed is that of the steeper piece: the 0.16 m rise over 0.2 s, not the 0.06 m descent
    assert swing.peak_vertical_speed() == pytest.approx(1.875 * 0.16 / 0.2, rel=1e-12)
    assert swing.peak_vertical_acceleration() == pytest.approx(10 / math.sqrt(3) * 0.16 / 0.04, rel=1e-12)


def test_a_swing_descending_faster_than_it_rises_peaks_on_the_descent():
    p = SwingParams(clearance=0.05, rise_fraction=0.45, descent_fraction=0.15, transfer_delay=0.1)
    swing = SwingTrajectory(FootPose(0.0, 0.0, 0.2), FootPose(0.3, 0.0, 0.0), 1.2, p)
    # apex 0.25: rise 0.05 m over 0.54 s, descent 0.25 m over 0.18 s
    assert swing.peak_vertical_speed() == pytest.approx(1.875 * 0.25 / 0.18, rel=1e-12)
    assert swing.peak_vertical_acceleration() == pytest.approx(10 / math.sqrt(3) * 0.25 / 0.18**2, rel=1e-12)
    ts = np.linspace(0.0, 1.2, 24001)
    vz = np.array([swing(t).velocity[2] for t in ts])
    assert -vz.min() == pytest.approx(1.875 * 0.25 / 0.18, rel=1e-6)
    assert swing(1.2 - 0.09).position[2] == pytest.approx(0.125, abs=1e-12)  # halfway down at mid-descent
    assert swing(0.45 * 1.2).position[2] == pytest.approx(0.25, abs=1e-12)


def test_a_swing_over_a_block_between_the_feet_clears_the_block_not_the_footholds():
    terrain = Terrain((Box((0.2, 0.0), (0.1, 0.4), 0.12, name="ridge"),))
    start, target = FootPose(0.0, 0.0, 0.0), FootPose(0.4, 0.0, 0.03)
    floor = swept_height(terrain, start, target, SOLE)
    assert floor == 0.12  # the sole passes over the ridge; both footholds are lower
    swing = SwingTrajectory(start, target, 1.0, SwingParams(clearance=0.06), floor)
    assert swing.apex == pytest.approx(0.18, abs=1e-15)
    assert swing(0.5).position[2] == pytest.approx(0.18, abs=1e-15)


def test_the_swept_height_of_a_path_beside_a_block_is_the_ground():
    terrain = Terrain((Box((0.2, 0.5), (0.1, 0.2), 0.12),))
    assert swept_height(terrain, FootPose(0.0, 0.0, 0.0), FootPose(0.4, 0.0, 0.0), SOLE) == 0.0


def _retarget(floor, target=FootPose(0.35, -0.05, 0.05, 0.2)):
    p = SwingParams(clearance=0.06, rise_fraction=0.4, descent_fraction=0.4, transfer_delay=0.15)
    now = SwingSample(np.array([0.1, -0.08, 0.09]), 0.05, np.array([0.4, 0.1, 0.2, 0.0, 0.0, 0.3]),
                      np.array([1.0, -0.5, -2.0, 0.0, 0.0, 0.1]))
    return RetargetedSwing(now, 0.3, target, 1.0, p, floor), now


def test_a_retargeted_swing_over_terrain_higher_than_its_target_rises_to_that_terrain_plus_clearance():
    swing, now = _retarget(floor=0.2)
    assert swing.apex == pytest.approx(0.26, abs=1e-15)
    # z: a quintic from the current state to the apex, at rest, at T - min(0.4 T, 0.6 (T - t0)) = 0.6 s
    t_d = 1.0 - min(0.4, 0.6 * 0.7)
    assert swing(t_d).position[2] == pytest.approx(0.26, abs=1e-12)
    assert swing(t_d).velocity[2] == pytest.approx(0.0, abs=1e-12)
    # then down to the target by the nominal min-jerk descent, halfway at the midpoint
    assert swing(0.5 * (t_d + 1.0)).position[2] == pytest.approx(0.5 * (0.26 + 0.05), abs=1e-12)
    assert swing(1.0).position[2] == pytest.approx(0.05, abs=1e-12)
    # the same retarget without the terrain turns at the target's own apex
    low, _ = _retarget(floor=-math.inf)
    assert low(t_d).position[2] == pytest.approx(0.11, abs=1e-12)


def test_a_retargeted_swing_starts_on_the_commanded_sample_and_reaches_its_target_before_touchdown():
    swing, now = _retarget(floor=0.2)
    s = swing(0.3)
    np.testing.assert_allclose(s.position, now.position, atol=1e-14)
    np.testing.assert_allclose(s.velocity, now.velocity, atol=1e-12)
    np.testing.assert_allclose(s.acceleration, now.acceleration, atol=1e-10)
    t_h = 1.0 - min(0.15 * 1.0, 0.25 * 0.7)  # the horizontal transfer ends 0.15 s before touch-down
    for t in (t_h, 0.5 * (t_h + 1.0), 1.0):
        assert swing(t).position[:2] == pytest.approx([0.35, -0.05], abs=1e-12)
        assert swing(t).yaw == pytest.approx(0.2, abs=1e-12)
        assert np.abs(swing(t).velocity[[0, 1, 5]]).max() == pytest.approx(0.0, abs=1e-12)
    # by finite differences, the horizontal velocity is the derivative of the position
    h = 1e-6
    for t in (0.4, 0.6, 0.8):
        fd = (swing(t + h).position - swing(t - h).position) / (2 * h)
        np.testing.assert_allclose(swing(t).velocity[:3], fd, atol=1e-7)


def test_a_retarget_too_late_for_an_apex_goes_straight_down_to_the_target():
    p = SwingParams()
    now = SwingSample(np.array([0.3, 0.0, 0.04]), 0.0, np.zeros(6), np.zeros(6))
    swing = RetargetedSwing(now, 0.97, FootPose(0.31, 0.0, 0.0), 1.0, p, 0.5)
    # t_d = 1 - min(0.4, 0.6 * 0.03) = 0.982: less than 0.04 s after the retarget, so one quintic
    zs = [swing(t).position[2] for t in np.linspace(0.97, 1.0, 31)]
    assert max(zs) == pytest.approx(0.04, abs=1e-12) and zs[-1] == pytest.approx(0.0, abs=1e-12)
    assert np.all(np.diff(zs) <= 1e-15)


@pytest.mark.parametrize("yaw", [0.0, math.pi / 2, -2.4])
def test_the_swept_sole_reaches_from_its_heel_to_its_toe_not_the_other_way(yaw):
    """A sole 5 cm behind the ankle and 20 cm ahead of it (+2 cm margin) standing still: a block
    18-30 cm ahead is under its toe, a block 8-30 cm behind it is not under its heel."""
    sole = SoleGeometry(heel=0.05, toe=0.2, width=0.1)
    c, s = math.cos(yaw), math.sin(yaw)
    foot = FootPose(0.4, -0.3, 0.0, yaw)

    def block_along(lo, hi):  # a block spanning [lo, hi] along the foot's heading, 0.3 m wide
        mid = 0.5 * (lo + hi)
        return Terrain((Box((foot.x + mid * c, foot.y + mid * s), (hi - lo, 0.3), 0.1, yaw=yaw),))

    assert swept_height(block_along(0.18, 0.3), foot, foot, sole) == 0.1
    assert swept_height(block_along(-0.3, -0.08), foot, foot, sole) == 0.0


def _hermite_quintic(T, p0, v0, a0, p1):
    """Coefficients of the quintic from (p0, v0, a0) at 0 to (p1, 0, 0) at T, by a linear solve."""
    rows = [[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 2, 0, 0, 0],
            [1, T, T**2, T**3, T**4, T**5], [0, 1, 2 * T, 3 * T**2, 4 * T**3, 5 * T**4],
            [0, 0, 2, 6 * T, 12 * T**2, 20 * T**3]]
    return np.linalg.solve(np.array(rows, float), [p0, v0, a0, p1, 0.0, 0.0])


def test_a_retargeted_swing_moves_horizontally_by_the_hermite_quintic_that_ends_before_touchdown():
    swing, now = _retarget(floor=0.2)
    t0, t_h = 0.3, 1.0 - min(0.15 * 1.0, 0.25 * 0.7)  # ends 0.15 s before touch-down, not 0.175
    cx = _hermite_quintic(t_h - t0, now.position[0], now.velocity[0], now.acceleration[0], 0.35)
    cy = _hermite_quintic(t_h - t0, now.position[1], now.velocity[1], now.acceleration[1], -0.05)
    cyaw = _hermite_quintic(t_h - t0, now.yaw, now.velocity[5], now.acceleration[5], 0.2)
    for t in (0.4, 0.6, 0.8, 0.84):
        h = t - t0
        powers = h ** np.arange(6)
        assert swing(t).position[0] == pytest.approx(cx @ powers, abs=1e-12)
        assert swing(t).position[1] == pytest.approx(cy @ powers, abs=1e-12)
        assert swing(t).yaw == pytest.approx(cyaw @ powers, abs=1e-12)
    assert abs(swing(0.84).velocity[0]) > 1e-4  # still moving 10 ms before the transfer ends


def test_the_horizontal_transfer_waits_its_share_of_a_long_swing_at_each_end():
    p = SwingParams(transfer_delay=0.1)
    T = 1.6  # waits 0.16 s, moves for 1.28 s
    swing = SwingTrajectory(FootPose(0.0, 0.1, 0.0, 0.0), FootPose(0.4, 0.1, 0.0, 0.0), T, p)
    for t in (0.0, 0.12, 0.16, 0.5, 0.8, 1.2, 1.44, 1.5, 1.6):
        u, du, _ = _min_jerk((t - 0.16) / 1.28)
        assert swing(t).position[0] == pytest.approx(0.4 * u, abs=1e-12)
        assert swing(t).velocity[0] == pytest.approx(0.4 * du / 1.28, abs=1e-12)


# -- parameter bounds, exactly at them and one float past ----------------------------------------

def test_rise_and_descent_fractions_are_accepted_exactly_at_their_bounds_and_refused_just_past():
    from tvdcm_ocp.errors import ConfigError

    for name in ("rise_fraction", "descent_fraction"):
        SwingParams(**{name: 0.05}, transfer_delay=0.0)
        SwingParams(**{name: 0.5})
        for bad in (np.nextafter(0.05, 0.0), np.nextafter(0.5, 1.0)):
            with pytest.raises(ConfigError, match=f"swing.{name}"):
                SwingParams(**{name: float(bad)}, transfer_delay=0.0)


def test_the_transfer_delay_must_stay_below_the_shorter_vertical_fraction():
    from tvdcm_ocp.errors import ConfigError

    SwingParams(rise_fraction=0.3, descent_fraction=0.2, transfer_delay=float(np.nextafter(0.2, 0.0)))
    SwingParams(transfer_delay=0.0)
    with pytest.raises(ConfigError, match="swing.transfer_delay"):
        SwingParams(rise_fraction=0.3, descent_fraction=0.2, transfer_delay=0.2)


def test_the_early_fraction_is_open_at_both_ends():
    from tvdcm_ocp.errors import ConfigError

    ContactParams(early_fraction=1e-12)
    ContactParams(early_fraction=float(np.nextafter(1.0, 0.0)))
    for bad in (0.0, 1.0):
        with pytest.raises(ConfigError, match="contact.early_fraction"):
            ContactParams(early_fraction=bad)
