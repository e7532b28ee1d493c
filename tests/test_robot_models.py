"""Robot models shared by a batch of runs: found by the description's value and its files' stamps,
built once per robot for a sweep's validation, and built again when the URDF changes."""

import os
import shutil
from dataclasses import replace

import numpy as np

import tvdcm_ocp.robot.models as models
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.experiments.sweep_axes import expand
from tvdcm_ocp.experiments.sweep_validation import validate_cases
from tvdcm_ocp.robot import load_robot, named_robot
from tvdcm_ocp.robot.files import installed_file
from tvdcm_ocp.robot.models import RobotModels

G1_URDF = "g1_description/urdf/g1_29dof_rev_1_0.urdf"


def _own_g1(tmp_path):
    path = tmp_path / "g1.urdf"
    shutil.copy(installed_file("example-robot-data", G1_URDF, "urdf"), path)
    return replace(named_robot("g1"), urdf=str(path), package=None), path


def test_equal_descriptions_share_one_model_and_a_different_one_gets_its_own(tmp_path):
    robots = RobotModels()
    g1 = named_robot("g1")
    twin = replace(g1, notes=tuple(g1.notes))  # another object, the same value
    assert twin is not g1 and twin == g1
    a, b = robots.get(g1), robots.get(twin)
    assert a is b and robots.builds == 1
    wide = robots.get(g1.with_feet(None, None, 0.08))
    assert robots.builds == 2 and wide.sole.width == 0.08 and a.sole.width == 0.06
    fresh = load_robot(g1)  # what is shared is what load_robot builds
    np.testing.assert_array_equal(a.q_standing, fresh.q_standing)
    assert a.mass == fresh.mass and a.geometry.com_height == fresh.geometry.com_height


def test_an_edited_urdf_is_read_again(tmp_path):
    robots = RobotModels()
    description, path = _own_g1(tmp_path)
    before = robots.get(description)
    assert robots.get(description) is before and robots.builds == 1
    # the pelvis 1 kg heavier, the file's time stamp moved on: the next get sees the new mass
    text = path.read_text()
    start = text.index('<link name="pelvis">')
    mass = text.index('<mass value="', start) + len('<mass value="')
    end = text.index('"', mass)
    old = float(text[mass:end])
    path.write_text(text[:mass] + repr(old + 1.0) + text[end:])
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    after = robots.get(description)
    assert robots.builds == 2 and after is not before
    assert abs((after.mass - before.mass) - 1.0) < 1e-9


def test_a_sweep_validation_builds_each_robot_once_for_all_its_cases(monkeypatch):
    builds = []
    monkeypatch.setattr(models, "load_robot", lambda d: builds.append(d.name) or load_robot(d))
    base = {"kind": "walk", "robot": "g1",
            "footsteps": {"generator": {"type": "walk", "n_steps": 2, "stride": 0.1}, "final_hold": 0.5}, "planner": {"dt": 0.005},
            "video": {"enabled": False}}
    sweep = {"grid": {"footsteps.generator.stride": [0.08, 0.1, 0.12, 0.14]}}
    cases = expand(base, Section(sweep, "sweep"))
    validate_cases("walk", cases, quiet=True)
    assert builds == ["g1"]
    two_robots = {"grid": {"robot": ["g1", "icub"], "footsteps.generator.stride": [0.08, 0.1]}}
    validate_cases("walk", expand(base, Section(two_robots, "sweep")), quiet=True)
    assert sorted(builds[1:]) == ["g1", "icub"]  # a new validation, its own models: each robot once
