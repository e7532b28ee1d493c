"""Validating every case of a sweep before anything runs: each case's config is parsed by its
runner's own ``parse``, as the CLI would, so a bad case is refused in one line naming the case and
its field, before any case runs.

A planning case costs 0.12 ms of CPU (10^5 cases: ~12 s; 0.34 ms of wall time each under load 10 on
this project's 2-core machine), a walk case 16 ms; a sweep of :data:`BAR_FROM` cases or more shows
the validation's progress on a terminal. (Forked processes were measured no faster on this
project's shared 2-core machine, so the cases are parsed in this process.) The validation owns one
:class:`~tvdcm_ocp.robot.models.RobotModels`: the runners whose ``parse`` takes ``robots`` (walk,
balance) get each robot's model built once for all the cases, not once per case.
"""

from __future__ import annotations

import importlib
import inspect
import json
import sys
from typing import TYPE_CHECKING, Sequence

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.registry import EXPERIMENTS, read_header
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.experiments.sweep_axes import Case

if TYPE_CHECKING:
    from tvdcm_ocp.robot.models import RobotModels

BAR_FROM = 200  # cases: a sweep this large shows its validation's progress


def _parser(kind: str, robots: RobotModels | None = None):
    """The runner's ``parse(config)``, None without one. A runner whose parse takes ``robots`` gets
    ``robots`` (None: models of its own, shared by every case this parser parses). Robot models are
    imported only for such runners: a planning sweep never loads Pinocchio."""
    parse = getattr(importlib.import_module(EXPERIMENTS[kind]), "parse", None)
    if parse is None or "robots" not in inspect.signature(parse).parameters:
        return parse
    if robots is None:
        from tvdcm_ocp.robot.models import RobotModels

        robots = RobotModels()
    return lambda sec: parse(sec, robots=robots)


def validate_case(kind: str, case: Case, robots: RobotModels | None = None) -> None:
    """Parse one case as its runner would; ``robots``: the models shared with other cases (None:
    built for this case). Raises ConfigError("case <i> (<axes>): <field>", reason)."""
    _validate(_parser(kind, robots), case)


def _validate(parse, case: Case) -> None:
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

    parse = _parser(kind)  # one model per robot for the whole sweep
    with tqdm(total=len(cases), unit="case", desc="validating", file=sys.stderr, mininterval=0.5,
              disable=quiet or len(cases) < BAR_FROM or not sys.stderr.isatty(), dynamic_ncols=True) as bar:
        for case in cases:
            _validate(parse, case)
            bar.update(1)
