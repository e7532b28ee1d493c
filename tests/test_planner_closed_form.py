"""Against closed forms: constant alpha reduces to the classic DCM exponential; RK2 is 2nd order."""

import math

import numpy as np

from tvdcm_ocp.dynamics import dcm_com_horizon, omega_horizon

ALPHA = math.sqrt(9.81 / 0.85)
T = 2.0


def _grid(dt):
    n = int(round(T / dt)) + 1
    return n, np.linspace(0.0, T, n)


def _omega(n, dt, omega_f):
    w, wd = omega_horizon(n)(np.full((1, n), ALPHA**2), omega_f, dt)
    return np.asarray(w).ravel(), np.asarray(wd).ravel()


def _dcm(n, dt, w, wd, vrp_xy, xi_f):
    ecmp = np.zeros((3, n))
    ecmp[:2] = np.array(vrp_xy)[:, None]
    out = dcm_com_horizon(n)(w[None], wd[None], ecmp, xi_f, [0, 0, 0.85], 90.0, dt)
    return np.asarray(out[1]).T


def test_constant_alpha_keeps_omega_at_alpha_and_reproduces_the_time_invariant_dcm_exponential():
    dt = 0.005
    n, t = _grid(dt)
    w, wd = _omega(n, dt, ALPHA)
    np.testing.assert_allclose(w, ALPHA, rtol=1e-14)
    np.testing.assert_allclose(wd, 0.0, atol=1e-12)
    vrp = np.array([0.05, -0.1])
    xi_f = np.array([0.25, 0.1, 0.85])
    xi = _dcm(n, dt, w, wd, vrp, xi_f)
    exact = vrp + (xi_f[:2] - vrp) * np.exp(ALPHA * (t - T))[:, None]  # eq. 2 solved backwards
    err = np.abs(xi[:, :2] - exact).max()
    assert err < 4e-6  # measured 3.6e-6: the O(dt^2) global error of Heun at dt = 5 ms
    np.testing.assert_allclose(xi[:, 2], 0.85, atol=1e-12)  # VRP height g / alpha^2 = 0.85 m


def _dcm_error(dt):
    n, t = _grid(dt)
    w, wd = _omega(n, dt, ALPHA)
    vrp, xi_f = np.array([0.05, -0.1]), np.array([0.25, 0.1, 0.85])
    exact = vrp + (xi_f[:2] - vrp) * np.exp(ALPHA * (t - T))[:, None]
    return np.abs(_dcm(n, dt, w, wd, vrp, xi_f)[:, :2] - exact).max()


def test_dcm_rk2_error_falls_four_fold_when_dt_halves():
    errors = [_dcm_error(dt) for dt in (0.01, 0.005, 0.0025)]
    ratios = [errors[i] / errors[i + 1] for i in range(2)]
    assert all(3.8 < r < 4.2 for r in ratios), ratios


def _omega_exact(t, omega_f):
    """omega' = omega^2 - alpha^2 with omega(T) = omega_f < alpha: omega = -alpha tanh(alpha (t - T) + phi)."""
    phi = -math.atanh(omega_f / ALPHA)
    return -ALPHA * np.tanh(ALPHA * (t - T) + phi)


def test_omega_rk2_matches_the_riccati_closed_form_with_second_order_convergence():
    omega_f = 0.7 * ALPHA
    errors = []
    for dt in (0.01, 0.005, 0.0025):
        n, t = _grid(dt)
        w, _ = _omega(n, dt, omega_f)
        errors.append(np.abs(w - _omega_exact(t, omega_f)).max())
    assert errors[1] < 1e-4
    ratios = [errors[i] / errors[i + 1] for i in range(2)]
    assert all(3.8 < r < 4.2 for r in ratios), ratios


def test_time_varying_dcm_matches_its_closed_form_for_a_fixed_vrp():
    """xi - v = (xi_f - v) exp(F(t) - F(T)), F the antiderivative of omega - omega_dot/omega."""
    omega_f = 0.7 * ALPHA
    phi = -math.atanh(omega_f / ALPHA)
    errors = []
    for dt in (0.01, 0.005, 0.0025):
        n, t = _grid(dt)
        w, wd = _omega(n, dt, omega_f)
        vrp, xi_f = np.array([0.05, -0.1]), np.array([0.25, 0.1, 0.0])
        xi = _dcm(n, dt, w, wd, vrp, xi_f)[:, :2]

        def antiderivative(s):
            return -np.log(np.cosh(ALPHA * (s - T) + phi)) - np.log(_omega_exact(s, omega_f))

        exact = vrp + (xi_f[:2] - vrp) * np.exp(antiderivative(t) - antiderivative(T))[:, None]
        errors.append(np.abs(xi - exact).max())
    assert errors[1] < 1e-4
    ratios = [errors[i] / errors[i + 1] for i in range(2)]
    assert all(3.6 < r < 4.4 for r in ratios), ratios
