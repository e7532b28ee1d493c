"""Atomic writers for everything an experiment puts under ``results/``, and the checks of the
paths a user names on the command line.

Each writer fills a temporary file in the target directory and renames it, so an
interrupted run leaves either the previous file or the new one, never half a file.
:func:`staged_folder` does the same for a whole results folder.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import math
import os
import shutil
import tempfile
import uuid
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from tvdcm_ocp._atomic import atomic_write as _atomic
from tvdcm_ocp._atomic import folder_mode
from tvdcm_ocp.errors import ConfigError


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if np.isfinite(v) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def write_json(path: Path, data: Any) -> Path:
    """Write data as indented JSON; numpy values become plain numbers, non-finite become null."""
    return _atomic(path, lambda p: p.write_text(json.dumps(_jsonable(data), indent=2) + "\n"), ".json")


def write_text(path: Path, text: str) -> Path:
    return _atomic(path, lambda p: p.write_text(text), ".txt")


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> Path:
    """Arrays into an uncompressed ``.npz`` (``np.load`` reads it). Not compressed: a walk's float
    log shrinks by 28 % (8.5 to 6.1 MB) for 15x the time (0.25 vs 0.014 s), and raw logs stay local."""
    return _atomic(path, lambda p: np.savez(p, **arrays), ".npz")


def save_figure(fig, path: Path, dpi: int = 110, tight: bool = True) -> Path:
    """Save a matplotlib figure atomically (format from the suffix) and close it. ``tight``: crop to
    what is drawn (one more draw of the figure; a figure with a fixed layout passes False)."""
    import matplotlib.pyplot as plt

    fmt = Path(path).suffix.lstrip(".") or "png"
    crop = {"bbox_inches": "tight"} if tight else {}
    out = _atomic(path, lambda p: fig.savefig(p, dpi=dpi, format=fmt, **crop), "." + fmt)
    plt.close(fig)
    return out


def drop_non_finite(metrics: dict, reasons: dict[str, str] | None = None) -> tuple[dict, list[str]]:
    """``metrics`` as JSON-ready data without any quantity that is not a finite number.

    A key whose value is NaN or infinite (or a list or array holding one) is removed; the notes
    say which and why (``a.b: not computed: <reason>``), the reason from ``reasons`` (keyed by the
    dotted key or one of its parents, ``*`` for any other) where the caller knows it. Metrics never
    hold NaN: absent means not computed.
    """
    notes: list[str] = []
    reasons = reasons or {}

    def why(name: str) -> str:
        parts = name.split(".")
        for i in range(len(parts), 0, -1):
            if ".".join(parts[:i]) in reasons:
                return reasons[".".join(parts[:i])]
        return reasons.get("*", "its value would not be a finite number")

    def finite(v) -> bool:
        if isinstance(v, float):
            return math.isfinite(v)
        if isinstance(v, list):
            return all(finite(x) for x in v)
        if isinstance(v, dict):
            return all(finite(x) for x in v.values())
        return True

    def clean(node: dict, prefix: str) -> dict:
        out = {}
        for key, value in node.items():
            name = f"{prefix}{key}"
            if isinstance(value, dict):
                out[key] = clean(value, f"{name}.")
            elif finite(value):
                out[key] = value
            else:
                notes.append(f"{name}: not computed: {why(name)}")
        return out

    return clean(_jsonable_finite(metrics), ""), notes


def _jsonable_finite(obj: Any) -> Any:
    """Like _jsonable but keeps NaN/inf as floats, for drop_non_finite to see them."""
    if isinstance(obj, dict):
        return {str(k): _jsonable_finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable_finite(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable_finite(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return float(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


# -- paths named on the command line ------------------------------------------------------------


def _show(path: Path) -> str:
    text = str(path)
    return text if len(text) <= 80 else f"{text[:50]}...{text[-25:]}"


def _limits(path: Path) -> tuple[int, int]:
    """(longest file name, longest path) in bytes on the file system of path's nearest folder."""
    for folder in (path, *path.parents):
        try:
            if folder.is_dir():
                return os.pathconf(folder, "PC_NAME_MAX"), os.pathconf(folder, "PC_PATH_MAX")
        except (OSError, ValueError):
            continue
    return 255, 4096


# never written into: the system's own trees, and these folders themselves (a run writes <folder>/<name>/)
SYSTEM_TREES = ("/bin", "/boot", "/dev", "/etc", "/lib", "/lib32", "/lib64", "/libx32", "/proc", "/run", "/sbin",
                "/sys", "/usr")
SYSTEM_FOLDERS = ("/", "/home", "/media", "/mnt", "/opt", "/root", "/srv", "/var")


def _refuse_system(absolute: Path, path: Path, option: str) -> None:
    """ConfigError(option) for the filesystem root, a system folder or what lies in a system tree,
    and the home folder itself."""
    real = os.path.realpath(absolute)
    home = os.path.realpath(os.path.expanduser("~"))
    trees = {os.path.realpath(t) for t in SYSTEM_TREES} | set(SYSTEM_TREES)
    inside = next((t for t in sorted(trees) if real == t or real.startswith(t + "/")), None)
    if inside is not None:
        raise ConfigError(option, f"{_show(path) or repr('')} lies in the system folder {inside}; give a folder of "
                                  "your own, e.g. results")
    if real in SYSTEM_FOLDERS or real == home:
        what = "your home folder itself" if real == home else "a system folder"
        raise ConfigError(option, f"{_show(path) or repr('')} is {what}; give a folder of your own inside it, "
                                  "e.g. results")


def _check_path(path: Path, option: str) -> Path:
    """Name lengths, not a system folder, and a nearest existing ancestor that is a folder we may write in."""
    absolute = Path(os.path.abspath(path))
    _refuse_system(absolute, path, option)
    name_max, path_max = _limits(absolute.parent)
    for part in absolute.parts:
        if len(os.fsencode(part)) > name_max:
            raise ConfigError(option, f"{_show(path)}: a file name is longer than {name_max} bytes")
    if len(os.fsencode(str(absolute))) >= path_max:
        raise ConfigError(option, f"{_show(path)}: the path is longer than {path_max - 1} bytes")
    for folder in absolute.parents:
        if os.path.lexists(folder):
            if not folder.is_dir():
                raise ConfigError(option, f"{_show(path)} lies under {_show(folder)}, which is a file, not a folder")
            if not os.access(folder, os.W_OK | os.X_OK):
                raise ConfigError(option, f"{_show(path)}: cannot create anything in {_show(folder)} "
                                          "(permission denied)")
            break
    return absolute


def check_output_file(path: Path, option: str) -> Path:
    """The file a command writes (``--out``): a file name in a folder that exists or can be made.
    Returns it absolute; ConfigError(option) otherwise."""
    if str(path) == "":
        raise ConfigError(option, "is empty; give a file name such as plan.npz")
    path = Path(path)
    if str(path) in ("", ".") or path.name in ("", ".", ".."):
        raise ConfigError(option, f"{_show(path) or repr('')} is not a file name; give one such as plan.npz")
    absolute = _check_path(path, option)
    if absolute.is_dir():
        raise ConfigError(option, f"{_show(path)} is a folder; give a file name such as plan.npz")
    if os.path.lexists(absolute) and not absolute.is_file():
        raise ConfigError(option, f"{_show(path)} exists and is not a regular file")
    if absolute.is_file() and not is_plan_file(absolute):
        raise ConfigError(option, f"{_show(path)} exists and is not a plan file tvdcm wrote; give a new file name "
                                  "or move it away")
    return absolute


def is_plan_file(path: Path) -> bool:
    """A plan file (:meth:`~tvdcm_ocp.planning.plan.Plan.save`): an .npz archive holding its
    ``format_version``. Reads the archive's index only."""
    import zipfile

    try:
        with zipfile.ZipFile(path) as archive:
            return "format_version.npy" in archive.namelist()
    except (OSError, zipfile.BadZipFile, ValueError):
        return False


def check_output_folder(path: Path, option: str) -> Path:
    """A folder a command writes into (``--results``, ``export-c --out``): one that exists or can be
    made. Returns it absolute; ConfigError(option) otherwise."""
    if str(path) == "":
        raise ConfigError(option, "is empty; give a folder such as results")
    path = Path(path)
    absolute = _check_path(path, option)
    if os.path.lexists(absolute) and not absolute.is_dir():
        raise ConfigError(option, f"{_show(path)} is a file, not a folder")
    if absolute.is_dir() and not os.access(absolute, os.W_OK | os.X_OK):
        raise ConfigError(option, f"{_show(path)}: cannot write in it (permission denied)")
    return absolute


# -- a results folder written as a whole --------------------------------------------------------


def _make_folders(folder: Path) -> list[Path]:
    """mkdir -p; returns the folders it created, outermost first."""
    missing = [f for f in (folder, *folder.parents) if not os.path.lexists(f)]
    for f in reversed(missing):
        f.mkdir()
    return list(reversed(missing))


def _remove_if_empty(folders: list[Path]) -> None:
    for f in reversed(folders):
        with contextlib.suppress(OSError):
            f.rmdir()


def _exchange(a: Path, b: Path) -> bool:
    """Swap two folders in one step (Linux renameat2 RENAME_EXCHANGE); False where unsupported."""
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    return renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0


def _replace_folder(stage: Path, final: Path) -> None:
    """Put the staged folder in place of ``final`` (absent, or a folder: the previous results)."""
    if not os.path.lexists(final):
        os.rename(stage, final)
    elif _exchange(stage, final):  # stage now holds the previous results
        shutil.rmtree(stage, ignore_errors=True)
    else:  # two renames: a crash between them leaves the previous results in .<name>.old-*
        old = final.parent / f".{final.name[:100]}.old-{uuid.uuid4().hex[:12]}"
        os.rename(final, old)
        os.rename(stage, final)
        shutil.rmtree(old, ignore_errors=True)


@contextlib.contextmanager
def staged_folder(final: Path) -> Iterator[Path]:
    """Yield a fresh temporary folder beside ``final``; when the block ends normally it replaces
    ``final`` (and the previous results in it) in one rename, otherwise it is removed and
    ``final`` is left as it was. Folders made for it (the results root) are removed again if the
    block fails before anything is kept. ``final`` must be absent or a real folder."""
    final = Path(final)
    if final.is_symlink() or (os.path.lexists(final) and not final.is_dir()):
        raise ConfigError("name", f"{_show(final)} exists and is not a folder; move it away")
    created = _make_folders(final.parent)
    try:
        stage = Path(tempfile.mkdtemp(prefix=f".{final.name[:100]}.staging-", dir=final.parent))
    except BaseException:
        _remove_if_empty(created)
        raise
    try:
        yield stage
        os.chmod(stage, folder_mode())
        _replace_folder(stage, final)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        _remove_if_empty(created)
        raise
