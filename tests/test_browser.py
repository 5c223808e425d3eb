"""The teaching app in a real browser: Voilà on 127.0.0.1, Debian's Chromium driven by Playwright.

Clicks Good, No reward and Bad and checks that the status line updates and that an ``<audio>``
element for each new attempt appears (and decodes), double-clicks Good and checks that one reward is
applied, saves the session and compares it with a script giving the same rewards; saves a screenshot
to ``artifacts/teach_app.png``. Without
``/usr/bin/chromium`` the test is skipped locally and fails under CI (``CI`` set).
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import TYPE_CHECKING, Iterator

import numpy as np
import pytest

from amd.app.server import SESSION_FILE_ENV, free_port, start, wait_for_port
from amd.teaching.session import DEFAULT_DURATION, Session

if TYPE_CHECKING:
    from playwright.sync_api import Page

pytestmark = pytest.mark.browser

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run"]
ARTIFACTS = Path(__file__).resolve().parent.parent / "artifacts"
#: Kernel start plus the first execution of the notebook (imports, first synthesis) may be slow on CI.
STARTUP_MS = 180_000
STEP_MS = 30_000
#: Resolves to the duration (s) of an <audio> element once the browser has decoded its header.
LOADED_DURATION_JS = """a => new Promise((resolve, reject) => {
    if (a.readyState >= 1) { resolve(a.duration); return; }
    a.addEventListener("loadedmetadata", () => resolve(a.duration));
    a.addEventListener("error", () => reject(new Error("audio error " + (a.error && a.error.code))));
    a.load();
})"""


def _require_chromium() -> None:
    if CHROMIUM.exists():
        return
    if os.environ.get("CI"):
        pytest.fail(f"{CHROMIUM} is missing on CI: install it with apt-get install -y chromium")
    pytest.skip(f"{CHROMIUM} not installed (apt-get install -y chromium)")


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Path, Path]]:
    """The Voilà app on a free 127.0.0.1 port; yields its URL, the session file it saves to and its log."""
    _require_chromium()
    tmp = tmp_path_factory.mktemp("teach-app")
    session_file = tmp / "browser-session.npz"
    port = free_port()
    with open(tmp / "voila.log", "wb") as log:
        process = start(port, env={SESSION_FILE_ENV: str(session_file)}, stdout=log, stderr=log)
    try:
        if not wait_for_port(port, timeout=STARTUP_MS / 1000, process=process):
            pytest.fail("Voila did not open its port:\n" + (tmp / "voila.log").read_text(errors="replace"))
        yield f"http://127.0.0.1:{port}/", session_file, tmp / "voila.log"
    finally:
        process.terminate()
        try:
            process.wait(timeout=15)
        except Exception:
            process.kill()
            process.wait()


def test_click_good_no_reward_bad_in_chromium(app: tuple[str, Path, Path]) -> None:
    from playwright.sync_api import Error as PlaywrightError
    from playwright.sync_api import sync_playwright

    url, session_file, log = app
    ARTIFACTS.mkdir(exist_ok=True)
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_FLAGS)
        page = browser.new_page(viewport={"width": 1100, "height": 1000})
        try:
            _teach_in_browser(page, url)
        except (AssertionError, PlaywrightError) as exc:
            try:
                page.screenshot(path=str(ARTIFACTS / "teach_app_failure.png"), full_page=True)
            except PlaywrightError:
                pass
            tail = log.read_text(errors="replace")[-3000:]
            raise AssertionError(f"{exc}\n--- screenshot: artifacts/teach_app_failure.png; "
                                 f"end of the Voila log:\n{tail}") from exc
        finally:
            browser.close()
    # What the browser taught is what a script giving the same rewards gets.
    saved = Session.load(session_file)
    script = Session(target="a", seed=0)
    for r in ("good", "none", "bad", "good"):
        script.reward(r)
    assert [int(h.reward) for h in saved.history] == [1, 0, -1, 1]
    np.testing.assert_array_equal(saved.attempt, script.attempt)


def _teach_in_browser(page: "Page", url: str) -> None:
    """Open the app, give three rewards and a double click, save; assert what the page shows."""
    from playwright.sync_api import expect

    page.goto(url, timeout=STARTUP_MS)
    panel = page.locator(".amd-teaching-panel")
    status = panel.get_by_text(re.compile(r"^Iteration \d+ "))
    expect(status).to_have_text(re.compile(r"^Iteration 0 "), timeout=STARTUP_MS)
    expect(panel.locator('audio[data-label="attempt 0"]')).to_have_count(1, timeout=STEP_MS)
    for n, label in enumerate(("Good", "No reward", "Bad"), start=1):
        panel.get_by_role("button", name=label, exact=True).click()
        expect(status).to_have_text(re.compile(rf"^Iteration {n} "), timeout=STEP_MS)
        audio = panel.locator(f'audio[data-label="attempt {n}"]')
        expect(audio).to_have_count(1, timeout=STEP_MS)
        assert audio.get_attribute("autoplay") is not None
        assert audio.get_attribute("src").startswith("data:audio/wav;base64,")
    expect(status).to_contain_text("rewards given: 1 Good, 1 No reward, 1 Bad")
    duration = audio.evaluate(LOADED_DURATION_JS)
    assert duration == pytest.approx(DEFAULT_DURATION, abs=0.01)  # the browser decodes the WAV
    # A double click on Good rewards attempt 3 once; the second click is refused.
    panel.get_by_role("button", name="Good", exact=True).dblclick()
    expect(panel.get_by_text(re.compile("^Ignored a second Good for attempt 3"))).to_have_count(
        1, timeout=STEP_MS)
    expect(status).to_contain_text("Iteration 4 ")
    expect(status).to_contain_text("rewards given: 2 Good, 1 No reward, 1 Bad")
    panel.get_by_role("button", name="Save", exact=True).click()
    expect(panel.get_by_text(re.compile("^Saved 4 rewards"))).to_have_count(1, timeout=STEP_MS)
    page.screenshot(path=str(ARTIFACTS / "teach_app.png"), full_page=True)
