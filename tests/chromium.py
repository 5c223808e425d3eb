"""Debian's Chromium, as the tests that open a page the way a reader's or a teacher's browser does launch it
(Playwright): the one binary and the one set of flags of ``tests/app/`` and ``tests/book/test_pages.py``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest

#: Debian's Chromium (``apt-get install -y chromium``), the browser every such test drives.
CHROMIUM = Path("/usr/bin/chromium")
#: Headless, no sandbox (CI runs as root), software rendering, and nothing that reaches the network on
#: its own (the book and the app must work offline: a request that leaves 127.0.0.1 is a failure).
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run"]
#: The flag that lets a page play sound without a click first (the microphone's and the robot's voice tests).
AUTOPLAY = "--autoplay-policy=no-user-gesture-required"


def launch(pw: Any, *extra: str) -> Any:
    """Chromium launched by Playwright ``pw`` with :data:`CHROMIUM_FLAGS` and ``extra`` flags."""
    return pw.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=[*CHROMIUM_FLAGS, *extra])


def require_chromium() -> None:
    """Skip the calling test when :data:`CHROMIUM` is not installed — fail it on CI (``$CI`` set), where
    ``.ci/run`` installs it."""
    if CHROMIUM.exists():
        return
    if os.environ.get("CI"):
        pytest.fail(f"{CHROMIUM} is missing on CI: install it with apt-get install -y chromium")
    pytest.skip(f"{CHROMIUM} not installed (apt-get install -y chromium)")
