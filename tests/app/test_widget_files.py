"""The teaching panel's files when something goes wrong (amd.app.widgets; "Trust, second pass" 1, 4): no
silent failure — a broken file or an unexpected error is said and changes nothing — and a session in a
read-only place opens read-only and continues as a copy."""

from __future__ import annotations

import errno
import os
import struct
import zipfile
from pathlib import Path

import pytest

from amd.app.widgets import TeachingPanel, continue_as_copy, continue_session, load_session
from amd.teaching.lock import lock_path, read_lock
from amd.teaching.session import Session
from amd.teaching.store import shown_path

pytestmark = pytest.mark.usefixtures("fallback_folder")


def _broken(src: Path, dst: Path, how: str) -> Path:
    """A copy of session file ``src`` that escaped SessionFileError before: a .npy header cut short
    (tokenize.TokenError) or a member flagged encrypted (RuntimeError)."""
    if how == "header":
        header = "{'descr': '<f8', 'fortran_order': False, 'shape': (10,"
        cut = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header) + 1) + header.encode() + b"\n" + b"\0" * 80
        with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
            for item in zin.infolist():
                zout.writestr(item, cut if item.filename == "start_point.npy" else zin.read(item))
        return dst
    raw = bytearray(src.read_bytes())
    at = raw.find(b"PK\x01\x02")
    while at >= 0:  # every entry of the central directory: encrypted
        struct.pack_into("<H", raw, at + 8, 0x1)
        at = raw.find(b"PK\x01\x02", at + 1)
    dst.write_bytes(bytes(raw))
    return dst


@pytest.mark.parametrize("how", ["header", "encrypted"])
@pytest.mark.parametrize("action", ["load", "continue"])
def test_load_and_continue_of_a_broken_file_say_why_and_change_nothing(panel: TeachingPanel, tmp_path: Path,
                                                                       how: str, action: str) -> None:
    """Load or Continue of such a file raised out of the button callback: the page showed nothing."""
    panel.buttons["Good"].click()
    _broken(tmp_path / panel.file, tmp_path / "broken.npz", how)
    session, file = panel.session, panel.file
    if action == "load":
        panel.path.value = "broken"
        assert panel.load_button.click() is None and panel.session is session
    else:
        panel.recent.options = [("broken", "broken.npz")]
        panel.recent.value = "broken.npz"
        panel.continue_button.click()
    assert panel.session is session and panel.file == file
    assert f"Could not {action}" in panel.message.value
    assert ("broken .npy header" if how == "header" else "is encrypted") in panel.message.value
    assert read_lock(lock_path(tmp_path / "broken.npz")) is None  # its lock was not kept
    panel.buttons["Good"].click()
    assert Session.load(tmp_path / file).iteration == 2  # the panel goes on with its own file


def test_an_unexpected_exception_in_a_file_callback_is_said(panel: TeachingPanel, tmp_path: Path,
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """Whatever a loader or the folder listing raises, the message says it (never silent)."""
    import amd.app.session_files as files

    panel.buttons["Good"].click()
    panel.save_button.click()  # a second file to load
    other = tmp_path / "other.npz"
    panel.session.save(other)

    def boom(*args: object, **kwargs: object) -> None:
        raise ZeroDivisionError("a bug\nin the loader")

    monkeypatch.setattr(files.Session, "load", boom)
    session = panel.session
    panel.path.value = "other"
    assert load_session(panel) is False and panel.session is session
    assert "Could not load: other.npz could not be read (ZeroDivisionError: a bug in the loader)" \
        in panel.message.value
    assert read_lock(lock_path(other)) is None
    monkeypatch.setattr(files, "recent_sessions", boom)
    panel.update_recent()
    assert panel.message.value == "Could not list the recent sessions: a bug in the loader (ZeroDivisionError)."
    monkeypatch.setattr(files, "_adopt", boom)
    assert continue_session(panel) is None and "Could not continue: a bug" in panel.message.value


@pytest.mark.parametrize("action", ["load", "continue"])
def test_a_session_in_a_read_only_folder_opens_read_only_and_continues_as_a_copy(
        class_folder: tuple[Path, Path, str], action: str) -> None:
    """Load and Continue failed creating the lock ("Read-only file system: ….lock")."""
    folder, mine, name = class_folder
    before = (folder / name).read_bytes()
    p = TeachingPanel(target="a", seed=0, progress=False, folder=folder)
    try:
        assert p.write_folder == mine and "read-only here" in p.folder_label.value  # its own file: mine
        assert p.recent.value == name
        if action == "load":
            p.path.value = name
            assert load_session(p) is True
        else:
            assert continue_session(p) is True
        assert p.read_only == folder / name and p.session.iteration == 3
        message = p.message.value
        assert f"Opened {name} read-only at iteration 3" in message and "cannot be written here" in message
        assert "will not autosave" in message and f"saves it in <code>{shown_path(mine)}</code>" in message
        assert "Continue as a copy" in p.buttons and p.copy_button.layout.display is None
        p.buttons["Good"].click()  # taught read-only: not saved, and the page says so
        assert p.session.iteration == 4 and "Not saved: student.npz is open read-only" in p.message.value
        assert (folder / name).read_bytes() == before and not list(mine.glob("*.npz"))
        p.buttons["Continue as a copy"].click()
        copy = mine / p.file
        assert p.read_only is None and p.write_folder == mine and Session.load(copy).iteration == 4
        assert f"Continuing a copy of {name} as {p.file} in <code>{shown_path(mine)}</code> at iteration 4" in p.message.value
        p.buttons["Bad"].click()  # and it autosaves from now on
        assert Session.load(copy).iteration == 5 and (folder / name).read_bytes() == before
        assert [r.reward for r in Session.load(copy).history] == [1, 0, -1, 1, -1]
        assert any(label.startswith(p.file) and f"(in {shown_path(mine)})" in label for label, _ in p.recent.options)
    finally:
        p.close()
    reloaded = TeachingPanel(target="a", seed=0, progress=False, folder=folder)  # after a reload
    try:
        assert reloaded.recent.value == str(copy)  # the copy is the newest session
        assert continue_session(reloaded) is True and reloaded.read_only is None
        assert reloaded.session.iteration == 5 and reloaded.file == copy.name
    finally:
        reloaded.close()


def test_a_read_only_lock_error_is_told_apart(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """EROFS (a read-only mount; not reproducible without privileges) opens read-only as EACCES does."""
    import amd.teaching.lock as lock

    monkeypatch.setenv("AMD_SESSIONS_FALLBACK_DIR", str(tmp_path / "mine"))
    folder = tmp_path / "ro"
    folder.mkdir()
    Session(target="a", seed=1).save(folder / "s.npz")
    p = TeachingPanel(target="a", seed=0, progress=False, folder=folder, write_folder=tmp_path / "mine")
    real_open = os.open

    def read_only_open(path: object, flags: int, *args: object) -> int:
        if str(path).startswith(str(folder)) and flags & os.O_CREAT:
            raise OSError(errno.EROFS, "Read-only file system", str(path))
        return real_open(path, flags, *args)

    monkeypatch.setattr(lock.os, "open", read_only_open)
    try:
        p.path.value = "s"
        assert load_session(p) is True and p.read_only == folder / "s.npz"
        assert "(Read-only file system)" in p.message.value
        assert continue_as_copy(p) is True and p.write_folder == tmp_path / "mine"
    finally:
        p.close()
