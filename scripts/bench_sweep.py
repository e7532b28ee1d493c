"""Benchmark of the sweep engine on the 40-case balance push map (configs/push_map.yaml).

Measured in one run, into temporary results folders:
1. serial (``--serial``) against Dask on a LocalCluster of ``--workers`` processes: wall time, the
   ratio, the scaling efficiency, and the engine's overhead per case;
2. determinism: the Dask table equals the serial table, wall times aside;
3. a worker killed (SIGKILL) mid-case: the sweep finishes, the killed case is retried, and a rerun
   recomputes nothing;
4. Ctrl-C (SIGINT to ``tvdcm run``): the finished cases are kept and the rerun resumes from them.

Writes results/bench/sweep.json. Usage: python scripts/bench_sweep.py [--workers 2] [--cases 40]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tvdcm_ocp.experiments.io import write_json  # noqa: E402
from tvdcm_ocp.experiments.registry import RunOptions  # noqa: E402
from tvdcm_ocp.experiments.schema import Section  # noqa: E402
from tvdcm_ocp.experiments.sweep import run  # noqa: E402


def config(n_cases: int) -> dict:
    data = yaml.safe_load((ROOT / "configs" / "push_map.yaml").read_text())
    grid = data["sweep"]["grid"]
    xs = grid["pushes[0].delta_velocity[0]"]
    ys = grid["pushes[0].delta_velocity[1]"]
    grid["pushes[0].delta_velocity[1]"] = ys[:max(1, n_cases // len(xs))]
    data["summary"]["plots"] = []
    return data


def stable(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if "time" not in k and not k.endswith("_ms")} for r in rows]


def timed_run(data: dict, out: Path, options: RunOptions) -> tuple[float, dict]:
    start = time.perf_counter()
    result = run(Section(json.loads(json.dumps(data)), ""), out, options)
    return time.perf_counter() - start, result


def case_walls(out: Path) -> list[float]:
    return [json.loads(p.read_text())["wall_s"] for p in (out / "cases").glob("*/case.json")]


def kill_a_worker(data: dict, out: Path, workers: int) -> dict:
    """Run on an external LocalCluster, SIGKILL one worker while it runs a case, then rerun."""
    import dask
    from distributed import Client, LocalCluster

    with dask.config.set({"distributed.scheduler.allowed-failures": 0, "distributed.scheduler.worker-saturation": 1.0}):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, dashboard_address=None, silence_logs=50)
        client = Client(cluster)
        pids = list(client.run(os.getpid).values())
        killed = {}

        def killer():
            while len(list((out / "cases").glob("*/case.json"))) < 3:
                time.sleep(0.05)
            time.sleep(0.5)  # well inside the next cases (each runs ~2 s)
            os.kill(pids[0], signal.SIGKILL)
            killed["pid"], killed["after_cases"] = pids[0], len(list((out / "cases").glob("*/case.json")))

        thread = threading.Thread(target=killer, daemon=True)
        thread.start()
        try:
            _, first = timed_run(data, out, RunOptions(quiet=True, scheduler=cluster.scheduler_address))
        finally:
            client.close()
            cluster.close()
    attempts = [json.loads(p.read_text())["attempts"] for p in (out / "cases").glob("*/case.json")]
    timing = json.loads((out / "timing.json").read_text())
    _, rerun = timed_run(data, out, RunOptions(quiet=True, serial=True))
    return {"killed_pid": killed.get("pid"), "killed_after_finished_cases": killed.get("after_cases"),
            "finished": first["finished"], "failed": first["failed"], "cases_with_2_attempts": attempts.count(2),
            "retried": timing["retried"], "rerun_ran": rerun["ran"], "rerun_skipped": rerun["skipped"]}


def interrupt(data: dict, root: Path, workers: int) -> dict:
    """SIGINT to ``tvdcm run`` after a few cases; then rerun and count what it recomputes."""
    data = {**data, "name": "interrupted"}
    path = root / "interrupted.yaml"
    path.write_text(yaml.safe_dump(data))
    cmd = [sys.executable, "-m", "tvdcm_ocp.experiments.cli", "run", str(path), "--results", str(root),
           "--quiet", "--workers", str(workers)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    cases = root / "interrupted" / "cases"
    while len(list(cases.glob("*/case.json"))) < 4 and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    start = time.perf_counter()
    out, err = proc.communicate(timeout=120)
    stop_s = time.perf_counter() - start
    kept = len(list(cases.glob("*/case.json")))
    rerun = subprocess.run(cmd, capture_output=True, text=True, timeout=1200)
    timing = json.loads((root / "interrupted" / "timing.json").read_text())
    return {"exit_status": proc.returncode, "message": err.strip().splitlines()[-1] if err.strip() else "",
            "stop_after_sigint_s": stop_s, "kept_cases": kept, "staging_left": len(list(cases.glob(".staging-*"))),
            "rerun_exit_status": rerun.returncode, "rerun_skipped": timing["cases_skipped"],
            "rerun_ran": timing["cases_run"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cases", type=int, default=40)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "bench" / "sweep.json")
    args = parser.parse_args()
    data = config(args.cases)
    with tempfile.TemporaryDirectory(prefix="tvdcm-bench-sweep-") as tmp:
        root = Path(tmp)
        print("serial ...", file=sys.stderr, flush=True)
        serial_wall, serial = timed_run(data, root / "serial", RunOptions(quiet=True, serial=True))
        print(f"  {serial_wall:.1f} s; dask ({args.workers} workers) ...", file=sys.stderr, flush=True)
        dask_wall, dask = timed_run(data, root / "dask", RunOptions(quiet=True, workers=args.workers))
        print(f"  {dask_wall:.1f} s; killing a worker ...", file=sys.stderr, flush=True)
        n = serial["cases"]
        same = stable(json.loads((root / "serial" / "table.json").read_text())) == stable(
            json.loads((root / "dask" / "table.json").read_text()))
        s_cases, d_cases = case_walls(root / "serial"), case_walls(root / "dask")
        killed = kill_a_worker(data, root / "killed", args.workers)
        print("  interrupting ...", file=sys.stderr, flush=True)
        interrupted = interrupt(data, root, args.workers)
    result = {
        "config": "configs/push_map.yaml", "cases": n, "workers": args.workers, "cpu_count": os.cpu_count(),
        "serial_wall_s": serial_wall, "dask_wall_s": dask_wall, "dask_over_serial": dask_wall / serial_wall,
        "scaling_efficiency": serial_wall / (args.workers * dask_wall),
        "serial_case_s_median": sorted(s_cases)[len(s_cases) // 2],
        "dask_case_s_median": sorted(d_cases)[len(d_cases) // 2],
        "serial_engine_overhead_per_case_s": (serial_wall - sum(s_cases)) / n,
        "dask_engine_overhead_per_case_s": (args.workers * dask_wall - sum(d_cases)) / n,
        "dask_table_equals_serial_table": same,
        "finished": {"serial": serial["finished"], "dask": dask["finished"]},
        "worker_killed": killed, "ctrl_c": interrupted,
    }
    write_json(args.out, result)
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
