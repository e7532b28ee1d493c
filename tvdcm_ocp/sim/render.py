"""Offscreen frames (MUJOCO_GL=egl, or osmesa with the system package libosmesa6) and the
interactive viewer, both optional.

Neither is needed for a run: :func:`offscreen_renderer` returns None with a reason where MuJoCo
cannot render, and :func:`open_viewer` returns None where there is no display.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class CameraView:
    """A free camera looking at the pelvis: distance [m], azimuth and elevation [deg] (MuJoCo's:
    azimuth 180 looks at the robot's front, which faces +x), ``height``: the point looked at, above
    (or, negative, below) the pelvis [m]; ``follow``: move with the pelvis (walking) or stay where the
    pelvis was at the first frame (balancing: the robot's own motion shows against the floor);
    ``ahead``: the point looked at lies this far [m] in front of the pelvis, along its heading, so that
    the terrain the robot walks onto is in the frame (the robot stands left of the centre)."""

    distance: float = 3.6
    azimuth: float = 125.0
    elevation: float = -20.0  # from above: little sky, the blocks' tops in view
    height: float = -0.45
    follow: bool = True
    ahead: float = 0.8


class FrameGrabber:
    """Renders the current state from a :class:`CameraView`. ``fast``: no shadows, reflections or
    multisampling (several times faster under software OpenGL, for videos)."""

    def __init__(self, model: mujoco.MjModel, width: int = 480, height: int = 360, fast: bool = False,
                 view: CameraView = CameraView()):
        samples = model.vis.quality.offsamples
        if fast:  # no multisampling either: 2.3x less time per frame under Mesa's llvmpipe (85 vs 193 ms)
            model.vis.quality.offsamples = 0
        try:  # the context reads it once, here; the physics never does
            self.renderer = mujoco.Renderer(model, height, width)
        finally:
            model.vis.quality.offsamples = samples
        self.fast = fast
        self.view = view
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance = view.distance
        self.camera.azimuth = view.azimuth
        self.camera.elevation = view.elevation
        self._lookat = None

    def grab(self, data: mujoco.MjData, arrows=()) -> np.ndarray:
        """(height, width, 3) uint8 image; ``arrows``: (from, to) points [m] drawn as red arrows (pushes)."""
        if self._lookat is None or self.view.follow:
            w, x, y, z = data.qpos[3:7]  # the base's quaternion: its heading is the yaw of its x axis
            yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
            self._lookat = data.qpos[:3] + np.array([self.view.ahead * np.cos(yaw), self.view.ahead * np.sin(yaw),
                                                     self.view.height])
        self.camera.lookat[:] = self._lookat
        self.renderer.update_scene(data, self.camera)
        scene = self.renderer.scene
        if self.fast:
            scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        for start, end in arrows:
            if scene.ngeom >= scene.maxgeom:
                break
            geom = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.zeros(9),
                                np.array([1.0, 0.15, 0.1, 1.0], dtype=np.float32))
            mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_ARROW, 0.04, np.asarray(start, float), np.asarray(end, float))
            scene.ngeom += 1
        return self.renderer.render().copy()

    def close(self) -> None:
        self.renderer.close()


def offscreen_renderer(model: mujoco.MjModel, width: int = 480, height: int = 360,
                       fast: bool = False, view: CameraView = CameraView()) -> tuple[FrameGrabber | None, str]:
    """(grabber, note): grabber is None where no offscreen OpenGL context can be made."""
    if os.environ.get("MUJOCO_GL", "") not in ("egl", "osmesa") and not os.environ.get("DISPLAY"):
        return None, "offscreen frames skipped: set MUJOCO_GL=egl or MUJOCO_GL=osmesa (no display)"
    try:
        return (FrameGrabber(model, width, height, fast, view),
                f"frames rendered with MUJOCO_GL={os.environ.get('MUJOCO_GL', 'glfw')}")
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
