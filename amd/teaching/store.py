"""Where the teaching app keeps its sessions: one folder, files named by the panel, never a path.

The folder is :func:`sessions_dir`: ``$AMD_SESSIONS_DIR`` if set (tests, a class's shared
folder), else ``<user data dir>/amd/sessions`` (``platformdirs``; ``~/.local/share/amd/sessions`` on
Linux), created with mode 0700. The app's *File* field takes a **name** (:func:`check_name`:
letters, digits, ``-``, ``_`` and ``.``, no separators, at most 100 characters, ``.npz`` appended
if missing), so a browser can neither write nor probe any other path. Each new panel gets a fresh
unique name (:func:`new_name`); :func:`recent_sessions` lists the newest session files for the
panel's *Continue* button.

A sessions folder may be read-only (a class's folder mounted read-only, another user's files):
:func:`can_write` tries, :func:`writable_dir` finds where a panel can save instead —
``$AMD_SESSIONS_FALLBACK_DIR``, else the user's own sessions folder, else a private folder in the
temporary directory — and :func:`is_read_only_error` tells such a refusal from other errors.
Book: Chapter 7.
"""

from __future__ import annotations

import errno
import os
import re
import secrets
import stat
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import platformdirs

from amd.teaching.session import session_summary

__all__ = ["newest_files", "SESSIONS_DIR_ENV", "FALLBACK_DIR_ENV", "SUFFIX", "MAX_NAME_LENGTH", "sessions_dir", "check_name",
           "new_name", "session_path", "SessionEntry", "recent_sessions", "can_write", "writable_dir",
           "is_read_only_error", "shown_path"]

#: Environment variable that overrides the sessions folder.
SESSIONS_DIR_ENV = "AMD_SESSIONS_DIR"
#: Environment variable naming where sessions are saved when the sessions folder cannot be written.
FALLBACK_DIR_ENV = "AMD_SESSIONS_FALLBACK_DIR"
#: The errors of a place that cannot be written (read-only file system, no permission).
_READ_ONLY_ERRNOS = frozenset({errno.EROFS, errno.EACCES, errno.EPERM})
#: Suffix of session files.
SUFFIX = ".npz"
#: Longest name accepted by :func:`check_name` (suffix included).
MAX_NAME_LENGTH = 100
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")


def sessions_dir(create: bool = True) -> Path:
    """The sessions folder (absolute); created (mode 0700) when ``create`` (a folder that cannot be
    created, on a read-only file system, is returned as it is: the panel opens its sessions read-only)."""
    override = os.environ.get(SESSIONS_DIR_ENV)
    folder = Path(override).expanduser() if override else _user_sessions_dir()
    folder = folder.absolute()
    if create:
        try:
            folder.mkdir(parents=True, exist_ok=True, mode=0o700)
        except OSError as exc:
            if not is_read_only_error(exc):
                raise
    return folder


def _user_sessions_dir() -> Path:
    return platformdirs.user_data_path("amd") / "sessions"


def shown_path(path: str | os.PathLike[str]) -> str:
    """A folder or file as the panels name it to a person: under the home directory as ``~/…``
    (``~/.local/share/amd/sessions`` on Linux), so that a page or a screenshot shown to a class names
    no user; elsewhere in full."""
    p = Path(path)
    try:
        rel = p.relative_to(Path.home())
    except (ValueError, RuntimeError):  # not under the home directory, or no home directory
        return str(p)
    return "~" if rel == Path(".") else f"~/{rel.as_posix()}"


def is_read_only_error(exc: BaseException) -> bool:
    """Whether ``exc`` says a place cannot be written (``EROFS``, ``EACCES``, ``EPERM``)."""
    return isinstance(exc, OSError) and exc.errno in _READ_ONLY_ERRNOS


def can_write(folder: str | os.PathLike[str]) -> bool:
    """Whether a file can be created in ``folder`` now: tried with a temporary file, since mode bits
    do not tell a read-only mount (or, for root, anything) apart."""
    try:
        fd, name = tempfile.mkstemp(prefix=".amd-write-test-", dir=folder)
    except OSError:
        return False
    os.close(fd)
    try:
        os.unlink(name)
    except OSError:
        pass
    return True


def _private_dir(folder: Path) -> bool:
    """Create ``folder`` (mode 0700) if needed; whether it is a folder of this user that only this
    user can enter (not a symlink: a shared temporary directory can hold someone else's)."""
    try:
        folder.mkdir(parents=True, exist_ok=True, mode=0o700)
        st = os.lstat(folder)
    except OSError:
        return False
    mine = not hasattr(os, "getuid") or st.st_uid == os.getuid()
    return stat.S_ISDIR(st.st_mode) and mine and not st.st_mode & 0o077


def writable_dir(folder: str | os.PathLike[str] | None = None) -> Path:
    """``folder`` (default :func:`sessions_dir`) if it can be written, else where its sessions can be
    saved instead: ``$AMD_SESSIONS_FALLBACK_DIR``, the user's own sessions folder
    (``platformdirs``), or ``<temporary directory>/amd-sessions-<user id>``, the first that can be
    created and written (the last two private to the user).

    Raises
    ------
    OSError
        If none of them can be written.
    """
    base = sessions_dir() if folder is None else Path(folder).absolute()
    if can_write(base):
        return base
    override = os.environ.get(FALLBACK_DIR_ENV)
    candidates = [Path(override).expanduser().absolute()] if override else []
    user = getattr(os, "getuid", lambda: "user")()
    candidates += [_user_sessions_dir().absolute(), Path(tempfile.gettempdir()) / f"amd-sessions-{user}"]
    for k, place in enumerate(candidates):
        if place == base:
            continue
        if override and k == 0:  # the user's choice: created if missing, its mode left as it is
            try:
                place.mkdir(parents=True, exist_ok=True, mode=0o700)
            except OSError:
                continue
        elif not _private_dir(place):
            continue
        if can_write(place):
            return place
    raise OSError(errno.EROFS, f"no folder to save sessions in: {str(base)!r} and "
                               f"{', '.join(repr(str(c)) for c in candidates)} cannot be written")


def check_name(name: object) -> str:
    """A valid session file name (``.npz`` appended if missing).

    Raises
    ------
    TypeError
        If ``name`` is not a string.
    ValueError
        If it is empty, too long, starts with a dot or contains anything but letters, digits,
        ``-``, ``_`` and ``.`` (so no ``/``, ``..`` or other path).
    """
    if not isinstance(name, str):
        raise TypeError(f"name must be a string, got {type(name).__name__}")
    name = name.strip()
    if not name.endswith(SUFFIX):
        name += SUFFIX
    if not _NAME.fullmatch(name) or ".." in name or len(name) > MAX_NAME_LENGTH:
        raise ValueError(f"name must be a file name of at most {MAX_NAME_LENGTH} characters: letters, "
                         "digits, '-', '_' and '.', starting with a letter or digit, no '/' or '..'; "
                         f"got {name[:MAX_NAME_LENGTH + 10]!r}")
    return name


def new_name(now: float | None = None) -> str:
    """A fresh unique name: ``session-YYYYmmdd-HHMMSS-<6 hex>.npz`` (local time)."""
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(time.time() if now is None else now))
    return f"session-{stamp}-{secrets.token_hex(3)}{SUFFIX}"


def session_path(name: str, folder: str | os.PathLike[str] | None = None) -> Path:
    """``folder / check_name(name)`` (default folder :func:`sessions_dir`)."""
    base = sessions_dir() if folder is None else Path(folder)
    return base / check_name(name)


@dataclass(frozen=True)
class SessionEntry:
    """One session file of the folder: its name, modification time and rewards given."""

    name: str
    mtime: float
    rewards: int
    target: str | None
    learner: str

    @property
    def label(self) -> str:
        """``name — N rewards, /a/, dudc, HH:MM`` for a menu."""
        target = "no target" if self.target is None else f"/{self.target}/"
        when = time.strftime("%d %b %H:%M", time.localtime(self.mtime))
        return f"{self.name} — {self.rewards} rewards, {target}, {self.learner}, {when}"


def newest_files(folder: Path, accept: Callable[[str], bool]) -> list[tuple[float, str]]:
    """``(mtime, name)`` of the regular files of ``folder`` (symlinks skipped) whose name ``accept``
    takes, newest first; empty if the folder cannot be read."""
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return []
    found = []
    for entry in entries:
        if not accept(entry.name):
            continue
        try:
            st = entry.stat(follow_symlinks=False)
        except OSError:
            continue
        if stat.S_ISREG(st.st_mode):
            found.append((st.st_mtime, entry.name))
    return sorted(found, reverse=True)


def recent_sessions(folder: str | os.PathLike[str] | None = None, limit: int = 10) -> list[SessionEntry]:
    """The newest session files of ``folder`` (regular files only, symlinks skipped), newest first.

    At most the 200 newest ``*.npz`` files are opened (only their ``session.json``).
    """
    base = sessions_dir() if folder is None else Path(folder)
    candidates = newest_files(base, lambda name: name.endswith(SUFFIX) and bool(_NAME.fullmatch(name)))
    out = []
    for mtime, name in candidates[:200]:
        meta = session_summary(base / name)
        if meta is None or type(meta.get("attempt_id")) is not int:
            continue
        target = meta.get("target")
        out.append(SessionEntry(name, mtime, meta["attempt_id"], target if isinstance(target, str) else None,
                                str(meta.get("learner", "?"))))
        if len(out) >= limit:
            break
    return out
