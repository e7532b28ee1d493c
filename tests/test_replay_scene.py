"""The replay's scene, without a browser: each robot mesh is drawn and animated frame by frame where
the recorded states put it, at the video's frame rate; blocks, soles, traces and the DCM marker sit
where the walk had them; the viewer starts paused on the first frame."""

from __future__ import annotations

import mujoco
import numpy as np

from tvdcm_ocp.experiments.replay import build_scene, camera_position
from tvdcm_ocp.references import walk_footsteps
from tvdcm_ocp.references.terrain import Box, Terrain

XML = """<mujoco><asset><mesh name="m" vertex="0 0 0 1 0 0 0 1 0 0 0 1"/></asset><worldbody>
<body pos="0 0 1"><freejoint/><geom type="mesh" mesh="m" group="1"/><geom type="box" size=".1 .1 .1"/></body>
</worldbody></mujoco>"""


def _scene():
    model = mujoco.MjModel.from_xml_string(XML)
    half = np.sqrt(0.5)
    states = [(k / 10, np.r_[0.1 * k, 0.0, 1.0, half, 0.0, 0.0, half]) for k in range(6)]  # yaw 90 deg, sliding x
    t = np.arange(60) * 0.01
    dcm = np.stack([t, 2 * t, np.full(60, 0.8)], axis=1)
    log = {"t": t, "dcm": dcm, "ref_dcm_plan": dcm, "vrp_cmd": dcm * [1, 1, 0], "ref_vrp": dcm * [1, 1, 0]}
    terrain = Terrain((Box((0.5, 0.1), (0.4, 0.6), 0.1, name="b"),))
    return build_scene(model, states, 10, log, walk_footsteps(2, 0.3, 0.17), terrain), model, states, dcm


def test_each_robot_mesh_is_animated_where_the_states_put_it_at_the_frame_rate():
    commands, model, states, _ = _scene()
    objects = [c["path"] for c in commands if c["type"] == "set_object"]
    assert [p for p in objects if "/robot/" in p] == ["/meshcat/robot/geom0"]  # the mesh, not the collision box
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    assert anim["options"]["play"] is False
    (clip,) = [a["clip"] for a in anim["animations"] if a["path"] == "/meshcat/robot/geom0"]
    assert clip["fps"] == 10
    position = {tr["name"]: tr["keys"] for tr in clip["tracks"]}[".position"]
    assert [k["time"] for k in position] == list(range(len(states)))
    xs = np.array([k["value"] for k in position])
    # the body slides 0.1 m per frame along x, and nothing else moves: a closed form, not mj_kinematics
    np.testing.assert_allclose(np.diff(xs[:, 0]), 0.1, atol=1e-12)
    np.testing.assert_allclose(xs[:, 1:] - xs[0, 1:], 0.0, atol=1e-12)
    quat = np.array({tr["name"]: tr["keys"] for tr in clip["tracks"]}[".quaternion"][0]["value"])
    assert abs(abs(quat @ quat) - 1.0) < 1e-12


def test_blocks_soles_traces_and_markers_sit_where_the_walk_had_them():
    commands, _, states, dcm = _scene()
    transforms = {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in commands if c["type"] == "set_transform"}
    box = transforms["/meshcat/terrain/box0"]
    np.testing.assert_allclose(box[:3, 3], [0.5, 0.1, 0.05])  # centred at half its height
    assert "/meshcat/footholds/step1" in transforms and "/meshcat/traces/dcm_estimated" in {
        c["path"] for c in commands if c["type"] == "set_object"}
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    (clip,) = [a["clip"] for a in anim["animations"] if a["path"] == "/meshcat/markers/dcm"]
    marker = np.array([k["value"] for k in {tr["name"]: tr["keys"] for tr in clip["tracks"]}[".position"]])
    np.testing.assert_allclose(marker, dcm[[int(round(t * 100)) for t, _ in states]], atol=1e-12)


def test_the_camera_backs_off_with_the_course_length():
    short, long = camera_position(walk_footsteps(2, 0.3, 0.17)), camera_position(walk_footsteps(10, 0.3, 0.17))
    assert long[2] > short[2] + 2.0 and long[0] > short[0]
