"""Small walks for the closed-loop tests: flat steps and one step up a block, VM planner backend."""

from __future__ import annotations

from tvdcm_ocp.codegen import CodegenOptions
from tvdcm_ocp.control.walking import WalkingParams
from tvdcm_ocp.planning import PlannerParams
from tvdcm_ocp.references.footsteps import FootPose, Footstep, FootstepPlan, Side, SoleGeometry
from tvdcm_ocp.references.generators import on_terrain
from tvdcm_ocp.references.terrain import Box, Terrain
from tvdcm_ocp.robot.mjcf import SimConfig
from tvdcm_ocp.robot.talos import load_talos
from tvdcm_ocp.sim.walking import WalkSetup, standing_feet

SOLE = SoleGeometry(0.105, 0.105, 0.13)


def straight_steps(left: FootPose, right: FootPose, n: int, stride: float, ds=0.32, ss=1.28,
                   final_hold=0.5) -> FootstepPlan:
    """n forward steps starting with the right foot, then the trailing foot closes."""
    steps, side = [], Side.RIGHT
    for i in range(n):
        y = right.y if side is Side.RIGHT else left.y
        steps.append(Footstep(side, FootPose(left.x + (i + 1) * stride, y, 0.0, 0.0), ds, ss))
        side = side.other
    y = right.y if side is Side.RIGHT else left.y
    steps.append(Footstep(side, FootPose(left.x + n * stride, y, 0.0, 0.0), ds, ss))
    return FootstepPlan(left, right, tuple(steps), SOLE, 0.32, final_hold)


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
