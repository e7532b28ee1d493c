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


def test_single_support_lifts_the_unloaded_foot_without_the_stance_foot_slipping():
    from tvdcm_ocp.experiments.balance import parse, simulate
    from tvdcm_ocp.experiments.schema import Section

    spec = parse(Section({"name": "lift", "kind": "balance", "scenario": "weight_shift", "duration": 4.6,
                          "frames": False, "sim": {"visual_meshes": False},
                          "weight_shift": {"move_time": 1.5, "hold_time": 1.6, "cycles": 1,
                                           "lift_height": 0.05}}, ""))
    result, _ = simulate(spec)
    L = result.log
    assert not result.fell and result.n_fallbacks == 0
    lifted = (L["t"] > 3.75) & (L["t"] < 4.05)  # lift-off 3.35 s, apex 3.9 s, touch-down 4.45 s
    assert np.all(L["foot_pos"][lifted][:, 1, 2] > 0.02)  # right sole in the air
    assert L["foot_pos"][:, 1, 2].max() > 0.04
    np.testing.assert_array_equal(L["force_meas"][lifted][:, 1], 0.0)  # MuJoCo: no right contact
    assert np.ptp(L["foot_pos"][:, 0, :2], axis=0).max() < 1e-3  # left sole does not slip
