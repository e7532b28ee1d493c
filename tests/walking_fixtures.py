"""Small walks for the closed-loop tests: flat steps and one step up a block, VM planner backend."""

from __future__ import annotations

from tvdcm_ocp.codegen import CodegenOptions
from tvdcm_ocp.control.walking import WalkingParams
from tvdcm_ocp.planning import PlannerParams
from tvdcm_ocp.references.footsteps import FootPose, FootstepPlan, SoleGeometry
from tvdcm_ocp.references.generators import on_terrain, translated, walk_footsteps
from tvdcm_ocp.references.terrain import Box, Terrain
from tvdcm_ocp.robot.mjcf import SimConfig
from tvdcm_ocp.robot.talos import load_talos
from tvdcm_ocp.sim.walking import WalkSetup, standing_feet

SOLE = SoleGeometry(0.105, 0.105, 0.13)  # the Talos sole box (RobotConfig defaults)


def straight_steps(left: FootPose, right: FootPose, n: int, stride: float, ds=0.32, ss=1.28,
                   final_hold=0.5) -> FootstepPlan:
    """n forward steps from the feet (left, right), right foot first, then the trailing foot closes."""
    plan = walk_footsteps(n, stride, left.y - right.y, ds_duration=ds, ss_duration=ss, close_feet=True, sole=SOLE,
                          final_ds_duration=0.32, final_hold=final_hold)
    return translated(plan, 0.5 * (left.x + right.x), 0.5 * (left.y + right.y))


def walk_setup(n_steps=3, stride=0.25, block_height=None, replan="double_support") -> WalkSetup:
    robot = load_talos()
    left, right = standing_feet(robot)
    terrain = Terrain((), 0.8)
    if block_height is not None:  # one block under the first two footholds (step up, then beside)
        terrain = Terrain((Box((left.x + stride / 2 + 0.1875, 0.0), (0.375, 0.8), block_height, name="block"),), 0.8)
    fs = on_terrain(straight_steps(left, right, n_steps, stride), terrain)
    params = PlannerParams(dt=0.005, com_height=0.81, mass=robot.mass)
    walking = WalkingParams(params, replan=replan, codegen=CodegenOptions(mode="vm"))
    return WalkSetup(fs, terrain, walking, sim=SimConfig(cone="elliptic", impratio=10.0), settle=0.3)


# the smallest walk config (one step and the closing one, VM planner): the base of config-level tests
TINY_WALK = {
    "footsteps": {"generator": {"type": "walk", "n_steps": 1, "stride": 0.25, "ds_duration": 0.32,
                                "ss_duration": 1.28, "close_feet": True},
                  "final_ds_duration": 0.32, "final_hold": 0.3},
    "terrain": {"friction": 0.8},
    "planner": {"dt": 0.005, "com_height": 0.81, "backend": "vm"},
    "settle": 0.2,
}
