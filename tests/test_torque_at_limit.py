"""scripts/torque_at_limit.py: the share of ticks at a torque limit and the rise of each foothold,
against counts and heights set up in the test."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from tvdcm_ocp.references.footsteps import FootPose, Footstep, FootstepPlan, Side

ROOT = Path(__file__).resolve().parents[1]


def _script():
    spec = importlib.util.spec_from_file_location("torque_at_limit", ROOT / "scripts" / "torque_at_limit.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_share_at_the_limit_counts_the_ticks_of_the_last_window_at_either_sign_of_the_limit():
    t = np.arange(301) / 100.0  # 0 .. 3 s, 2.0 exactly at index 200
    limit = np.array([10.0, 20.0, 5.0])
    tau = np.zeros((t.size, 3))
    tau[t >= 2.5, 0] = -10.0          # the last 0.5 s at the negative limit
    tau[:, 1] = 19.0                  # always under 0.99 * 20
    tau[(t >= 1.0) & (t < 2.2), 2] = 5.0  # at the limit, but mostly before the window
    share = _script().at_limit_share(t, tau, limit, window=1.0)
    in_window = np.arange(301) >= 200  # t in [2, 3]: 101 ticks
    assert share[0] == pytest.approx(np.count_nonzero(t[in_window] >= 2.5) / np.count_nonzero(in_window), abs=1e-12)
    assert share[1] == 0.0
    assert share[2] == pytest.approx(np.count_nonzero(t[in_window] < 2.2)
                                     / np.count_nonzero(in_window), abs=1e-12)


def test_each_rise_is_the_foothold_above_the_other_foot_where_it_stands_then():
    pose = lambda x, y, z: FootPose(x, y, z, 0.0)
    steps = [Footstep(Side.RIGHT, pose(0.3, -0.1, 0.05), 0.3, 1.0),   # up 0.04 from the left at 0.01
             Footstep(Side.LEFT, pose(0.6, 0.1, 0.12), 0.3, 1.0),     # up 0.07 from the right at 0.05
             Footstep(Side.RIGHT, pose(0.9, -0.1, 0.02), 0.3, 1.0)]   # down 0.10 from the left at 0.12
    plan = FootstepPlan(pose(0.0, 0.1, 0.01), pose(0.0, -0.1, 0.0), steps, final_ds_duration=0.3)
    assert _script().step_ups(plan) == pytest.approx([0.04, 0.07, -0.10], abs=1e-12)
