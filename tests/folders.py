"""A folder made read-only for real, and writable again: for the tests of a session in a class's
read-only folder (``tests/app/test_widget_files.py``, ``tests/app/test_browser_trust.py``)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest


def make_read_only(folder: Path) -> str:
    """Make ``folder`` read-only for this process and its children, really: mode 0555 for a user, the
    immutable flag for root (whom modes do not stop); returns how (for :func:`make_writable`), or skips."""
    if os.geteuid() != 0:
        folder.chmod(0o555)
        return "chmod"
    if shutil.which("chattr") and subprocess.run(["chattr", "+i", str(folder)], capture_output=True).returncode == 0:
        return "chattr"
    pytest.skip("cannot make a folder read-only for root here (no chattr +i)")


def make_writable(folder: Path, how: str) -> None:
    """Undo :func:`make_read_only` (``how``: what it returned)."""
    if how == "chattr":
        subprocess.run(["chattr", "-i", str(folder)], check=True)
    else:
        folder.chmod(0o755)
