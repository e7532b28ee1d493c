"""MP4 videos of a simulation, rendered and encoded off the control loop.

The loop only copies the state (``qpos``, a few hundred bytes) every 1/fps of simulated time into a
bounded queue; a writer thread owns the offscreen OpenGL context (MUJOCO_GL=egl or osmesa), its own
``MjData``, and the ffmpeg pipe of imageio-ffmpeg, and renders and encodes the frames in order. When
the queue is full the loop waits for the writer (memory stays bounded; no frame is dropped). The
file is written under a temporary name and renamed into place when complete.

A recorder may film a second run beside a first one (``beside``: the first run's model and states)
and mark pushes: an arrow at the pelvis in the push's direction and a caption while it acts.
"""

from __future__ import annotations

import os
import queue
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import mujoco
import numpy as np

from tvdcm_ocp.errors import ConfigError, TvdcmError

QUEUE_FRAMES = 32  # states waiting for the writer thread (32 x 512 x 384 x 3 bytes once rendered)
PUSH_SHOWN = 0.5  # [s] a push stays marked this long after it acts
_DONE = object()


@dataclass(frozen=True)
class VideoConfig:
    """enabled; fps [1/s]; width, height [px] (of each panel); variants: also film every variant;
    replay: write each walk's interactive 3D replay (replay.html, experiments/replay.py; no OpenGL needed)."""

    enabled: bool = True
    fps: int = 20
    width: int = 512
    height: int = 384
    variants: bool = False
    replay: bool = True

    def __post_init__(self):
        if not 1 <= self.fps <= 60:
            raise ConfigError("video.fps", f"must lie in [1, 60], got {self.fps}")
        for name in ("width", "height"):
            v = getattr(self, name)
            if not 64 <= v <= 1920 or v % 16:
                raise ConfigError(f"video.{name}", f"must be a multiple of 16 in [64, 1920], got {v}")


@dataclass(frozen=True)
class PushMark:
    """A push to mark: at ``time`` [s], the base's velocity changed by ``delta_velocity`` [m/s] (3,)."""

    time: float
    delta_velocity: tuple[float, float, float]


@dataclass(frozen=True)
class Panel:
    """A run shown in the frame: its MuJoCo model, its states [(t, qpos)] (None: the live run) and caption."""

    model: mujoco.MjModel
    states: list | None
    caption: str


class FrameWriter:
    """A thread that turns items into frames (``render(item)``, after ``start()`` ran in the thread)
    and pipes them to ffmpeg in the order they were put, behind a queue of ``capacity`` items.
    :meth:`close` waits for the last frame and returns the mp4's path (None if no frame came); an
    exception in the thread is raised again by :meth:`put` or :meth:`close`."""

    def __init__(self, path: Path, width: int, height: int, fps: int, render: Callable = lambda frame: frame,
                 start: Callable[[], None] = lambda: None, stop: Callable[[], None] = lambda: None,
                 capacity: int = QUEUE_FRAMES):
        import imageio_ffmpeg  # a core dependency; the import fails loudly, not as a missing video

        self.path, self.size, self.fps = Path(path), (width, height), fps
        self.frames = 0
        self._render, self._start, self._stop = render, start, stop
        self._queue: queue.Queue = queue.Queue(maxsize=capacity)
        self._error: BaseException | None = None
        self._finished = False
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(suffix=".mp4", dir=self.path.parent, prefix=".tmp-")
        os.close(fd)
        self._tmp = Path(tmp)
        self._ffmpeg = imageio_ffmpeg.write_frames(str(self._tmp), self.size, fps=fps, quality=6,
                                                   macro_block_size=16, ffmpeg_log_level="error")
        self._thread = threading.Thread(target=self._work, name=f"video:{self.path.name}", daemon=True)
        self._thread.start()

    def _work(self) -> None:
        try:
            self._start()
            self._ffmpeg.send(None)
            while (item := self._queue.get()) is not _DONE:
                frame = np.ascontiguousarray(self._render(item), dtype=np.uint8)
                if frame.shape != (self.size[1], self.size[0], 3):
                    raise TvdcmError(f"video frame of shape {frame.shape}, expected {(self.size[1], self.size[0], 3)}")
                self._ffmpeg.send(frame)
                self.frames += 1
        except BaseException as exc:  # kept for the caller's thread; the queue is drained so put() never blocks
            self._error = exc
            while self._queue.get() is not _DONE:
                pass
        finally:
            try:
                self._stop()
            finally:
                self._ffmpeg.close()

    def put(self, item) -> None:
        if self._error is not None:
            self._finish()
            raise TvdcmError(f"video writer failed: {self._error}") from self._error
        self._queue.put(item)

    def _finish(self) -> None:
        """Stop the thread (once) and drop the temporary file unless it holds a complete video."""
        if self._thread.is_alive() or not self._finished:
            self._finished = True
            self._queue.put(_DONE)
            self._thread.join()
        if self._error is not None or self.frames == 0:
            self._tmp.unlink(missing_ok=True)

    def close(self) -> Path | None:
        self._finish()
        if self._error is not None:
            raise TvdcmError(f"video writer failed: {self._error}") from self._error
        if self.frames == 0:
            return None
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self._tmp, 0o666 & ~umask)  # mkstemp makes it private; a video is an ordinary file
        os.replace(self._tmp, self.path)
        return self.path


class VideoRecorder:
    """``recorder(t, data)`` after every control tick samples the state every 1/fps of simulated
    time; a :class:`FrameWriter` thread renders it from ``view`` (sim.render.CameraView; None: the
    walking view) and encodes it. ``path`` None: keep the states only (``states``, for a later
    side-by-side video). ``beside``: a finished run drawn in a panel left of this one. :meth:`close`
    returns the mp4's path, or None with the reason in ``note``."""

    def __init__(self, path: Path | None, config: VideoConfig, view=None, pushes: tuple[PushMark, ...] = (),
                 beside: Panel | None = None, caption: str = "", keep: bool = False):
        self.path, self.config, self.view = path, config, view
        self.pushes, self.beside, self.caption = tuple(pushes), beside, caption
        self.keep = keep or path is None
        self.states: list[tuple[float, np.ndarray]] = []
        self.model: mujoco.MjModel | None = None
        self.next_time = 0.0
        self._last: tuple[float, np.ndarray] | None = None
        self._writer: FrameWriter | None = None
        self._grabbers: list = []
        self.note = "no frame recorded"

    @property
    def frames(self) -> int:
        return self._writer.frames if self._writer is not None else len(self.states)

    def _open(self, model: mujoco.MjModel) -> None:
        from tvdcm_ocp.sim.render import CameraView, offscreen_renderer

        self.model = model
        if self.path is None:
            return
        panels = ([self.beside] if self.beside is not None else []) + [Panel(model, None, self.caption)]
        c = self.config
        view = self.view or CameraView()
        datas = [mujoco.MjData(p.model) for p in panels]

        def start() -> None:  # in the writer thread: the OpenGL context belongs to it
            for p in panels:
                grabber, self.note = offscreen_renderer(p.model, c.width, c.height, fast=True, view=view)
                if grabber is None:
                    raise _NoFrames(self.note)
                self._grabbers.append(grabber)

        def render(item) -> np.ndarray:
            t, qpos = item
            out = []
            for p, d, g in zip(panels, datas, self._grabbers):
                states = p.states
                q = qpos if states is None else states[min(len(states) - 1, round(t * c.fps))][1]
                d.qpos[:] = q
                mujoco.mj_forward(p.model, d)
                image = g.grab(d, arrows=self._arrows(t, q))
                out.append(_caption(image, p.caption, t, self._push_caption(t)))
            return np.concatenate(out, axis=1)

        def stop() -> None:
            for g in self._grabbers:
                g.close()

        self._writer = FrameWriter(self.path, c.width * len(panels), c.height, c.fps, render, start, stop)

    def _active(self, t: float) -> list[PushMark]:
        return [p for p in self.pushes if p.time - 1e-9 <= t <= p.time + PUSH_SHOWN]

    def _arrows(self, t: float, qpos: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """(from, to) [m] of an arrow ending at the pelvis along each active push."""
        out = []
        for p in self._active(t):
            v = np.asarray(p.delta_velocity, dtype=float)
            if np.linalg.norm(v) > 0:
                tip = np.asarray(qpos[:3], dtype=float)
                out.append((tip - 0.8 * v / np.linalg.norm(v), tip - 0.12 * v / np.linalg.norm(v)))
        return out

    def _push_caption(self, t: float) -> str:
        return "; ".join(f"PUSH {np.linalg.norm(p.delta_velocity):.1f} m/s at {p.time:.2f} s" for p in self._active(t))

    def __call__(self, t: float, data: mujoco.MjData) -> None:
        if self.model is None:
            self._open(data.model)
        if t + 1e-9 < self.next_time:
            return
        self.next_time += 1.0 / self.config.fps
        state = self._last = (t, data.qpos.copy())
        if self.keep:
            self.states.append(state)
        if self._writer is not None:
            try:
                self._writer.put(state)
            except TvdcmError as exc:
                self._stop_writer(exc)

    def _stop_writer(self, exc: TvdcmError) -> None:
        writer, self._writer = self._writer, None
        self._abandon(writer, exc)

    def _abandon(self, writer: FrameWriter, exc: TvdcmError) -> None:
        """The writer failed (no GL context in its thread, ffmpeg gone): no video, not no run; the
        reason stays in ``note``. Closing again after a failure only joins the finished thread."""
        try:
            writer.close()
        except TvdcmError:
            pass
        cause = exc.__cause__
        self.note = str(cause) if isinstance(cause, _NoFrames) else f"video skipped: {exc}"

    def close(self) -> Path | None:
        if self._writer is None:
            return None
        writer, self._writer = self._writer, None
        try:
            if self.beside is not None and self._last is not None:  # this run ended first (a fall): the other goes on
                t_last, q_last = self._last
                for t, _ in self.beside.states[round(t_last * self.config.fps) + 1:]:
                    writer.put((t, q_last))
            path = writer.close()
        except TvdcmError as exc:
            self._abandon(writer, exc)
            return None
        self.note = f"{writer.frames} frames" if path else "no frame recorded"
        return path


class _NoFrames(Exception):
    """No offscreen OpenGL context in the writer thread (the message says why)."""


def _caption(image: np.ndarray, title: str, t: float, push: str) -> np.ndarray:
    """The panel's title and simulated time top left, the push (if one acts) below in red."""
    from PIL import Image, ImageDraw, ImageFont

    img = Image.fromarray(image)
    draw = ImageDraw.Draw(img)
    size = max(12, image.shape[0] // 24)
    try:
        font = ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: one fixed size
        font = ImageFont.load_default()
    draw.text((8, 6), f"{title}  t = {t:5.2f} s" if title else f"t = {t:5.2f} s", fill=(255, 255, 255), font=font,
              stroke_width=2, stroke_fill=(0, 0, 0))
    if push:
        draw.text((8, 10 + size), push, fill=(255, 60, 40), font=font, stroke_width=2, stroke_fill=(0, 0, 0))
    return np.asarray(img)
