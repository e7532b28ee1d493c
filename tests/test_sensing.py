"""Encoder noise and the Kalman filter on the joint velocities (paper, Sec. V)."""

import dataclasses

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.sim.sensing import JointSensing, SensorNoise, steady_state_gain

DT, Q_STD, V_STD, ACC = 0.002, 1e-3, 0.05, 50.0


def test_the_steady_state_gain_is_the_discrete_riccati_solution():
    a = np.array([[1.0, DT], [0.0, 1.0]])
    q = ACC**2 * np.array([[DT**4 / 4, DT**3 / 2], [DT**3 / 2, DT**2]])
    r = np.diag([Q_STD**2, V_STD**2])
    prior = solve_discrete_are(a.T, np.eye(2), q, r)  # the filter's prior covariance (dual of control)
    expected = prior @ np.linalg.inv(prior + r)
    assert np.abs(steady_state_gain(DT, Q_STD, V_STD, ACC) - expected).max() <= 1e-6  # measured 1.3e-8


def test_the_filter_estimates_joint_velocities_better_than_the_raw_encoder():
    sensing = JointSensing(SensorNoise(Q_STD, V_STD, ACC, True, 1), DT, 1)
    raw = JointSensing(SensorNoise(Q_STD, V_STD, ACC, False, 1), DT, 1)
    t = np.arange(5000) * DT
    q_true, v_true = 0.3 * np.sin(2 * np.pi * t), 0.6 * np.pi * np.cos(2 * np.pi * t)
    errors = {"filtered": [], "raw": []}
    for k in range(t.size):
        q, v = np.zeros(8), np.zeros(7)
        q[7], v[6] = q_true[k], v_true[k]
        for name, s in (("filtered", sensing), ("raw", raw)):
            _, v_est = s(q, v)
            errors[name].append(v_est[6] - v_true[k])
            assert np.array_equal(v_est[:6], v[:6]), "the floating base passes through"
    rms = {k: float(np.sqrt(np.mean(np.square(e[500:])))) for k, e in errors.items()}
    assert rms["raw"] == pytest.approx(V_STD, rel=0.05)
    assert rms["filtered"] < 0.9 * rms["raw"]  # measured 0.042 vs 0.050 rad/s


def test_sensing_is_reproducible_from_its_seed_and_exact_without_noise():
    q, v = np.arange(10.0), np.arange(9.0)
    a, b = JointSensing(SensorNoise(1e-3, 0.01, seed=3), DT, 3), JointSensing(SensorNoise(1e-3, 0.01, seed=3), DT, 3)
    assert all(np.array_equal(x, y) for x, y in zip(a(q, v), b(q, v)))
    exact = JointSensing(SensorNoise(), DT, 3)
    assert all(x is y for x, y in zip(exact(q, v), (q, v)))


@pytest.mark.parametrize("kwargs, field", [({"q_std": -1.0}, "sensing.q_std"), ({"v_std": 100.0}, "sensing.v_std"),
                                           ({"accel_std": 0.0}, "sensing.accel_std"), ({"seed": -2}, "sensing.seed")])
def test_a_bad_sensing_value_names_its_field(kwargs, field):
    with pytest.raises(ConfigError) as exc:
        SensorNoise(**kwargs)
    assert exc.value.field == field


@pytest.mark.slow
def test_talos_walks_on_noisy_encoders_through_the_filter():
    from tvdcm_ocp.sim.walk_metrics import walk_metrics
    from tvdcm_ocp.sim.walking import simulate_walk
    from walking_fixtures import walk_setup

    setup = dataclasses.replace(walk_setup(n_steps=2), sensing=SensorNoise(5e-4, 0.02, 50.0, True, 0))
    metrics = walk_metrics(setup, simulate_walk(setup))
    assert metrics["completed"]
    assert metrics["dcm_error_m"]["horizontal_rms"] < 0.01
