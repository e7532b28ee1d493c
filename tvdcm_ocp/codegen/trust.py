"""The cache folder the program owns, and the only libraries it loads.

A shared library runs code when it is loaded (its constructors), so a library is loaded only from a
folder nobody else can write: the cache folder is created 0700; an existing one, each folder below
it up to the library and the library itself must be owned by this user, not symbolic links, and not
writable by group or others; the folders above it by this user or root, and writable by others
only when sticky (``/tmp``), so that nobody else can rename an entry on the way. The cache folder
comes from the program (``--cache-dir``, ``$TVDCM_CACHE_DIR``, the user's cache home), never from
a config file.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from tvdcm_ocp.errors import CodegenError

PRIVATE = 0o700


class UnsafeCacheError(CodegenError):
    """The cache folder (or a file in it) could be written by someone else: nothing is loaded from it.

    Attributes:
        path: the folder or file refused.
        reason: what is wrong with it.
    """

    def __init__(self, path: Path, reason: str):
        self.path, self.reason = Path(path), reason
        super().__init__(f"cache folder {_show(path)}: {reason}; fix it (chmod 700, chown) or choose another "
                         "with --cache-dir or TVDCM_CACHE_DIR")


def _show(path) -> str:
    text = str(path)
    return text if len(text) <= 100 else f"{text[:60]}...{text[-30:]}"


def _owner_ok(st: os.stat_result, allow_root: bool) -> bool:
    return st.st_uid == os.geteuid() or (allow_root and st.st_uid == 0)


def _check_owned(path: Path, st: os.stat_result, kind: str) -> None:
    if stat.S_ISLNK(st.st_mode):
        raise UnsafeCacheError(path, f"{kind} {_show(path)} is a symbolic link")
    if not _owner_ok(st, allow_root=False):
        raise UnsafeCacheError(path, f"{kind} {_show(path)} is owned by uid {st.st_uid}, not by this user "
                                     f"(uid {os.geteuid()})")
    if st.st_mode & 0o022:
        raise UnsafeCacheError(path, f"{kind} {_show(path)} is writable by group or others "
                                     f"(mode {stat.S_IMODE(st.st_mode):o})")


def _check_ancestors(folder: Path) -> None:
    """Folders above the cache: this user's or root's, and others may write only in sticky ones."""
    for parent in folder.parents:
        try:
            st = os.stat(parent)
        except FileNotFoundError:
            continue
        if not _owner_ok(st, allow_root=True):
            raise UnsafeCacheError(folder, f"it lies in {_show(parent)}, owned by uid {st.st_uid}")
        if st.st_mode & 0o022 and not st.st_mode & stat.S_ISVTX:
            raise UnsafeCacheError(folder, f"it lies in {_show(parent)}, writable by others (mode "
                                           f"{stat.S_IMODE(st.st_mode):o}, not sticky)")


def check_cache_root(root: Path) -> Path:
    """``root`` absolute, checked as it is now without creating anything (absent is fine).

    Raises:
        UnsafeCacheError: it, or a folder above it, could be written by someone else.
    """
    root = Path(os.path.abspath(Path(root).expanduser()))
    if root == root.parent:
        raise UnsafeCacheError(root, "it is the filesystem root")
    _check_ancestors(root)
    try:
        st = os.lstat(root)
    except FileNotFoundError:
        return root
    if not stat.S_ISDIR(st.st_mode) and not stat.S_ISLNK(st.st_mode):
        raise UnsafeCacheError(root, "it is a file, not a folder")
    _check_owned(root, st, "folder")
    return root


def private_folder(root: Path, name: str | None = None) -> Path:
    """The cache folder ``root`` (or its entry ``name``), created 0700 where missing, after checking it.

    Raises:
        UnsafeCacheError: as :func:`check_cache_root`, or the entry is not this user's private folder.
        CodegenError: the folder cannot be created.
    """
    root = check_cache_root(root)
    missing = [f for f in (root, *root.parents) if not os.path.lexists(f)]
    try:
        for f in reversed(missing):
            os.mkdir(f, PRIVATE)
    except FileExistsError:  # another process made it meanwhile: checked below
        pass
    except OSError as exc:
        raise CodegenError(f"cannot create the cache folder {_show(root)}: {exc.strerror}") from None
    _check_owned(root, os.lstat(root), "folder")
    if name is None:
        return root
    folder = root / name
    try:
        os.mkdir(folder, PRIVATE)
    except FileExistsError:
        pass
    except OSError as exc:
        raise CodegenError(f"cannot create {_show(folder)}: {exc.strerror}") from None
    st = os.lstat(folder)
    if not stat.S_ISDIR(st.st_mode):
        raise UnsafeCacheError(folder, f"{_show(folder)} is not a folder")
    _check_owned(folder, st, "folder")
    return folder


def check_library(library: Path) -> Path:
    """``library`` may be loaded: a regular file of this user, writable by nobody else, in a folder
    that passes the same test (the caller checked the cache root above it). Call just before loading.

    Raises:
        UnsafeCacheError: it may not.
    """
    library = Path(library)
    st = os.lstat(library)
    if not stat.S_ISREG(st.st_mode) and not stat.S_ISLNK(st.st_mode):
        raise UnsafeCacheError(library, f"{_show(library)} is not a regular file")
    _check_owned(library, st, "library")
    _check_owned(library.parent, os.lstat(library.parent), "folder")
    return library
