"""Success rate against block height, one line per method, from a sweep's table.csv.

    python scripts/plot_success_vs_height.py results/classics_random_blocks
        [--x footsteps.generator.heights[1]] [--group planner.method] [--value completed]

Writes rate_vs_height.png and rate_vs_height.json (per group and x: cases done, successes, rate,
cases that did not finish as a walk: refused or crashed) beside the table. A case counts when the
sweep ran it to the end (status done); its success is the boolean column ``value``.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tvdcm_ocp.experiments.io import save_figure, write_json  # noqa: E402


def rates(rows: list[dict], x: str, group: str, value: str) -> dict:
    out: dict = defaultdict(dict)
    cells = defaultdict(list)
    for r in rows:
        cells[(r[group], float(r[x]))].append(r)
    for (g, xv), rs in sorted(cells.items(), key=lambda kv: (kv[0][0], kv[0][1])):
        done = [r for r in rs if r["status"] == "done" and r.get(value) in ("True", "False")]
        wins = sum(r[value] == "True" for r in done)
        out[g][f"{xv:g}"] = {"cases": len(done), "successes": wins, "rate": wins / len(done) if done else None,
                             "not_run": len(rs) - len(done)}
    return dict(out)


def figure(table: dict, x: str, value: str, xlabel: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.0))
    for i, (g, cells) in enumerate(table.items()):
        xs = sorted(cells, key=float)
        ax.plot([float(v) for v in xs], [100 * (cells[v]["rate"] or 0.0) for v in xs], marker="osd^vP"[i % 6],
                label=f"{g} (n = {sum(cells[v]['cases'] for v in xs)})")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(f"{value} [% of courses]")
    ax.set_ylim(-5, 105)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left")
    fig.tight_layout()
    return fig


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("results", type=Path, help="a sweep's results folder (with table.csv)")
    p.add_argument("--x", default="footsteps.generator.heights[1]")
    p.add_argument("--group", default="planner.method")
    p.add_argument("--value", default="completed")
    p.add_argument("--xlabel", default="highest block of the course [m]")
    a = p.parse_args(argv)
    with open(a.results / "table.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    table = rates(rows, a.x, a.group, a.value)
    write_json(a.results / "rate_vs_height.json", table)
    save_figure(figure(table, a.x, a.value, a.xlabel), a.results / "rate_vs_height.png")
    for g, cells in table.items():
        print(g, {k: f"{v['successes']}/{v['cases']}" for k, v in cells.items()})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
