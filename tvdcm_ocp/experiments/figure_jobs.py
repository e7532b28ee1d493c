"""Figures of a run rendered beside it: in a child process on a machine with a spare core, else here.

A walk's figures take matplotlib's import (0.2 s on a quiet core, over a second under load) and
0.2-0.5 s of drawing, all after the simulation, while the run's own process would otherwise only
write its log. :class:`FigureProcess` starts a child Python before the simulation: it imports
matplotlib while the walk runs on the other core, then draws each figure it is sent while the run
writes its log and replay, and :meth:`~FigureProcess.wait` returns when every figure is on disk.
:class:`InlineFigures` draws each figure when it is submitted (one core, or no child possible).
Both take the same :class:`FigureJob` and save it with :func:`~tvdcm_ocp.experiments.io.save_figure`
(atomic writes); a figure that fails raises :class:`FigureError` from ``wait``, as it would inline.
"""

from __future__ import annotations

import importlib
import os
import pickle
import queue
import subprocess
import sys
import threading
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

from tvdcm_ocp.errors import TvdcmError

PLOT_MODULES = ("tvdcm_ocp.experiments.walk_plots",)  # what a job may call: figure functions only


class FigureError(TvdcmError):
    """A figure could not be drawn or saved: its file and the error."""

    def __init__(self, path: str, reason: str):
        self.path, self.reason = path, reason
        super().__init__(f"figure {path}: {reason}")


@dataclass(frozen=True)
class FigureJob:
    """``module.function(*args, **kwargs)`` returns a matplotlib Figure, saved to ``path`` at ``dpi``;
    ``tight``: crop to the drawn content (an extra draw; not needed when the figure lays itself out)."""

    module: str
    function: str
    path: Path
    args: tuple = ()
    kwargs: dict = field(default_factory=dict)
    dpi: int = 80
    tight: bool = True

    def __post_init__(self):
        if self.module not in PLOT_MODULES:
            raise ValueError(f"figure module must be one of {PLOT_MODULES}, got {self.module!r}")


def render(job: FigureJob) -> dict:
    """Draw and save one job here: {"path", "wall_s", "cpu_s"}."""
    from tvdcm_ocp.experiments.io import save_figure

    wall, cpu = time.perf_counter(), time.process_time()
    fig = getattr(importlib.import_module(job.module), job.function)(*job.args, **job.kwargs)
    save_figure(fig, job.path, dpi=job.dpi, tight=job.tight)
    return {"path": str(job.path), "wall_s": time.perf_counter() - wall, "cpu_s": time.process_time() - cpu}


class InlineFigures:
    """Draws each figure in this process when it is submitted."""

    def __init__(self):
        self._done: list[dict] = []

    def submit(self, job: FigureJob) -> None:
        self._done.append(render(job))

    def wait(self) -> list[dict]:
        """The figures rendered since the last wait ({"path", "wall_s", "cpu_s"} each)."""
        done, self._done = self._done, []
        return done

    def close(self) -> None:
        pass


class FigureProcess:
    """A child process that renders jobs in the order submitted, while the caller goes on."""

    def __init__(self):
        import tvdcm_ocp

        root = str(Path(tvdcm_ocp.__file__).resolve().parents[1])  # the child imports this same tree
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, *filter(None, [os.environ.get("PYTHONPATH")])]),
               "MPLBACKEND": "Agg"}
        self._proc = subprocess.Popen([sys.executable, "-m", "tvdcm_ocp.experiments.figure_jobs"], cwd=root, env=env,
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        self._pending: list[FigureJob] = []
        # the pipe holds 64 kB and the child reads only once matplotlib is imported: a thread writes
        # the jobs, so that submit never waits for the child
        self._outbox: queue.Queue = queue.Queue()
        self._sender = threading.Thread(target=self._send, name="figure-jobs", daemon=True)
        self._sender.start()

    def _send(self) -> None:
        while (data := self._outbox.get()) is not None:
            try:
                self._proc.stdin.write(data)
                self._proc.stdin.flush()
            except (BrokenPipeError, OSError):  # the child is gone: wait() reports it
                return
        try:
            self._proc.stdin.close()
        except OSError:
            pass

    def submit(self, job: FigureJob) -> None:
        self._outbox.put(pickle.dumps(job, protocol=pickle.HIGHEST_PROTOCOL))
        self._pending.append(job)

    def wait(self) -> list[dict]:
        """Block until every submitted figure is written: their {"path", "wall_s", "cpu_s"} (the
        child's times); raises FigureError for the first that failed."""
        done, error = [], None
        pending, self._pending = self._pending, []
        for job in pending:
            try:
                ok, result = pickle.load(self._proc.stdout)
            except (EOFError, pickle.UnpicklingError):
                raise FigureError(str(job.path), f"the figure process ended (exit status {self._proc.wait()})") from None
            if ok:
                done.append(result)
            elif error is None:
                error = FigureError(str(job.path), result)
        if error is not None:
            raise error
        return done

    def close(self) -> None:
        """End the child (after the figures already submitted)."""
        self._outbox.put(None)  # the sender closes the child's stdin after the last job
        self._sender.join(timeout=30)
        try:
            self._proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()


def spare_core() -> bool:
    """Whether a core is idle beside the one this process runs on: at least two cores, and the
    machine's load (1-minute average of runnable processes, which counts a walk that just ended
    and this one) at most their number less a half: walks run back to back on 2 cores load them
    ~1.2. On a busy machine a child only adds its own start (an interpreter, numpy, matplotlib:
    0.5 s of CPU) to the queue."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return cores >= 2 and os.getloadavg()[0] <= cores - 0.5


def figure_renderer(enabled: bool = True):
    """A :class:`FigureProcess` where a spare core can draw while this one works (:func:`spare_core`),
    else :class:`InlineFigures` (``enabled`` False: no figure expected; or no child possible)."""
    if enabled and spare_core():
        try:
            return FigureProcess()
        except OSError:
            pass
    return InlineFigures()


def _serve() -> None:
    """The child: jobs from stdin, (ok, result or error) to the original stdout; anything a library
    prints goes to stderr so that it cannot corrupt the replies."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle; its exit closes stdin
    replies = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    import tvdcm_ocp.experiments.walk_plots  # noqa: F401  (matplotlib's import, while the run simulates)

    source = sys.stdin.buffer
    while True:
        try:
            job = pickle.load(source)
        except EOFError:
            return
        try:
            reply = (True, render(job))
        except Exception as exc:  # reported to the parent, which raises it
            reply = (False, f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=-3)}"[:3000])
        pickle.dump(reply, replies, protocol=pickle.HIGHEST_PROTOCOL)
        replies.flush()


if __name__ == "__main__":
    _serve()
