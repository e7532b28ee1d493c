"""scripts/torque_budget.py: the statics of a robot on one sole, against the moment of the weight
carried by each joint (summed link by link here), and the stance its search returns."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from tvdcm_ocp.robot.model import load_robot
from tvdcm_ocp.robot.named import named_robot

ROOT = Path(__file__).resolve().parents[1]
G = np.array([0.0, 0.0, -9.81])


def _script():
    spec = importlib.util.spec_from_file_location("torque_budget", ROOT / "scripts" / "torque_budget.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def stance():
    return _script().SingleStance(load_robot(named_robot("romeo")), side=1)


def _weight_moment_about(model, data, q, joint: int) -> float:
    """Moment about the joint's axis of the weight of every link on the base side of the joint (the
    links the joint carries when the robot stands on a sole below it) [N m]."""
    pin.forwardKinematics(model, data, q)
    below = {j for j in range(joint, model.njoints) if joint in model.supports[j]}
    axis_frame = data.oMi[joint]
    kind = model.joints[joint].shortname()
    local = {"JointModelRX": [1.0, 0.0, 0.0], "JointModelRY": [0.0, 1.0, 0.0], "JointModelRZ": [0.0, 0.0, 1.0]}[kind]
    axis = axis_frame.rotation @ np.array(local)
    moment = np.zeros(3)
    for j in range(1, model.njoints):
        if j in below:
            continue
        inertia = model.inertias[j]
        c = data.oMi[j].act(inertia.lever)
        moment += np.cross(c - axis_frame.translation, inertia.mass * G)
    return float(axis @ moment)


def test_each_stance_leg_joint_torque_is_the_moment_of_the_weight_it_carries(stance):
    model, model_data = stance.model, stance.model.createData()
    rng = np.random.default_rng(3)
    x = np.append(stance.q0[7 + stance.leg] + rng.uniform(-0.1, 0.1, len(stance.leg)), [0.03, 0.12])
    q = stance.configuration(x)
    _, tau, f, pose = stance.statics(q)
    for k, dof in enumerate(stance.leg):
        joint = next(j for j in range(2, model.njoints) if model.joints[j].idx_v - 6 == dof)
        assert tau[dof] == pytest.approx(_weight_moment_about(model, model_data, q, joint), abs=1e-9), k
    # the sole carries the weight: its force, turned to the world, is m g upwards
    assert pose.rotation @ f[:3] == pytest.approx(-stance.robot.mass * G, abs=1e-9)


def test_the_least_ratio_stance_holds_the_com_at_the_height_over_the_sole_and_reports_its_own_torques(stance):
    row = stance.least_ratio(0.63, 0.1)
    assert row is not None
    x = np.array([row["posture_rad"][n] for n in row["posture_rad"]] + [0.0, 0.1])
    com, tau, _, pose = stance.statics(stance.configuration(x))
    assert com[2] == pytest.approx(0.63, abs=1e-5) and abs(com[1]) < 1e-5
    assert -stance.robot.sole.heel - 1e-6 <= com[0] <= stance.robot.sole.toe + 1e-6
    assert np.linalg.norm(pin.log3(pose.rotation)) < 1e-5
    lim = stance.robot.effort_limit[stance.leg]
    assert row["max_ratio"] == pytest.approx(np.max(np.abs(tau[stance.leg]) / lim), abs=2e-3)
    assert row["limiting_joint"] == stance.robot.joint_names[stance.leg[np.argmax(np.abs(tau[stance.leg]) / lim)]]
