"""The teaching app in a real browser: Voilà on 127.0.0.1, Debian's Chromium driven by Playwright.

Clicks Good, No reward and Bad and checks that the status line updates and that an ``<audio>``
element for each new attempt appears (and decodes), double-clicks Good and checks that one reward is
applied, saves the session under a name (a path is refused) and compares it with a script giving the
same rewards, with no request leaving 127.0.0.1 and no warning or error in the browser console; then teaches 20 rewards, opens a second tab (a file
of its own), reloads the first and continues it from iteration 20; a second tab asked to continue a session that
the first holds is refused and continues a copy. Screenshots go to
``artifacts/teach_app*.png``. Without
``/usr/bin/chromium`` the test is skipped locally and fails under CI (``CI`` set).
"""

from __future__ import annotations

import contextlib
import os
import re
from pathlib import Path
from typing import TYPE_CHECKING, Iterator

import numpy as np
import pytest

from amd.app.server import app_url, free_port, new_token, start, stop, wait_until_ready
from amd.teaching.session import DEFAULT_DURATION, Session
from chromium import launch, require_chromium  # tests/chromium.py

if TYPE_CHECKING:
    from playwright.sync_api import Page

pytestmark = pytest.mark.browser

#: The session panel's page (the app itself now raises the robot: tests/app/test_robot_app.py).
SESSION_APP = Path(__file__).resolve().parents[2] / "app" / "session.ipynb"
ARTIFACTS = Path(__file__).resolve().parents[2] / "artifacts"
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


def served(tmp_path_factory: pytest.TempPathFactory, name: str, notebook: Path | None = None,
           **options: object) -> Iterator[tuple[str, Path, Path]]:
    """Serve ``notebook`` (default the app's) on a free 127.0.0.1 port with a sessions folder of its
    own; yields its URL (with the token), the folder and the server's log (for a module fixture)."""
    require_chromium()
    tmp = tmp_path_factory.mktemp(name)
    folder = tmp / "sessions"
    port, token = free_port(), new_token()
    extra = {} if notebook is None else {"notebook": notebook}
    with open(tmp / "server.log", "wb") as log:
        process = start(port, token, env={"AMD_SESSIONS_DIR": str(folder)}, stdout=log, stderr=log,
                        **extra, **options)
    try:
        if not wait_until_ready(port, token, STARTUP_MS / 1000, process):
            pytest.fail("the server did not start:\n" + (tmp / "server.log").read_text(errors="replace"))
        yield app_url(port, token), folder, tmp / "server.log"
    finally:
        stop(process)


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Path, Path]]:
    """The session panel's page on a free 127.0.0.1 port: its URL (with the token), the sessions
    folder, its log."""
    yield from served(tmp_path_factory, "teach-app", SESSION_APP)


def _browser(pw: object) -> object:
    return launch(pw)


@contextlib.contextmanager
def _two_tabs() -> Iterator[tuple["Page", "Page"]]:
    """Two tabs of one Chromium window (one browser context, as a person opens a second tab).

    As a person does, the tests bring a tab to the front before they use it: Chromium throttles the
    timers of a tab in the background to one a second, which made every click there take 2-3 s."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = _browser(pw)
        try:
            context = browser.new_context(viewport={"width": 1100, "height": 1100})
            yield context.new_page(), context.new_page()
        finally:
            browser.close()


def _run(page: "Page", log: Path, name: str, body: object) -> None:
    from playwright.sync_api import Error as PlaywrightError

    try:
        body()
    except (AssertionError, PlaywrightError) as exc:
        try:
            page.screenshot(path=str(ARTIFACTS / f"{name}_failure.png"), full_page=True)
        except PlaywrightError:
            pass
        tail = log.read_text(errors="replace")[-3000:]
        raise AssertionError(f"{exc}\n--- screenshot: artifacts/{name}_failure.png; end of the server "
                             f"log:\n{tail}") from exc


def test_click_good_no_reward_bad_in_chromium(app: tuple[str, Path, Path]) -> None:
    from playwright.sync_api import sync_playwright

    url, folder, log = app
    ARTIFACTS.mkdir(exist_ok=True)
    with sync_playwright() as pw:
        browser = _browser(pw)
        page = browser.new_page(viewport={"width": 1100, "height": 1100})
        external: list[str] = []
        page.on("request", lambda r: external.append(r.url) if not r.url.startswith(
            ("http://127.0.0.1", "ws://127.0.0.1", "data:", "blob:")) else None)
        console: list[str] = []
        page.on("console", lambda m: console.append(f"{m.type}: {m.text}") if m.type in ("warning", "error")
                else None)
        try:
            _run(page, log, "teach_app", lambda: _teach_in_browser(page, url))
        finally:
            browser.close()
    assert external == []  # every asset is served locally (Font Awesome came from a CDN)
    # Issue #12: 13 "Unsatisfied version ... of shared singleton module" warnings per load, from lab
    # extensions built against a newer JupyterLab than Voilà's page (see requirements.txt).
    assert console == [], "the app's browser console has warnings or errors:\n" + "\n".join(console)
    # What the browser taught is what a script giving the same rewards gets (autosaved file).
    saved = Session.load(folder / "browser-test.npz")
    script = Session(target="a", seed=0)
    for r in ("good", "none", "bad", "good"):
        script.reward(r)
    assert [int(h.reward) for h in saved.history] == [1, 0, -1, 1]
    np.testing.assert_array_equal(saved.attempt, script.attempt)


def _status(page: "Page") -> object:
    return page.locator(".amd-teaching-panel").get_by_text(re.compile(r"^Iteration \d+ "))


def _open(page: "Page", url: str) -> None:
    from playwright.sync_api import expect

    page.bring_to_front()
    page.goto(url, timeout=STARTUP_MS)
    expect(_status(page)).to_have_text(re.compile(r"^Iteration 0 "), timeout=STARTUP_MS)


def _file_of(page: "Page") -> str:
    return page.locator(".amd-teaching-panel input[type=text]").first.input_value()


def test_reload_continues_and_two_tabs_keep_two_files(app: tuple[str, Path, Path]) -> None:
    """Issue #12 (11): 20 rewards, a reload, Continue: iteration 20 again; two tabs, two files."""
    from playwright.sync_api import expect

    url, folder, log = app
    names: dict[str, str] = {}  # the module's other tests share the server's folder: check these two
    ARTIFACTS.mkdir(exist_ok=True)
    with _two_tabs() as (tab1, tab2):

        def body() -> None:
            _open(tab1, url)
            panel = tab1.locator(".amd-teaching-panel")
            for n in range(1, 21):
                label = ("Good", "No reward", "Bad")[n % 3]
                panel.get_by_role("button", name=label, exact=True).click()
                expect(_status(tab1)).to_have_text(re.compile(rf"^Iteration {n} "), timeout=STEP_MS)
            first_file = names["first"] = _file_of(tab1)
            assert Session.load(folder / first_file).iteration == 20  # autosaved
            _open(tab2, url)  # a second tab: a fresh session with a file of its own
            second_file = names["second"] = _file_of(tab2)
            assert second_file != first_file
            tab2.locator(".amd-teaching-panel").get_by_role("button", name="Bad", exact=True).click()
            expect(_status(tab2)).to_have_text(re.compile(r"^Iteration 1 "), timeout=STEP_MS)
            tab1.bring_to_front()
            tab1.reload(timeout=STARTUP_MS)  # the reload used to reset to 0 and lose everything
            expect(_status(tab1)).to_have_text(re.compile(r"^Iteration 0 "), timeout=STARTUP_MS)
            recent = tab1.locator(".amd-teaching-panel .amd-recent select")
            options = recent.locator("option").all_text_contents()
            assert options[0].startswith(second_file) and any(o.startswith(first_file) for o in options)
            recent.select_option(label=next(o for o in options if o.startswith(first_file)))
            tab1.locator(".amd-teaching-panel").get_by_role("button", name="Continue", exact=True).click()
            expect(_status(tab1)).to_have_text(re.compile(r"^Iteration 20 "), timeout=STEP_MS)
            panel.get_by_role("button", name="Good", exact=True).click()
            expect(_status(tab1)).to_have_text(re.compile(r"^Iteration 21 "), timeout=STEP_MS)
            tab1.screenshot(path=str(ARTIFACTS / "teach_app_continued.png"), full_page=True)

        _run(tab1, log, "teach_app_reload", body)
    assert Session.load(folder / names["first"]).iteration == 21
    assert Session.load(folder / names["second"]).iteration == 1


def test_two_tabs_cannot_both_continue_one_file(app: tuple[str, Path, Path]) -> None:
    """Issue #12: Continue of one session in two tabs let both autosave to one file (last writer
    won). The second tab is told the file is open in the first and continues a copy instead."""
    from playwright.sync_api import expect

    url, folder, log = app
    names: dict[str, str] = {}
    with _two_tabs() as (tab1, tab2):

        def body() -> None:
            _open(tab1, url)
            panel1 = tab1.locator(".amd-teaching-panel")
            for n, label in enumerate(("Good", "Bad"), start=1):
                panel1.get_by_role("button", name=label, exact=True).click()
                expect(_status(tab1)).to_have_text(re.compile(rf"^Iteration {n} "), timeout=STEP_MS)
            first = names["first"] = _file_of(tab1)
            _open(tab2, url)
            panel2 = tab2.locator(".amd-teaching-panel")
            own = _file_of(tab2)
            recent = panel2.locator(".amd-recent select")
            option = next(o for o in recent.locator("option").all_text_contents() if o.startswith(first))
            assert option.replace("\xa0", " ").endswith("(open in another tab)")  # the menu says so
            recent.select_option(label=option)
            panel2.get_by_role("button", name="Continue", exact=True).click()
            # said while it waits for the other tab, not after a silent pause
            expect(panel2.get_by_text(re.compile(r"is open in another tab; waiting up to \d+ s in case that "
                                                 "tab is closing"))).to_have_count(1, timeout=STEP_MS)
            expect(panel2.get_by_text(re.compile(rf"^Could not continue: {re.escape(first)} is open in "
                                                 "another tab"))).to_have_count(1, timeout=STEP_MS)
            expect(_status(tab2)).to_have_text(re.compile(r"^Iteration 0 "))  # nothing changed
            assert _file_of(tab2) == own
            panel2.get_by_role("button", name="Continue as a copy", exact=True).click()
            expect(_status(tab2)).to_have_text(re.compile(r"^Iteration 2 "), timeout=STEP_MS)
            copy = names["copy"] = _file_of(tab2)
            assert copy not in (first, own)
            panel2.get_by_role("button", name="Good", exact=True).click()
            expect(_status(tab2)).to_have_text(re.compile(r"^Iteration 3 "), timeout=STEP_MS)
            tab1.bring_to_front()
            panel1.get_by_role("button", name="No reward", exact=True).click()
            expect(_status(tab1)).to_have_text(re.compile(r"^Iteration 3 "), timeout=STEP_MS)
            tab2.screenshot(path=str(ARTIFACTS / "teach_app_copy.png"), full_page=True)

        _run(tab2, log, "teach_app_two_tabs", body)
    # Each tab wrote only its own file: nothing was lost, nothing overwritten by the other tab.
    assert [int(h.reward) for h in Session.load(folder / names["first"]).history] == [1, -1, 0]
    assert [int(h.reward) for h in Session.load(folder / names["copy"]).history] == [1, -1, 1]


def _teach_in_browser(page: "Page", url: str) -> None:
    """Open the app, give three rewards and a double click, save; assert what the page shows."""
    from playwright.sync_api import expect

    _open(page, url)
    panel = page.locator(".amd-teaching-panel")
    status = _status(page)
    expect(panel.locator('audio[data-label="attempt 0"]')).to_have_count(1, timeout=STEP_MS)
    expect(panel.get_by_text(re.compile("^Sessions folder:"))).to_have_count(1)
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
    field = panel.locator("input[type=text]").first
    field.fill("/etc/passwd")
    field.press("Enter")
    panel.get_by_role("button", name="Save", exact=True).click()
    expect(panel.get_by_text(re.compile("^Could not save: name must be a file name"))).to_have_count(
        1, timeout=STEP_MS)
    field.fill("browser-test")
    field.press("Enter")
    panel.get_by_role("button", name="Save", exact=True).click()
    expect(panel.get_by_text(re.compile("^Saved 4 rewards to browser-test.npz"))).to_have_count(
        1, timeout=STEP_MS)
    page.screenshot(path=str(ARTIFACTS / "teach_app.png"), full_page=True)
