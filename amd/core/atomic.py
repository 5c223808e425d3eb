"""Atomic file writes: a teaching session, a WAV or a statistics file is either written whole or
not at all (a temporary file beside the target, flushed and fsynced, then renamed over it).

The temporary file is created with the permissions a new file gets (``0o666`` less the umask), or
with the mode of the file it replaces, so a rewrite never changes who may read the file. Its name is
``.<name>.<random><suffix>``; :func:`remove_orphans` deletes such files left behind by a process
that was killed while writing (``kill -9``: no ``finally`` runs).
"""

from __future__ import annotations

import os
import secrets
import stat
import time
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Iterator

__all__ = ["atomic_write", "remove_orphans", "TEMP_SUFFIX", "ORPHAN_AGE"]

#: Default suffix of the temporary files.
TEMP_SUFFIX = ".tmp"
#: A temporary file older than this (seconds) is an orphan: no write takes that long.
ORPHAN_AGE = 60.0


def _temp_name(path: Path, suffix: str) -> Path:
    return path.with_name(f".{path.name}.{secrets.token_hex(6)}{suffix}")


@contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "wb", encoding: str | None = None,
                 *, suffix: str = TEMP_SUFFIX) -> Iterator[IO]:
    """Open a temporary file beside ``path``; on success it replaces ``path`` atomically.

    Parameters
    ----------
    path : path-like
        The file to (re)write. Its folder must exist.
    mode : {"wb", "w"}
        Binary or text.
    encoding : str, optional
        Text encoding (text mode only; default UTF-8).
    suffix : str
        Suffix of the temporary file's name (callers that clean up their orphans use their own).

    If the body raises, the temporary file is removed and ``path`` is left untouched. The new file
    keeps the permission bits of the regular file it replaces; a new file gets ``0o666 & ~umask``.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"mode must be 'wb' or 'w', got {mode!r}")
    path = Path(path)
    try:
        old = os.lstat(path)
        keep_mode = stat.S_IMODE(old.st_mode) if stat.S_ISREG(old.st_mode) else None
    except FileNotFoundError:
        keep_mode = None
    tmp = _temp_name(path, suffix)
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o666)
    try:
        if keep_mode is not None:
            os.fchmod(fd, keep_mode)
        with os.fdopen(fd, mode, encoding=(encoding or "utf-8") if mode == "w" else None) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.lexists(tmp):
            os.unlink(tmp)
        raise


def remove_orphans(folder: str | os.PathLike[str], suffix: str, age: float = ORPHAN_AGE) -> list[Path]:
    """Delete the temporary files of :func:`atomic_write` in ``folder`` older than ``age`` seconds.

    Only regular files (not symlinks) named ``.<name>.<12 hex digits><suffix>`` and owned by this
    user are removed; returns what was removed. Errors (a file removed meanwhile) are ignored.
    """
    if not suffix or "/" in suffix:
        raise ValueError(f"suffix must be a non-empty file name suffix, got {suffix!r}")
    removed = []
    now = time.time()
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        name = entry.name
        if not (name.startswith(".") and name.endswith(suffix)):
            continue
        token = name[: -len(suffix)].rsplit(".", 1)[-1]
        if len(token) != 12 or any(c not in "0123456789abcdef" for c in token):
            continue
        try:
            st = entry.stat(follow_symlinks=False)
            if (stat.S_ISREG(st.st_mode) and st.st_uid == os.geteuid()
                    and now - st.st_mtime > age):
                os.unlink(entry.path)
                removed.append(Path(entry.path))
        except OSError:
            continue
    return removed
