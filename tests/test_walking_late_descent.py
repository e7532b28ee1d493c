"""The late descent of a swing foot that has not touched down at its planned time: the approach law
(speed v_td + h / T_a on the measured height h left above the planned surface) against its closed
form, and the former constant-speed law."""

import math
from dataclasses import replace

import numpy as np
import pytest

from tvdcm_ocp.control.walking.late_descent import approach_descent, constant_descent
from tvdcm_ocp.control.walking.swing import SwingParams, SwingTrajectory
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.references.footsteps import FootPose

# asymmetric, non-default numbers so that a swapped or dropped parameter shows
P = SwingParams(touchdown_speed=0.07, approach_time=0.04, sink_speed=0.013, late_ramp=0.03, max_late_depth=0.045)
Z = 0.137  # the planned surface under the foot [m]


def _fly(foot_z, tau0, duration, n=40000):
    """The sole moved by the law's own velocity command (RK4 on z_dot = rate(tau, z)): the motion of a
    foot that follows its command exactly, the truth the closed forms are checked against."""
    h = duration / n
    f = lambda tau, z: approach_descent(tau, Z, P, z)[1]  # noqa: E731
    z, tau = foot_z, tau0
    for _ in range(n):
        k1 = f(tau, z)
        k2 = f(tau + 0.5 * h, z + 0.5 * h * k1)
        k3 = f(tau + 0.5 * h, z + 0.5 * h * k2)
        k4 = f(tau + h, z + h * k3)
        z += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        tau += h
    return z


def test_past_the_ramp_the_approach_speed_is_the_touchdown_speed_plus_the_height_left_over_the_approach_time():
    for h in (0.0001, 0.004, 0.012, 0.03):
        z, rate, _ = approach_descent(P.late_ramp + 0.01, Z, P, Z + h)
        assert rate == pytest.approx(-(P.touchdown_speed + h / P.approach_time), abs=1e-12)


def test_a_foot_following_the_approach_closes_its_height_at_first_order_and_meets_the_surface_at_the_touchdown_speed():
    h0, tau0 = 0.012, P.late_ramp  # from the end of the ramp on, the law is the linear ODE h_dot = -(v_td + h / T_a)
    c = P.touchdown_speed * P.approach_time
    contact = P.approach_time * math.log(1.0 + h0 / c)  # h(t) = (h0 + c) exp(-t / T_a) - c = 0
    for t in (0.25 * contact, 0.8 * contact):
        truth = (h0 + c) * math.exp(-t / P.approach_time) - c
        assert _fly(Z + h0, tau0, t) - Z == pytest.approx(truth, abs=1e-9)
    just_above = Z + 1e-9
    assert approach_descent(tau0 + contact, Z, P, just_above)[1] == pytest.approx(-P.touchdown_speed, abs=1e-7)


def test_the_approach_acceleration_is_the_derivative_of_its_velocity_along_the_law_in_and_after_the_ramp():
    d = 1e-7
    for tau in (0.3 * P.late_ramp, 0.7 * P.late_ramp, 2 * P.late_ramp):
        for h in (0.002, 0.02):
            z0 = Z + h
            _, v0, a0 = approach_descent(tau, Z, P, z0)
            _, v1, _ = approach_descent(tau + d, Z, P, z0 + v0 * d)
            _, vm, _ = approach_descent(tau - d, Z, P, z0 - v0 * d)
            assert (v1 - vm) / (2 * d) == pytest.approx(a0, rel=1e-5, abs=1e-6)


def test_above_the_surface_the_approach_position_sinks_below_it_at_the_sink_speed_so_a_hovering_foot_still_lands():
    tau = P.late_ramp + 0.2
    z, _, _ = approach_descent(tau, Z, P, Z + 0.003)
    assert z == pytest.approx(Z - P.sink_speed * (tau - 0.5 * P.late_ramp), abs=1e-12)  # int_0^1 min_jerk = 1/2


def test_the_approach_speed_is_capped_at_the_swings_speed_limit():
    capped = replace(P, max_speed=0.2)
    _, rate, acc = approach_descent(1.0, Z, capped, Z + 0.04)  # uncapped: 0.07 + 1.0 m/s
    assert rate == -0.2 and acc == 0.0


def test_a_late_foot_below_the_planned_surface_goes_on_at_the_touchdown_speed_and_holds_at_the_depth_limit():
    tau = P.late_ramp + 0.05
    below = Z - 0.01
    z, rate, acc = approach_descent(tau, Z, P, below)
    sink = P.sink_speed * (tau - 0.5 * P.late_ramp)
    assert z == pytest.approx(below - 0.01 - sink, abs=1e-12) and rate == pytest.approx(-P.touchdown_speed, abs=1e-12)
    assert acc == 0.0
    at_the_surface = approach_descent(tau, Z, P, Z)  # both branches meet there
    assert at_the_surface[0] == pytest.approx(Z - sink, abs=1e-12)
    deep = approach_descent(tau, Z, P, Z - P.max_late_depth - 0.001)
    assert deep == (Z - P.max_late_depth, 0.0, 0.0)
    nearly = approach_descent(tau, Z, P, Z - P.max_late_depth + 0.002)  # its lead never reaches below the floor
    assert nearly[0] == Z - P.max_late_depth


def test_without_a_measurement_the_approach_is_a_steady_descent_at_the_touchdown_speed_to_the_depth_limit():
    tau = P.late_ramp + 0.1
    z, rate, acc = approach_descent(tau, Z, P)
    assert z == pytest.approx(Z - P.touchdown_speed * (tau - 0.5 * P.late_ramp), abs=1e-12)
    assert (rate, acc) == (pytest.approx(-P.touchdown_speed, abs=1e-12), 0.0)
    assert approach_descent(10.0, Z, P) == (Z - P.max_late_depth, 0.0, 0.0)


def test_the_constant_law_descends_at_the_late_descent_speed_whatever_the_height_left():
    p = replace(P, late_descent="constant", late_descent_speed=0.15)
    tau = p.late_ramp + 0.1
    for foot in (None, Z + 0.03, Z - 0.01):
        z, rate, _ = constant_descent(tau, Z, p, foot)
        assert z == pytest.approx(Z - 0.15 * (tau - 0.5 * p.late_ramp), abs=1e-12) and rate == pytest.approx(-0.15)


def test_the_approach_starts_from_the_nominal_swings_rest_at_the_planned_touch_down():
    swing = SwingTrajectory(FootPose(0.0, -0.085, 0.1, 0.4), FootPose(0.3, -0.085, Z, 0.4), 1.1, P)
    end, after = swing(swing.duration), swing(swing.duration + 1e-9, Z + 0.012)
    assert end.position[2] == after.position[2] == Z
    assert abs(after.velocity[2]) < 1e-12 and abs(after.acceleration[2] - end.acceleration[2]) < 1e-4
    late = swing(swing.duration + 0.1, Z + 0.012)  # the measured height reaches the law through the swing
    assert late.velocity[2] == pytest.approx(-(P.touchdown_speed + 0.012 / P.approach_time), abs=1e-12)
    np.testing.assert_allclose(late.position[:2], [0.3, -0.085], atol=1e-15)


def test_an_unknown_late_descent_law_or_a_non_positive_touchdown_speed_is_refused_naming_the_field():
    with pytest.raises(ConfigError, match="swing.late_descent.*approach, constant"):
        SwingParams(late_descent="fast")
    for name in ("touchdown_speed", "approach_time", "sink_speed"):
        with pytest.raises(ConfigError, match=f"swing.{name}"):
            SwingParams(**{name: 0.0})
