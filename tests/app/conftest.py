"""Fixtures of the app's tests: a teaching panel, and where a panel saves when its folder cannot be written."""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import pytest

from amd.app.widgets import TeachingPanel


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
