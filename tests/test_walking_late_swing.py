"""A late swing extends the single support: past the planned touch-down the DCM reference follows
eq. 10 with the VRP, omega and omega_dot held where the plan leaves them, instead of freezing."""

import math
from dataclasses import replace

import numpy as np
import pytest

from tests.walking_fixtures import walk_setup
from tvdcm_ocp.control.dcm_controller import DcmReference
from tvdcm_ocp.control.reference import Measurement
from tvdcm_ocp.control.walking import WalkingController
from tvdcm_ocp.control.walking.late_swing import extended_single_support


def _eq10_rk4(xi, r, rate, duration, n=20000):
    """xi_dot = rate (xi - r), integrated by classical RK4 in n steps: the truth of the closed form."""
    h = duration / n
    f = lambda x: rate * (x - r)  # noqa: E731
    for _ in range(n):
        k1 = f(xi)
        k2 = f(xi + 0.5 * h * k1)
        k3 = f(xi + 0.5 * h * k2)
        k4 = f(xi + h * k3)
        xi = xi + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return xi


def _plan_end(omega=3.6, omega_dot=-0.7):
    """The reference at a planned touch-down heading 30 degrees left, DCM 9 cm ahead of the VRP and
    moving by eq. 10 with omega_dot != 0; z at rest."""
    r = np.array([1.20, 0.35, 0.90])
    xi = r + np.array([0.09 * math.cos(0.52), 0.09 * math.sin(0.52), 0.0])
    rate = omega - omega_dot / omega
    return DcmReference(xi, rate * (xi - r), omega, omega_dot), r, rate


def test_the_late_reference_is_eq10_with_the_end_of_swing_vrp_held():
    ref, r, rate = _plan_end()
    for overrun in (0.004, 0.126, 0.5):
        late = extended_single_support(ref, overrun)
        truth = _eq10_rk4(ref.dcm[:2], r[:2], rate, overrun)
        np.testing.assert_allclose(late.dcm[:2], truth, rtol=0, atol=1e-9)
        np.testing.assert_allclose(late.dcm_rate[:2], rate * (truth - r[:2]), rtol=0, atol=1e-9)  # eq. 10
        # the PI law's feed-forward VRP, xi - xi_dot / rate, stays on the end-of-swing VRP
        np.testing.assert_allclose(late.dcm[:2] - late.dcm_rate[:2] / rate, r[:2], rtol=0, atol=1e-12)
        assert late.dcm[2] == ref.dcm[2] and late.dcm_rate[2] == 0.0  # the height holds
        assert (late.omega, late.omega_rate) == (ref.omega, ref.omega_rate)


def test_the_late_reference_starts_continuously_and_is_the_plan_itself_on_time():
    ref, _, rate = _plan_end(omega=3.3, omega_dot=0.4)
    assert extended_single_support(ref, 0.0) is ref
    tiny = extended_single_support(ref, 1e-7)
    np.testing.assert_allclose(tiny.dcm, ref.dcm + 1e-7 * np.r_[ref.dcm_rate[:2], 0.0], atol=1e-13)
    np.testing.assert_allclose(tiny.dcm_rate[:2], ref.dcm_rate[:2] * math.exp(rate * 1e-7), atol=1e-13)


SETUP = walk_setup(n_steps=2)
FS = SETUP.footsteps
DS, SS = FS.steps[0].ds_duration, FS.steps[0].ss_duration


def _measurement(right_sole, right_force, com):
    feet = np.array([FS.initial_left.position, right_sole])
    forces = np.array([[0.0, 0.0, 600.0], [0.0, 0.0, right_force]])
    return Measurement(np.asarray(com, float), np.zeros(3), feet, np.zeros(2), forces, np.full(3, np.nan))


def test_a_walking_controller_continues_the_plan_through_a_late_swing_and_replans_at_the_late_contact():
    walker = WalkingController(FS, SETUP.walking, control_period=0.002)
    com = 0.5 * (FS.initial_left.position + FS.initial_right.position) + [0.0, 0.0, 0.81]
    walker(0.0, _measurement(FS.initial_right.position, 400.0, com))
    airborne = FS.steps[0].pose.position + [0.0, 0.0, 0.02]  # 2 cm above its target: no contact
    walker(DS + 0.01, _measurement(airborne, 0.0, com))  # lift-off
    plan, k = walker.plan, int(round((DS + SS) / walker.plan.dt))  # the planned touch-down, a sample
    assert plan.t[k] == pytest.approx(DS + SS, abs=1e-12)
    rate = plan.omega[k] - plan.omega_dot[k] / plan.omega[k]
    r = plan.vrp[k]  # the plan's own VRP there (eq. 10 holds on the plan's samples)
    for overrun in (0.0, 0.05, 0.126):
        target = walker(DS + SS + overrun, _measurement(airborne, 0.0, com))
        assert walker.gait.overrun(DS + SS + overrun) == pytest.approx(overrun, abs=1e-12)
        truth = r[:2] + math.exp(rate * overrun) * (plan.dcm[k, :2] - r[:2])
        np.testing.assert_allclose(target.dcm.dcm[:2], truth, rtol=0, atol=1e-9)
        np.testing.assert_allclose(target.info["dcm_plan"][:2], truth, rtol=0, atol=1e-9)  # what metrics compare
        np.testing.assert_allclose(target.dcm.dcm[2], plan.dcm[k, 2], atol=1e-12)
        assert target.info["plan_time"] == pytest.approx(DS + SS, abs=1e-12)  # the plan clock holds
    # the foot lands 0.126 s late: the touch-down replan starts at the contact, from the measured DCM
    late = DS + SS + 0.13
    walker(late, _measurement(FS.steps[0].pose.position, 300.0, com))
    assert walker.landings[-1].timing == "late" and walker.plan_start == pytest.approx(late)
    assert walker.gait.overrun(late + 0.01) == 0.0
    np.testing.assert_allclose(walker.plan.dcm[0], com, atol=1e-12)  # at rest: xi = the measured CoM


@pytest.mark.slow
def test_talos_stepping_down_off_a_platform_lands_late_softly_and_without_the_dcm_error_jumping():
    """MuJoCo: a 0.10 m step down off a platform lands late (the sole lags its command by ~1 cm
    there). Holding the reference at the swing's end (before the extension) let the DCM error reach
    8.2 cm here; extending the single support keeps it under 1 cm. The default late descent
    (approach, control/walking/late_descent.py) meets the ground at about its touch-down speed:
    the peak vertical force stays under 2 m g, below the former constant 0.15 m/s descent's
    (both walked here)."""
    from tests.walking_fixtures import straight_steps
    from tvdcm_ocp.references.generators import on_terrain
    from tvdcm_ocp.references.terrain import Box, Terrain
    from tvdcm_ocp.robot.talos import load_talos
    from tvdcm_ocp.sim.walk_metrics import walk_metrics
    from tvdcm_ocp.sim.walking import WalkSetup, simulate_walk, standing_feet

    robot = load_talos()
    left, right = standing_feet(robot)
    terrain = Terrain((Box((left.x - 0.2, 0.0), (0.64, 0.8), 0.10, name="platform"),), 0.8)
    fs = on_terrain(straight_steps(left, right, 2, 0.30), terrain)
    assert fs.initial_left.z == 0.10 and fs.steps[0].pose.z == 0.0
    peaks = {}
    for law in ("approach", "constant"):
        walking = replace(SETUP.walking, swing=replace(SETUP.walking.swing, late_descent=law))
        setup = WalkSetup(fs, terrain, walking, sim=SETUP.sim, settle=0.3)
        result = simulate_walk(setup)
        m = walk_metrics(setup, result)
        assert m["completed"] and not result.loop.fell and m["qp_failures"] == 0
        assert m["landings"][0]["timing"] == "late" and m["touchdown_timing"]["forced"] == 0
        peaks[law] = m["peak_vertical_force_mg"]["total"]
        if law == "approach":
            assert m["dcm_error_m"]["horizontal_max"] < 0.01  # held at the swing's end: 0.082
            assert m["dcm_error_vs_tracked_reference_m"]["horizontal_max"] < 0.01
            log, foot = result.loop.log, 0 if fs.steps[0].side.value == "left" else 1
            t, z, fz = log["t"], log["foot_pos"][:, foot, 2], log["force_meas"][:, foot, 2]
            mid = np.flatnonzero(log["ref_phase"] == 1)[0] + int(0.5 * fs.steps[0].ss_duration / (t[1] - t[0]))
            first = mid + np.flatnonzero(fz[mid:] > 1.0)[0]  # step 0's first contact after mid-swing
            speed = (z[first - 5] - z[first - 1]) / (t[first - 1] - t[first - 5])
            assert speed < 1.3 * walking.swing.touchdown_speed  # met at about the touch-down speed
    assert peaks["approach"] < 2.0 and peaks["approach"] < peaks["constant"]
