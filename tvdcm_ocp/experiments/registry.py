"""Experiment kinds: the ``kind:`` key of a YAML config names a runner module.

Runners are imported lazily so a planning run never imports MuJoCo or Pinocchio.
Each runner module exposes ``run(config: Section, out_dir: Path, options: RunOptions) -> dict``
that returns the metrics it wrote; the CLI has already read the config's header (:func:`read_header`).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section

EXPERIMENTS: dict[str, str] = {
    "plan": "tvdcm_ocp.experiments.planning",
    "balance": "tvdcm_ocp.experiments.balance",
    "mpc_fig3": "tvdcm_ocp.experiments.mpc_fig3",
    "mpc_push": "tvdcm_ocp.experiments.mpc_push",
    "mpc_omega_nlp": "tvdcm_ocp.experiments.mpc_omega_nlp",
    "walk": "tvdcm_ocp.experiments.walk",
    "sweep": "tvdcm_ocp.experiments.sweep",
    "ccc": "tvdcm_ocp.experiments.ccc",
}


@dataclass(frozen=True)
class RunOptions:
    """Command-line options shared by every runner."""

    view: bool = False  # open the MuJoCo viewer where a display exists
    quiet: bool = False  # no progress output
    video: bool = True  # simulations: write an mp4 video where MuJoCo can render (--no-video: none)
    figures: bool = True  # simulations: write the run's figures (a sweep's cases: only if sweep.case_outputs asks)
    log: bool = True  # simulations: write log.npz, every tick's arrays (a sweep's cases: likewise)
    workers: int | None = None  # sweeps: Dask worker processes (None: one per core)
    serial: bool = False  # sweeps: run the cases in the calling process
    scheduler: str | None = None  # sweeps: address of an existing Dask scheduler
    config_dir: Path | None = None  # folder of the config file: relative paths in it start here


@dataclass(frozen=True)
class Header:
    """The keys every experiment config shares: name (results go to results/<name>/), kind, description."""

    name: str
    kind: str
    description: str


def read_header(config: Section, default_name: str = "") -> Header:
    """Read (and mark as used) the header keys of a config."""
    return Header(config.string("name", default_name), config.string("kind", "plan"),
                  config.string("description", ""))


def runner(kind: str) -> Callable:
    if kind not in EXPERIMENTS:
        raise ConfigError("kind", f"unknown experiment kind {kind!r}; known: {', '.join(sorted(EXPERIMENTS))}")
    return importlib.import_module(EXPERIMENTS[kind]).run
