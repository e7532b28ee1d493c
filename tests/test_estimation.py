"""The stand calibration measures the robot's true mass and horizontal CoM from its contact forces, and
the corrected model carries exactly what it measured; checked against physics written out here and
against MuJoCo's own masses (uniformly scaled, and a payload on one body)."""

import math

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from tvdcm_ocp.control.dcm_controller import DcmController
from tvdcm_ocp.control.estimation import MassEstimate, StandCalibration, corrected_robot, estimate_from_stand
from tvdcm_ocp.control.wbc.controller import WholeBodyController
from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import ConfigError, TvdcmError
from tvdcm_ocp.references.terrain import Terrain
from tvdcm_ocp.robot.mjcf import SimConfig, build_mujoco_model
from tvdcm_ocp.robot.model_error import ModelError, apply_model_error
from tvdcm_ocp.robot.state_map import pinocchio_to_mujoco
from tvdcm_ocp.robot.talos import load_talos
from tvdcm_ocp.sim.calibration_stand import stand_and_calibrate, window_ticks
from tvdcm_ocp.sim.fall import FallDetector
from tvdcm_ocp.sim.mujoco_sim import Simulator


@pytest.fixture(scope="module")
def robot():
    return load_talos()


# -- eqs. 1-2 against a swaying point mass, its forces and centre of pressure written from Newton-Euler --

def _sway(m=83.7, z0=0.15, dt=1e-4, T=0.37):
    """A CoM swaying forward (3 cm at 2.1 rad/s) and bobbing (1 cm at 3.3 rad/s) above soles at z0, no
    angular momentum about the CoM; the window is not a whole period, so neither the CoP nor the normal
    force averages to the static answer."""
    t = np.arange(int(round(T / dt)) + 1) * dt
    c0 = np.array([0.05, -0.02, z0 + 0.85])
    ax, wx, az, wz = 0.03, 2.1, 0.01, 3.3
    c = np.tile(c0, (len(t), 1))
    c[:, 0] += ax * np.sin(wx * t)
    c[:, 2] += az * np.sin(wz * t)
    cd = np.zeros_like(c)
    cd[:, 0], cd[:, 2] = ax * wx * np.cos(wx * t), az * wz * np.cos(wz * t)
    cdd = np.zeros_like(c)
    cdd[:, 0], cdd[:, 2] = -ax * wx**2 * np.sin(wx * t), -az * wz**2 * np.sin(wz * t)
    F = m * (cdd + np.array([0.0, 0.0, GRAVITY]))  # Newton
    Ldot = m * np.cross(c, cdd)  # d/dt (m c x c_dot), k_G = 0
    # Euler about the origin: Ldot = M_contact + c x (-m g e_z), contacts at z0 with CoP p
    px = (z0 * F[:, 0] + m * GRAVITY * c[:, 0] - Ldot[:, 1]) / F[:, 2]
    py = (Ldot[:, 0] + z0 * F[:, 1] + m * GRAVITY * c[:, 1]) / F[:, 2]
    forces = np.zeros((len(t) - 1, 2, 3))
    forces[:, 0] = 0.6 * F[:-1]  # any split between the soles
    forces[:, 1] = 0.4 * F[:-1]
    mean_c = c0[:2] + np.array([ax * (1 - math.cos(wx * T)) / (wx * T), 0.0])  # (1/T) int c dt, exactly
    return dict(forces=forces, cop=np.stack([px, py], axis=1)[:-1], sole_height=np.full(len(t) - 1, z0), com=c,
                com_velocity=cd, angular_momentum=np.zeros_like(c), dt=dt), m, mean_c


def test_a_swaying_robot_gives_its_mass_and_its_time_mean_com_to_first_order_in_the_tick():
    errors = []
    for dt in (2e-4, 1e-4):
        data, m, mean_c = _sway(dt=dt)
        est = estimate_from_stand(**data, model_mass=90.0)
        errors.append((abs(est.mass - m) / m, np.abs(est.com_xy - mean_c).max()))
    (em1, ec1), (em2, ec2) = errors
    assert em2 < 2e-6 and ec2 < 5e-6  # the rectangle rule's O(dt) remainder (1.4e-6, 4.1e-6 m)
    assert 1.9 < em1 / em2 < 2.1 and 1.9 < ec1 / ec2 < 2.1  # first order: halving the tick halves it


def test_without_the_momentum_terms_the_sway_would_bias_the_estimate():
    """What eqs. 1-2 add over the static formulas (sum F_z / (g T), the mean CoP) is not negligible here:
    the test above would catch dropping either."""
    data, m, mean_c = _sway()
    fz = data["forces"][:, :, 2].sum(axis=1)
    static_mass = fz.sum() * data["dt"] / (GRAVITY * len(fz) * data["dt"])
    static_com = fz @ data["cop"] / fz.sum()
    assert abs(static_mass - m) / m > 1e-3
    assert np.abs(static_com - mean_c).max() > 1e-3


def test_the_estimate_reports_the_error_against_the_model():
    est = MassEstimate(81.0, np.array([0.01, -0.02]), 90.0, np.array([0.0, -0.025]), 100)
    assert est.mass_ratio == pytest.approx(0.9, abs=1e-15)
    np.testing.assert_allclose(est.com_offset, [0.01, 0.005, 0.0], atol=1e-15)


def test_a_stand_without_contact_is_refused_with_the_reason():
    data, _, _ = _sway()
    data["cop"][5] = np.nan  # a tick without any sole contact
    with pytest.raises(TvdcmError, match="did not stand on its soles"):
        estimate_from_stand(**data, model_mass=90.0)
    data, _, _ = _sway()
    with pytest.raises(TvdcmError, match="expected"):
        estimate_from_stand(**{**data, "cop": data["cop"][:-1]}, model_mass=90.0)


@pytest.mark.parametrize("kwargs, field", [({"duration": 0.1}, "estimation.stand_time"),
                                           ({"duration": 1.0, "window": 1.5}, "estimation.window"),
                                           ({"window": 0.01}, "estimation.window"),
                                           ({"enabled": "yes"}, "estimation.calibrate")])
def test_a_bad_calibration_setting_names_its_field(kwargs, field):
    with pytest.raises(ConfigError) as exc:
        StandCalibration(**kwargs)
    assert exc.value.field == field


def test_calibration_is_off_unless_asked_for():
    assert StandCalibration().enabled is False


# -- the corrected model -----------------------------------------------------------------------------

def _q_bent(robot):
    q = robot.q_standing.copy()
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.02, -0.05, 0.4)).coeffs()  # a yawed, tilted base
    q[7:] += 0.05 * np.sin(np.arange(robot.nu))
    return q


def test_the_corrected_model_has_the_measured_mass_and_com_in_the_stand_posture(robot):
    q = _q_bent(robot)
    model_com = pin.centerOfMass(robot.model, robot.model.createData(), q)
    est = MassEstimate(0.87 * robot.mass, model_com[:2] + [0.013, -0.021], robot.mass, model_com[:2], 100)
    fixed = corrected_robot(robot, est, q)
    assert fixed.mass == pytest.approx(0.87 * robot.mass, rel=1e-13)
    assert sum(i.mass for i in fixed.model.inertias) == pytest.approx(fixed.mass, rel=1e-13)
    com = pin.centerOfMass(fixed.model, fixed.model.createData(), q)
    np.testing.assert_allclose(com - model_com, [0.013, -0.021, 0.0], atol=1e-12)
    assert robot.mass == pytest.approx(90.272192, abs=1e-6), "the robot it was made from is untouched"
    assert fixed.model.nq == robot.model.nq and fixed.joint_names == robot.joint_names


def test_a_uniform_correction_scales_every_gravity_torque_by_the_mass_ratio(robot):
    """The same ratio on every body: a body left out would show in its joints' torques."""
    q = _q_bent(robot)
    est = MassEstimate(1.15 * robot.mass, np.zeros(2), robot.mass, np.zeros(2), 100)
    fixed = corrected_robot(robot, est, q)
    g0 = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q)
    g1 = pin.computeGeneralizedGravity(fixed.model, fixed.model.createData(), q)
    np.testing.assert_allclose(g1, 1.15 * g0, rtol=1e-12, atol=1e-9)
    v = np.linspace(-0.3, 0.3, robot.model.nv)
    M0 = pin.crba(robot.model, robot.model.createData(), q) - np.diag(robot.model.armature)
    M1 = pin.crba(fixed.model, fixed.model.createData(), q) - np.diag(fixed.model.armature)
    np.testing.assert_allclose(M1 @ v, 1.15 * M0 @ v, rtol=1e-12, atol=1e-9)


# -- the stand in MuJoCo, against MuJoCo's masses ---------------------------------------------------

MASS_TOLERANCE = 3e-4  # relative: ~25 g of 80-100 kg, against the 9-14 kg the model is off by
COM_TOLERANCE = 5e-4  # [m]


def _stand(robot, error: ModelError, calibration=StandCalibration(True, 1.5, 0.75)):
    qpos, _ = pinocchio_to_mujoco(robot.q_standing, np.zeros(robot.model.nv))
    model = apply_model_error(build_mujoco_model(robot, Terrain((), 0.8), SimConfig()), error, qpos)
    sim = Simulator(robot, model)
    sim.reset(robot.q_standing)
    wbc, dcm = WholeBodyController(robot), DcmController(robot.mass)
    true_com = []
    fall = FallDetector(min_base_height=0.6 * robot.geometry.base_height)  # the robot's own fall line
    loop, est = stand_and_calibrate(sim, wbc, dcm, calibration, 2, fall,
                                    frame_callback=lambda t: true_com.append(sim.com()))
    assert loop.survived and est is not None
    # MuJoCo's CoM after ticks k = 0 .. n-1; the window's periods end at ticks a+1 .. n-1
    n = len(loop.log["t"])
    w = window_ticks(calibration, sim.dt * 2, n)
    window_com = np.mean(true_com[n - 1 - w:n - 1], axis=0)
    return est, mujoco.mj_getTotalmass(model), window_com, loop


@pytest.mark.slow
@pytest.mark.parametrize("error", [ModelError(mass_scale=0.85), ModelError(mass_scale=1.15),
                                   ModelError(payload_mass=9.0, payload_body="torso_2_link",
                                              payload_position=(-0.1, 0.0, 0.1)),
                                   ModelError(payload_mass=-9.0, payload_body="torso_2_link",
                                              payload_position=(0.0, 0.0, 0.164)),
                                   ModelError(mass_scale=0.9, com_offset=(0.02, -0.01, 0.0))],
                         ids=["0.85", "1.15", "torso+9kg", "torso-9kg", "0.9+offset"])
def test_a_still_stand_measures_the_simulated_mass_and_com(robot, error):
    est, true_mass, true_com, _ = _stand(robot, error)
    assert abs(est.mass - true_mass) / true_mass < MASS_TOLERANCE
    assert np.abs(est.com_xy - true_com[:2]).max() < COM_TOLERANCE
    assert est.model_mass == robot.mass


@pytest.mark.slow
@pytest.mark.parametrize("name", ["g1", "icub"])
def test_the_stand_measures_other_humanoids_too(name):
    """Nothing in the estimate is Talos's: G1 (~33 kg) and iCub (~28 kg), 15 % lighter than their URDFs."""
    from tvdcm_ocp.robot import load_robot, named_robot
    other = load_robot(named_robot(name))
    est, true_mass, true_com, _ = _stand(other, ModelError(mass_scale=0.85))
    assert abs(est.mass - true_mass) / true_mass < MASS_TOLERANCE
    assert np.abs(est.com_xy - true_com[:2]).max() < COM_TOLERANCE


@pytest.mark.slow
def test_with_the_model_right_the_stand_measures_the_model(robot):
    est, true_mass, _, _ = _stand(robot, ModelError())
    assert true_mass == pytest.approx(robot.mass, rel=1e-12)
    assert abs(est.mass_ratio - 1.0) < MASS_TOLERANCE
    assert np.abs(est.com_offset).max() < COM_TOLERANCE


# -- the walk config and a walk ------------------------------------------------------------------------

def _walk_config(**sections):
    import copy

    from tests.walking_fixtures import TINY_WALK
    cfg = copy.deepcopy(TINY_WALK)
    cfg.update(sections)
    return cfg


def _setup(cfg):
    from tvdcm_ocp.experiments.schema import Section
    from tvdcm_ocp.experiments.walk_config import walk_setup
    return walk_setup(Section(cfg, ""))


def test_a_walk_config_without_an_estimation_section_keeps_the_model():
    assert _setup(_walk_config()).estimation == StandCalibration()
    setup = _setup(_walk_config(estimation={"calibrate": True, "stand_time": 2.0, "window": 1.0}))
    assert setup.estimation == StandCalibration(True, 2.0, 1.0)


@pytest.mark.parametrize("sections, field", [
    ({"estimation": {"calibrate": True, "stand_time": 1.0, "window": 1.5}}, "estimation.window"),
    ({"estimation": {"calibrate": 1}}, "estimation.calibrate"),
    ({"estimation": {"stand": 1.0}}, "estimation.stand"),
    ({"model_error": {"payload": {"mass": 5.0, "body": "torso_link"}}}, "model_error.payload.body"),
    ({"model_error": {"payload": {"mass": 5.0}}}, "model_error.payload.body"),
    ({"model_error": {"payload": {"mass": 80.0, "body": "torso_2_link"}}}, "model_error.payload.mass"),
    ({"model_error": {"payload": {"mass": 5.0, "body": "torso_2_link", "at": [0, 0, 0]}}}, "model_error.payload.at"),
])
def test_a_bad_estimation_or_payload_setting_is_refused_at_parse_time_naming_its_field(sections, field):
    with pytest.raises(ConfigError) as exc:
        _setup(_walk_config(**sections))
    assert exc.value.field == field


@pytest.mark.slow
def test_a_calibrated_walk_on_a_robot_10_percent_lighter_walks_at_the_nominal_height():
    """Uniformly lighter: after the stand the controller's model is the simulated robot to the estimate's
    tolerance, so the walk's CoM height is the nominal walk's (uncorrected, the vertical momentum task
    leaves the robot ~5 cm taller, the cause of the falls on the Fig. 6 course)."""
    from tvdcm_ocp.sim.walk_metrics import walk_metrics
    from tvdcm_ocp.sim.walking import simulate_walk

    nominal = simulate_walk(_setup(_walk_config()))
    setup = _setup(_walk_config(model_error={"mass_scale": 0.9}, estimation={"calibrate": True}))
    light = simulate_walk(setup)
    raw = simulate_walk(_setup(_walk_config(model_error={"mass_scale": 0.9})))
    assert nominal.loop.survived and light.loop.survived and raw.loop.survived
    true_mass = 0.9 * light.robot.mass
    assert abs(light.calibration.mass - true_mass) / true_mass < MASS_TOLERANCE
    z_nominal, z_light, z_raw = (r.loop.log["com"][-1, 2] for r in (nominal, light, raw))
    assert abs(z_light - z_nominal) < 0.005 < 0.03 < z_raw - z_nominal
    m = walk_metrics(setup, light)
    assert m["estimation"]["mass_kg"] == light.calibration.mass
    assert m["estimation"]["true_mass_kg"] == pytest.approx(true_mass, rel=1e-12)
    assert "estimation" not in walk_metrics(_setup(_walk_config()), nominal)


# -- the online vertical force observer (eq. 3) -----------------------------------------------------

from tvdcm_ocp.control.estimation import ObserverSettings, VerticalForceObserver  # noqa: E402


def _observe(K, dt, d, n, seed=3, m=88.0):
    """r_k of the observer fed a robot whose momentum obeys the model plus d (any measured forces)."""
    rng = np.random.default_rng(seed)
    obs = VerticalForceObserver(m, K, dt)
    p, out = 0.4 * m, []
    for _ in range(n):
        f = m * GRAVITY + 200.0 * rng.standard_normal()  # whatever the contacts do
        out.append(obs.update(f, p / m))
        p += (f - m * GRAVITY + d) * dt  # the robot: the model's momentum law plus d
    return np.array(out), obs


def test_the_observer_converges_as_its_closed_form_whatever_the_contact_forces():
    K, dt, d = 20.0, 0.002, -88.56
    r, obs = _observe(K, dt, d, 600)
    k = np.arange(600)
    np.testing.assert_allclose(r, d * (1.0 - (1.0 - K * dt) ** k), rtol=0, atol=1e-9 * abs(d))
    assert obs.measured_mass == pytest.approx(88.0 - r[-1] / GRAVITY, rel=1e-15)


def test_the_observer_is_first_order_in_continuous_time():
    """r(t) = d (1 - exp(-K t)): the discrete law's gap to it shrinks with the tick."""
    K, d, t_end = 15.0, 50.0, 0.2
    gaps = []
    for dt in (0.002, 0.001):
        n = int(round(t_end / dt))
        r, _ = _observe(K, dt, d, n + 1)
        gaps.append(abs(r[n] - d * (1.0 - math.exp(-K * t_end))))
    assert gaps[1] < 0.1 and 1.9 < gaps[0] / gaps[1] < 2.1  # 0.056 N of 50 N at 1 ms


def test_the_observer_corrects_only_the_vertical_momentum_rate_and_skips_bad_samples():
    obs = VerticalForceObserver(90.0, 20.0, 0.002)
    forces = np.array([[1.0, 2.0, 400.0], [-1.0, 0.0, 480.0]])
    obs(np.zeros(3), forces, np.array([0.0, 0.0, 0.01]))  # first tick: r = 0, p0 taken
    out = obs(np.array([1.0, 2.0, 3.0]), forces, np.array([0.0, 0.0, 0.01]))
    assert obs.residual != 0.0
    np.testing.assert_array_equal(out[:2], [1.0, 2.0])
    assert out[2] == pytest.approx(3.0 - obs.residual, abs=1e-12)
    before = (obs.residual, obs._integral)
    same = np.array([4.0, 5.0, 6.0])
    assert obs(same, np.full((2, 3), np.nan), np.zeros(3)) is same and (obs.residual, obs._integral) == before


@pytest.mark.parametrize("gain, dt", [(0.0, 0.002), (500.0, 0.002), (float("nan"), 0.002)])
def test_an_observer_gain_outside_its_stable_range_is_refused(gain, dt):
    with pytest.raises(ConfigError) as exc:
        VerticalForceObserver(90.0, gain, dt)
    assert exc.value.field == "estimation.observer_gain"


def test_the_walk_config_refuses_an_observer_faster_than_its_control_tick():
    assert _setup(_walk_config()).observer == ObserverSettings()
    with pytest.raises(ConfigError) as exc:
        _setup(_walk_config(estimation={"observer": True, "observer_gain": 600.0}))
    assert exc.value.field == "estimation.observer_gain" and "below" in exc.value.reason


@pytest.mark.slow
def test_an_observed_walk_on_a_robot_15_percent_lighter_measures_its_mass_and_nearly_keeps_its_height():
    from tvdcm_ocp.sim.walk_metrics import walk_metrics
    from tvdcm_ocp.sim.walking import simulate_walk

    nominal = simulate_walk(_setup(_walk_config()))
    setup = _setup(_walk_config(model_error={"mass_scale": 0.85}, estimation={"observer": True}))
    light = simulate_walk(setup)
    assert light.loop.survived
    true_mass = 0.85 * light.robot.mass
    # 0.3 s after the last touch-down: 0.36 % off with the approach late descent (0.2 % with the former
    # constant one); the robot still settles. NB: with a 1 s final hold this walk falls (issue 27)
    assert abs(light.observer.measured_mass - true_mass) / true_mass < 5e-3
    raw = simulate_walk(_setup(_walk_config(model_error={"mass_scale": 0.85})))
    z_nominal, z_light, z_raw = (r.loop.log["com"][-1, 2] for r in (nominal, light, raw))
    # the contact forces carry the robot's weight; the joints' gravity terms are still the model's, so the
    # height is not the nominal one (2.1 cm low) but within a third of the uncorrected walk's error
    assert abs(z_light - z_nominal) < 0.03 and abs(z_light - z_nominal) < abs(z_raw - z_nominal) / 3
    m = walk_metrics(setup, light)["estimation"]
    assert m["observer_mass_kg"] == light.observer.measured_mass and "mass_kg" not in m
