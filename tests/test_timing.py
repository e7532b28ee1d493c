"""The phase split of a run (timing.json): bookkeeping only, no wall time is asserted."""

from __future__ import annotations

import numpy as np
import pytest

from tvdcm_ocp.experiments.timing import PhaseClock
from tvdcm_ocp.sim.loop import LoopResult
from tvdcm_ocp.sim.walk_metrics import TICK_PARTS, loop_time_split


def test_a_split_phase_becomes_its_rest_and_parts_in_order_and_keeps_its_total():
    clock = PhaseClock()
    clock.add("robot", 0.5, 0.4)
    clock.add("simulate", 10.0, 7.0)
    clock.add("metrics", 0.25, 0.25)
    clock.add("metrics", 0.5)  # a phase entered twice adds up
    clock.split("simulate", {"control": 6.0, "physics": 2.5}, rest="setup", parts_cpu=6.5)
    assert list(clock.wall) == ["robot", "setup", "control", "physics", "metrics"]
    assert clock.wall["setup"] == pytest.approx(1.5, abs=1e-15)
    assert sum(clock.wall.values()) == pytest.approx(0.5 + 10.0 + 0.75, abs=1e-14)
    assert clock.cpu == pytest.approx({"robot": 0.4, "metrics": 0.25, "setup": 0.5}, abs=1e-15)
    report = clock.report(simulated=20.0)
    assert report["unaccounted_s"] == pytest.approx(report["total_wall_s"] - 11.25, abs=1e-12)
    assert report["real_time_factor"] == pytest.approx(20.0 / report["total_wall_s"], rel=1e-15)


def test_a_timed_block_counts_even_when_it_raises():
    clock = PhaseClock()
    with pytest.raises(ValueError):
        with clock.phase("figures"):
            raise ValueError("no figure")
    assert clock.wall["figures"] >= 0.0 and "figures" in clock.cpu


def test_the_loop_split_adds_up_to_the_loops_wall_time():
    k = 5
    rng = np.random.default_rng(3)
    parts = {key: rng.uniform(1e-5, 1e-4, k) for _, key in TICK_PARTS}
    log = {"t": np.arange(k) * 0.002, **parts, "time_tick": sum(parts.values()) + 2e-5}
    loop = LoopResult(log, False, None, None, wall_time=0.01, physics_time=0.002, sim_time=0.01, n_fallbacks=0)
    split = loop_time_split(loop, frames=0.001)
    assert split["control_other"] == pytest.approx(k * 2e-5, abs=1e-15)
    assert split["control_pinocchio"] == pytest.approx(parts["time_terms"].sum(), abs=1e-18)
    assert split["physics"] == 0.002 and split["frames"] == 0.001
    assert sum(split.values()) == pytest.approx(0.01, abs=1e-15)
