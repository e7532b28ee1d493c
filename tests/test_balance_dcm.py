"""The time-varying PI DCM law (Sec. IV-D) gives the closed-loop error dynamics it promises."""

import math

import numpy as np
import pytest

from tvdcm_ocp.control.balance_reference import CoMWaypointReference, natural_frequency
from tvdcm_ocp.control.dcm_controller import DcmController, DcmGains, DcmReference
from tvdcm_ocp.errors import ConfigError


def _closed_form_error(e0, k, ki, t):
    """e'' + k e' + ki e = 0 with e(0) = e0, e'(0) = -k e0 (the integral starts at zero)."""
    disc = k * k - 4 * ki
    r1, r2 = (-k + math.sqrt(disc)) / 2, (-k - math.sqrt(disc)) / 2
    # e = A exp(r1 t) + B exp(r2 t), A + B = e0, r1 A + r2 B = -k e0
    A = e0 * (-k - r2) / (r1 - r2)
    return A * np.exp(r1 * t) + (e0 - A) * np.exp(r2 * t)


@pytest.mark.parametrize("varying", [False, True])
def test_point_mass_under_the_law_has_pi_error_dynamics(varying):
    """A point mass with x_ddot = l_dot_d / m: the DCM error obeys e' = -k_xi e - k_Xi int e
    for constant AND time-varying omega (the law cancels the (omega - omega_dot/omega) dynamics)."""
    m, k, ki = 90.0, 2.0, 0.3
    ctrl = DcmController(m, DcmGains(k, ki, integral_limit=1e9))
    dt = 1e-4
    omega0 = 3.3
    omega = (lambda t: omega0 + 0.3 * math.sin(2 * t)) if varying else (lambda t: omega0)
    omega_dot = (lambda t: 0.6 * math.cos(2 * t)) if varying else (lambda t: 0.0)
    x = np.array([0.02, -0.01, 0.9])
    xd = np.zeros(3)
    xi_r = np.array([0.0, 0.0, 0.9])  # constant reference: xi_dot_r = 0
    e0 = xi_r - (x + xd / omega(0.0))
    errs = []
    ts = np.arange(0, 3.0, dt)
    for t in ts:
        cmd = ctrl.step(x, xd, DcmReference(xi_r, np.zeros(3), omega(t), omega_dot(t)), dt)
        errs.append(cmd.error.copy())
        xdd = cmd.momentum_rate / m
        x, xd = x + dt * xd + 0.5 * dt * dt * xdd, xd + dt * xdd
    errs = np.array(errs)
    expected = np.stack([_closed_form_error(e0[j], k, ki, ts) for j in range(3)], axis=1)
    # first-order time stepping of the integral and the point mass: O(dt) agreement
    assert np.abs(errs - expected).max() < 5e-4 * np.abs(e0).max() + 1e-6


def test_the_integral_includes_the_error_of_the_current_tick():
    """Hand-computed ticks of the law: omega = 3, omega_dot = 1.5 give the rate 3 - 1.5/3 = 2.5 of
    eq. 10 and omega^2 - omega_dot = 7.5; the CoM state gives xi = (0.02, -0.02, 0.9) by eq. 6."""
    ctrl = DcmController(90.0, DcmGains(k_xi=2.0, k_Xi=0.5, integral_limit=0.05))
    ref = DcmReference(np.array([0.0, 0.0, 0.9]), np.array([0.05, 0.0, 0.0]), 3.0, 1.5)
    com, vel = np.array([0.01, -0.02, 0.9]), np.array([0.03, 0.0, 0.0])
    first = ctrl.step(com, vel, ref, 0.01)
    np.testing.assert_allclose(first.dcm, [0.02, -0.02, 0.9], rtol=0, atol=1e-15)
    np.testing.assert_allclose(first.error, [-0.02, 0.02, 0.0], rtol=0, atol=1e-15)
    # integral after the first tick: error * dt = (-2e-4, 2e-4, 0); x: 0.02 - (0.05 - 0.04 - 0.0001) / 2.5
    np.testing.assert_allclose(ctrl.integral, [-2e-4, 2e-4, 0.0], rtol=0, atol=1e-18)
    np.testing.assert_allclose(first.vrp, [0.01604, -0.03604, 0.9], rtol=0, atol=1e-15)
    # l_dot_d = 90 * 7.5 * (com - vrp) = 675 * (-0.00604, 0.01604, 0)
    np.testing.assert_allclose(first.momentum_rate, [-4.077, 10.827, 0.0], rtol=0, atol=1e-12)
    second = ctrl.step(com, vel, ref, 0.01)  # the integral doubles: x: 0.02 - (0.01 - 0.0002) / 2.5
    np.testing.assert_allclose(second.vrp, [0.01608, -0.03608, 0.9], rtol=0, atol=1e-15)


def test_a_saturated_integral_leaves_the_offset_its_limit_predicts():
    """Point mass with a constant disturbance acceleration d (x_ddot = l_dot_d / m + d). Fully
    rejecting d needs k_Xi int e = -d / omega; along x that exceeds k_Xi * integral_limit, so the
    integral stops at -limit and e'= -k_xi e - k_Xi (-limit) - d / omega settles at
    e = -(d / omega - k_Xi limit) / k_xi. Along y it fits under the limit: no offset remains."""
    m, omega, k, ki, limit = 90.0, 3.3, 4.0, 4.0, 0.01
    d = np.array([0.3, 0.02, 0.0])  # needs int e = -d / (omega k_Xi) = (-0.0227, -0.0015, 0)
    ctrl = DcmController(m, DcmGains(k, ki, integral_limit=limit))
    ref = DcmReference(np.array([0.0, 0.0, 0.9]), np.zeros(3), omega, 0.0)
    x, xd, dt = ref.dcm.copy(), np.zeros(3), 1e-3
    largest = np.zeros(3)
    for _ in range(8000):
        cmd = ctrl.step(x, xd, ref, dt)
        largest = np.maximum(largest, np.abs(ctrl.integral))
        xdd = cmd.momentum_rate / m + d
        x, xd = x + dt * xd + 0.5 * dt * dt * xdd, xd + dt * xdd
    assert largest[0] == limit and ctrl.integral[0] == -limit  # the clip holds exactly
    # the offset is the fixed point of the discrete loop too: left after 8 s, exp(-4 * 8) of 0.03 m
    assert cmd.error[0] == pytest.approx(-(d[0] / omega - ki * limit) / k, abs=1e-12)
    # y: double pole at -2 1/s; left at 8 s: e = -(d / omega) t exp(-2 t) = -5.5e-9 m (measured
    # -5.6e-9) and 2.9e-9 m s of the integral's approach to its final value
    assert abs(cmd.error[1]) < 1e-8
    assert ctrl.integral[1] == pytest.approx(-d[1] / (omega * ki), abs=1e-8)


def test_at_the_reference_the_vrp_is_the_dcm_minus_feedforward():
    ctrl = DcmController(90.0)
    omega = 3.0
    xi_r = np.array([0.1, 0.2, 0.8])
    xid_r = np.array([0.05, -0.02, 0.0])
    com = np.array([0.09, 0.2, 0.8])
    cmd = ctrl.step(com, omega * (xi_r - com), DcmReference(xi_r, xid_r, omega, 0.0), 0.002)
    np.testing.assert_allclose(cmd.dcm, xi_r, atol=1e-15)
    np.testing.assert_allclose(cmd.vrp, xi_r - xid_r / omega, atol=1e-15)  # eq. 10 solved for r_vrp
    np.testing.assert_allclose(cmd.momentum_rate, 90.0 * omega**2 * (com - cmd.vrp), atol=1e-12)


def test_uncontrollable_omega_is_rejected():
    ctrl = DcmController(90.0)
    with pytest.raises(ConfigError, match="omega"):
        ctrl.step(np.zeros(3), np.zeros(3), DcmReference(np.zeros(3), np.zeros(3), 2.0, 5.0), 0.002)
    with pytest.raises(ConfigError, match="dcm.k_xi"):
        DcmGains(k_xi=-1.0)


def test_weight_shift_reference_rate_is_the_derivative_of_the_reference():
    omega = natural_frequency(0.88)
    ref = CoMWaypointReference(np.array([[0, 0, 0.88], [0, 0.085, 0.88], [0, 0, 0.88]]), 1.5, 1.0, omega)
    h = 1e-6
    for t in (1.2, 1.7, 2.0, 3.9, 4.6):
        fd = (ref(t + h).dcm.dcm - ref(t - h).dcm.dcm) / (2 * h)
        np.testing.assert_allclose(ref(t).dcm.dcm_rate, fd, atol=1e-6)
    np.testing.assert_allclose(ref(0.5).dcm.dcm, [0, 0, 0.88], atol=1e-15)
    np.testing.assert_allclose(ref(2.6).dcm.dcm, [0, 0.085, 0.88], atol=1e-15)
    np.testing.assert_allclose(ref(100.0).dcm.dcm, [0, 0, 0.88], atol=1e-15)


def test_plan_sampler_interpolates_linearly_and_holds_outside():
    from tvdcm_ocp.control.reference import PlanSampler

    t = np.array([0.0, 0.5, 1.0])
    dcm = np.array([[0, 0, 0.9], [0.1, 0.0, 0.9], [0.1, 0.2, 0.9]])
    plan = PlanSampler(t, dcm, np.zeros((3, 3)), np.array([3.0, 3.2, 3.4]), np.array([0.0, 0.4, 0.0]),
                       stance=np.array([[1, 1], [1, 0], [1, 1]]))
    s = plan(0.25)
    np.testing.assert_allclose(s.dcm.dcm, [0.05, 0.0, 0.9], atol=1e-15)
    assert s.dcm.omega == pytest.approx(3.1, abs=1e-15) and s.dcm.omega_rate == pytest.approx(0.2, abs=1e-15)
    assert s.stance == (True, True) and plan(0.6).stance == (True, False) and plan(2.0).stance == (True, True)
    np.testing.assert_allclose(plan(-1.0).dcm.dcm, dcm[0])
    np.testing.assert_allclose(plan(5.0).dcm.dcm, dcm[-1])


def test_plan_sampler_omega_at_is_the_references_omega_to_the_bit_and_checked_plans_sample_the_same():
    from tvdcm_ocp.control.reference import PlanSampler

    rng = np.random.default_rng(5)
    t = np.arange(50) * 0.01
    args = (t, rng.normal(size=(50, 3)), rng.normal(size=(50, 3)), 3.0 + rng.random(50), rng.normal(size=50))
    plain, checked = PlanSampler(*args), PlanSampler(*args, checked=True)
    for time_ in (-0.1, 0.0, 0.123, 0.2567, 0.49, 0.7):
        ref = plain.reference(time_)
        assert plain.omega_at(time_) == (ref.omega, ref.omega_rate)
        other = checked.reference(time_)
        np.testing.assert_array_equal(other.dcm, ref.dcm)
        np.testing.assert_array_equal(other.dcm_rate, ref.dcm_rate)
    with pytest.raises(ConfigError, match=r"plan.dcm"):  # a shape is still checked
        PlanSampler(t, np.zeros((49, 3)), np.zeros((50, 3)), np.full(50, 3.0), np.zeros(50), checked=True)


def test_plan_sampler_rejects_uncontrollable_plans_naming_the_time():
    from tvdcm_ocp.control.reference import PlanSampler

    with pytest.raises(ConfigError, match=r"plan.omega.*t = 0.500"):
        PlanSampler([0.0, 0.5], np.zeros((2, 3)), np.zeros((2, 3)), [3.0, 1.0], [0.0, 2.0])
    with pytest.raises(ConfigError, match="plan.t"):
        PlanSampler([0.0, 0.0], np.zeros((2, 3)), np.zeros((2, 3)), [3.0, 3.0], [0.0, 0.0])
    with pytest.raises(ConfigError, match="plan.dcm_dot.*finite"):
        PlanSampler([0.0, 0.5], np.zeros((2, 3)), np.full((2, 3), np.nan), [3.0, 3.0], [0.0, 0.0])


def test_a_non_finite_measurement_does_not_poison_the_integral():
    ctrl = DcmController(90.0)
    ref = DcmReference(np.array([0.0, 0.0, 0.9]), np.zeros(3), 3.3, 0.0)
    ctrl.step(np.array([0.01, 0.0, 0.9]), np.zeros(3), ref, 0.002)
    before = ctrl.integral.copy()
    bad = ctrl.step(np.array([np.nan, 0.0, 0.9]), np.zeros(3), ref, 0.002)
    assert not np.all(np.isfinite(bad.momentum_rate))
    np.testing.assert_array_equal(ctrl.integral, before)
    good = ctrl.step(np.array([0.01, 0.0, 0.9]), np.zeros(3), ref, 0.002)
    assert np.all(np.isfinite(good.momentum_rate))
