"""Fixtures of the app's tests: a teaching panel, where a panel saves when its folder cannot be written, and a
class's read-only sessions folder."""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import pytest

from amd.app.widgets import TeachingPanel
from amd.teaching.session import Session
from folders import make_read_only, make_writable  # tests/folders.py


@pytest.fixture
def fallback_folder(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Where a panel saves when its folder cannot be written: never the user's own data folder."""
    folder = tmp_path_factory.mktemp("fallback")
    monkeypatch.setenv("AMD_SESSIONS_FALLBACK_DIR", str(folder))
    return folder


@pytest.fixture
def panel(tmp_path: Path) -> Iterator[TeachingPanel]:
    """A panel teaching /a/ (seed 0, no progress view) that saves in the test's own folder."""
    p = TeachingPanel(target="a", seed=0, progress=False, folder=tmp_path)
    yield p
    p.close()


@pytest.fixture
def class_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[tuple[Path, Path, str]]:
    """A sessions folder holding one session of 3 rewards, read-only; and the user's writable folder."""
    folder, mine = tmp_path / "class", tmp_path / "mine"
    folder.mkdir()
    s = Session(target="a", seed=1)
    for r in (1, 0, -1):
        s.reward(r)
    s.save(folder / "student.npz")
    how = make_read_only(folder)
    monkeypatch.setenv("AMD_SESSIONS_FALLBACK_DIR", str(mine))
    yield folder, mine, "student.npz"
    make_writable(folder, how)
