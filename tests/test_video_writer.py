"""Videos are rendered and encoded off the control loop: the writer thread keeps the frames in the
order they were put, its queue is bounded (the loop waits rather than memory growing), a failure in
the thread reaches the caller and leaves no file, and a recorder on a MuJoCo model writes a valid mp4
(two panels side by side, a push marked in red) where MuJoCo can render offscreen."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from tvdcm_ocp.errors import TvdcmError
from tvdcm_ocp.experiments.video import FrameWriter

W, H = 160, 96


def _frame(k: int) -> np.ndarray:
    """Dark grey with a white bar whose left edge is at 4 k px: its position survives h264."""
    f = np.full((H, W, 3), 30, np.uint8)
    f[:, 4 * k: 4 * k + 8] = 255
    return f


def _read(path) -> tuple[dict, list[np.ndarray]]:
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    return meta, [np.frombuffer(b, np.uint8).reshape(h, w, 3) for b in reader]


def test_frames_arrive_in_the_order_they_were_put_in_a_valid_mp4(tmp_path):
    writer = FrameWriter(tmp_path / "v.mp4", W, H, fps=20, render=_frame, capacity=4)
    for k in range(36):
        writer.put(k)  # the writer renders item k into frame k in its own thread
    path = writer.close()
    assert path == tmp_path / "v.mp4" and writer.frames == 36
    meta, frames = _read(path)
    assert meta["fps"] == 20 and meta["size"] == (W, H) and len(frames) == 36
    edges = [int(np.argmax(f[H // 2, :, 0] > 128)) for f in frames]
    assert edges == [4 * k for k in range(36)]
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".tmp-")]


def test_the_queue_is_bounded_so_a_slow_writer_holds_the_loop_back(tmp_path):
    release = threading.Event()

    def slow(k):
        release.wait(10)
        return _frame(k)

    writer = FrameWriter(tmp_path / "v.mp4", W, H, fps=20, render=slow, capacity=3)
    done = []
    feeder = threading.Thread(target=lambda: [writer.put(k) or done.append(k) for k in range(10)])
    feeder.start()
    time.sleep(0.5)
    # one item in the writer's hands, three in the queue: the fifth put waits
    assert len(done) == 4 and feeder.is_alive()
    release.set()
    feeder.join(10)
    assert done == list(range(10))
    assert writer.close() is not None and writer.frames == 10


def test_a_failure_in_the_writer_thread_reaches_the_caller_and_leaves_no_file(tmp_path):
    def bad(k):
        if k == 3:
            raise ValueError("frame 3 cannot be drawn")
        return _frame(k)

    writer = FrameWriter(tmp_path / "v.mp4", W, H, fps=20, render=bad, capacity=2)
    with pytest.raises(TvdcmError, match="frame 3 cannot be drawn"):
        for k in range(50):
            writer.put(k)
            time.sleep(0.002)
        writer.close()
    assert os.listdir(tmp_path) == []


BOX = """<mujoco><worldbody><light pos="0 0 3"/><geom type="plane" size="5 5 0.1" rgba=".4 .5 .6 1"/>
<body pos="0 0 0.9"><freejoint/><geom type="box" size="0.15 0.1 0.4" rgba=".9 .9 .9 1"/></body>
</worldbody></mujoco>"""

# Run in a child process: MuJoCo picks its OpenGL backend (MUJOCO_GL) once, when it first renders.
FILM = """
import sys, mujoco
from pathlib import Path
sys.path.insert(0, sys.argv[2])
from test_video_writer import BOX
from tvdcm_ocp.experiments.video import Panel, PushMark, VideoConfig, VideoRecorder
model = mujoco.MjModel.from_xml_string(BOX)
config = VideoConfig(fps=10, width=192, height=144)
first = VideoRecorder(None, config)  # keeps the states only
data = mujoco.MjData(model)
for k in range(31):  # 3 s, one call per frame: the box slides 1 m along x
    data.qpos[0] = k / 30
    first(k * 0.1, data)
assert len(first.states) == 31 and first.close() is None
second = VideoRecorder(Path(sys.argv[1]), config, pushes=(PushMark(1.0, (0.0, 0.6, 0.0)),),
                       beside=Panel(model, first.states, "first"), caption="second")
for k in range(21):  # the second run stops at 2 s (a fall): the first one's last second follows
    data.qpos[0] = 0.0
    second(k * 0.1, data)
print("written" if second.close() else "no video: " + second.note)
"""


def test_a_recorder_films_two_runs_side_by_side_with_the_push_marked(tmp_path):
    path = tmp_path / "pair.mp4"
    notes = []
    for backend in ("egl", "osmesa"):
        env = {**os.environ, "MUJOCO_GL": backend, "PYOPENGL_PLATFORM": backend}
        out = subprocess.run([sys.executable, "-c", FILM, str(path), str(Path(__file__).parent)], env=env,
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr
        if out.stdout.strip() == "written":
            break
        notes.append(f"{backend}: {out.stdout.strip()}")
    else:
        pytest.skip("MuJoCo cannot render offscreen here (" + "; ".join(notes) + "); "
                    "apt-get install libegl1 or libosmesa6")
    meta, frames = _read(path)
    assert meta["size"] == (2 * 192, 144) and len(frames) == 31
    red = [int(np.sum((f[..., 0] > 180) & (f[..., 1] < 110) & (f[..., 2] < 110))) for f in frames]
    assert all(red[k] > 30 for k in (10, 12, 14)), red  # the arrow and the caption while the push acts
    assert all(red[k] < 5 for k in (0, 5, 9, 20, 30)), red
    # the left panel moves (the first run), the right one stays: compare the first and last frames
    left, right = (np.abs(frames[-1][:, s].astype(int) - frames[0][:, s].astype(int)).mean()
                   for s in (slice(0, 192), slice(192, 384)))
    assert left > 2 * right
