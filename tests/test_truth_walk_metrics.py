"""What the walk metrics mean, on tiny hand-made logs whose answers are worked out here: the
horizontal RMS, `completed` after a fall with every foothold reached, the slip of a sole that only
moves vertically, the CoP's distance outside the support polygon, the measured VRP of eq. 9."""

import math

import numpy as np
import pytest

from tests.walking_fixtures import walk_setup
from tvdcm_ocp.control.walking import WalkingController
from tvdcm_ocp.control.walking.controller import Landing
from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.references.footsteps import FootPose
from tvdcm_ocp.robot.talos import load_talos
from tvdcm_ocp.sim.loop import LoopResult
from tvdcm_ocp.sim.walk_metrics import _rms_max, cop_outside, measured_vrp, stance_slip, walk_metrics
from tvdcm_ocp.sim.walking import WalkResult

W = 1000.0  # body weight [N] of the hand-made logs


def _log(k, **arrays):
    base = {"t": 0.002 * np.arange(k), "force_meas": np.zeros((k, 2, 3)), "foot_pos": np.zeros((k, 2, 3)),
            "foot_yaw": np.zeros((k, 2)), "cop_meas": np.zeros((k, 2)), "ref_stance": np.ones((k, 2))}
    base.update(arrays)
    return base


# -- CoP outside the support polygon -------------------------------------------------------------

def _cop_log(cop, feet, yaws, fz):
    k = len(cop)
    forces = np.zeros((k, 2, 3))
    forces[:, :, 2] = fz
    return _log(k, cop_meas=np.asarray(cop, float), foot_pos=np.asarray(feet, float),
                foot_yaw=np.asarray(yaws, float), force_meas=forces)


def test_the_cop_beyond_a_soles_toe_and_corner_is_the_euclidean_distance_to_the_rectangle():
    one = [[0.0, 0.0, 0.0], [5.0, 5.0, 0.0]]  # the right sole is far away and unloaded
    cops = [[0.13, 0.0], [0.13, 0.09], [0.05, 0.02], [-0.1, 0.05]]
    log = _cop_log(cops, [one] * 4, [[0.0, 0.0]] * 4, [[500.0, 0.0]] * 4)
    # sole 0.2 m x 0.1 m centred at the origin: 3 cm past the toe; (3, 4) cm past the corner; inside; on the corner
    np.testing.assert_allclose(cop_outside(log, 0.1, 0.05, W), [0.03, 0.05, 0.0, 0.0], atol=1e-12)


def test_a_sole_turned_a_quarter_turn_measures_its_length_along_y():
    feet = [[[0.2, 0.3, 0.0], [5.0, 5.0, 0.0]]] * 3
    cops = [[0.2, 0.3 + 0.13], [0.2 + 0.08, 0.3], [0.2 + 0.04, 0.3 - 0.09]]
    log = _cop_log(cops, feet, [[math.pi / 2, 0.0]] * 3, [[500.0, 0.0]] * 3)
    np.testing.assert_allclose(cop_outside(log, 0.1, 0.05, W), [0.03, 0.03, 0.0], atol=1e-12)


def test_a_sole_centre_ahead_of_its_frame_moves_along_the_feet_heading():
    # the frame at (0.2, 0.3) heading +y; the sole's centre 3 cm ahead of it: (0.2, 0.33)
    feet = [[[0.2, 0.3, 0.0], [5.0, 5.0, 0.0]]] * 3
    cops = [[0.2, 0.33 + 0.13], [0.2, 0.33 - 0.12], [0.2 + 0.06, 0.33]]
    log = _cop_log(cops, feet, [[math.pi / 2, 0.0]] * 3, [[500.0, 0.0]] * 3)
    np.testing.assert_allclose(cop_outside(log, 0.1, 0.05, W, ahead=0.03), [0.03, 0.02, 0.01], atol=1e-12)


def test_with_both_soles_loaded_the_polygon_is_their_hull_and_a_light_sole_does_not_count():
    feet = [[[0.0, 0.1, 0.0], [0.0, -0.1, 0.0]]] * 4
    cops = [[0.0, 0.0], [0.15, 0.0], [0.0, 0.0], [0.0, 0.0]]
    fz = [[500.0, 500.0], [500.0, 500.0], [500.0, 0.02 * W], [500.0, np.nextafter(0.02 * W, 0.0)]]
    out = cop_outside(_cop_log(cops, feet, [[0.0, 0.0]] * 4, fz), 0.1, 0.05, W)
    # between the soles: inside the hull; 5 cm ahead of both toes; the right sole at exactly 2 % of
    # the weight still counts; just below it the polygon is the left sole alone, 5 cm away
    np.testing.assert_allclose(out, [0.0, 0.05, 0.0, 0.05], atol=1e-12)


def test_a_tick_without_a_loaded_sole_has_no_cop_distance():
    log = _cop_log([[0.0, 0.0], [0.3, 0.0]], [[[0.0, 0.0, 0.0], [0.0, -0.2, 0.0]]] * 2, [[0.0, 0.0]] * 2,
                   [[0.0, 0.0], [500.0, 0.0]])
    out = cop_outside(log, 0.1, 0.05, W)
    assert math.isnan(out[0]) and out[1] == pytest.approx(0.2, abs=1e-12)


# -- stance slip ---------------------------------------------------------------------------------

def _slip_log(feet, fz):
    k = len(feet)
    forces = np.zeros((k, 2, 3))
    forces[:, :, 2] = fz
    return _log(k, foot_pos=np.asarray(feet, float), force_meas=forces)


def test_a_loaded_sole_that_only_moves_vertically_does_not_slip():
    k = 100
    feet = np.zeros((k, 2, 3))
    feet[:, 0, 2] = np.linspace(0.0, 0.01, k)  # sinks 1 cm into a soft floor, say
    feet[:, 1] = [0.0, -0.2, 0.0]
    slips = stance_slip(_slip_log(feet, np.full((k, 2), 500.0)), W)
    assert [s["slip"] for s in slips] == [0.0, 0.0]


def test_the_slip_is_the_largest_horizontal_drift_after_the_settling_time():
    k = 100  # 0.2 s at 2 ms
    feet = np.zeros((k, 2, 3))
    feet[:10, 0, 0] = 0.05  # during the first 20 ms (settle 50 ms): not counted
    feet[40:, 0, :2] = [0.003, 0.004]  # 5 mm later on
    feet[60:70, 0, :2] = [0.03, 0.04]  # 5 cm while unloaded: not counted
    fz = np.full((k, 2), 500.0)
    fz[60:70, 0] = 0.05 * W  # below the 10 % load
    slips = stance_slip(_slip_log(feet, fz), W)
    left = [s for s in slips if s["foot"] == "left"]
    assert len(left) == 1 and left[0]["slip"] == pytest.approx(0.005, abs=1e-15)
    assert left[0]["t0"] == 0.0 and left[0]["t1"] == pytest.approx(0.002 * (k - 1))


def test_each_stance_interval_is_measured_from_its_own_start():
    k = 200
    feet = np.zeros((k, 2, 3))
    feet[:, 1] = [0.0, -0.2, 0.0]
    feet[100:, 0, 0] = 0.3  # the left foot stepped 30 cm during its swing (ticks 80..99)
    feet[150:, 0, 0] = 0.302  # and slides 2 mm in its second stance
    stance = np.ones((k, 2))
    stance[80:100, 0] = 0.0
    log = _slip_log(feet, np.full((k, 2), 500.0))
    log["ref_stance"] = stance
    left = [s["slip"] for s in stance_slip(log, W) if s["foot"] == "left"]
    np.testing.assert_allclose(left, [0.0, 0.002], atol=1e-12)


# -- measured VRP and RMS ------------------------------------------------------------------------

def test_the_measured_vrp_inverts_the_dynamics_that_produced_the_sole_forces():
    mass, k = 90.0, 3
    omega = np.array([3.5, 3.6, 3.4])
    omega_dot = np.array([0.8, -1.2, 0.0])
    com = np.array([[0.1, 0.0, 0.8], [0.2, 0.05, 0.82], [0.0, -0.1, 0.79]])
    vrp = np.array([[0.05, 0.02, 0.0], [0.25, -0.05, 0.1], [0.0, 0.0, 0.05]])
    lam = omega**2 - omega_dot
    accel = lam[:, None] * (com - vrp)  # x_ddot = (omega^2 - omega_dot)(x - r) (eq. 9)
    total = mass * (accel + [0.0, 0.0, GRAVITY])
    forces = np.stack([0.3 * total, 0.7 * total], axis=1)  # any split between the soles
    log = {"ref_omega": omega, "ref_omega_dot": omega_dot, "com": com, "force_meas": forces}
    np.testing.assert_allclose(measured_vrp(log, mass), vrp, atol=1e-12)
    assert k == len(com)


def test_the_horizontal_rms_and_max_ignore_the_vertical_error():
    err = np.array([[0.03, 0.04, 0.0], [0.0, 0.0, 0.1], [0.0, 0.0, 0.0], [-0.06, -0.08, 0.0]])
    out = _rms_max(err)
    assert out["horizontal_rms"] == pytest.approx(math.sqrt((0.05**2 + 0.1**2) / 4), rel=1e-14)
    assert out["horizontal_max"] == pytest.approx(0.1, rel=1e-14)
    np.testing.assert_allclose(out["rms"], [math.sqrt(0.0045 / 4), math.sqrt(0.008 / 4), 0.05], rtol=1e-14)
    np.testing.assert_allclose(out["max"], [0.06, 0.08, 0.1], rtol=1e-14)


# -- walk_metrics on a hand-made walk ------------------------------------------------------------

@pytest.fixture(scope="module")
def walk():
    setup = walk_setup(n_steps=2)
    return setup, load_talos(setup.robot)


def _result(setup, robot, fell, landed_offsets, timings=None):
    ctrl = WalkingController(setup.footsteps, setup.walking)
    steps = setup.footsteps.steps
    for j, (s, d) in enumerate(zip(steps, landed_offsets)):
        p = s.pose
        ctrl.landings.append(Landing(j, 1.0 + j, (timings or {}).get(j, "on_time"), p,
                                     FootPose(p.x + d[0], p.y + d[1], p.z + 0.01, p.yaw)))
    k = 4
    final = setup.footsteps.final_feet()
    feet = np.array([[final[0].position, final[1].position]] * k)
    forces = np.zeros((k, 2, 3))
    forces[:, :, 2] = 0.5 * robot.mass * GRAVITY
    err = np.array([[0.03, 0.04, 0.0], [0.0, 0.0, 0.1], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    zeros3 = np.zeros((k, 3))
    log = {"t": 0.002 * np.arange(k), "com": zeros3 + [0, 0, 0.8], "dcm": zeros3, "dcm_ref": zeros3,
           "ref_dcm_plan": err, "ref_dcm_rk2": 2 * err, "vrp_cmd": zeros3, "ref_vrp": zeros3,
           "ref_omega": np.full(k, 3.5), "ref_omega_dot": np.zeros(k), "force_meas": forces, "foot_pos": feet,
           "foot_yaw": np.zeros((k, 2)), "cop_meas": np.full((k, 2), np.nan), "ref_stance": np.ones((k, 2)),
           "qp_success": np.ones(k), "time_terms": np.zeros(k), "time_build": np.zeros(k), "time_qp": np.zeros(k),
           "time_tick": np.zeros(k), "ref_mpc_zmp_outside": np.array([0.005, 0.006, np.nan, 0.0])}
    loop = LoopResult(log, fell, 2.0 if fell else None, "tilt" if fell else None, 1.0, 0.5, 0.008, 0)
    return WalkResult(loop, ctrl, robot, None)


def test_a_walk_that_falls_after_reaching_every_foothold_is_not_completed(walk):
    setup, robot = walk
    n = len(setup.footsteps.steps)
    m = walk_metrics(setup, _result(setup, robot, True, [(0.0, 0.0)] * n))
    assert m["footholds_reached"] == n and m["steps_completed"] == n and m["fell"]
    assert m["completed"] is False
    assert walk_metrics(setup, _result(setup, robot, False, [(0.0, 0.0)] * n))["completed"] is True


def test_a_foothold_is_reached_within_2_cm_horizontally_and_a_forced_touchdown_never_reaches_it(walk):
    setup, robot = walk
    n = len(setup.footsteps.steps)
    # (12, 15.9) mm: 19.9 mm is reached; 20.01 mm is not (the 1 cm height error never counts)
    offsets = [(0.012, 0.0159), (0.0, 0.02001)] + [(0.0, 0.0)] * (n - 2)
    m = walk_metrics(setup, _result(setup, robot, False, offsets))
    assert m["footholds_reached"] == n - 1 and m["completed"] is False
    assert m["landing_error_m"]["per_step"][:2] == pytest.approx([math.hypot(0.012, 0.0159), 0.02001], abs=1e-15)
    m = walk_metrics(setup, _result(setup, robot, False, [(0.0, 0.0)] * n, timings={n - 1: "forced"}))
    assert m["footholds_reached"] == n - 1 and m["completed"] is False
    assert m["touchdown_timing"]["forced"] == 1 and m["touchdown_timing"]["on_time"] == n - 1


def test_the_walks_dcm_error_is_the_plan_minus_the_measured_dcm_with_a_horizontal_rms(walk):
    setup, robot = walk
    n = len(setup.footsteps.steps)
    m = walk_metrics(setup, _result(setup, robot, False, [(0.0, 0.0)] * n))
    assert m["dcm_error_m"]["horizontal_rms"] == pytest.approx(0.025, rel=1e-14)  # sqrt(0.05^2 / 4)
    assert m["dcm_error_m"]["horizontal_max"] == pytest.approx(0.05, rel=1e-14)
    assert m["dcm_error_vs_reverse_time_plan_m"]["horizontal_max"] == pytest.approx(0.1, rel=1e-14)
    assert m["final_foot_error_m"] == [0.0, 0.0]
    # both soles carry half the weight: 0.5 mg per foot, 1 mg in all
    assert m["peak_vertical_force_mg"]["per_foot"] == pytest.approx(0.5, rel=1e-12)
    assert m["peak_vertical_force_mg"]["total"] == pytest.approx(1.0, rel=1e-12)


def test_the_mpc_zmp_outside_the_polygon_counts_ticks_strictly_over_5_mm_and_skips_unlogged_ones(walk):
    setup, robot = walk
    n = len(setup.footsteps.steps)
    out = walk_metrics(setup, _result(setup, robot, False, [(0.0, 0.0)] * n))["mpc_zmp_outside_polygon_m"]
    # logged ticks 5 mm, 6 mm, 0: one over 5 mm; p99 between the two largest, 0.98 of the way
    assert out["ticks_over_5mm"] == 1 and out["max"] == 0.006
    assert out["p99"] == pytest.approx(0.005 + 0.98 * 0.001, abs=1e-15)
