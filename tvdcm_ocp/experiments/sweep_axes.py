"""Sweep axes: expand ``grid``, ``zip`` and ``random`` axes into cases of a base config.

An axis is addressed by a field path of the base config, as the config's own error messages
spell it: ``pushes[0].delta_velocity[0]``, ``walking.mpc.variant``, ``footsteps.generator.seed``.
The cases are the Cartesian product of every grid axis, the zipped lists (one axis, their lists
walked together) and the random samples (one axis of ``n`` draws from a seeded generator), in that
order. A case's id hashes its whole config, so it is stable across runs and machines and changes
whenever any value of the case changes.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import re
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section

MAX_CASES = 100_000  # a sweep larger than this is almost certainly a typo in an axis
_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]")
_PATH = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*(\.[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*)*")
_DISTRIBUTIONS = ("uniform", "integers", "choice")


@dataclass(frozen=True)
class Case:
    """One point of a sweep: the axis values it sets and the full config they make."""

    case_id: str  # 12 hex digits of the SHA-256 of the canonical JSON of ``config``
    index: int  # position in the expansion order
    values: tuple[tuple[str, Any], ...]  # (field path, value) for every axis
    config: dict  # the base config with every value set


def parse_path(path: str, field: str) -> tuple[str | int, ...]:
    """``a.b[2].c`` -> ("a", "b", 2, "c"); ``field`` names the axis in errors."""
    if not isinstance(path, str) or not _PATH.fullmatch(path):
        raise ConfigError(field, f"must be a field path such as pushes[0].time, got {path!r}"[:200])
    return tuple(m.group(1) if m.group(1) else int(m.group(2)) for m in _TOKEN.finditer(path))


def set_path(data: dict, keys: tuple[str | int, ...], value: Any, field: str) -> None:
    """Set ``value`` at ``keys`` in ``data`` (in place). Missing mapping keys are created;
    list indices must exist, so an axis never silently grows a list."""
    node: Any = data
    for i, key in enumerate(keys):
        last = i == len(keys) - 1
        here = "".join(f"[{k}]" if isinstance(k, int) else f".{k}" for k in keys[:i + 1]).lstrip(".")
        if isinstance(key, int):
            if not isinstance(node, list):
                raise ConfigError(field, f"{here}: the base config has no list here")
            if key >= len(node):
                raise ConfigError(field, f"{here}: index out of range (the base list has {len(node)} entries)")
        else:
            if node is None or not isinstance(node, dict):
                raise ConfigError(field, f"{here}: the base config has no mapping here")
            if not last and node.get(key) is None:
                node[key] = [] if isinstance(keys[i + 1], int) else {}
        if last:
            node[key] = copy.deepcopy(value)
        else:
            node = node[key]


def case_id(config: dict) -> str:
    """Stable id of a case config: equal configs give equal ids, any change gives a new one."""
    text = json.dumps(config, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def _values(sec: Section, key: str) -> list:
    values = sec.raw(key)
    if not isinstance(values, list) or not values:
        raise ConfigError(sec._field(key), f"must be a non-empty list of values, got {values!r}"[:200])
    return values


def _distribution(spec: Section) -> Callable[[np.random.Generator], Any]:
    """The draw of one random axis (``uniform: [lo, hi]``, ``integers: [lo, hi]`` or ``choice: [...]``),
    its spec validated once."""
    kinds = [k for k in _DISTRIBUTIONS if spec.has(k)]
    if len(kinds) != 1:
        raise ConfigError(spec.path, f"must give exactly one of {', '.join(_DISTRIBUTIONS)}")
    kind = kinds[0]
    if kind == "choice":
        options = _values(spec, "choice")
        spec.done()
        return lambda rng: copy.deepcopy(options[int(rng.integers(len(options)))])
    lo, hi = spec.vector(kind, 2)
    spec.done()
    if hi < lo:
        raise ConfigError(f"{spec.path}.{kind}", f"needs low <= high, got [{lo:g}, {hi:g}]")
    if kind == "integers":
        if lo != int(lo) or hi != int(hi):
            raise ConfigError(f"{spec.path}.{kind}", "bounds must be integers")
        return lambda rng: int(rng.integers(int(lo), int(hi), endpoint=True))
    return lambda rng: float(rng.uniform(lo, hi))


def _random_axis(sec: Section) -> tuple[list[str], list[tuple]]:
    n = sec.integer("n", minimum=1)
    if n > MAX_CASES:
        raise ConfigError(sec._field("n"), f"at most {MAX_CASES} samples, got {n}")
    seed = sec.integer("seed", minimum=0)
    axes = sec.section("axes", required=True)
    paths = list(axes.data)
    if not paths:
        raise ConfigError(axes.path, "needs at least one axis")
    draws = [_distribution(axes.section(p, required=True)) for p in paths]
    axes.done()
    sec.done()
    rng = np.random.default_rng(seed)  # draws in axis order, sample after sample: reproducible
    return paths, [tuple(draw(rng) for draw in draws) for _ in range(n)]


def expand(base: dict, sweep: Section) -> list[Case]:
    """The cases of ``sweep`` (keys ``grid``, ``zip``, ``random``) applied to ``base``.

    Raises ConfigError naming the axis when a path does not fit the base config, a list is
    empty, zipped lists differ in length, or the sweep exceeds MAX_CASES cases.
    """
    axes: list[tuple[list[str], list[tuple]]] = []  # (paths, rows of values)
    grid = sweep.section("grid")
    for path in grid.data:
        axes.append(([path], [(v,) for v in _values(grid, path)]))
    grid.done()
    zipped = sweep.section("zip")
    if zipped.data:
        paths = list(zipped.data)
        lists = [_values(zipped, p) for p in paths]
        if len({len(v) for v in lists}) != 1:
            sizes = ", ".join(f"{p}: {len(v)}" for p, v in zip(paths, lists))
            raise ConfigError(zipped.path, f"zipped lists must have equal lengths, got {sizes}")
        axes.append((paths, list(zip(*lists))))
    zipped.done()
    if sweep.has("random"):
        axes.append(_random_axis(sweep.section("random")))
    if not axes:
        raise ConfigError(sweep.path or "sweep", "needs at least one axis (grid, zip or random)")
    total = int(np.prod([len(rows) for _, rows in axes], dtype=float))
    if total > MAX_CASES:
        raise ConfigError(sweep.path or "sweep", f"expands to {total} cases, more than the limit of {MAX_CASES}")
    prefix = sweep.path or "sweep"
    all_paths = [p for paths, _ in axes for p in paths]
    duplicate = next((p for p in all_paths if all_paths.count(p) > 1), None)
    if duplicate is not None:
        raise ConfigError(prefix, f"field {duplicate!r} is swept by more than one axis")
    parsed = {p: parse_path(p, f"{prefix}.{p}") for p in all_paths}
    cases = []
    for index, combo in enumerate(itertools.product(*[rows for _, rows in axes])):
        config = copy.deepcopy(base)
        values = []
        for (paths, _), row in zip(axes, combo):
            for path, value in zip(paths, row):
                set_path(config, parsed[path], value, f"{prefix}.{path}")
                values.append((path, value))
        cases.append(Case(case_id(config), index, tuple(values), config))
    ids = {}
    for c in cases:
        if c.case_id in ids:
            raise ConfigError(prefix, f"cases {ids[c.case_id]} and {c.index} are the same config "
                                      f"({dict(c.values)}); an axis repeats a value")
        ids[c.case_id] = c.index
    return cases
