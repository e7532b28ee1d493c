"""The interactive replay is one self-contained HTML file: headless Chromium opens it offline and its
screenshot shows the robot, where the recorded states put it (the robot's light-grey pixels move with
it). Chromium is Debian's ``chromium``: installed here with apt-get where it is missing and possible,
the test skipped with the reason otherwise."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.slow

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync")


@pytest.fixture(scope="module")
def chromium() -> str:
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found:
        return found
    if shutil.which("apt-get") is None or os.geteuid() != 0:
        pytest.skip("chromium is missing and cannot be installed here (needs apt-get as root): apt-get install chromium")
    out = subprocess.run(["apt-get", "install", "-y", "-q", "chromium"], capture_output=True, text=True, timeout=900)
    found = shutil.which("chromium")
    if not found:
        pytest.skip(f"apt-get install chromium failed: {(out.stderr or out.stdout).strip().splitlines()[-1:]}")
    return found


def _replay(path: Path, shift: float) -> Path:
    from tvdcm_ocp.experiments import config_file, walk
    from tvdcm_ocp.experiments.replay import write_replay
    from tvdcm_ocp.robot.mjcf import build_mujoco_model
    from tvdcm_ocp.robot.state_map import pinocchio_to_mujoco
    from tvdcm_ocp.robot.talos import load_talos

    root = Path(__file__).resolve().parents[1]
    setup = walk.parse(config_file.load_yaml(root / "configs" / "fig6_cinder_blocks.yaml"))[0]
    robot = load_talos(setup.robot)
    model = build_mujoco_model(robot, setup.terrain, setup.sim)
    states = []
    for k in range(10):  # the robot standing, `shift` m along x from its start
        q = robot.q_standing.copy()
        q[0] += shift
        states.append((k / 10, pinocchio_to_mujoco(q, np.zeros(robot.model.nv))[0]))
    t = np.arange(200) * 0.05
    line = np.stack([t * 0.3, 0.05 * np.sin(t), np.full(t.size, 0.8)], axis=1)
    log = {"t": t, "dcm": line, "ref_dcm_plan": line, "vrp_cmd": line * [1, 1, 0], "ref_vrp": line * [1, 1, 0]}
    return write_replay(path, model, states, 10, log, setup.footsteps, setup.terrain, "replay test")


def _screenshot(chromium: str, html: Path, tmp_path: Path) -> np.ndarray:
    import matplotlib.image as mpimg

    shot, profile = tmp_path / f"{html.stem}.png", tmp_path / f"profile-{html.stem}"
    profile.mkdir()
    out = subprocess.run([chromium, *FLAGS, f"--user-data-dir={profile}", "--window-size=900,650",
                          "--virtual-time-budget=20000", f"--screenshot={shot}", html.as_uri()],
                         capture_output=True, text=True, timeout=300)
    assert shot.is_file(), out.stderr[-2000:]
    return (mpimg.imread(shot)[..., :3] * 255).astype(int)


def _robot_pixels(image: np.ndarray) -> np.ndarray:
    """(row, column) of light-grey pixels: the robot (sky and floor are blue, blocks brown, soles coloured)."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    grey = (r > 150) & (np.abs(r - g) < 14) & (np.abs(g - b) < 14)
    grey[-60:] = False  # the caption box at the bottom
    return np.argwhere(grey)


def test_the_replay_is_self_contained_and_shows_the_robot_where_its_states_put_it(chromium, tmp_path):
    start, ahead = _replay(tmp_path / "start.html", 0.0), _replay(tmp_path / "ahead.html", 2.0)
    text = start.read_text()
    assert not re.search(r"""(src|href)\s*=\s*["']?https?:""", text)  # nothing fetched from the network
    assert "MeshCat.Viewer" in text and start.stat().st_size > 1e6  # viewer and meshes inlined
    a, b = _screenshot(chromium, start, tmp_path), _screenshot(chromium, ahead, tmp_path)
    pa, pb = _robot_pixels(a), _robot_pixels(b)
    assert len(pa) > 2000 and len(pb) > 1000, (len(pa), len(pb))
    # 2 m further along x, which the camera sees from the robot's right side: further right on screen
    assert pb[:, 1].mean() > pa[:, 1].mean() + 80


def test_the_replay_has_a_time_slider_and_play_controls(chromium, tmp_path):
    html = _replay(tmp_path / "controls.html", 0.0)
    profile = tmp_path / "profile"
    profile.mkdir()
    out = subprocess.run([chromium, *FLAGS, f"--user-data-dir={profile}", "--virtual-time-budget=20000", "--dump-dom",
                          html.as_uri()], capture_output=True, text=True, timeout=300)
    controls = set(re.findall(r'property-name">([^<]+)<', out.stdout))
    assert {"play", "pause", "time", "timeScale"} <= controls, controls  # meshcat's Animations panel
    assert "replay test (loaded)" in out.stdout  # every scene command went through
