"""The CasADi functions agree with independent numpy evaluations."""

import numpy as np
import pytest

from reference_numpy import dcm_com, omega_reverse_rk2
from tvdcm_ocp import dynamics as dyn

G = 9.81
rng = np.random.default_rng(7)


def _v(x):
    return np.asarray(x, dtype=float).ravel()


@pytest.mark.parametrize("trial", range(20))
def test_pointwise_functions_match_numpy_on_random_inputs(trial):
    w, wd, a2 = rng.uniform(2, 5), rng.uniform(-3, 3), rng.uniform(5, 20)
    x, xi, vrp, ecmp, f, zmp = (rng.normal(size=3) for _ in range(6))
    m, zdd, tau = rng.uniform(20, 100), rng.uniform(-3, 3), rng.normal(size=2) * 20
    lam = w**2 - wd
    np.testing.assert_allclose(_v(dyn.omega_rate(w, a2)), w**2 - a2, rtol=1e-15)
    np.testing.assert_allclose(_v(dyn.dcm_rate(xi, vrp, w, wd)), (w - wd / w) * (xi - vrp), rtol=1e-14)
    np.testing.assert_allclose(_v(dyn.com_rate(x, xi, w)), w * (xi - x), rtol=1e-14)
    np.testing.assert_allclose(_v(dyn.vrp_from_com(x, f, w, wd)), x - f / lam, rtol=1e-14)
    np.testing.assert_allclose(_v(dyn.vrp_from_ecmp(ecmp, w, wd)), ecmp + [0, 0, G / lam], rtol=1e-14)
    np.testing.assert_allclose(_v(dyn.ecmp_from_force(x, f, m, w, wd)), x - f / (m * lam), rtol=1e-14)
    np.testing.assert_allclose(_v(dyn.ecmp_from_zmp(zmp, tau, m, zdd)),
                               zmp + np.array([tau[1], -tau[0], 0]) / (m * (G + zdd)), rtol=1e-14)
    np.testing.assert_allclose(_v(dyn.alpha_squared(1.0, zdd, 0.1)), (zdd + G) / 0.9, rtol=1e-15)


def test_vrp_from_com_and_from_ecmp_agree_for_the_same_contact_force():
    """eq. 9 with xdd = f/m - g equals eq. 11 with the eCMP of eq. 12."""
    x, f = np.array([0.1, -0.2, 0.9]), np.array([30.0, -12.0, 850.0])
    m, w, wd = 80.0, 3.4, 0.7
    xdd = f / m - [0, 0, G]
    ecmp = _v(dyn.ecmp_from_force(x, f, m, w, wd))
    np.testing.assert_allclose(_v(dyn.vrp_from_com(x, xdd, w, wd)), _v(dyn.vrp_from_ecmp(ecmp, w, wd)), atol=1e-14)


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
