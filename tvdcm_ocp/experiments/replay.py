"""An interactive 3D replay of a walk: one self-contained HTML file that opens in any browser, offline.

The scene is built with meshcat's own objects and written as meshcat's static HTML export does
(the viewer's JavaScript inlined, each drawing command a base64 msgpack blob), without its server:
the robot's meshes (MuJoCo's, so exactly what was simulated) moving as the walk did, the blocks,
the planned soles, the DCM (desired, estimated) and VRP (planned, commanded) traces and two spheres
riding them, with meshcat's Animations panel (play, pause and a time slider) to scrub through it.
"""

from __future__ import annotations

import base64
import html
from pathlib import Path

import mujoco
import numpy as np

from tvdcm_ocp.references.footsteps import FootstepPlan
from tvdcm_ocp.references.terrain import Terrain

MAX_TRACE_POINTS = 2000  # per trace: a line through every control tick would only weigh the file
VISUAL_GROUPS = (1, 2)  # MuJoCo geom groups of the robot's visual meshes (robot.mjcf; collision: 0 or 3)


class _Commands:
    """A meshcat window that keeps the lowered commands instead of sending them to a server."""

    def __init__(self):
        self.commands: list[dict] = []

    def send(self, command) -> None:
        self.commands.append(command.lower())


def _pose(pos: np.ndarray, mat: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.asarray(mat, dtype=float).reshape(3, 3)
    T[:3, 3] = pos
    return T


def _robot_geoms(model: mujoco.MjModel) -> list[int]:
    return [i for i in range(model.ngeom) if model.geom_type[i] == mujoco.mjtGeom.mjGEOM_MESH
            and model.geom_group[i] in VISUAL_GROUPS]


def _color(rgba) -> int:
    r, g, b = (int(round(255 * float(c))) for c in rgba[:3])
    return (r << 16) | (g << 8) | b


def _trace(points: np.ndarray) -> np.ndarray:
    step = max(1, len(points) // MAX_TRACE_POINTS)
    return np.ascontiguousarray(points[::step].T, dtype=np.float32)


def build_scene(model: mujoco.MjModel, states: list[tuple[float, np.ndarray]], fps: int, log: dict,
                footsteps: FootstepPlan, terrain: Terrain) -> list[dict]:
    """The meshcat commands of the replay: objects, then one animation over ``states`` [(t [s], qpos)]."""
    import meshcat
    import meshcat.geometry as g
    from meshcat.animation import Animation

    window = _Commands()
    vis = meshcat.Visualizer(window=window)
    data = mujoco.MjData(model)
    geoms = _robot_geoms(model)
    for i in geoms:
        mesh = model.geom_dataid[i]
        v0, nv = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        f0, nf = model.mesh_faceadr[mesh], model.mesh_facenum[mesh]
        rgba = model.mat_rgba[model.geom_matid[i]] if model.geom_matid[i] >= 0 else model.geom_rgba[i]
        vis["robot"][f"geom{i}"].set_object(
            g.TriangularMeshGeometry(model.mesh_vert[v0:v0 + nv].astype(np.float32), model.mesh_face[f0:f0 + nf]),
            g.MeshLambertMaterial(color=_color(rgba)))
    for k, b in enumerate(terrain.boxes):
        vis["terrain"][f"box{k}"].set_object(g.Box([b.size[0], b.size[1], b.height]),
                                             g.MeshLambertMaterial(color=0x9c8c7a))
        T = np.eye(4)
        c, s = np.cos(b.yaw), np.sin(b.yaw)
        T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
        T[:3, 3] = [b.center[0], b.center[1], b.height / 2]
        vis["terrain"][f"box{k}"].set_transform(T)
    sole = footsteps.sole
    for k, step in enumerate(footsteps.steps):
        p = step.pose
        node = vis["footholds"][f"step{k}"]
        node.set_object(g.Box([sole.heel + sole.toe, sole.width, 0.004]),
                        g.MeshLambertMaterial(color=0x1f77b4 if step.side.value == "left" else 0xd62728,
                                              opacity=0.6, transparent=True))
        c, s = np.cos(p.yaw), np.sin(p.yaw)
        center = p.sole_center(sole)
        T = np.eye(4)
        T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
        T[:3, 3] = [center[0], center[1], p.z + 0.003]
        node.set_transform(T)
    traces = (("dcm_desired", "ref_dcm_plan", 0x000000), ("dcm_estimated", "dcm", 0x1f77b4),
              ("vrp_planned", "ref_vrp", 0x7f7f7f), ("vrp_commanded", "vrp_cmd", 0x2ca02c))
    for name, key, color in traces:
        if key in log and len(log[key]):
            vis["traces"][name].set_object(g.Line(g.PointsGeometry(_trace(np.asarray(log[key]))),
                                                  g.LineBasicMaterial(color=color, linewidth=2)))
    vis["markers"]["dcm"].set_object(g.Sphere(0.03), g.MeshLambertMaterial(color=0x1f77b4))
    vis["markers"]["vrp"].set_object(g.Sphere(0.03), g.MeshLambertMaterial(color=0x2ca02c))

    if states:  # the first frame's pose, shown before the animation plays
        data.qpos[:] = states[0][1]
        mujoco.mj_kinematics(model, data)
        for i in geoms:
            vis["robot"][f"geom{i}"].set_transform(_pose(data.geom_xpos[i], data.geom_xmat[i]))
    # the course centred on the viewer's origin, which its camera orbits
    ends = np.array([footsteps.initial_left.position, footsteps.final_feet()[0].position])
    middle = np.eye(4)
    middle[:2, 3] = -0.5 * (ends[0, :2] + ends[1, :2])
    vis.set_transform(middle)
    t_log = np.asarray(log.get("t", []))
    anim = Animation(default_framerate=fps)
    for k, (t, qpos) in enumerate(states):
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        with anim.at_frame(vis, k) as frame:
            for i in geoms:
                frame["robot"][f"geom{i}"].set_transform(_pose(data.geom_xpos[i], data.geom_xmat[i]))
            if t_log.size:
                j = min(int(np.searchsorted(t_log, t)), t_log.size - 1)
                for name, key in (("dcm", "dcm"), ("vrp", "vrp_cmd")):
                    T = np.eye(4)
                    T[:3, 3] = log[key][j]
                    frame["markers"][name].set_transform(T)
    vis.set_animation(anim, play=False)
    return window.commands


def camera_position(footsteps: FootstepPlan) -> list[float]:
    """Where the viewer's camera starts, in its y-up frame ([x, z, -y] of the world) around the
    course's middle: front left of the course, far enough back to see all of it."""
    ends = np.array([footsteps.initial_left.position, footsteps.final_feet()[0].position])
    length = float(np.linalg.norm(ends[1, :2] - ends[0, :2]))
    return [round(0.35 * length + 0.6, 3), round(1.2 + 0.1 * length, 3), round(0.9 * length + 1.6, 3)]


def replay_html(commands: list[dict], title: str, camera: list[float] = (1.2, 1.8, 3.6)) -> str:
    """meshcat's static HTML: its viewer inlined and the commands as base64 msgpack blobs."""
    import meshcat
    import umsgpack

    viewer_js = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text()
    blobs = ",\n".join(f'"{base64.b64encode(umsgpack.packb(c)).decode()}"' for c in commands)
    return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>body {{margin: 0;}} #meshcat-pane {{width: 100vw; height: 100vh; overflow: hidden;}}
#caption {{position: absolute; left: 10px; bottom: 10px; font: 13px sans-serif; color: #222;
background: rgba(255,255,255,0.75); padding: 4px 8px;}}</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="caption">{html.escape(title)}: Animations (top right) plays and scrubs the walk; DCM desired
(black) and estimated (blue), VRP planned (grey) and commanded (green); soles: left blue, right red</div>
<script>{viewer_js}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var blobs = [{blobs}];
for (const b of blobs) {{
  const raw = atob(b), bytes = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
  viewer.handle_command_bytearray(bytes);
}}
// meshcat's camera frame is y-up: [x, z, -y] of the world (see camera_position)
viewer.set_property(["Cameras", "default", "rotated", "<object>"], "position", {list(camera)});
document.title = "{html.escape(title)} (loaded)";
</script>
</body>
</html>
"""


def write_replay(path: Path, model: mujoco.MjModel, states: list[tuple[float, np.ndarray]], fps: int, log: dict,
                 footsteps: FootstepPlan, terrain: Terrain, title: str) -> Path:
    """Write the replay of a walk atomically; ``states`` [(t [s], qpos)] at ``fps``."""
    from tvdcm_ocp._atomic import atomic_write

    text = replay_html(build_scene(model, states, fps, log, footsteps, terrain), title, camera_position(footsteps))
    atomic_write(Path(path), lambda p: p.write_text(text, encoding="utf-8"), ".html")
    return Path(path)
