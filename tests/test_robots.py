"""Any humanoid: the named robots stand and walk, a user's robot comes in through YAML, and the
quantities derived from a description match sums taken by hand from its URDF."""

import math
import shutil
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments import robot_config as rc
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.robot import load_robot, named_robot
from tvdcm_ocp.robot.files import installed_file

ROBOTS = ("talos", "g1", "icub", "romeo")
ROMEO_URDF = "romeo_description/urdf/romeo_small.urdf"


def _walk_config(robot, n_steps=3, **over):
    """A short flat walk, the stride scaled by the leg as in configs/robots/*_walk_flat.yaml."""
    legs = {"talos": 0.705, "g1": 0.664, "icub": 0.437, "romeo": 0.61}
    scale = legs.get(robot if isinstance(robot, str) else "romeo", 0.61) / 0.705
    data = {"name": "t", "kind": "walk", "robot": robot,
            "footsteps": {"generator": {"type": "walk", "n_steps": n_steps, "stride": round(0.3 * scale, 3),
                                        "ds_duration": 0.32, "ss_duration": 1.28, "close_feet": True},
                          "final_ds_duration": 0.32, "final_hold": 0.3},
            "planner": {"dt": 0.005, "omega_mode": "time_varying", "zmp": {"ds_end": 0.0, "ss_end": 0.0}},
            "mpc": {"horizon": 100, "vrp_weight": 1.0, "input_weight": 1.0e-4, "terminal_dcm_weight": 1.0e+6},
            "sim": {"cone": "elliptic", "impratio": 10.0, "visual_meshes": False}, "settle": 0.3}
    data.update(over)
    return data


def _walk(data):
    from tvdcm_ocp.experiments.walk import parse
    from tvdcm_ocp.sim.walking import simulate_walk

    setup, _, _ = parse(Section(data, ""))
    return setup, simulate_walk(setup)


# ---------------------------------------------------------------- derived quantities, by hand

def _rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _urdf_at_zero(path):
    """World pose of every link of the URDF with all joints at 0 and the root at the origin, summing
    the joints' origin offsets by hand (numpy only), and (mass, CoM in the link) of each link."""
    root = ET.parse(path).getroot()
    num = lambda e, k: np.array([float(v) for v in (e.get(k, "0 0 0") if e is not None else "0 0 0").split()])  # noqa: E731
    child_of = {j.find("child").get("link"): j for j in root.iter("joint")}
    links = {link.get("name"): link for link in root.iter("link")}
    pose = {}

    def world(name):
        if name not in pose:
            j = child_of.get(name)
            if j is None:
                pose[name] = (np.eye(3), np.zeros(3))
            else:
                R, p = world(j.find("parent").get("link"))
                o = j.find("origin")
                pose[name] = (R @ _rpy(*num(o, "rpy")), p + R @ num(o, "xyz"))
        return pose[name]

    inertial = {}
    for name, link in links.items():
        world(name)
        i = link.find("inertial")
        if i is not None:
            inertial[name] = (float(i.find("mass").get("value")), num(i.find("origin"), "xyz"))
    return pose, inertial, child_of


def test_leg_length_and_com_height_match_hand_sums_of_the_urdf_offsets():
    """Romeo at zero joint angles: the leg is hip yaw -> knee (0.32 m) -> ankle (0.29 m) in the URDF,
    and the CoM height is the mass-weighted sum of link positions, less the sole's."""
    path = installed_file("example-robot-data", ROMEO_URDF, "urdf")
    pose, inertial, child_of = _urdf_at_zero(path)
    mass = sum(m for m, _ in inertial.values())
    com = sum(m * (pose[n][1] + pose[n][0] @ c) for n, (m, c) in inertial.items()) / mass
    sole_z = 0.5 * (pose["l_sole"][1][2] + pose["r_sole"][1][2])
    offset = lambda joint: np.array([float(v) for v in child_of_joint[joint].find("origin").get("xyz").split()])  # noqa: E731
    child_of_joint = {j.get("name"): j for j in child_of.values()}
    thigh = np.linalg.norm(offset("LHipRoll") + offset("LHipPitch") + offset("LKneePitch"))
    shank = np.linalg.norm(offset("LAnklePitch") + offset("LAnkleRoll"))

    sec = Section({"robot": {"urdf": "romeo_small.urdf", "package": "example-robot-data", "min_inertia": 1e-6,
                             "feet": {"left": "l_sole", "right": "r_sole", "heel": 0.08, "toe": 0.14, "width": 0.1}}}, "")
    robot = load_robot(rc.robot_description(sec))  # no posture: every joint at 0
    g = robot.geometry
    assert thigh + shank == pytest.approx(0.61, abs=1e-12)
    assert g.leg_length == pytest.approx(thigh + shank, abs=1e-12)
    assert robot.mass == pytest.approx(mass, rel=1e-12)
    assert g.com_height == pytest.approx(com[2] - sole_z, abs=1e-9)
    assert g.stance_width == pytest.approx(pose["l_sole"][1][1] - pose["r_sole"][1][1], abs=1e-12)
    # omega of the defaults is sqrt(g / z) of that hand-summed height
    assert rc.robot_defaults(robot).omega == pytest.approx(math.sqrt(9.81 / (com[2] - sole_z)), rel=1e-9)


@pytest.mark.parametrize("name", ROBOTS)
def test_defaults_follow_the_robot_by_dynamic_similarity(name):
    robot, talos = load_robot(named_robot(name)), load_robot(named_robot("talos"))
    d = rc.robot_defaults(robot)
    lam = robot.geometry.leg_length / talos.geometry.leg_length
    rate = math.sqrt(talos.geometry.com_height / robot.geometry.com_height)  # omega / omega_talos
    assert d.omega == pytest.approx(math.sqrt(9.81 / robot.geometry.com_height), rel=1e-12)
    assert d.com_height == robot.geometry.com_height
    assert d.swing.clearance == pytest.approx(0.06 * lam, rel=1e-12)
    # the late descent's speeds scale as speeds, its approach time as a duration
    assert d.swing.touchdown_speed / d.swing.late_descent_speed == pytest.approx(0.10 / 0.15, rel=1e-12)
    assert d.swing.sink_speed / d.swing.late_descent_speed == pytest.approx(0.02 / 0.15, rel=1e-12)
    assert d.swing.approach_time / d.swing.late_ramp == pytest.approx(0.1 / 0.05, rel=1e-12)
    assert d.step_adjustment.max_forward == pytest.approx(0.5 * lam, rel=1e-12)
    assert d.contact.touchdown_force / (robot.mass * 9.81) == pytest.approx(60.0 / (talos.mass * 9.81), rel=1e-12)
    assert d.dcm.k_xi == pytest.approx(2.0 * rate, rel=1e-12)
    assert d.wbc.kp_swing_foot == pytest.approx(400.0 * rate**2, rel=1e-12)
    # a force residual weighs as much against the acceleration tasks as for Talos: w m^2 is kept
    assert d.wbc.w_linear_momentum * robot.mass**2 == pytest.approx(1.0 * talos.mass**2, rel=1e-12)
    # a fall is the base under the same share of its standing height as Talos's 0.6 m of 1.019 m
    assert d.fall.min_base_height / robot.geometry.base_height == pytest.approx(
        0.6 / talos.geometry.base_height, rel=1e-12)
    if name == "talos":  # the reference robot gets its own tuning, bit for bit
        from tvdcm_ocp.control.walking.swing import SwingParams
        from tvdcm_ocp.control.wbc.controller import WbcConfig

        assert d.swing == SwingParams() and d.wbc == WbcConfig()


# ---------------------------------------------------------------- a user's robot, through YAML

def _renamed_romeo(tmp_path):
    """romeo_small.urdf copied with its sole links renamed (a robot example-robot-data does not know)."""
    text = installed_file("example-robot-data", ROMEO_URDF, "urdf").read_text()
    text = text.replace('"l_sole"', '"LeftFootSole"').replace('"r_sole"', '"RightFootSole"')
    path = tmp_path / "my_robot.urdf"
    path.write_text(text)
    srdf = installed_file("example-robot-data", "romeo_description/srdf/romeo_small.srdf", "srdf")
    shutil.copy(srdf, tmp_path / "my_robot.srdf")
    return path


def _user_robot(tmp_path, **over):
    robot = {"name": "my_robot", "urdf": str(_renamed_romeo(tmp_path)), "srdf": str(tmp_path / "my_robot.srdf"),
             "posture": {"LKneePitch": 0.7, "RKneePitch": 0.7, "LHipPitch": -0.35, "RHipPitch": -0.35,
                         "LAnklePitch": -0.35, "RAnklePitch": -0.35},
             "feet": {"left": "LeftFootSole", "right": "RightFootSole", "heel": 0.08, "toe": 0.14, "width": 0.1},
             "joints": [{"name": "leg", "match": ["?Hip*", "?Knee*", "?Ankle*"], "armature": 0.03, "damping": 0.3},
                        {"name": "rest", "match": ["*"], "armature": 0.005}],
             "min_inertia": 1e-6}
    robot.update(over)
    return robot


def test_a_wrong_frame_name_is_one_line_naming_the_field_and_the_closest_frames(tmp_path):
    robot = _user_robot(tmp_path)
    robot["feet"] = {**robot["feet"], "left": "LeftFootSol"}
    with pytest.raises(ConfigError) as info:
        load_robot(rc.robot_description(Section({"robot": robot}, "")))
    assert info.value.field == "robot.feet.left"
    assert "LeftFootSol'" in str(info.value) and "closest: LeftFootSole" in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("over, field", [
    ({"posture": {"LKneeBend": 0.3}}, "robot.posture.LKneeBend"),
    ({"posture": {"LKneePitch": 3.0}}, "robot.posture.LKneePitch"),  # beyond the joint's limit
    ({"torso": "torsoo"}, "robot.torso"),
    ({"srdf_state": "crouch"}, "robot.srdf_state"),
    ({"urdf": "/nonexistent/robot.urdf"}, "robot.urdf"),
    ({"feet": {"left": "LeftFootSole", "right": "RightFootSole", "heel": 0.08, "toe": 0.14}}, "robot.feet.width"),
])
def test_bad_user_robots_get_one_line_errors_naming_the_field(tmp_path, over, field):
    robot = _user_robot(tmp_path, **over)
    with pytest.raises(ConfigError) as info:
        load_robot(rc.robot_description(Section({"robot": robot}, "")))
    assert info.value.field == field, str(info.value)
    assert "\n" not in str(info.value)


def test_a_joint_in_no_group_is_named(tmp_path):
    """The user's groups cover the legs only: the first arm joint is named with the groups."""
    robot = _user_robot(tmp_path)
    del robot["joints"][1]
    with pytest.raises(ConfigError, match="TrunkYaw matches no group"):
        load_robot(rc.robot_description(Section({"robot": robot}, "")))


# ---------------------------------------------------------------- named robots stand and walk

@pytest.mark.slow
@pytest.mark.parametrize("name", ROBOTS)
def test_each_named_robot_stands_for_three_seconds(name):
    from tvdcm_ocp.experiments.balance import parse, simulate

    spec = parse(Section({"name": "t", "kind": "balance", "robot": name, "duration": 3.0,
                          "sim": {"visual_meshes": False}}, ""))
    result, extra = simulate(spec)
    assert result.outcome == "ok", result.outcome_reason
    assert result.sim_time == pytest.approx(3.0, abs=0.01)
    base = result.log["base_pos"][:, 2]  # the base holds its standing height within 2 % of the leg
    assert np.abs(base - base[0]).max() < 0.02 * extra["robot"].geometry.leg_length
    assert int(np.sum(result.log["qp_success"] == 0)) == 0
@pytest.mark.slow
def test_a_users_robot_described_in_yaml_walks_three_steps(tmp_path):
    robot = _user_robot(tmp_path)
    setup, result = _walk(_walk_config(robot))
    assert setup.robot.name == "my_robot" and setup.robot.feet[0].frame == "LeftFootSole"
    assert not result.loop.fell, result.loop.fall_reason
    assert len(result.controller.landings) == len(setup.footsteps.steps)  # 3 steps and the closing one
    assert max(d.error for d in result.controller.landings) < 0.02


@pytest.mark.slow
@pytest.mark.parametrize("name", ROBOTS)
def test_each_named_robot_walks_three_flat_steps(name):
    setup, result = _walk(_walk_config(name))
    assert not result.loop.fell, result.loop.fall_reason
    assert len(result.controller.landings) == len(setup.footsteps.steps)  # 3 steps and the closing one
    assert max(d.error for d in result.controller.landings) < 0.02
    assert int(np.sum(result.loop.log["qp_success"] == 0)) == 0
