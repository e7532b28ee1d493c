"""Validating every case of a sweep before anything runs: each case's config is parsed by its
runner's own ``parse``, as the CLI would, so a bad case is refused in one line naming the case and
its field, before any case runs.

A planning case costs 0.12 ms of CPU (10^5 cases: ~12 s; 0.34 ms of wall time each under load 10 on
this project's 2-core machine), a walk case 16 ms (it builds the robot's model); a sweep of
:data:`BAR_FROM` cases or more shows the validation's progress on a terminal. (Forked processes were measured no faster on this project's shared 2-core machine, so
the cases are parsed in this process.)
"""

from __future__ import annotations

import importlib
import json
import sys
from typing import Sequence

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.registry import EXPERIMENTS, read_header
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.experiments.sweep_axes import Case

BAR_FROM = 200  # cases: a sweep this large shows its validation's progress


def validate_case(kind: str, case: Case) -> None:
    """Parse one case as its runner would. Raises ConfigError("case <i> (<axes>): <field>", reason)."""
    parse = getattr(importlib.import_module(EXPERIMENTS[kind]), "parse", None)
    if parse is None:
        return
    try:
        sec = Section(json.loads(json.dumps(case.config)), "")  # a private copy: parsers fill defaults in
        read_header(sec)  # as the CLI does before a runner sees the config
        parse(sec)
    except ConfigError as exc:
        axes = ", ".join(f"{p}={v!r}" for p, v in case.values)[:300]
        raise ConfigError(f"case {case.index} ({axes}): {exc.field}", exc.reason) from None


def validate_cases(kind: str, cases: Sequence[Case], quiet: bool = False) -> None:
    """Validate every case in order, showing progress on a terminal.

    Raises:
        ConfigError: the first case its runner refuses.
    """
    from tqdm import tqdm

    with tqdm(total=len(cases), unit="case", desc="validating", file=sys.stderr, mininterval=0.5,
              disable=quiet or len(cases) < BAR_FROM or not sys.stderr.isatty(), dynamic_ncols=True) as bar:
        for case in cases:
            validate_case(kind, case)
            bar.update(1)
