"""The sessions folder (amd.teaching.store): names, and where to save when the folder is read-only."""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
from pathlib import Path
from typing import Iterator

import pytest

from amd.teaching import store
from amd.teaching.store import can_write, check_name, is_read_only_error, sessions_dir, writable_dir


@pytest.fixture
def read_only(tmp_path: Path) -> Iterator[Path]:
    """A folder this process cannot write: mode 0555 for a user, the immutable flag for root."""
    folder = tmp_path / "ro"
    folder.mkdir()
    if os.geteuid() != 0:
        folder.chmod(0o555)
        yield folder
        folder.chmod(0o755)
        return
    if not shutil.which("chattr") or subprocess.run(["chattr", "+i", str(folder)], capture_output=True).returncode:
        pytest.skip("cannot make a folder read-only for root here (no chattr +i)")
    yield folder
    subprocess.run(["chattr", "-i", str(folder)], check=True)


@pytest.fixture
def no_user_folders(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The user's sessions folder and the temporary directory, both under tmp_path."""
    monkeypatch.delenv(store.FALLBACK_DIR_ENV, raising=False)
    monkeypatch.setattr(store, "_user_sessions_dir", lambda: tmp_path / "user" / "sessions")
    monkeypatch.setattr(store.tempfile, "gettempdir", lambda: str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    return tmp_path


def test_check_name() -> None:
    assert check_name("lesson") == "lesson.npz" and check_name(" a-b_c.1 ") == "a-b_c.1.npz"
    for bad in ("../x", "a/b", ".hidden", "", "x" * 120):
        with pytest.raises(ValueError, match="name must be a file name"):
            check_name(bad)


def test_can_write_tries_and_leaves_nothing(tmp_path: Path, read_only: Path) -> None:
    assert can_write(tmp_path) and list(tmp_path.iterdir()) == [read_only]
    assert not can_write(read_only) and not can_write(tmp_path / "missing")


def test_is_read_only_error() -> None:
    for code in (errno.EROFS, errno.EACCES, errno.EPERM):
        assert is_read_only_error(OSError(code, "x"))
    assert not is_read_only_error(OSError(errno.ENOENT, "x")) and not is_read_only_error(ValueError("x"))


def test_a_writable_folder_is_its_own_place(tmp_path: Path) -> None:
    assert writable_dir(tmp_path) == tmp_path.absolute()


def test_a_read_only_folder_saves_in_the_fallback_then_the_users_folder(
        read_only: Path, no_user_folders: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(store.FALLBACK_DIR_ENV, str(no_user_folders / "chosen"))
    assert writable_dir(read_only) == no_user_folders / "chosen" and (no_user_folders / "chosen").is_dir()
    monkeypatch.delenv(store.FALLBACK_DIR_ENV)
    user = no_user_folders / "user" / "sessions"
    assert writable_dir(read_only) == user and (user.stat().st_mode & 0o777) == 0o700


def test_the_temporary_fallback_must_be_private(read_only: Path, no_user_folders: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    """A folder in a shared temporary directory that is a symlink, or open to others, is not used:
    another user could have made it to read the sessions."""
    monkeypatch.setattr(store, "_user_sessions_dir", lambda: read_only / "sessions")  # cannot be made
    private = no_user_folders / "tmp" / f"amd-sessions-{os.getuid()}"
    assert writable_dir(read_only) == private and (private.stat().st_mode & 0o777) == 0o700
    private.chmod(0o777)
    with pytest.raises(OSError, match="no folder to save sessions in"):
        writable_dir(read_only)
    private.rmdir()
    (no_user_folders / "elsewhere").mkdir(mode=0o700)
    private.symlink_to(no_user_folders / "elsewhere")
    with pytest.raises(OSError, match="no folder to save sessions in"):
        writable_dir(read_only)


def test_sessions_dir_in_a_read_only_place_is_returned_not_raised(read_only: Path,
                                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(store.SESSIONS_DIR_ENV, str(read_only / "sessions"))
    assert sessions_dir() == read_only / "sessions" and not (read_only / "sessions").exists()


def test_shown_path_names_the_home_directory_as_a_tilde(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    home = tmp_path / "reader"
    monkeypatch.setenv("HOME", str(home))
    assert store.shown_path(home / ".local" / "share" / "amd" / "sessions") == "~/.local/share/amd/sessions"
    assert store.shown_path(home) == "~"
    assert store.shown_path(tmp_path / "class") == str(tmp_path / "class")  # not under the home: in full
    assert store.shown_path(tmp_path / "reader-2") == str(tmp_path / "reader-2")  # a sibling is not inside
