"""The walk's progress bar: on a terminal it shows simulated time, footholds landed and an ETA;
in a log (not a terminal) and under --quiet it writes nothing."""

from __future__ import annotations

import io
from types import SimpleNamespace

from tvdcm_ocp.experiments.progress import WalkProgress


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _walk(progress: WalkProgress, landings_at: dict[float, int], end: float) -> None:
    walker = SimpleNamespace(landings=[])
    t = 0.0
    while t < end - 1e-12:
        t = round(t + 0.002, 6)  # the 2 ms control tick
        while len(walker.landings) < max([n for s, n in landings_at.items() if s <= t], default=0):
            walker.landings.append(object())
        progress(t, walker)
    progress.close()


def test_a_terminal_sees_simulated_time_footholds_and_an_eta():
    out = Terminal()
    bar = WalkProgress("fig6", 19.42, 11, stream=out, min_interval=0.0)
    assert bar.shown
    _walk(bar, {3.0: 1, 4.6: 2, 6.2: 3}, 7.0)
    text = out.getvalue()
    assert "[fig6]" in text and "/19.4 s simulated" in text and "ETA" in text
    assert "0.0/19.4 s simulated, footholds 0/11 [" in text.split("\r")[1]  # the very first draw
    assert "s simulated, footholds 3/11 [" in text and "footholds 4/11" not in text
    # the last redraw is at most MIN_STEP behind the 7.0 s simulated
    assert "7.0/19.4 s simulated" in text or "6.9/19.4 s simulated" in text


def test_a_log_and_quiet_get_nothing():
    for stream, quiet in ((io.StringIO(), False), (Terminal(), True)):
        bar = WalkProgress("fig6", 19.42, 11, quiet=quiet, stream=stream)
        assert not bar.shown
        _walk(bar, {1.0: 1}, 2.0)
        assert stream.getvalue() == ""
