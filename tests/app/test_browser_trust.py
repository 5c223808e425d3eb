"""The teaching app as a person meets it when something is wrong ("Trust, second pass", items 2 and
4), in Debian's Chromium driven by Playwright: the session app (``app/session.ipynb``) on 127.0.0.1.

* Limited to 2 sessions, a third tab reads why it cannot teach, what to do and when it tries again
  (not a bare "503: Service Unavailable"); once the first tab's browser is killed (SIGKILL: no unload
  event, no beacon), that third tab gets a panel by itself within a minute of the release of a gone
  page's kernel. The server releases it after :data:`GONE` seconds, the app's ``page_gone_timeout``
  set shorter than its default (60 s, whose wording "about a minute" tests/app/test_server.py
  checks): the same release, the same retries of the page, sooner.
* Sessions in a folder that cannot be written: Load and Continue open them read-only, the page says
  why it will not autosave, and Continue as a copy saves the session, with the rewards given since,
  in the user's writable folder.

Screenshots go to ``artifacts/trust_*.png``. Without ``/usr/bin/chromium`` the tests are skipped
locally and fail under CI (``CI`` set).
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import time
from pathlib import Path
from typing import Iterator

import pytest

from amd.app.server import app_url, free_port, new_token, start, stop, wait_for_port, wait_until_ready
from amd.teaching.session import Session
from chromium import CHROMIUM, CHROMIUM_FLAGS, launch, require_chromium  # tests/chromium.py

pytestmark = pytest.mark.browser

_ROOT = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").is_file())
SESSION_APP = _ROOT / "app" / "session.ipynb"
ARTIFACTS = _ROOT / "artifacts"
STARTUP_MS = 180_000
STEP_MS = 30_000
#: Seconds before the server releases a gone page's kernel (``page_gone_timeout``; the app's default
#: is 60). Longer than the page's heartbeat (every 15 s, :data:`amd.app.routes.HEARTBEAT_S`), so a
#: page still connecting on a busy machine keeps its kernel by its heartbeat, as at the default.
GONE = 20
#: What "a new tab gets a panel within a minute of the release" allows, from the kill to the panel on
#: the page (at the default release, 60 s, this was the issue's 2 minutes).
FREED_WITHIN_S = GONE + 60


@contextlib.contextmanager
def _app(tmp: Path, env: dict[str, str], **options: int) -> Iterator[tuple[str, Path]]:
    """The session app on a free port; yields its URL (with the token) and its log."""
    port, token = free_port(), new_token()
    log_path = tmp / "server.log"
    with open(log_path, "wb") as log:
        process = start(port, token, notebook=SESSION_APP, env=env, stdout=log, stderr=log,
                        server_options=options)
    try:
        if not wait_until_ready(port, token, STARTUP_MS / 1000, process):
            pytest.fail("the server did not start:\n" + log_path.read_text(errors="replace"))
        yield app_url(port, token), log_path
    finally:
        stop(process)


@contextlib.contextmanager
def _killable_chromium(pw: object, profile: Path) -> Iterator[tuple[object, subprocess.Popen]]:
    """A Chromium of its own process group (Playwright attached over CDP), so that the test can kill
    it as a crash would: SIGKILL, no unload event, no shutdown beacon."""
    port = free_port()
    proc = subprocess.Popen([str(CHROMIUM), *CHROMIUM_FLAGS, f"--remote-debugging-port={port}",
                             f"--user-data-dir={profile}", "about:blank"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        assert wait_for_port(port, timeout=60, process=proc), "Chromium did not open its debugging port"
        yield pw.chromium.connect_over_cdp(f"http://127.0.0.1:{port}"), proc
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)


def _status(page: object) -> object:
    return page.locator(".amd-teaching-panel").get_by_text(re.compile(r"^Iteration \d+ "))


def _panel_shown(page: object, url: str) -> None:
    from playwright.sync_api import expect

    page.goto(url, timeout=STARTUP_MS)
    expect(_status(page)).to_have_text(re.compile(r"^Iteration 0 "), timeout=STARTUP_MS)


def _shot(page: object, name: str) -> None:
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"{name}.png"), full_page=True)


def test_a_third_tab_is_told_the_app_is_full_and_gets_a_panel_once_a_browser_is_killed(tmp_path: Path) -> None:
    from playwright.sync_api import expect, sync_playwright

    require_chromium()
    env = {"AMD_SESSIONS_DIR": str(tmp_path / "sessions")}
    with _app(tmp_path, env, max_kernels=2, page_gone_timeout=GONE) as (url, log), sync_playwright() as pw:
        with _killable_chromium(pw, tmp_path / "profile") as (first, first_process):
            _panel_shown(first.contexts[0].new_page(), url)
            second = launch(pw)
            third = launch(pw)
            try:
                second_page = second.new_page()
                _panel_shown(second_page, url)
                page = third.new_page(viewport={"width": 900, "height": 700})
                response = page.goto(url, timeout=STARTUP_MS)
                assert response.status == 503
                heading = page.get_by_role("heading", name="The teaching app is full")
                expect(heading).to_be_visible()
                text = " ".join(page.inner_text("body").split())
                assert "Both places are taken" in text and "close a tab of the teaching app" in text
                assert "tries again by itself every 15 seconds" in text and f"about {GONE} seconds" in text
                assert "Service Unavailable" not in text
                _shot(page, "trust_full")
                os.killpg(first_process.pid, signal.SIGKILL)  # the first tab's browser crashes
                killed = time.monotonic()
                # the third tab, left alone, retries by itself and gets a panel
                expect(_status(page)).to_have_text(re.compile(r"^Iteration 0 "), timeout=FREED_WITHIN_S * 1000)
                freed = time.monotonic() - killed
                _shot(page, "trust_full_freed")
                # the second tab, open all along, still has its kernel: a reward is applied
                second_page.locator(".amd-teaching-panel").get_by_role("button", name="Good", exact=True).click()
                expect(_status(second_page)).to_have_text(re.compile(r"^Iteration 1 "), timeout=STEP_MS)
            finally:
                second.close()
                third.close()
    text = log.read_text(errors="replace")
    assert text.count("released kernel") == 1 and "Traceback" not in text, text[-3000:]  # the killed tab's only
    print(f"a new tab got a panel {freed:.0f} s after the first tab's browser was killed")
    assert GONE - 1 <= freed < FREED_WITHIN_S  # released no sooner than the server was told


def test_a_session_in_a_read_only_folder_opens_read_only_and_continues_as_a_copy(
        tmp_path: Path, class_folder: tuple[Path, Path, str]) -> None:
    from playwright.sync_api import expect, sync_playwright

    require_chromium()
    folder, mine, _ = class_folder
    before = (folder / "student.npz").read_bytes()
    env = {"AMD_SESSIONS_DIR": str(folder), "AMD_SESSIONS_FALLBACK_DIR": str(mine)}
    with _app(tmp_path, env) as (url, log), sync_playwright() as pw:
        browser = launch(pw)
        console: list[str] = []
        try:
            page = browser.new_page(viewport={"width": 1100, "height": 1100})
            page.on("console", lambda m: console.append(f"{m.type}: {m.text}")
                    if m.type in ("warning", "error") else None)
            _panel_shown(page, url)
            panel = page.locator(".amd-teaching-panel")
            expect(panel.get_by_text(re.compile(r"read-only here: its sessions open read-only"))).to_have_count(1)
            field = panel.locator("input[type=text]").first
            field.fill("student")
            field.press("Enter")
            panel.get_by_role("button", name="Load", exact=True).click()
            message = panel.get_by_text(re.compile(r"^Opened student\.npz read-only at iteration 3"))
            expect(message).to_have_count(1, timeout=STEP_MS)
            expect(message).to_contain_text("cannot be written here")
            expect(message).to_contain_text("so this session will not autosave")
            expect(_status(page)).to_have_text(re.compile(r"^Iteration 3 "))
            _shot(page, "trust_read_only")
            panel.get_by_role("button", name="Good", exact=True).click()
            expect(_status(page)).to_have_text(re.compile(r"^Iteration 4 "), timeout=STEP_MS)
            expect(panel.get_by_text(re.compile("Not saved: student.npz is open read-only"))).to_have_count(1)
            panel.get_by_role("button", name="Continue as a copy", exact=True).click()
            expect(panel.get_by_text(re.compile(r"^Continuing a copy of student\.npz as session-"))
                   ).to_have_count(1, timeout=STEP_MS)
            panel.get_by_role("button", name="Bad", exact=True).click()
            expect(_status(page)).to_have_text(re.compile(r"^Iteration 5 "), timeout=STEP_MS)
            _shot(page, "trust_read_only_copy")
            # a reload: Continue of the read-only session opens it read-only again
            _panel_shown(page, url)
            recent = panel.locator(".amd-recent select")
            option = next(o for o in recent.locator("option").all_text_contents() if o.startswith("student"))
            recent.select_option(label=option)
            panel.get_by_role("button", name="Continue", exact=True).click()
            expect(panel.get_by_text(re.compile(r"^Opened student\.npz read-only at iteration 3"))
                   ).to_have_count(1, timeout=STEP_MS)
        finally:
            browser.close()
    assert (folder / "student.npz").read_bytes() == before  # the read-only session is untouched
    copies = [p for p in mine.glob("session-*.npz") if Session.load(p).iteration == 5]
    assert len(copies) == 1 and [int(h.reward) for h in Session.load(copies[0]).history] == [1, 0, -1, 1, -1]
    assert console == [], "\n".join(console)
    assert "Traceback" not in log.read_text(errors="replace")
