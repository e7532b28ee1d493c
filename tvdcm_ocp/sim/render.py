"""Offscreen frames (MUJOCO_GL=egl or osmesa) and the interactive viewer, both optional.

Neither is needed for a run: :func:`offscreen_renderer` returns None with a reason where MuJoCo
cannot render, and :func:`open_viewer` returns None where there is no display.
"""

from __future__ import annotations

import os

import mujoco
import numpy as np


class FrameGrabber:
    """Renders the current state from a camera that follows the pelvis. ``fast``: no shadows or
    reflections (3x faster under software OpenGL, for videos)."""

    def __init__(self, model: mujoco.MjModel, width: int = 480, height: int = 360, fast: bool = False):
        self.renderer = mujoco.Renderer(model, height, width)
        self.fast = fast
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance = 2.8
        self.camera.azimuth = 150.0
        self.camera.elevation = -10.0

    def grab(self, data: mujoco.MjData) -> np.ndarray:
        """(height, width, 3) uint8 image."""
        self.camera.lookat[:] = data.qpos[:3] - np.array([0.0, 0.0, 0.25])
        self.renderer.update_scene(data, self.camera)
        if self.fast:
            self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        return self.renderer.render().copy()

    def close(self) -> None:
        self.renderer.close()


def offscreen_renderer(model: mujoco.MjModel, width: int = 480, height: int = 360,
                       fast: bool = False) -> tuple[FrameGrabber | None, str]:
    """(grabber, note): grabber is None where no offscreen OpenGL context can be made."""
    if os.environ.get("MUJOCO_GL", "") not in ("egl", "osmesa") and not os.environ.get("DISPLAY"):
        return None, "offscreen frames skipped: set MUJOCO_GL=egl or MUJOCO_GL=osmesa (no display)"
    try:
        return FrameGrabber(model, width, height, fast), f"frames rendered with MUJOCO_GL={os.environ.get('MUJOCO_GL', 'glfw')}"
    except Exception as exc:  # any GL backend failure means: no frames, not no run
        return None, f"offscreen frames skipped: MuJoCo cannot render here ({str(exc).splitlines()[0][:100]})"


def open_viewer(model: mujoco.MjModel, data: mujoco.MjData):
    """A passive MuJoCo viewer handle, or (None, note) where there is no display."""
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        return None, "--view ignored: no display (DISPLAY is not set)"
    try:
        import mujoco.viewer

        return mujoco.viewer.launch_passive(model, data), "viewer open"
    except Exception as exc:
        return None, f"--view ignored: {str(exc).splitlines()[0][:100]}"
