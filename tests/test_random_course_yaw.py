"""Random cinder-block courses honour their block-yaw range: each block holds the sole at the yaw
drawn for it, so no draw is redrawn for being steep."""

import math

import numpy as np
import pytest

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.references.footsteps import SoleGeometry
from tvdcm_ocp.references.generators import check_on_terrain
from tvdcm_ocp.references.random_course import CourseParams, block_size, random_course

SOLE = SoleGeometry(0.09, 0.12, 0.13)  # toe != heel: the block centres on the sole, not the ankle


@pytest.mark.parametrize("yaw", [0.0, 0.1, -0.26, 0.5, math.pi / 4])
def test_a_block_holds_the_sole_turned_by_its_yaw_with_the_margin_to_spare_on_every_side(yaw):
    margin = 0.017
    length, width = block_size(SOLE, yaw, margin)
    half_l, half_w = 0.5 * (SOLE.heel + SOLE.toe), 0.5 * SOLE.width
    corners = np.array([(a * half_l, b * half_w) for a in (-1, 1) for b in (-1, 1)])
    c, s = math.cos(-yaw), math.sin(-yaw)  # the sole in the block's frame
    in_block = corners @ np.array([[c, s], [-s, c]])
    # the farthest corner sits exactly the margin inside each side
    assert np.abs(in_block[:, 0]).max() == pytest.approx(0.5 * length - margin, abs=1e-12)
    assert np.abs(in_block[:, 1]).max() == pytest.approx(0.5 * width - margin, abs=1e-12)
    if yaw == 0.0:
        assert (length, width) == pytest.approx((SOLE.heel + SOLE.toe + 2 * margin, SOLE.width + 2 * margin), abs=1e-15)


def test_block_yaws_fill_the_requested_range_as_a_uniform_draw_does():
    params = CourseParams(n_steps=6, block_yaw=math.radians(15.0), step_width=0.17)
    yaws, ground, steps, refused = [], 0, 0, 0
    for seed in range(150):
        try:
            plan, terrain = random_course(seed, params, SOLE)
        except ConfigError:  # a foothold with neither a block nor free ground under it: named, never silent
            refused += 1
            continue
        check_on_terrain(plan, terrain, tolerance=1e-12)
        on_blocks = [s for s in plan.steps if s.pose.z > 0]
        yaws += [abs(math.remainder(b.yaw - s.pose.yaw, 2 * math.pi)) for b, s in zip(terrain.boxes, on_blocks)]
        ground += len(plan.steps) - len(on_blocks)
        steps += len(plan.steps)
    assert refused <= 3
    yaws = np.degrees(yaws)
    # |U(-15, 15)|: max near 15, 22 % beyond 11.7 degrees (the old blocks' limit), mean 7.5
    assert 14.5 < yaws.max() <= 15.0
    assert 0.17 < np.mean(yaws > 11.7) < 0.28  # the sole-sized blocks: 0.6 %
    assert np.mean(yaws) == pytest.approx(7.5, abs=0.6)
    assert ground / steps == pytest.approx(params.ground_share, abs=0.05)  # steep draws no longer fall back to the ground
