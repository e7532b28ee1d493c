"""Running sweep cases: in this process (``--serial``) or on Dask (a LocalCluster or a scheduler).

A case runs in a private temporary folder on whichever machine executes it; its files come back
to the calling process as bytes, which writes them with one rename into ``cases/<case-id>/``.
The calling process is the only writer, so a worker needs no shared filesystem, and a case that
dies half-way (exception, killed worker, Ctrl-C) leaves nothing behind. A case that raised or
whose worker died is retried ``retries`` times; a :class:`~tvdcm_ocp.errors.TvdcmError` (bad
config, solver failure) is deterministic and is not retried. Both engines share
:func:`execute_case` and :class:`SweepRun`, so ``--serial`` debugs the code path Dask runs.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import sys
import tempfile
import time
import traceback
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

from tvdcm_ocp.errors import TvdcmError
from tvdcm_ocp.experiments.scheduler import (CONNECT_TIMEOUT_S, SchedulerUnreachable, max_workers,
                                             probe_scheduler)

MAX_FILE_BYTES = 50_000_000  # a case file larger than this (a raw log) is left out, with a note
# what a case may write beside metrics.json (sweep.case_outputs): a sweep is read from its table,
# and a walk's figures and log cost more than its metrics (0.3-2 s and 8 MB a case)
CASE_OUTPUTS = ("figures", "log")
@dataclass(frozen=True)
class EngineConfig:
    """How to run the cases. workers: processes of the LocalCluster (None: one per core)."""

    serial: bool = False
    workers: int | None = None
    scheduler: str | None = None  # address of a running scheduler, e.g. tcp://host:8786
    retries: int = 1

    def __post_init__(self):
        if self.workers is not None and self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {self.workers}")
        if self.scheduler is None and self.workers is not None and self.workers > max_workers():
            raise ValueError(f"workers must be <= {max_workers()} without a scheduler, got {self.workers}")
        if self.retries < 0:
            raise ValueError(f"retries must be >= 0, got {self.retries}")


@dataclass(frozen=True)
class CaseTask:
    """What a worker needs to run one case: plain data, cheap to pickle."""

    case_id: str
    kind: str  # experiment kind of the base config
    config: dict  # the case's full config
    outputs: tuple[str, ...] = ()  # what the case writes beside its metrics (CASE_OUTPUTS): none by default


@dataclass(frozen=True)
class CaseOutcome:
    """What comes back from a worker: the case's files, or its error."""

    case_id: str
    ok: bool
    files: dict[str, bytes] = field(default_factory=dict)  # relative path -> content
    returned: dict = field(default_factory=dict)  # the runner's return value (scalars)
    error: str = ""  # one line: exception type and message
    detail: str = ""  # traceback, for the failure record
    retryable: bool = False  # not a deliberate TvdcmError: worth running again
    wall_s: float = 0.0
    worker: str = ""


def execute_case(task: CaseTask) -> CaseOutcome:
    """Run one case in a temporary folder and return its files. Never raises for a case error."""
    from tvdcm_ocp.experiments.registry import RunOptions, read_header, runner
    from tvdcm_ocp.experiments.schema import Section

    start = time.perf_counter()
    worker = f"{os.uname().nodename}:{os.getpid()}"
    with tempfile.TemporaryDirectory(prefix=f"tvdcm-case-{task.case_id}-") as tmp:
        try:
            config = Section(task.config, "")
            read_header(config)  # as the CLI does before a runner sees the config
            with _output_to(Path(tmp) / "output.log"):
                # no video or replay; figures and log.npz only where sweep.case_outputs asks
                options = RunOptions(quiet=True, video=False, figures="figures" in task.outputs,
                                     log="log" in task.outputs)
                returned = runner(task.kind)(config, Path(tmp), options) or {}
        except Exception as exc:  # one case must never end the sweep
            return CaseOutcome(task.case_id, False, error=f"{type(exc).__name__}: {exc}"[:500],
                               detail=traceback.format_exc()[-4000:], retryable=not isinstance(exc, TvdcmError),
                               wall_s=time.perf_counter() - start, worker=worker)
        log = Path(tmp) / "output.log"
        if log.is_file() and log.stat().st_size == 0:
            log.unlink()
        files, skipped = {}, []
        for path in sorted(Path(tmp).rglob("*")):
            if path.is_file():
                rel = str(path.relative_to(tmp))
                if path.stat().st_size > MAX_FILE_BYTES:
                    skipped.append(rel)
                else:
                    files[rel] = path.read_bytes()
    scalars = {k: v for k, v in returned.items() if isinstance(v, (bool, int, float, str)) or v is None}
    if skipped:
        scalars["files_left_out"] = ", ".join(skipped)
    return CaseOutcome(task.case_id, True, files, scalars, wall_s=time.perf_counter() - start, worker=worker)


@contextlib.contextmanager
def _output_to(path: Path):
    """Send this process's stdout and stderr, C libraries included (solver banners), to ``path``."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    with open(path, "wb") as log:
        os.dup2(log.fileno(), 1)
        os.dup2(log.fileno(), 2)
        try:
            yield
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)


def killed_outcome(case_id: str, exc: BaseException) -> CaseOutcome:
    return CaseOutcome(case_id, False, error=f"{type(exc).__name__}: {exc}"[:500], retryable=True)


class SweepRun:
    """Collects outcomes, decides on retries and writes each finished case atomically."""

    def __init__(self, cases_dir: Path, retries: int, on_outcome: Callable[[CaseOutcome, int], None],
                 record: Callable[[CaseOutcome, int], dict[str, bytes]] | None = None):
        self.cases_dir = Path(cases_dir)
        self.retries = retries
        self.on_outcome = on_outcome
        self.record = record  # extra files written with a finished case (its case.json)
        self.attempts: dict[str, int] = {}

    def accept(self, outcome: CaseOutcome) -> bool:
        """Record an outcome; True when the case must be run again."""
        n = self.attempts[outcome.case_id] = self.attempts.get(outcome.case_id, 0) + 1
        if not outcome.ok and outcome.retryable and n <= self.retries:
            return True
        if outcome.ok:
            extra = self.record(outcome, n) if self.record else {}
            write_case(self.cases_dir, outcome.case_id, {**outcome.files, **extra})
        self.on_outcome(outcome, n)
        return False


def write_case(cases_dir: Path, case_id: str, files: dict[str, bytes]) -> Path:
    """Write a case's files into a hidden staging folder, then rename it to ``<case-id>/``."""
    final = cases_dir / case_id
    staging = cases_dir / f".staging-{case_id}-{uuid.uuid4().hex[:8]}"
    try:
        for rel, content in files.items():
            path = staging / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(content)
            path.chmod(0o644)
        staging.mkdir(parents=True, exist_ok=True)
        if final.exists():  # a stale copy from an unfinished earlier run: the new one wins
            shutil.rmtree(final)
        os.replace(staging, final)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return final


def clean_staging(cases_dir: Path) -> int:
    """Remove staging folders left by an interrupted run; returns how many."""
    stale = list(Path(cases_dir).glob(".staging-*")) if Path(cases_dir).is_dir() else []
    for path in stale:
        shutil.rmtree(path, ignore_errors=True)
    return len(stale)


def run_serial(tasks: Iterable[CaseTask], run: SweepRun) -> dict:
    for task in tasks:
        while run.accept(execute_case(task)):
            pass
    return {"engine": "serial", "workers": 1}


def run_dask(tasks: list[CaseTask], run: SweepRun, config: EngineConfig) -> dict:
    """Submit every case to a Dask cluster and accept outcomes as they complete."""
    if not tasks:  # everything finished in an earlier run: no cluster to start
        return {"engine": "none (nothing to run)", "workers": 0}
    if config.scheduler:  # in seconds, before Dask is imported, with a message that says what answered
        probe_scheduler(config.scheduler)
    import dask
    from distributed import Client, LocalCluster, as_completed

    # A worker that dies takes its case with it: hand the failure to SweepRun's retry instead of
    # letting the scheduler silently re-run it up to three times.
    with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                          # one case per worker at a time: a worker that dies holds no queued cases
                          "distributed.scheduler.worker-saturation": 1.0,
                          "distributed.logging.distributed": "error"}):
        cluster = None
        if config.scheduler:
            try:
                client = Client(config.scheduler, timeout=f"{2 * CONNECT_TIMEOUT_S:g}s")
            except (OSError, TimeoutError) as exc:
                raise SchedulerUnreachable(config.scheduler, f"the Dask client could not connect within "
                                                             f"{2 * CONNECT_TIMEOUT_S:g} s: {exc}") from None
            except (TypeError, ValueError) as exc:  # tls:// without Dask's TLS settings: no ssl_context
                raise SchedulerUnreachable(config.scheduler, "the Dask client could not connect (tls:// needs Dask's "
                                                             "TLS settings: distributed.comm.tls.ca-file, client.cert "
                                                             f"and client.key): {exc}") from None
        else:
            workers = config.workers or os.cpu_count() or 1
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", silence_logs=40)  # any free port
            client = Client(cluster)
        futures = {}
        try:
            n_workers = len(client.scheduler_info().get("workers", {}))
            by_key = {}
            for task in tasks:
                fut = client.submit(execute_case, task, pure=False, key=f"case-{task.case_id}-0")
                futures[fut.key] = fut
                by_key[fut.key] = task
            pending = as_completed(list(futures.values()))
            for fut in pending:
                task = by_key[fut.key]
                try:
                    outcome = fut.result()
                except Exception as exc:  # KilledWorker, CommClosedError: the process died mid-case
                    outcome = killed_outcome(task.case_id, exc)
                futures.pop(fut.key, None)
                fut.release()
                if run.accept(outcome):
                    retry = client.submit(execute_case, task, pure=False,
                                          key=f"case-{task.case_id}-{run.attempts[task.case_id]}")
                    futures[retry.key] = retry
                    by_key[retry.key] = task
                    pending.add(retry)
        finally:
            client.cancel(list(futures.values()), force=True)
            client.close()
            if cluster is not None:
                cluster.close()
    return {"engine": f"dask {config.scheduler or 'LocalCluster'}", "workers": n_workers}
