"""The table and figures of a sweep: one row per case (axes, status, metrics) and summary plots.

Plots (``summary.plots`` of a sweep config):
- ``map``: a metric (survived, or a number) over two axes, one panel per value of ``facet``;
- ``line``: one or more metrics (``y``: a name or a list) against one axis, one line per metric and
  value of ``hue``, ``logy: true`` for a log scale;
- ``rate``: the share of cases where a boolean metric holds, per value of ``group``.

An axis role (x, y, hue, facet, group) may name several zipped axes as a list: their values are
joined into one label ("single 0.25"). ``where: {axis: value}`` keeps only the matching cases;
``names: {metric or value: legend name}`` names the lines.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.report import rounded
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.experiments.sweep_axes import Case

_PLOTS = {"map": ("x", "y", "value", "facet"), "line": ("x", "y", "hue"), "rate": ("group", "value")}
_AXIS_ROLES = {"map": ("x", "y", "facet"), "line": ("x", "hue"), "rate": ("group",)}


@dataclass(frozen=True)
class PlotSpec:
    type: str  # map | line | rate
    roles: tuple[tuple[str, str], ...]  # (role, axis path or metric name)
    title: str = ""
    metrics: tuple[str, ...] = ()  # line: the y metrics
    logy: bool = False
    xlabel: str = ""  # default: the axis path
    ylabel: str = ""  # default: the metric name
    where: tuple[tuple[str, Any], ...] = ()  # only the cases whose axes have these values
    names: tuple[tuple[str, str], ...] = ()  # legend name of a metric or an axis value

    def get(self, role: str) -> str | None:
        return dict(self.roles).get(role)


def plot_specs(sections: list[Section], axes: list[str]) -> list[PlotSpec]:
    specs = []
    for sec in sections:
        kind = sec.string("type", choices=tuple(_PLOTS))
        roles, metrics = [], ()
        if kind == "line" and isinstance(sec.data.get("y"), list):
            metrics = tuple(sec.raw("y"))
            if not metrics or not all(isinstance(m, str) for m in metrics):
                raise ConfigError(sec._field("y"), "must be a metric name or a non-empty list of names")
        for role in _PLOTS[kind]:
            if role == "y" and metrics:
                continue
            optional = role in ("facet", "hue")
            value = sec.raw(role, None)
            if value is None:
                if not optional:
                    raise ConfigError(sec._field(role), "is required")
                continue
            names = value if isinstance(value, list) and role in _AXIS_ROLES[kind] else [value]
            if not names or not all(isinstance(v, str) for v in names):
                raise ConfigError(sec._field(role), f"must be a name or a list of axis names, got {value!r}"[:200])
            for name in names if role in _AXIS_ROLES[kind] else ():
                if name not in axes:
                    raise ConfigError(sec._field(role), f"{name!r} is not an axis of this sweep; axes: {', '.join(axes)}")
            roles.append((role, " + ".join(names)))
        title = sec.string("title", "")
        logy = sec.boolean("logy", False) if kind == "line" else False
        xlabel, ylabel = sec.string("xlabel", ""), sec.string("ylabel", "")
        where = sec.section("where")
        for name in where.data:
            if name not in axes:
                raise ConfigError(f"{where.path}.{name}", f"is not an axis of this sweep; axes: {', '.join(axes)}")
        where_items = tuple((k, label(v)) for k, v in where.data.items())
        names = sec.section("names")
        name_items = tuple((str(k), str(v)) for k, v in names.data.items())
        sec.done()
        if kind == "line" and not metrics:
            metrics = (dict(roles)["y"],)
        specs.append(PlotSpec(kind, tuple(roles), title, metrics, logy, xlabel, ylabel, where_items, name_items))
    return specs


def flatten(data: dict, prefix: str = "") -> dict[str, Any]:
    """Nested mappings of scalars -> {"a.b": value}; lists are left out (they are per-sample data)."""
    out = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + "."))
        elif isinstance(value, (bool, int, float, str)) or value is None:
            out[name] = value
    return out


def label(value: Any) -> Any:
    """An axis value as a table cell: scalars as they are, anything else as compact JSON."""
    return value if isinstance(value, (bool, int, float, str)) or value is None else json.dumps(value)


# the first columns of every row of table.json / table.csv; the axes (by field path) and the metrics follow
FIXED_COLUMNS = ("case_id", "index", "status", "error")


def case_row(case: Case, cases_dir: Path, failure: dict | None, columns: tuple[str, ...] | None) -> dict:
    """A case's row: FIXED_COLUMNS, its axis values, then ``columns`` of its metrics (None: every
    scalar metric; a named list as compact JSON; a metric named like a fixed column or an axis as
    ``metrics.<name>``)."""
    row: dict[str, Any] = {"case_id": case.case_id, "index": case.index}
    folder = Path(cases_dir) / case.case_id
    metrics: dict[str, Any] = {}
    timing: dict[str, Any] = {}
    if (folder / "case.json").is_file():
        row["status"] = "done"
        metrics.update(json.loads((folder / "case.json").read_text()).get("returned", {}))
        if (folder / "metrics.json").is_file():
            raw = json.loads((folder / "metrics.json").read_text())
            metrics.update(flatten(raw))
            for key in columns or ():  # a list the config names as a column: its compact JSON
                value = _at(raw, key)
                if isinstance(value, list):
                    metrics[key] = label(value)
        if (folder / "timing.json").is_file():  # wall times: only where a column asks for one
            timing = flatten(json.loads((folder / "timing.json").read_text()))
    else:
        row["status"] = "failed" if failure else "not_run"
    row["error"] = failure["error"] if failure and row["status"] == "failed" else ""
    for path, value in case.values:
        row[path] = label(value)
    keys = columns if columns is not None else sorted(k for k in metrics if k not in timing)
    for key in keys:  # a metric named like a fixed column or an axis keeps its value under metrics.<key>
        row[f"metrics.{key}" if key in row else key] = rounded(metrics[key] if key in metrics else timing.get(key))
    return row


def _at(data: dict, dotted: str) -> Any:
    """The value at a dotted key ("a.b") of nested mappings, None where there is none."""
    for part in dotted.split("."):
        if not isinstance(data, dict) or part not in data:
            return None
        data = data[part]
    return data


def table_csv(rows: list[dict]) -> str:
    fields: list[str] = []
    for r in rows:
        fields += [k for k in r if k not in fields]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=fields, restval="")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def _number(value: Any) -> float:
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, (int, float)) and math.isfinite(value):
        return float(value)
    return math.nan


def _ordered(values) -> list:
    uniq = list(dict.fromkeys(values))
    try:
        return sorted(uniq)
    except TypeError:
        return uniq


def _map(ax, rows: list[dict], spec: PlotSpec, facet_value=None) -> None:
    import numpy as np

    x, y, v = spec.get("x"), spec.get("y"), spec.get("value")
    xs, ys = _ordered(r[x] for r in rows), _ordered(r[y] for r in rows)
    grid = np.full((len(ys), len(xs)), np.nan)
    for r in rows:
        grid[ys.index(r[y]), xs.index(r[x])] = _number(r.get(v))
    boolean = all(isinstance(r.get(v), bool) for r in rows if r.get(v) is not None)
    cmap = "RdYlGn" if boolean else "viridis"
    im = ax.imshow(grid, origin="lower", aspect="auto", cmap=cmap, vmin=0 if boolean else None,
                   vmax=1 if boolean else None)
    for (i, j), value in np.ndenumerate(grid):
        text = "–" if np.isnan(value) else ("✓" if boolean and value else "✗" if boolean else f"{value:.3g}")
        ax.text(j, i, text, ha="center", va="center", fontsize=18 if boolean else 9,
                color="white" if boolean else "black", fontweight="bold" if boolean else "normal")
    if boolean:  # what the colours and marks mean, below the map
        from matplotlib.patches import Patch

        ax.legend(handles=[Patch(color=im.cmap(1.0), label=f"✓ {v}"), Patch(color=im.cmap(0.0), label=f"✗ not {v}"),
                           Patch(color="white", ec="0.5", label="– no result")],
                  loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=3, fontsize=9, frameon=False)
    long = len(xs) > 6 or max(len(str(v)) for v in xs) > 8
    ax.set_xticks(range(len(xs)), [str(s) for s in xs], rotation=40 if long else 0, ha="right" if long else "center")
    ax.set_yticks(range(len(ys)), [str(s) for s in ys])
    ax.set_xlabel(spec.xlabel or x)
    ax.set_ylabel(spec.ylabel or y)
    if facet_value is not None:
        ax.set_title(f"{spec.get('facet')} = {facet_value}", fontsize=10)
    if not boolean:
        ax.figure.colorbar(im, ax=ax, label=v)


def _line(ax, rows: list[dict], spec: PlotSpec) -> None:
    x, hue = spec.get("x"), spec.get("hue")
    groups = _ordered(r[hue] for r in rows) if hue else [None]
    markers, styles = "osd^vP*X", ("-", "--", ":", "-.")
    k = 0
    for m, metric in enumerate(spec.metrics):  # each line its own colour and marker; style per metric
        for g in groups:
            sel = sorted((r for r in rows if hue is None or r[hue] == g), key=lambda r: _number(r[x]))
            named = dict(spec.names)
            parts = ([named.get(metric, metric)] if len(spec.metrics) > 1 else []) + (
                [named.get(str(g), f"{hue} = {g}")] if hue else [])
            ax.plot([_number(r[x]) for r in sel], [_number(r.get(metric)) for r in sel], styles[m % len(styles)],
                    color=f"C{k % 10}", marker=markers[k % len(markers)], label=", ".join(parts) or None)
            k += 1
    if spec.logy:
        ax.set_yscale("log")
    ax.set_xlabel(spec.xlabel or x)
    ax.set_ylabel(spec.ylabel or (spec.metrics[0] if len(spec.metrics) == 1 else "value"))
    ax.grid(alpha=0.3)
    if k > 1:  # beside the axes: the curves stay visible
        ax.legend(fontsize=9, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)


def _rate(ax, rows: list[dict], spec: PlotSpec) -> None:
    group, v = spec.get("group"), spec.get("value")
    groups = _ordered(r[group] for r in rows)
    rates, counts = [], []
    for g in groups:
        vals = [bool(r.get(v)) for r in rows if r[group] == g and r.get(v) is not None]
        rates.append(100.0 * sum(vals) / len(vals) if vals else math.nan)
        counts.append(len(vals))
    bars = ax.bar(range(len(groups)), rates, color="tab:green")
    for b, rate, n in zip(bars, rates, counts):
        ax.text(b.get_x() + b.get_width() / 2, (0 if math.isnan(rate) else rate) + 1, f"{rate:.0f} % of {n}",
                ha="center", fontsize=9)
    ax.set_xticks(range(len(groups)), [str(g) for g in groups])
    ax.set_ylim(0, 110)
    ax.set_xlabel(group)
    ax.set_ylabel(f"{v} [% of cases]")


def _joined(row: dict, spec: PlotSpec) -> dict:
    """The row with a label column for every role that names several axes ("a + b")."""
    out = dict(row)
    for _, name in spec.roles:
        if " + " in name:
            out[name] = " ".join(str(row.get(part)) for part in name.split(" + "))
    return out


def figure(rows: list[dict], spec: PlotSpec, description: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    done = [_joined(r, spec) for r in rows if r["status"] == "done" and all(r.get(k) == v for k, v in spec.where)]
    facet = spec.get("facet") if spec.type == "map" else None
    facets = _ordered(r[facet] for r in done) if facet else [None]
    wide = 3.0 if spec.type == "line" else 0.0  # room for the legend beside the axes
    columns = len(_ordered(r[spec.get("x")] for r in done)) if spec.type == "map" and done else 0
    panel = max(4.2, 0.75 * columns + 1.5)  # a map cell per x value, wide enough for its label
    fig, axes = plt.subplots(1, len(facets), figsize=(max(5.0, panel * len(facets)) + wide, 4.0 + (1.0 if columns > 6
                             else 0.0)), squeeze=False, constrained_layout=True)
    for ax, fv in zip(axes[0], facets):
        sel = [r for r in done if facet is None or r[facet] == fv]
        {"map": lambda: _map(ax, sel, spec, fv), "line": lambda: _line(ax, sel, spec),
         "rate": lambda: _rate(ax, sel, spec)}[spec.type]()
    value = spec.get("value") or ", ".join(spec.metrics)
    fig.suptitle(spec.title or f"{description or 'sweep'}: {value} ({len(done)} of {len(rows)} cases)", fontsize=11)
    return fig


def write_summary(out_dir: Path, rows: list[dict], summary: dict, plots: tuple[PlotSpec, ...],
                  description: str) -> list[Path]:
    from tvdcm_ocp.experiments.io import write_json, write_text

    paths = [write_text(Path(out_dir) / "table.csv", table_csv(rows)),
             write_json(Path(out_dir) / "table.json", rows),
             write_json(Path(out_dir) / "summary.json", summary)]
    if any(r["status"] == "done" for r in rows):
        for k, spec in enumerate(plots):
            paths.append(_plot(out_dir, rows, plots, k, spec, description))
    return paths


def _plot(out_dir: Path, rows: list[dict], plots: tuple[PlotSpec, ...], k: int, spec: PlotSpec,
          description: str) -> Path:
    """One summary figure. Its texts come from the config (title, labels, description, axis values):
    drawn as written, never parsed as matplotlib mathtext (``$\\frac{`` would raise at savefig)."""
    import matplotlib

    from tvdcm_ocp.experiments.io import save_figure

    with matplotlib.rc_context({"text.parse_math": False}):
        what = spec.get("value") or (spec.metrics[0] if spec.metrics else "plot")
        name = f"{spec.type}_{what.replace('.', '_')}"
        name = name if sum(p.type == spec.type and (p.get("value") or (p.metrics or ("plot",))[0]) == what
                           for p in plots) == 1 else f"{name}_{k}"
        return save_figure(figure(rows, spec, description), Path(out_dir) / f"{name}.png")
