"""Atomic file writing, shared by every layer that saves files (no dependencies)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Callable


def umask() -> int:
    """The process umask, read without changing it where Linux allows (``os.umask`` sets it, for
    every thread, while it reads it)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """The mode a plain ``open(path, "w")`` would give: 0666 minus the umask (0644 under 022)."""
    return 0o666 & ~umask()


def folder_mode() -> int:
    """The mode a plain ``mkdir`` would give: 0777 minus the umask (0755 under 022)."""
    return 0o777 & ~umask()


def atomic_write(path: Path, write: Callable[[Path], None], suffix: str = "") -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it onto ``path``.

    An interrupted write leaves the previous file (or none), never half a file. The file gets the
    mode of an ordinary new file (mkstemp creates it 0600, readable by its owner only).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name[:100]}.", suffix=suffix)  # name <= 255 bytes
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
