"""Reading a YAML config file into a strict :class:`Section` (the only place configs are parsed)."""

from __future__ import annotations

from pathlib import Path

import yaml

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section


def parse_yaml(text: str, source: str) -> Section:
    """Parse config text; ``source`` names it in errors. YAML syntax errors become ConfigError."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(source, f"invalid YAML: {exc}".splitlines()[0]) from None
    return Section(data, "")


def load_yaml(path: Path) -> Section:
    """Read a config file into a :class:`Section`."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(str(path), "config file not found")
    return parse_yaml(path.read_text(), str(path))
