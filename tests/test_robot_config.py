"""Bad robot, terrain, simulation and controller configs get one-line errors naming the field."""

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.balance import parse
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.references.terrain import Box, Terrain
from tvdcm_ocp.robot.mjcf import SimConfig, build_mujoco_model
from tvdcm_ocp.robot.talos import TALOS, load_talos

ROOT = Path(__file__).resolve().parents[1]


def _parse(**over):
    data = {"name": "t", "kind": "balance"}
    data.update(over)
    return parse(Section(data, ""))


@pytest.mark.parametrize("over, field", [
    ({"robot": {"armature": {"leg": -0.1}}}, "robot.armature.leg"),
    ({"robot": {"damping": {"tail": 1.0}}}, "robot.damping.tail"),
    ({"robot": {"feet": {"toe": 2.0}}}, "robot.feet.toe"),
    ({"robot": "asimo"}, "robot"),
    ({"robot": {"name": "g1", "armature": {"leg": 0.1}}}, "robot.armature.leg"),
    ({"robot": {"posture": {"knee": 0.3}}}, "robot.posture"),
    ({"robot": {"mass": 90}}, "robot.mass"),
    ({"terrain": {"friction": 0.0}}, "terrain.friction"),
    ({"terrain": {"boxes": [{"center": [1.0, 0.0], "size": [0.4, 0.4], "height": -0.1}]}}, "terrain.boxes[0].height"),
    ({"terrain": {"boxes": [{"center": [1.0], "size": [0.4, 0.4], "height": 0.1}]}}, "terrain.boxes[0].center"),
    ({"terrain": {"boxes": [{"center": [0.0, 0.0], "size": [0.4, 0.1], "height": 0.1}]}}, "terrain.boxes"),
    ({"sim": {"timestep": 0.02}}, "sim.timestep"),
    ({"sim": {"control_decimation": 5}}, "sim.control_decimation"),
    ({"sim": {"integrator": "leapfrog"}}, "sim.integrator"),
    ({"wbc": {"backend": "gurobi"}}, "wbc.backend"),
    ({"wbc": {"w_posture": -1.0}}, "wbc.w_posture"),
    ({"dcm": {"k_xi": "fast"}}, "dcm.k_xi"),
    ({"pushes": [{"time": 20.0, "delta_velocity": [0.1, 0, 0]}]}, "pushes[0].time"),
    ({"cases": [{"name": "a", "pushes": []}]}, "cases"),  # push maps are sweeps: kind: sweep
    ({"pushes": [{"time": 1.0, "delta_velocity": [0.1, 0]}]}, "pushes[0].delta_velocity"),
    ({"scenario": "dance"}, "scenario"),
    ({"duraton": 3.0}, "duraton"),
])
def test_bad_config_raises_config_error_naming_the_field(over, field):
    with pytest.raises(ConfigError) as info:
        spec = _parse(**over)
        if field == "terrain.boxes":  # only detectable once the robot is placed
            from tvdcm_ocp.experiments.balance import simulate

            simulate(spec)
    assert info.value.field == field, str(info.value)
    assert "\n" not in str(info.value)


def test_robot_description_rejects_unknown_groups_directly():
    with pytest.raises(ConfigError, match="robot.armature.wing"):
        TALOS.with_groups({"leg": 0.1, "wing": 1.0}, {})


def test_cli_exits_with_status_2_and_one_line_for_a_bad_config(tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("name: bad\nkind: balance\nwbc: {backend: cplex}\n")
    proc = subprocess.run([sys.executable, "-m", "tvdcm_ocp.experiments.cli", "run", str(cfg),
                           "--results", str(tmp_path / "res")], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "wbc.backend" in proc.stderr
    assert not (tmp_path / "res").exists()


def test_terrain_boxes_become_mujoco_geoms_where_the_planner_sees_them():
    robot = load_talos()
    terrain = Terrain((Box((1.0, 0.5), (0.4, 0.3), 0.15, yaw=0.3, name="block"),), friction=0.6)
    mj = build_mujoco_model(robot, terrain, SimConfig(visual_meshes=False))
    g = mj.geom("terrain_0_block")
    np.testing.assert_allclose(mj.geom_size[g.id], [0.2, 0.15, 0.075])
    np.testing.assert_allclose(mj.geom_pos[g.id], [1.0, 0.5, 0.075])
    data = mujoco.MjData(mj)
    mujoco.mj_forward(mj, data)
    R = data.geom_xmat[g.id].reshape(3, 3)
    np.testing.assert_allclose(R[:2, 0], [np.cos(0.3), np.sin(0.3)], atol=1e-12)
    assert mj.geom_friction[g.id][0] == 0.6 and mj.geom_friction[mj.geom("left_sole").id][0] == 0.6
    # the top face is where Terrain.height_at says it is: a ray straight down hits it at 0.15 m
    geomid = np.zeros(1, dtype=np.int32)
    dist = mujoco.mj_ray(mj, data, np.array([1.0, 0.5, 1.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geomid)
    assert abs((1.0 - dist) - terrain.height_at(1.0, 0.5)) < 1e-9 and geomid[0] == g.id
