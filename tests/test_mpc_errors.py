"""Bad MPC input gets a ConfigError naming the field, never a NaN or a traceback from numpy."""

from __future__ import annotations

import numpy as np
import pytest

from tests.mpc_fixtures import reverse_time_plan
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.planning.mpc_problem import MpcParams, MpcWindow


@pytest.mark.parametrize("field,value", [
    ("vrp_weight", -1.0), ("input_weight", 0.0), ("input_weight", -1e-4),
    ("terminal_dcm_weight", -1e6), ("terminal_dcm_velocity_weight", float("nan")), ("horizon", 0),
    ("horizon", 2.5),
])
def test_bad_mpc_parameters_are_rejected_naming_the_field(field, value):
    with pytest.raises(ConfigError) as err:
        MpcParams(**{field: value})
    assert err.value.field == field


def test_a_window_longer_than_the_plan_is_rejected():
    omega, omega_dot, dcm, dcm_dot, vrp = reverse_time_plan(n=50)
    with pytest.raises(ConfigError, match="horizon: window of N = 50 steps .* needs 51 plan samples, the plan has 50"):
        MpcWindow.from_plan_arrays(50, omega, omega_dot, dcm, dcm_dot, vrp, dcm[0], dcm_dot[0], 0.005)
    MpcWindow.from_plan_arrays(49, omega, omega_dot, dcm, dcm_dot, vrp, dcm[0], dcm_dot[0], 0.005)


def test_an_uncontrollable_window_is_rejected():
    omega, omega_dot, dcm, dcm_dot, vrp = reverse_time_plan(n=50)
    bad = omega_dot.copy()
    bad[7] = omega[7] ** 2 + 1.0  # omega^2 - omega_dot < 0: eq. 10 loses controllability
    with pytest.raises(ConfigError, match="omega_dot: .* at sample 7"):
        MpcWindow(omega, bad, dcm, dcm_dot, vrp, dcm[0], dcm_dot[0], 0.005)
    with pytest.raises(ConfigError, match="xi0"):
        MpcWindow(omega, omega_dot, dcm, dcm_dot, vrp, [0.0, np.nan, 0.0], dcm_dot[0], 0.005)
    with pytest.raises(ConfigError, match="vrp: must have 50 rows"):
        MpcWindow(omega, omega_dot, dcm, dcm_dot, vrp[:-1], dcm[0], dcm_dot[0], 0.005)
