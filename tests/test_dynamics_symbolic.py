"""The CasADi functions give hand-computed values, the identities that define them, and the
plain-numpy recursion of the test oracle."""

import numpy as np
import pytest

from reference_numpy import dcm_com, omega_reverse_rk2
from tvdcm_ocp import dynamics as dyn

G = 9.81
rng = np.random.default_rng(7)


def _v(x):
    return np.asarray(x, dtype=float).ravel()


def test_each_pointwise_function_gives_its_hand_computed_value():
    # omega = 3, omega_dot = 1: omega - omega_dot / omega = 8/3, omega^2 - omega_dot = 8
    np.testing.assert_allclose(_v(dyn.omega_rate(3.0, 5.0)), 4.0, rtol=0, atol=1e-15)  # 9 - 5
    np.testing.assert_allclose(_v(dyn.alpha_squared(1.0, 0.19, 0.1)), 100 / 9, rtol=1e-15)  # 10 / 0.9
    np.testing.assert_allclose(_v(dyn.dcm_rate([1.0, 2.0, 3.0], [0.5, 1.0, 1.0], 2.0, 1.0)),
                               [0.75, 1.5, 3.0], rtol=1e-15)  # (2 - 1/2) (0.5, 1, 2)
    np.testing.assert_allclose(_v(dyn.com_rate([0.0, 0.0, 1.0], [0.1, -0.2, 1.0], 3.0)),
                               [0.3, -0.6, 0.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(_v(dyn.vrp_from_com([0.1, 0.0, 0.9], [0.5, -1.0, 0.0], 3.0, 1.0)),
                               [0.0375, 0.125, 0.9], rtol=0, atol=1e-15)  # x - xdd / 8
    np.testing.assert_allclose(_v(dyn.vrp_from_ecmp([0.2, 0.1, 0.0], 3.0, 1.0)),
                               [0.2, 0.1, 1.22625], rtol=0, atol=1e-15)  # + 9.81 / 8
    np.testing.assert_allclose(_v(dyn.ecmp_from_force([0.1, 0.0, 0.9], [80.0, 0.0, 720.0], 90.0, 3.0, 1.0)),
                               [0.1 - 1 / 9, 0.0, -0.1], rtol=0, atol=1e-15)  # x - f / 720
    np.testing.assert_allclose(_v(dyn.ecmp_from_zmp([0.1, 0.2, 0.0], [9.0, -18.0], 90.0, 0.19)),
                               [0.08, 0.19, 0.0], rtol=0, atol=1e-15)  # + (-18, -9, 0) / 900


@pytest.mark.parametrize("t", [0.0, 0.4, 1.3])
def test_eqs_7_and_10_are_the_time_derivatives_of_the_dcm_of_eq_6(t):
    """A smooth CoM path and omega(t) with analytic derivatives: xi = x + x_dot / omega (eq. 6) and
    r_vrp = x - x_ddot / (omega^2 - omega_dot) (eq. 9) must give x_dot (eq. 7) and xi_dot (eq. 10)."""
    P = np.polynomial.Polynomial
    path = [P([0.1, 0.3, -0.2, 0.05]), P([-0.05, 0.1, 0.4, -0.1]), P([0.9, 0.02, -0.03, 0.01])]
    om = P([3.3, 0.4, -0.2])
    x, xd, xdd = (np.array([c.deriv(k)(t) for c in path]) for k in range(3))
    w, wd = om(t), om.deriv(1)(t)
    xi = x + xd / w
    xi_dot = xd + xdd / w - xd * wd / w**2  # d/dt of eq. 6 by the quotient rule
    vrp = x - xdd / (w**2 - wd)
    np.testing.assert_allclose(_v(dyn.com_rate(x, xi, w)), xd, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(_v(dyn.dcm_rate(xi, vrp, w, wd)), xi_dot, rtol=1e-13, atol=1e-15)


def test_the_ecmp_of_a_contact_wrench_lies_on_its_force_line_through_the_com():
    """One total contact force f at the ZMP p with moment tau = (p - x) x f about the CoM: the eCMP of
    eq. 14 (from the ZMP), of eq. 12 (from the force, with omega^2 - omega_dot from eq. 13) and the
    geometric point x + (p_z - x_z) / f_z f coincide; eq. 9 and eq. 11 give the same VRP."""
    x, f, p, m = np.array([0.1, -0.2, 0.9]), np.array([30.0, -12.0, 850.0]), np.array([0.15, -0.05, 0.02]), 80.0
    zdd = f[2] / m - G
    tau = np.cross(p - x, f)
    on_line = x + (p[2] - x[2]) / f[2] * f
    np.testing.assert_allclose(_v(dyn.ecmp_from_zmp(p, tau[:2], m, zdd)), on_line, rtol=0, atol=1e-15)
    lam = float(_v(dyn.alpha_squared(x[2], zdd, p[2]))[0])
    w = 3.4
    wd = w**2 - lam  # any omega with omega^2 - omega_dot = alpha^2
    ecmp = _v(dyn.ecmp_from_force(x, f, m, w, wd))
    np.testing.assert_allclose(ecmp, on_line, rtol=0, atol=1e-15)
    xdd = f / m - [0, 0, G]
    np.testing.assert_allclose(_v(dyn.vrp_from_com(x, xdd, w, wd)), _v(dyn.vrp_from_ecmp(ecmp, w, wd)),
                               rtol=0, atol=1e-14)


@pytest.mark.parametrize("trial", range(5))
def test_horizon_functions_match_a_plain_numpy_loop(trial):
    n, dt = int(rng.integers(20, 300)), float(rng.uniform(0.002, 0.01))
    alpha2 = rng.uniform(9, 14) + rng.uniform(0, 2) * np.sin(np.linspace(0, 6, n) + rng.uniform(0, 6))
    ecmp = rng.normal(size=(n, 3)) * 0.1
    xi_f, x0, m = rng.normal(size=3), rng.normal(size=3), float(rng.uniform(30, 100))
    w_f = float(np.sqrt(alpha2[-1]) * rng.uniform(0.9, 1.1))
    out = dyn.plan_horizon(n)(alpha2[None], ecmp.T, w_f, xi_f, x0, m, dt)
    names = dyn.plan_horizon(n).name_out()
    got = {k: np.asarray(v).T for k, v in zip(names, out)}
    w, wd = omega_reverse_rk2(alpha2, w_f, dt)
    np.testing.assert_allclose(got["omega"].ravel(), w, rtol=1e-13)
    np.testing.assert_allclose(got["omega_dot"].ravel(), wd, rtol=1e-12, atol=1e-12)
    for key, value in dcm_com(w, wd, ecmp, xi_f, x0, m, dt).items():
        np.testing.assert_allclose(got[key], value, rtol=1e-12, atol=1e-12, err_msg=key)


def test_horizon_rejects_a_grid_of_one_sample():
    with pytest.raises(ValueError, match="n must be an integer >= 2"):
        dyn.omega_horizon(1)
