"""The ``balance`` runner end to end: config in, weight moved over each sole, files out."""

import json

import numpy as np
import pinocchio as pin
import yaml

from tvdcm_ocp.experiments.cli import main
from tvdcm_ocp.robot.talos import load_talos


def test_weight_shift_puts_the_com_over_the_left_sole_and_writes_results(tmp_path):
    cfg = {"name": "ws", "kind": "balance", "scenario": "weight_shift", "duration": 2.0, "frames": False,
           "sim": {"visual_meshes": False},
           "weight_shift": {"move_time": 1.0, "hold_time": 0.4, "fraction": 1.0, "cycles": 1}}
    path = tmp_path / "ws.yaml"
    path.write_text(yaml.safe_dump(cfg))
    assert main(["run", str(path), "--results", str(tmp_path / "res"), "--quiet"]) == 0
    out = tmp_path / "res" / "ws"
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["survived"] and metrics["fallbacks"] == 0
    assert (out / "balance.png").stat().st_size > 10_000 and (out / "config.yaml").is_file()
    log = np.load(out / "log.npz")
    robot = load_talos()
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_standing)
    left = data.oMf[robot.model.getFrameId("left_sole_link")].translation
    held = (log["t"] > 1.5) & (log["t"] < 1.8)  # the hold over the left sole
    np.testing.assert_allclose(log["com"][held][:, 1], left[1], atol=0.01)
    # the left sole now carries most of the weight, measured by MuJoCo
    assert np.all(log["force_meas"][held][:, 0, 2] > 0.8 * robot.mass * 9.81)
