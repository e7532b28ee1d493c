"""The whole-body QP keeps every joint inside its position range: the bound's closed form, its
feasibility from any state, the compiled assembly's rows equal to the numpy ones, a joint driven at its
limit by the posture task stopping short of it, and the QP's friction share of the terrain's."""

import numpy as np
import pinocchio as pin
import pytest

from tvdcm_ocp.codegen.options import CodegenOptions
from tvdcm_ocp.control.wbc.constraints import JointRanges
from tvdcm_ocp.control.wbc.controller import WbcCommand, WbcConfig, WholeBodyController
from tvdcm_ocp.control.wbc.task_set import WbcTasks
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.robot_config import FRICTION_MARGIN, wbc_config
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.robot.talos import load_talos

VM = CodegenOptions(mode="vm")
INF = np.inf


@pytest.fixture(scope="module")
def robot():
    return load_talos()


def test_bound_is_the_horizon_closed_form_with_clamps_narrow_ranges_and_unlimited_joints():
    T, m, amax = 0.2, 0.02, 30.0
    ranges = JointRanges(lower=np.array([-1.0, -0.733, -INF, 0.0, -1.0, -1.0]),
                         upper=np.array([1.0, 0.5, INF, 0.05, 1.0, 1.0]), horizon=T, margin=m, max_deceleration=amax)
    q = np.array([0.9, -0.8, 0.3, 0.01, 0.5, 0.0])
    v = np.array([0.5, -0.1, 2.0, 0.0, 5.0, -0.3])
    lo, hi = ranges.bounds(q, v)
    k = 2 / T**2  # 50 1/s^2
    # joint 0: moving up near its upper end: a <= 50 (0.98 - 0.9 - 0.1) = -1 (brake)
    # joint 1: past its lower limit (iCub's ankle): a >= 50 (-0.713 + 0.8 + 0.02) = 5.35 (push back)
    # joint 2: unlimited; joint 3: range 0.05 < 4 margins: margin 0.0125 at each end
    # joint 4: 5 rad/s toward its upper end: 50 (0.98 - 0.5 - 1.0) = -26, inside the clamp -30
    # joint 5: lower side, the plain form
    np.testing.assert_allclose(hi, [k * (0.98 - 0.9 - 0.1), k * (0.48 + 0.8 + 0.02), INF, k * (0.0375 - 0.01),
                                    k * (0.98 - 0.5 - 1.0), k * (0.98 + 0.06)], rtol=1e-14)
    np.testing.assert_allclose(lo, [k * (-0.98 - 0.9 - 0.1), k * (-0.713 + 0.8 + 0.02), -INF, k * (0.0125 - 0.01),
                                    k * (-0.98 - 0.5 - 1.0), k * (-0.98 + 0.06)], rtol=1e-14)
    assert hi[0] == pytest.approx(-1.0, abs=1e-12) and lo[1] == pytest.approx(5.35, abs=1e-12)
    # faster than the braking a_max can absorb: the bound asks for a_max, no more
    lo, hi = ranges.bounds(q, np.array([0.5, -0.1, 2.0, 0.0, 8.0, -9.0]))
    assert hi[4] == -amax and lo[5] == amax  # 50 (0.48 - 1.6) = -56 and 50 (-0.98 + 1.8) = 41 clamped


def test_margin_never_excludes_the_reference_posture():
    ranges = JointRanges(np.array([-1.0, -1.0]), np.array([0.0, 1.0]), margin=0.05, reference=np.array([0.0, 0.97]))
    qlo, qhi = ranges.inner_limits()
    np.testing.assert_array_equal(qlo, [-0.95, -0.95])
    np.testing.assert_allclose(qhi, [0.0, 0.97], rtol=0, atol=1e-15)  # a posture at / near a limit stays reachable


def test_bounds_admit_an_acceleration_from_any_state(robot):
    ranges = WbcTasks.of(robot, WbcConfig(joint_limits=True)).joint_ranges
    rng = np.random.default_rng(2)
    for _ in range(200):  # inside, outside, fast: lo <= hi always
        q = rng.uniform(-4.0, 4.0, robot.nu)
        v = rng.uniform(-40.0, 40.0, robot.nu)
        lo, hi = ranges.bounds(q, v)
        assert np.all(lo <= hi)
        assert np.all(hi >= -ranges.max_deceleration) and np.all(lo <= ranges.max_deceleration)


def _same(new, old, tol=1e-12):
    fin = np.isfinite(old)
    assert np.array_equal(np.isfinite(new), fin) and np.array_equal(new[~fin], old[~fin])
    return np.abs(new[fin] - old[fin]).max() <= tol * max(1.0, np.abs(old[fin]).max())


@pytest.mark.parametrize("backend", ["qpoases", "daqp"])
def test_compiled_rows_equal_numpy_rows_near_and_past_the_limits(robot, backend):
    wbc = WholeBodyController(robot, WbcConfig(backend=backend, joint_limits=True), codegen=VM)
    ranges = wbc.joint_ranges
    rng = np.random.default_rng(11)
    upper = ranges.upper.copy()
    try:
        ranges.upper[3] = INF  # as a continuous joint: infinite rows in both assemblies
        ranges.horizon, ranges.max_deceleration = 0.15, 40.0  # changed after construction: both follow
        for _ in range(3):
            q = robot.q_standing.copy()
            q[7:] = np.clip(q[7:] + rng.normal(scale=0.05, size=robot.nu), ranges.lower - 0.05, upper + 0.05)
            q[7 + 0], q[7 + 4] = upper[0] + 0.03, ranges.lower[4] + 0.001  # past one limit, at another
            v = rng.normal(scale=0.5, size=robot.model.nv)
            wbc.update(q, v)
            cmd = WbcCommand(rng.normal(scale=10.0, size=3))
            new, old = wbc.build(cmd), wbc.build_numpy(cmd)
            for name, a, b in zip(("H", "g", "A", "lba", "uba"), new, old):
                assert _same(a, b), name
            # the rows are the closed form at this state (written out here, not read from the class)
            rows = slice(WbcTasks.rows(robot.nu) - 2 * robot.nu, WbcTasks.rows(robot.nu) - robot.nu)
            T, k = 0.15, 2 / 0.15**2
            assert new[3][rows][0] <= new[4][rows][0] == pytest.approx(max(
                k * (upper[0] - 0.02 - q[7] - v[6] * T), -40.0), rel=1e-12)
            assert new[4][rows][3] == INF and new[3][rows][4] == pytest.approx(min(
                k * (ranges.lower[4] + 0.02 - q[11] - v[10] * T), 40.0), rel=1e-12)
            np.testing.assert_array_equal(new[2][rows][:, 6:robot.model.nv], np.eye(robot.nu))
    finally:
        ranges.upper[:] = upper
        ranges.horizon, ranges.max_deceleration = wbc.config.joint_limit_horizon, wbc.config.joint_limit_deceleration


def _drive_elbow(robot, limited: bool, ticks=400, dt=0.0025):
    """Integrate the QP's accelerations (Pinocchio only) while the posture task pulls the left elbow
    0.4 rad past its upper limit (0 rad); the base and feet follow the QP in double support."""
    wbc = WholeBodyController(robot, WbcConfig(backend="daqp", joint_limits=limited), assembly="numpy")
    j = robot.joint_names.index("arm_left_4_joint")
    posture = robot.q_standing[7:].copy()
    posture[j] = robot.model.upperPositionLimit[7 + j] + 0.4
    q, v = robot.q_standing.copy(), np.zeros(robot.model.nv)
    trace = []
    for _ in range(ticks):
        out = wbc.step(q, v, WbcCommand(np.zeros(3), posture=posture))
        assert out.success, out.status
        v = v + out.qdd * dt
        q = pin.integrate(robot.model, q, v * dt)
        trace.append(q[7 + j])
    return np.array(trace), robot.model.upperPositionLimit[7 + j]


def test_a_joint_driven_at_its_limit_stops_inside_the_range(robot):
    free, upper = _drive_elbow(robot, limited=False)
    assert free[-1] > upper + 0.2  # without the rows the posture task takes it 0.4 rad past the limit
    held, _ = _drive_elbow(robot, limited=True)
    margin = WbcConfig().joint_limit_margin
    # arriving at ~1 rad/s it overshoots the margin line by 0.015 rad (measured max -0.0052 rad), inside the range
    assert held.max() < upper - 0.2 * margin
    assert abs(held[-1] - (upper - margin)) < 2e-3


def test_qp_friction_is_a_share_of_the_terrains():
    assert wbc_config(Section({}, "wbc"), 0.8).friction == pytest.approx(FRICTION_MARGIN * 0.8, rel=1e-15)
    assert FRICTION_MARGIN * 0.8 == pytest.approx(0.7)
    assert wbc_config(Section({"friction_margin": 0.5}, "wbc"), 0.6).friction == pytest.approx(0.3, rel=1e-15)
    assert wbc_config(Section({"friction": 0.65}, "wbc"), 0.8).friction == 0.65
    for bad in (0.0, 1.2, -0.1):
        with pytest.raises(ConfigError) as err:
            wbc_config(Section({"friction_margin": bad}, "wbc"), 0.8)
        assert err.value.field == "wbc.friction_margin"
    with pytest.raises(ConfigError) as err:
        wbc_config(Section({"friction": 0.6, "friction_margin": 0.9}, "wbc"), 0.8)
    assert err.value.field == "wbc.friction_margin" and "not both" in err.value.reason


def test_joint_limit_parameters_are_validated():
    for name in ("joint_limit_horizon", "joint_limit_deceleration"):
        with pytest.raises(ConfigError) as err:
            WbcConfig(**{name: 0.0})
        assert err.value.field == f"wbc.{name}"


def test_joint_limits_off_leave_the_rows_with_infinite_bounds(robot):
    off = WholeBodyController(robot, WbcConfig(), assembly="numpy")
    off.update(robot.q_standing, np.zeros(robot.model.nv))
    _, _, A, lba, uba = off.build(WbcCommand(np.zeros(3)))
    rows = slice(WbcTasks.rows(robot.nu) - 2 * robot.nu, WbcTasks.rows(robot.nu) - robot.nu)
    assert A.shape[0] == WbcTasks.rows(robot.nu)
    assert np.all(lba[rows] == -INF) and np.all(uba[rows] == INF)
    with pytest.raises(ConfigError) as err:
        wbc_config(Section({"joint_limits": 1}, "wbc"), 0.8)
    assert err.value.field == "wbc.joint_limits"
    assert wbc_config(Section({"joint_limits": True}, "wbc"), 0.8).joint_limits
