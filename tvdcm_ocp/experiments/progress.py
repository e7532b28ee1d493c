"""A walk's progress bar: simulated time, footholds landed and the time left, on a terminal only.

tqdm's estimate of the time left divides the simulated time still to go by the rate measured so far
(simulated seconds per wall second), so it already counts the video and the every-tick MPC. In a log
or a pipe (stderr not a terminal) and under ``--quiet`` the bar writes nothing at all.
"""

from __future__ import annotations

import sys
from typing import TextIO

from tqdm import tqdm

MIN_STEP = 0.05  # [s] of simulated time between redraws (a control tick is 2 ms)


class WalkProgress:
    """``progress(t, walker)`` after each control tick: t [s] simulated, ``walker.landings`` the
    footholds landed so far. ``shown``: whether the bar draws (a terminal and not quiet);
    ``min_interval`` [s] of wall time between redraws."""

    def __init__(self, label: str, duration: float, n_footholds: int, quiet: bool = False,
                 stream: TextIO | None = None, min_interval: float = 0.25):
        stream = sys.stderr if stream is None else stream
        self.shown = not quiet and stream.isatty()
        self.n_footholds = n_footholds
        self._landed = 0
        self._bar = tqdm(total=round(duration, 3), desc=f"  [{label}]", unit="s", leave=False, file=stream,
                         disable=not self.shown, mininterval=min_interval, postfix=f"footholds 0/{n_footholds}",
                         bar_format="{desc} {bar:20} {n:.1f}/{total:.1f} s simulated{postfix} "
                                    "[{elapsed} elapsed, ETA {remaining}]")

    def __call__(self, t: float, walker) -> None:
        landed = len(walker.landings)
        if landed != self._landed:
            self._landed = landed
            self._bar.set_postfix_str(f"footholds {landed}/{self.n_footholds}", refresh=False)
        elif t - self._bar.n < MIN_STEP:
            return
        self._bar.update(min(t, self._bar.total) - self._bar.n)

    def close(self) -> None:
        self._bar.close()
