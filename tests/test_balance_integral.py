"""Closed loop in MuJoCo: a constant push force on the pelvis is rejected only by the k_Xi integral.

With constant omega and a whole-body QP that delivers the commanded momentum rate, a constant
external force F adds d = F / (m omega) to the DCM rate, so the error e = xi_r - xi obeys
e'' + k_xi e' + k_Xi e = 0 with e(0) = 0, e'(0) = -d (PI law of Sec. IV-D), and
e' = -k_xi e - d for k_Xi = 0: a steady offset -d / k_xi that only the integral removes.
Gains k_xi = 3, k_Xi = 2 put the poles at -1 and -2 1/s so the run settles in 6 s (the paper's
k_Xi = 0.3 has a 6 s time constant); the integral needs F / (m omega k_Xi) = 0.033 m s, inside the
default anti-windup limit of 0.05 m s.
"""

import numpy as np
import pytest

from tvdcm_ocp.control.dcm_controller import DcmController, DcmGains
from tvdcm_ocp.control.wbc.controller import WholeBodyController
from tvdcm_ocp.experiments.balance import parse, reference_for
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.robot.mjcf import build_mujoco_model
from tvdcm_ocp.robot.talos import load_talos
from tvdcm_ocp.sim.loop import run_closed_loop
from tvdcm_ocp.sim.mujoco_sim import Simulator

FORCE = np.array([20.0, -10.0, 0.0])  # [N] on the pelvis, world frame, from t = 0
K_XI, K_INT = 3.0, 2.0


def _run(gains: DcmGains, duration: float):
    spec = parse(Section({"name": "t", "kind": "balance", "duration": duration, "frames": False,
                          "sim": {"visual_meshes": False}}, ""))
    robot = load_talos(spec.robot)
    sim = Simulator(robot, build_mujoco_model(robot, spec.terrain, spec.sim))
    q0 = robot.q_standing.copy()  # flat ground: the soles rest on z = 0
    sim.reset(q0)
    sim.data.xfrc_applied[sim.model.body("base_link").id, :3] = FORCE  # held by MuJoCo until changed
    dcm = DcmController(robot.mass, gains)
    reference = reference_for(spec, robot, q0)
    result = run_closed_loop(sim, WholeBodyController(robot, spec.wbc), dcm, reference, duration,
                             spec.control_decimation, fall=spec.fall)
    assert not result.fell and result.n_fallbacks == 0
    omega = reference(0.0).dcm.omega
    return result.log, dcm, FORCE / (robot.mass * omega), robot.mass * omega


@pytest.fixture(scope="module")
def p_only():
    return _run(DcmGains(k_xi=K_XI, k_Xi=0.0), 3.0)


@pytest.fixture(scope="module")
def pi():
    return _run(DcmGains(k_xi=K_XI, k_Xi=K_INT), 6.0)


def test_without_the_integral_a_constant_force_leaves_the_dcm_offset_minus_d_over_k_xi(p_only):
    log, _, d, _ = p_only
    e = (log["dcm_ref"] - log["dcm"])[-1, :2]
    # the QP meets the momentum task up to its force regularization: measured 3.0 % (x), 4.5 % (y)
    # more offset than -d / k_xi = (-22.1, 11.0) mm
    np.testing.assert_allclose(e, -d[:2] / K_XI, rtol=0.1)


def test_with_the_integral_the_offset_vanishes_along_the_predicted_pi_response(pi):
    log, dcm, d, m_omega = pi
    t, e = log["t"], (log["dcm_ref"] - log["dcm"])[:, :2]
    r1, r2 = -1.0, -2.0  # roots of s^2 + 3 s + 2
    model = -d[:2] * ((np.exp(r1 * t) - np.exp(r2 * t)) / (r1 - r2))[:, None]
    # after the first 10 ms (the soles settle into contact: 2.2 mm at 4 ms with no force at all),
    # the QP shortfall above (~3 % of the 16 mm peak): measured 0.57 mm (x), 0.39 mm (y)
    settled = t >= 0.01
    assert np.max(np.abs(e - model)[settled]) < 1e-3
    # steady state: the model leaves 0.16 mm at 6 s; measured 0.18 mm (x), 0.09 mm (y), against
    # the 22 mm that k_Xi = 0 leaves
    assert np.max(np.abs(e[-1])) < 5e-4
    # the integral holds the force: k_Xi int e = -F / (m omega), measured 3.3 % (x), 4.5 % (y) more
    # (the QP shortfall again)
    np.testing.assert_allclose(dcm.integral[:2], -FORCE[:2] / (m_omega * K_INT), rtol=0.1)
