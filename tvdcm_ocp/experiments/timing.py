"""Wall-clock medians for benchmark scripts and the phase split of a run (``timing.json``); never
asserted in tests."""

from __future__ import annotations

import time
from contextlib import contextmanager
from typing import Callable, Iterator

import numpy as np


def median_time(fn: Callable[[], object], repeats: int, warmup: int = 1) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls [s], after ``warmup`` untimed calls
    (the first call builds CasADi functions and solvers)."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


class PhaseClock:
    """Wall and CPU time [s] of the named phases of one run, in the order they first ran.

    ``with clock.phase("metrics"): ...`` times a block (a phase entered twice adds up);
    :meth:`add` records a phase measured elsewhere (the closed loop's own split). On a shared
    machine wall minus CPU is the time spent waiting for a core: both are reported."""

    def __init__(self):
        self.wall: dict[str, float] = {}
        self.cpu: dict[str, float] = {}
        self._start, self._cpu_start = time.perf_counter(), time.process_time()

    @contextmanager
    def phase(self, name: str) -> Iterator[None]:
        wall, cpu = time.perf_counter(), time.process_time()
        try:
            yield
        finally:
            self.add(name, time.perf_counter() - wall, time.process_time() - cpu)

    def add(self, name: str, wall: float, cpu: float | None = None) -> None:
        self.wall[name] = self.wall.get(name, 0.0) + float(wall)
        if cpu is not None:
            self.cpu[name] = self.cpu.get(name, 0.0) + float(cpu)

    def split(self, name: str, parts: dict[str, float], rest: str, parts_cpu: float | None = None) -> None:
        """Replace the phase ``name``, where it stands, by ``rest`` (what remains of it) and its
        ``parts`` (wall [s], measured inside it). ``parts_cpu``: the CPU time [s] of all the parts
        together, if known; ``rest`` then keeps the remaining CPU time."""
        whole_cpu = self.cpu.pop(name, None)
        wall = {}
        for key, value in self.wall.items():
            if key == name:
                wall[rest] = value - sum(parts.values())
                wall.update(parts)
            else:
                wall[key] = value
        self.wall = wall
        if whole_cpu is not None and parts_cpu is not None:
            self.cpu[rest] = whole_cpu - parts_cpu

    def report(self, simulated: float | None = None) -> dict:
        """{"wall_s": per phase, "cpu_s": per phase, "total_wall_s", "total_cpu_s", "unaccounted_s",
        "share": per phase of the total wall time, and, given the simulated time [s], "real_time_factor"}."""
        total, cpu = time.perf_counter() - self._start, time.process_time() - self._cpu_start
        out = {"wall_s": dict(self.wall), "cpu_s": dict(self.cpu), "total_wall_s": total, "total_cpu_s": cpu,
               "unaccounted_s": total - sum(self.wall.values()),
               "share": {k: v / total for k, v in self.wall.items()} if total > 0 else {}}
        if simulated is not None:
            out["simulated_s"] = float(simulated)
            out["real_time_factor"] = float(simulated) / total if total > 0 else float("nan")
        return out
