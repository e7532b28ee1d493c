"""The folder ``tvdcm export-c`` writes: checked up front, filled in a staging folder, moved into place.

An export overwrites ``Makefile``, ``main.c``, ... , so it writes only into a folder that is new,
empty, or holds an earlier export that nobody has edited: each export leaves a manifest
(:data:`MANIFEST`, the SHA-256 of every file it wrote). Files ``make`` and CMake build from the
export (:data:`BUILD_PRODUCTS`) may sit beside them. Anything else (someone's own ``main.c``, a
file of the export changed since) refuses the folder before anything is generated. The files are
generated into a hidden staging folder beside the target and moved into it only when the whole
export succeeded, so an export that exits non-zero leaves the folder as it was.
"""

from __future__ import annotations

import contextlib
import fnmatch
import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterator

from tvdcm_ocp._atomic import file_mode, folder_mode
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.config_file import show_path

MANIFEST = ".tvdcm-export.json"
# what `make` (the exported Makefile), `./tvdcm_plan` and the README's CMake build put beside the export
BUILD_PRODUCTS = ("*.o", "*.a", "*.d", "tvdcm_plan", "plan.txt", "build", "cmake-build*")


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _inside(rel: str) -> bool:
    """A plain relative path below the folder (the manifest is a file anyone could have edited)."""
    parts = rel.split("/")
    return bool(rel) and not rel.startswith("/") and all(p not in ("", ".", "..") for p in parts) and "\\" not in rel


def _manifest(folder: Path, option: str) -> dict[str, str]:
    path = folder / MANIFEST
    if not path.is_file():
        return {}
    try:
        files = json.loads(path.read_text()).get("files", {})
    except (OSError, ValueError, AttributeError):
        files = None
    if not isinstance(files, dict) or not all(isinstance(k, str) and _inside(k) for k in files):
        raise ConfigError(option, f"{show_path(path)} is not a manifest export-c wrote (it lists paths outside the "
                                  "folder or is not one); export into a new or empty folder")
    return {k: str(v) for k, v in files.items()}


def check_export_folder(out: Path, option: str = "--out") -> dict[str, str]:
    """Refuse ``out`` if it holds anything export-c did not write (or wrote and someone changed).

    Returns the manifest of the earlier export in it ({} for a new or empty folder).

    Raises:
        ConfigError(option): one line naming the first foreign file.
    """
    out = Path(out)
    if not out.is_dir():
        return {}
    written = _manifest(out, option)
    ours = {rel.split("/")[0] for rel in written} | {MANIFEST}
    for entry in sorted(os.listdir(out)):
        if entry in ours and (out / entry).is_symlink():
            raise ConfigError(option, f"{show_path(out / entry)} is a symbolic link; export-c writes no links")
        if entry in ours or any(fnmatch.fnmatch(entry, p) for p in BUILD_PRODUCTS):
            continue
        raise ConfigError(option, f"{show_path(out)} holds {entry!r}, which export-c did not write; export into a new "
                                  "or empty folder (or one holding only an earlier export)")
    for rel, digest in written.items():
        path = out / rel
        if path.is_symlink() or (path.exists() and (not path.is_file() or _digest(path) != digest)):
            raise ConfigError(option, f"{show_path(path)} changed since export-c wrote it; move it away or export "
                                      "into a new folder")
    for entry in sorted(os.listdir(out)):  # a folder of the export (daqp/) holds only its own files
        if (out / entry).is_dir() and not (out / entry).is_symlink() and entry in ours:
            for path in sorted((out / entry).rglob("*")):
                rel = path.relative_to(out).as_posix()
                if not path.is_dir() and rel not in written:
                    raise ConfigError(option, f"{show_path(out)} holds {rel!r}, which export-c did not write")
    return written


def _write_manifest(stage: Path) -> None:
    files = {p.relative_to(stage).as_posix(): _digest(p) for p in sorted(stage.rglob("*")) if p.is_file()}
    (stage / MANIFEST).write_text(json.dumps({"files": files}, indent=1) + "\n")


def _move_into(stage: Path, out: Path, previous: dict[str, str]) -> None:
    """Every staged file onto its place in ``out`` (one rename each); files of the earlier export
    that this one does not write are removed."""
    staged = {p.relative_to(stage).as_posix() for p in stage.rglob("*") if p.is_file()}
    for rel in sorted(staged):
        target = out / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(stage / rel, target)
    for rel in previous:
        if rel not in staged:
            with contextlib.suppress(FileNotFoundError):
                (out / rel).unlink()
            if (out / rel).parent != out:
                with contextlib.suppress(OSError):  # its folder, if the export left it empty
                    (out / rel).parent.rmdir()


@contextlib.contextmanager
def staged_export(out: Path, option: str = "--out") -> Iterator[Path]:
    """Check ``out`` (:func:`check_export_folder`), yield an empty staging folder, and move what the
    block wrote into ``out`` when it ends normally. When it raises, nothing of it is left."""
    out = Path(out)
    previous = check_export_folder(out, option)
    missing = [f for f in (out, *out.parents) if not os.path.lexists(f)]
    for f in reversed(missing[1:]):
        f.mkdir()
    base = out.parent
    try:
        stage = Path(tempfile.mkdtemp(prefix=f".{out.name[:100]}.export-", dir=base))
    except BaseException:
        for f in missing[1:]:
            with contextlib.suppress(OSError):
                f.rmdir()
        raise
    try:
        yield stage
        _write_manifest(stage)
        for path in stage.rglob("*"):
            os.chmod(path, folder_mode() if path.is_dir() else file_mode())
        if not os.path.lexists(out):
            os.chmod(stage, folder_mode())
            os.rename(stage, out)
        else:
            _move_into(stage, out, previous)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        for f in missing[1:]:
            with contextlib.suppress(OSError):
                f.rmdir()
        raise
    shutil.rmtree(stage, ignore_errors=True)
