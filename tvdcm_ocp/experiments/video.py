"""MP4 videos of a simulation: offscreen MuJoCo frames piped to the ffmpeg that imageio-ffmpeg ships."""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from tvdcm_ocp.errors import ConfigError


@dataclass(frozen=True)
class VideoConfig:
    """enabled; fps [1/s]; width, height [px]; variants: also film every variant (not only the base walk)."""

    enabled: bool = True
    fps: int = 20
    width: int = 512
    height: int = 384
    variants: bool = False

    def __post_init__(self):
        if not 1 <= self.fps <= 60:
            raise ConfigError("video.fps", f"must lie in [1, 60], got {self.fps}")
        for name in ("width", "height"):
            v = getattr(self, name)
            if not 64 <= v <= 1920 or v % 16:
                raise ConfigError(f"video.{name}", f"must be a multiple of 16 in [64, 1920], got {v}")


class VideoRecorder:
    """``recorder(t, data)`` grabs a frame every 1/fps of simulated time from the simulation's own
    model (``data.model``); :meth:`close` writes the mp4 atomically (a temporary file renamed into
    place) and returns its path, or None with the reason in ``note``."""

    def __init__(self, path: Path, config: VideoConfig, view=None):
        self.path, self.config = Path(path), config
        self.view = view  # sim.render.CameraView; None: the walking view that follows the pelvis
        self.next_time = 0.0
        self.frames = 0
        self.grabber = None
        self._writer = None
        self._opened = False
        self.note = "no frame recorded"

    def _open(self, model: mujoco.MjModel) -> bool:
        from tvdcm_ocp.sim.render import offscreen_renderer

        from tvdcm_ocp.sim.render import CameraView

        self.grabber, self.note = offscreen_renderer(model, self.config.width, self.config.height, fast=True,
                                                     view=self.view or CameraView())
        if self.grabber is None:
            return False
        try:
            import imageio_ffmpeg
        except ImportError:
            self.grabber.close()
            self.grabber, self.note = None, "video skipped: pip install imageio-ffmpeg"
            return False
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(suffix=".mp4", dir=self.path.parent, prefix=".tmp-")
        os.close(fd)
        self._tmp = Path(tmp)
        c = self.config
        self._writer = imageio_ffmpeg.write_frames(str(self._tmp), (c.width, c.height), fps=c.fps, quality=6,
                                                   macro_block_size=16, ffmpeg_log_level="error")
        self._writer.send(None)
        return True

    def __call__(self, t: float, data: mujoco.MjData) -> None:
        if not self._opened:
            self._opened = True
            self._open(data.model)
        if self._writer is None or t + 1e-9 < self.next_time:
            return
        self._writer.send(np.ascontiguousarray(self.grabber.grab(data)))
        self.frames += 1
        self.next_time += 1.0 / self.config.fps

    def close(self) -> Path | None:
        if self.grabber is not None:
            self.grabber.close()
            self.grabber = None
        if self._writer is None:
            return None
        self._writer.close()
        self._writer = None
        if self.frames == 0:
            self._tmp.unlink(missing_ok=True)
            return None
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self._tmp, 0o666 & ~umask)  # mkstemp makes it private; a video is an ordinary file
        os.replace(self._tmp, self.path)
        return self.path
