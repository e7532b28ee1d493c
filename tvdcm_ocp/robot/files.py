"""Locating a robot's files: a path, or the end of a path inside an installed Python distribution.

example-robot-data installs its URDFs under a cmeel prefix and its Python module is not
importable, so files are found through the distribution's file list (importlib.metadata).
"""

from __future__ import annotations

import importlib.metadata
from functools import lru_cache
from pathlib import Path

from tvdcm_ocp.errors import ConfigError


@lru_cache(maxsize=None)
def _distribution_files(package: str) -> tuple[tuple[str, str], ...]:
    try:
        dist = importlib.metadata.distribution(package)
    except importlib.metadata.PackageNotFoundError:
        raise ConfigError("robot.package", f"pip package {package} is not installed") from None
    return tuple((str(f), str(dist.locate_file(f))) for f in dist.files or ())


def installed_file(package: str, suffix: str, field: str) -> Path:
    """The file of installed distribution ``package`` whose path ends with ``suffix``."""
    suffix = suffix.lstrip("/")
    for rel, path in _distribution_files(package):
        if rel == suffix or rel.endswith("/" + suffix):
            return Path(path)
    raise ConfigError(field, f"{package} has no file ending in {suffix}")


def description_file(name: str, package: str | None, field: str) -> Path:
    """``name`` inside ``package`` (an installed distribution), or ``name`` as a path."""
    if package is not None:
        return installed_file(package, name, field)
    path = Path(name).expanduser()
    if not path.is_file():
        raise ConfigError(field, f"no file {name} (give a path, or package: and the file's path inside it)")
    return path


def package_share(path: Path) -> Path | None:
    """The ``share`` folder above ``path`` (where ``package://`` mesh names resolve), if any."""
    for parent in path.parents:
        if parent.name == "share":
            return parent
    return None
