"""What a walk sweep's validation costs per case, with each robot's model built once for the
sweep (``validate_cases``: one RobotModels) and, the baseline, built again for every case (the
validation before the shared models: ``validate_case`` with models of its own), measured in the
same run, alternating, on the same cases.

    PYTHONPATH=. python scripts/bench_sweep_validation.py            # configs/robots/g1_random_blocks.yaml
    PYTHONPATH=. python scripts/bench_sweep_validation.py --config configs/walk_random_blocks.yaml

Writes results/bench/sweep_validation.json (medians and p90 over the repeats of the per-case
wall and CPU times [ms], the load average beside them).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from tvdcm_ocp.experiments.config_file import load_yaml
from tvdcm_ocp.experiments.io import write_json
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.experiments.sweep_axes import expand
from tvdcm_ocp.experiments.sweep_validation import validate_case, validate_cases


def _timed(fn) -> tuple[float, float]:
    w, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w, time.process_time() - c


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default="configs/robots/g1_random_blocks.yaml")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default="results/bench/sweep_validation.json")
    args = ap.parse_args()
    cfg = load_yaml(Path(args.config)).data
    kind = cfg["base"].get("kind", "plan")
    cases = expand(cfg["base"], Section(cfg["sweep"], "sweep"))
    n = len(cases)

    def per_case():
        for c in cases:
            validate_case(kind, c)

    runs = {"shared_models": lambda: validate_cases(kind, cases, quiet=True), "model_per_case": per_case}
    runs["shared_models"]()  # imports and compiled kernels out of the timings
    times: dict[str, list] = {k: [] for k in runs}
    load = [os.getloadavg()[0]]
    for _ in range(args.repeats):
        for name, fn in runs.items():  # alternating: both see the same machine
            times[name].append(_timed(fn))
    load.append(os.getloadavg()[0])
    out = {"config": args.config, "kind": kind, "cases": n, "repeats": args.repeats,
           "load_average_1min": {"start": load[0], "end": load[1]}}
    for name, t in times.items():
        a = np.array(t) / n * 1e3
        out[name] = {"wall_ms_per_case": {"median": float(np.median(a[:, 0])), "p90": float(np.percentile(a[:, 0], 90))},
                     "cpu_ms_per_case": {"median": float(np.median(a[:, 1])), "p90": float(np.percentile(a[:, 1], 90))}}
    out["cpu_ratio_per_case_over_shared"] = (out["model_per_case"]["cpu_ms_per_case"]["median"]
                                             / out["shared_models"]["cpu_ms_per_case"]["median"])
    write_json(Path(args.out), out)
    print(f"{n} cases of {args.config}, load {load[0]:.2f}-{load[1]:.2f}: CPU per case (median) "
          f"shared models {out['shared_models']['cpu_ms_per_case']['median']:.2f} ms, "
          f"a model per case {out['model_per_case']['cpu_ms_per_case']['median']:.2f} ms")


if __name__ == "__main__":
    main()
