"""YAML -> a random cinder-block course (``footsteps.generator.type: random_blocks`` in a walk).

Keys: seed, n_steps, stride [min, max] [m], heights [min, max] [m] (default: the reference robot's
scaled by the leg length), block_yaw_deg, turn_deg, ground_share, margin [m], step_width [m]
(default: the robot's stance), ds_duration, ss_duration [s];
``final_hold`` beside the generator. The
course starts at the robot's feet and brings its own blocks; ``terrain:`` may set the friction
only.
"""

from __future__ import annotations

import math

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.experiments.planning_config import sole_from_config
from tvdcm_ocp.references.footsteps import FootPose, FootstepPlan
from tvdcm_ocp.references.random_course import CourseParams, random_course
from tvdcm_ocp.references.terrain import Terrain

TYPE = "random_blocks"


def is_random_course(footsteps: dict) -> bool:
    gen = footsteps.get("generator") if isinstance(footsteps, dict) else None
    return isinstance(gen, dict) and gen.get("type") == TYPE


def course_from_config(fs: Section, terrain: Terrain, left: FootPose, right: FootPose,
                       leg_scale: float = 1.0) -> tuple[FootstepPlan, Terrain]:
    """The footsteps and the terrain of a random course from the robot's standing feet (left,
    right: the default step width is their distance); ``terrain`` must have no boxes of its own.
    ``leg_scale``: the robot's leg length over the reference robot's, by which the default strides
    and block heights (the reference robot's) are scaled."""
    if terrain.boxes:
        raise ConfigError("terrain.boxes", f"a {TYPE} course brings its own blocks; remove the boxes")
    gen = fs.section("generator", required=True)
    gen.string("type")
    d = CourseParams()
    params = CourseParams(
        n_steps=gen.integer("n_steps", d.n_steps, minimum=1),
        stride=gen.vector("stride", 2, [leg_scale * v for v in d.stride]),
        height=gen.vector("heights", 2, [leg_scale * v for v in d.height]),
        block_yaw=math.radians(gen.number("block_yaw_deg", math.degrees(d.block_yaw))),
        turn=math.radians(gen.number("turn_deg", math.degrees(d.turn))),
        ground_share=gen.number("ground_share", d.ground_share), margin=gen.number("margin", d.margin),
        step_width=gen.number("step_width", round(left.y - right.y, 6), positive=True),
        ds=gen.number("ds_duration", d.ds, positive=True), ss=gen.number("ss_duration", d.ss, positive=True))
    seed = gen.integer("seed", minimum=0)
    gen.done()
    hold = fs.number("final_hold", 0.5, nonnegative=True, maximum=10.0)
    sole = sole_from_config(fs.section("sole"))
    fs.done()
    return random_course(seed, params, sole, left, right, terrain.friction, hold)
