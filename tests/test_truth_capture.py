"""Capture with the time-varying DCM against truths of its own: a closed-form omega(t) whose
transition exp(int s dt) is known exactly, an RK4 integration of eq. 10 on the continuous rate
(not the module's samples or coefficient), CoP bounds built from the sole's edges, and the best
constant CoP offset found by brute force."""

import math

import numpy as np
import pytest

from tvdcm_ocp.planning.capture import CopAuthority, RateIntegral, capture_offset_xy, transition


def omega(t):
    return 3.5 + 0.3 * np.sin(2.0 * t)


def omega_dot(t):
    return 0.6 * np.cos(2.0 * t)


def phi_exact(tau, end):
    """exp(int_tau^end (omega - omega_dot / omega) dt): int omega = 3.5 t - 0.15 cos 2t, int omega_dot / omega = ln omega."""
    return math.exp(3.5 * (end - tau) - 0.15 * (math.cos(2 * end) - math.cos(2 * tau))) * omega(tau) / omega(end)


def _sampled(dt, horizon=2.0):
    t = np.arange(0.0, horizon + dt / 2, dt)
    return t, omega(t), omega_dot(t)


TAU, END = 0.3037, 1.2711  # between samples


def test_the_transition_of_a_sampled_omega_converges_to_the_closed_form_at_second_order():
    errors = []
    for dt in (0.02, 0.01, 0.005):
        t, w, wd = _sampled(dt)
        phi = transition(t, w, wd, TAU, END)
        assert RateIntegral(t, w, wd).transition(TAU, END) == pytest.approx(phi, rel=1e-12)
        errors.append(abs(phi / phi_exact(TAU, END) - 1.0))
    assert 3.5 < errors[0] / errors[1] < 4.5 and 3.5 < errors[1] / errors[2] < 4.5  # trapezoid: O(dt^2)
    t, w, wd = _sampled(0.001)
    assert transition(t, w, wd, TAU, END) == pytest.approx(phi_exact(TAU, END), rel=2e-6)


def test_the_transition_over_no_time_is_one_and_composes_over_consecutive_intervals():
    t, w, wd = _sampled(0.01)
    rate = RateIntegral(t, w, wd)
    assert rate.transition(0.77, 0.77) == 1.0
    mid = 0.9
    assert rate.transition(TAU, mid) * rate.transition(mid, END) == pytest.approx(rate.transition(TAU, END), rel=1e-13)
    assert transition(t, w, wd, TAU, mid) * transition(t, w, wd, mid, END) == pytest.approx(
        transition(t, w, wd, TAU, END), rel=1e-13)


def _rk4_error(e0, dr, tau, end, steps=4000):
    """e_dot = s(t) (e - dr) (eq. 10 for the error, a constant CoP offset dr), s = omega - omega_dot / omega
    evaluated in closed form, RK4."""
    f = lambda time, e: (omega(time) - omega_dot(time) / omega(time)) * (e - dr)  # noqa: E731
    e, h = np.array(e0, float), (end - tau) / steps
    for k in range(steps):
        a = tau + k * h
        k1 = f(a, e)
        k2 = f(a + h / 2, e + h / 2 * k1)
        k3 = f(a + h / 2, e + h / 2 * k2)
        k4 = f(a + h, e + h * k3)
        e = e + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return e


def _authority_by_edges(zmp, ankle, yaw, heel, toe, width, share):
    """The box of CoP offsets (forward, left) in the foot frame: ``share`` of the way from the ZMP
    to each edge of the sole, from the sole's corners in the world (and 0 if the ZMP is past an edge)."""
    c, s = math.cos(yaw), math.sin(yaw)
    fwd, left = np.array([c, s]), np.array([-s, c])
    toe_pt, heel_pt = ankle + toe * fwd, ankle - heel * fwd
    left_pt, right_pt = ankle + 0.5 * width * left, ankle - 0.5 * width * left
    z = np.asarray(zmp)
    return ((min(share * float((heel_pt - z) @ fwd), 0.0), min(share * float((right_pt - z) @ left), 0.0)),
            (max(share * float((toe_pt - z) @ fwd), 0.0), max(share * float((left_pt - z) @ left), 0.0)))


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5])
def test_the_cop_authority_reaches_the_given_share_of_the_way_to_each_sole_edge(yaw):
    zmp, ankle = np.array([0.32, -0.07]), np.array([0.3, -0.09])
    cop = CopAuthority.on_sole(zmp, ankle, yaw, heel=0.1, toe=0.13, width=0.12, share=0.6)
    low, high = _authority_by_edges(zmp, ankle, yaw, 0.1, 0.13, 0.12, 0.6)
    np.testing.assert_allclose(cop.low, low, atol=1e-15)
    np.testing.assert_allclose(cop.high, high, atol=1e-15)
    # a ZMP beyond the toe leaves no forward authority, and the backward one reaches past the heel's share
    past = ankle + 0.15 * np.array([math.cos(yaw), math.sin(yaw)])
    cop = CopAuthority.on_sole(past, ankle, yaw, heel=0.1, toe=0.13, width=0.12, share=0.6)
    assert cop.high[0] == 0.0 and cop.low[0] == pytest.approx(-0.6 * 0.25, abs=1e-15)


@pytest.mark.parametrize("yaw, error", [(0.0, (0.05, -0.01)), (0.7, (0.01, 0.004)), (-2.5, (-0.12, 0.2)),
                                        (1.2, (0.0, 0.0))])
def test_the_predicted_offset_is_where_an_rk4_of_eq_10_puts_the_error_with_the_best_constant_cop(yaw, error):
    zmp, ankle = np.array([0.32, -0.07]), np.array([0.3, -0.09])
    cop = CopAuthority.on_sole(zmp, ankle, yaw, heel=0.1, toe=0.13, width=0.12, share=0.5)
    low, high = _authority_by_edges(zmp, ankle, yaw, 0.1, 0.13, 0.12, 0.5)
    e0 = np.array(error)
    phi = phi_exact(TAU, END)
    got = np.array(capture_offset_xy(*e0, phi, cop))
    # brute force: the CoP offset in the box (foot frame) that brings the error at touch-down nearest 0
    R = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    us, vs = np.meshgrid(np.linspace(low[0], high[0], 401), np.linspace(low[1], high[1], 401))
    drs = np.stack([us.ravel(), vs.ravel()], axis=1) @ R.T
    ends = phi * e0 - (phi - 1.0) * drs
    best = drs[np.argmin(np.linalg.norm(ends, axis=1))]
    assert np.linalg.norm(got) <= np.linalg.norm(ends, axis=1).min() + 1e-12
    # and RK4 of eq. 10 from that offset's CoP lands where the prediction says
    dr = (phi * e0 - got) / (phi - 1.0)
    u, v = R.T @ dr
    assert low[0] - 1e-12 <= u <= high[0] + 1e-12 and low[1] - 1e-12 <= v <= high[1] + 1e-12
    np.testing.assert_allclose(_rk4_error(e0, dr, TAU, END), got, atol=1e-10)
    np.testing.assert_allclose(_rk4_error(e0, best, TAU, END), phi * e0 - (phi - 1.0) * best, atol=1e-10)


def test_without_cop_authority_the_offset_is_the_error_grown_by_the_rk4_of_eq_10():
    e0 = np.array([0.02, -0.01])
    phi = phi_exact(TAU, END)
    np.testing.assert_allclose(capture_offset_xy(*e0, phi, None), _rk4_error(e0, np.zeros(2), TAU, END), rtol=1e-10)
    assert phi > 20.0  # about a second of single support: the error grows 27-fold
