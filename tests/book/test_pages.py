"""Every page of the built (FAST) book as a reader's browser shows it: Debian's Chromium, Playwright.

The book that ``scripts/build_book.py --fast`` built (``artifacts/book-fast/_build/html``) is served
on 127.0.0.1 and every page is opened in one window at a laptop's size, one after another as a reader goes
from page to page (each process of the run has its window). A page fails on

* a console error or an uncaught exception (e.g. a script declared twice),
* a request answered 404 (or any error status), or a request that fails (the book must work offline),
* content wider than the content column: an element of the article that sticks out of it, or that
  hides part of its content behind a horizontal scrollbar (tables, figures, equations, code),
* a widget the page's saved state describes that is not drawn, or the widget manager's 3.7 MB of
  scripts on a page without widgets (``book/_ext/widget_scripts.py`` adds them where they are needed),
* a text drawing (a ``text`` block: the layers, the tree) whose lines the column wraps,
* an ``<audio>`` element without a name (``aria-label`` or a ``<figcaption>`` of its ``<figure>``),
  or one whose sound the browser cannot decode.

A full-page screenshot of every page goes to ``artifacts/screenshots/`` (kept by CI). Run after the
FAST build (``make test`` does); without that build the test is skipped locally and fails under CI.
"""

from __future__ import annotations

import functools
import http.server
import os
import threading
import time
from pathlib import Path
from typing import Iterator

import pytest

from chromium import launch, require_chromium  # tests/chromium.py

pytestmark = [pytest.mark.browser, pytest.mark.built_book]

ROOT = Path(__file__).resolve().parents[2]
#: The FAST book; AMD_BOOK_HTML=_build/html checks the full book instead (screenshots then go to
#: artifacts/screenshots-full/).
HTML = ROOT / os.environ.get("AMD_BOOK_HTML", "artifacts/book-fast/_build/html")
SCREENSHOTS = ROOT / "artifacts" / ("screenshots" if "AMD_BOOK_HTML" not in os.environ else "screenshots-full")
VIEWPORT = {"width": 1280, "height": 900}
LOAD_MS = 60_000
#: Slack in CSS pixels for sub-pixel rounding.
SLACK = 1.5


def _pages() -> list[str]:
    """The book's pages, relative to the HTML root (the redirecting index.html left out)."""
    if not HTML.is_dir():
        return []
    skip = {"_static", "_sources", "_images"}
    pages = []
    for path in sorted(HTML.rglob("*.html")):
        rel = path.relative_to(HTML)
        if rel.parts[0] in skip:
            continue
        if rel == Path("index.html") and 'http-equiv="Refresh"' in path.read_text(errors="replace"):
            continue
        pages.append(rel.as_posix())
    return pages


PAGES = _pages() or ["(no FAST book built)"]


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:  # noqa: A002 - the base's name
        pass


@pytest.fixture(scope="module")
def server() -> Iterator[str]:
    """The built book over HTTP on a free 127.0.0.1 port (so that 404s are real 404s)."""
    if not HTML.is_dir():
        message = f"no book at {HTML.relative_to(ROOT)}: run `make test` (or scripts/build_book.py --fast)"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    require_chromium()
    handler = functools.partial(_QuietHandler, directory=str(HTML))
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{httpd.server_address[1]}/"
    finally:
        httpd.shutdown()
        httpd.server_close()


#: Run before any script of every document of the window: the page's storage starts empty, as in a
#: new reader's browser (``about:blank`` has none to empty).
FRESH_STORAGE_JS = "try { sessionStorage.clear(); localStorage.clear(); } catch (e) {}"


class _Window:
    """One browser window that goes from page to page, as a reader's does: a context (a private
    profile at :data:`VIEWPORT`) and its tab, opened at the first page and kept. A new context for
    every page cost Chromium about 1.2 s of a core each, a new tab in the same context 0.35 s; the
    pages themselves about 1 s. Each page still opens as a new reader's would: its storage is
    emptied before its scripts run (the theme keeps the sidebar's scroll position there, which
    scrolled the book's title out of the next page's screenshot). :meth:`leave` blanks the tab
    after each page, so that nothing of one page (a late request, a console message) reaches the
    next; a tab that cannot be blanked is thrown away, and the next page gets a fresh context."""

    def __init__(self, browser: object) -> None:
        self.browser = browser
        self.context: object | None = None
        self.tab: object | None = None

    def open(self) -> object:
        """The window's tab (a new context and tab if there is none, or it was thrown away)."""
        if self.tab is None:
            self.context = self.browser.new_context(viewport=VIEWPORT)  # type: ignore[attr-defined]
            self.context.add_init_script(FRESH_STORAGE_JS)  # type: ignore[attr-defined]
            self.tab = self.context.new_page()  # type: ignore[attr-defined]
        return self.tab

    def leave(self) -> None:
        """Blank the tab (``about:blank``); throw the context away if that fails."""
        try:
            self.tab.goto("about:blank", timeout=LOAD_MS)  # type: ignore[attr-defined]
        except Exception:  # noqa: BLE001 - any failure: the next page gets a fresh context
            self.close()

    def close(self) -> None:
        if self.context is not None:
            try:
                self.context.close()  # type: ignore[attr-defined]
            except Exception:  # noqa: BLE001 - a crashed context is gone already
                pass
        self.context = self.tab = None


@pytest.fixture(scope="module")
def window(server: str) -> Iterator[_Window]:
    """Chromium with one :class:`_Window` for every page of the module's process."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        chromium = launch(pw)
        shared = _Window(chromium)
        try:
            yield shared
        finally:
            shared.close()
            chromium.close()


#: Resolves once MathJax (if the page has it) has typeset the page.
TYPESET_JS = """() => new Promise(resolve => {
    const done = () => requestAnimationFrame(() => resolve(true));
    const mj = window.MathJax;
    if (mj && mj.startup && mj.startup.promise) { mj.startup.promise.then(done, done); }
    else { done(); }
})"""

#: Resolves once the page's fonts are loaded and two frames have been laid out since (widgets and
#: fonts settled): a condition, not a fixed wait.
SETTLED_JS = """() => document.fonts.ready.then(() => new Promise(resolve =>
    requestAnimationFrame(() => requestAnimationFrame(() => resolve(true)))))"""

#: What sticks out of the content column or hides content behind a scrollbar.
OVERFLOW_JS = """(slack) => {
    const article = document.querySelector('.bd-article') || document.querySelector('main');
    if (!article) { return {column: null, offenders: ['no .bd-article on the page']}; }
    const box = article.getBoundingClientRect();
    const describe = el => {
        const cls = (el.getAttribute('class') || '').split(/\\s+/).slice(0, 3).join('.');
        const text = (el.textContent || el.getAttribute('src') || '').trim().replace(/\\s+/g, ' ').slice(0, 60);
        const section = el.closest('section');
        const where = section && section.id ? ' in #' + section.id : '';
        return `<${el.tagName.toLowerCase()}${cls ? '.' + cls : ''}>${where} "${text}"`;
    };
    const offenders = [];
    const seen = new Set();
    for (const el of article.querySelectorAll('*')) {
        const style = getComputedStyle(el);
        if (style.display === 'none' || style.visibility === 'hidden') { continue; }
        const r = el.getBoundingClientRect();
        if (r.width === 0 || r.height === 0) { continue; }
        // Inside an element already reported (or inside an equation, judged as a whole).
        if ([...seen].some(p => p.contains(el))) { continue; }
        if (el.closest('mjx-container') && el.tagName.toLowerCase() !== 'mjx-container') { continue; }
        let why = null;
        if (r.right > box.right + slack || r.left < box.left - slack) {
            why = `${Math.round(r.width)} px wide, column ${Math.round(box.width)} px`;
        } else if (['auto', 'scroll', 'hidden'].includes(style.overflowX)
                   && el.scrollWidth > el.clientWidth + slack) {
            why = `scrolls: ${el.scrollWidth} px of content in ${el.clientWidth} px`;
        }
        if (why) {
            offenders.push(`${describe(el)}: ${why}`);
            seen.add(el);
        }
    }
    return {column: box.width, offenders};
}"""

#: <audio> elements without a name.
UNLABELLED_AUDIO_JS = """() => [...document.querySelectorAll('audio')].filter(a => {
    if ((a.getAttribute('aria-label') || '').trim()) { return false; }
    const fig = a.closest('figure');
    const cap = fig && fig.querySelector('figcaption');
    return !(cap && cap.textContent.trim());
}).length"""


#: Text blocks (```text: diagrams, trees, tables drawn in characters) whose lines the column wraps: the
#: book's code wraps inside the column (book/_static/amd.css), which breaks a drawing's columns and
#: bars. A block wraps when it is taller than its lines; the first characters of each such block.
WRAPPED_TEXT_JS = """() => [...document.querySelectorAll('.bd-article div.highlight-text pre')].filter(pre => {
    const style = getComputedStyle(pre);
    const line = parseFloat(style.lineHeight);
    const lines = pre.textContent.replace(/\\n$/, '').split('\\n').length;
    const inner = pre.clientHeight - parseFloat(style.paddingTop) - parseFloat(style.paddingBottom);
    return Number.isFinite(line) && inner > (lines + 0.5) * line;
}).map(pre => pre.textContent.trim().slice(0, 40))"""


#: Cell outputs a cell printed to stderr (a warning, a library's log line): the first words of each.
STDERR_JS = """() => [...document.querySelectorAll('.output.stderr')].map(e => e.textContent.trim().slice(0, 120))"""


#: The page's widgets: views in its saved state, views drawn (each view's cell output holds a drawn
#: widget; the widget manager draws them after the load, so this waits up to 10 s), and whether the
#: page has widget state and loads the widget manager.
WIDGETS_JS = """() => new Promise(resolve => {
    const views = [...document.querySelectorAll('script[type="application/vnd.jupyter.widget-view+json"]')];
    const count = () => views.filter(s => s.parentElement && s.parentElement.querySelector('.jupyter-widgets')).length;
    const report = () => resolve({views: views.length, drawn: count(),
        state: !!document.querySelector('script[type="application/vnd.jupyter.widget-state+json"]'),
        manager: !!document.querySelector('script[src*="embed-amd.js"]')});
    const start = performance.now();
    const poll = () => (count() === views.length || performance.now() - start > 10000) ? report() : setTimeout(poll, 50);
    poll();
})"""

#: Durations (s) of the page's <audio> elements once decoded (NaN: not decodable).
AUDIO_DURATIONS_JS = """() => Promise.all([...document.querySelectorAll('audio')].map(a => new Promise(resolve => {
    if (a.readyState >= 1) { resolve(a.duration); return; }
    a.addEventListener('loadedmetadata', () => resolve(a.duration), {once: true});
    a.addEventListener('error', () => resolve(NaN), {once: true});
    setTimeout(() => resolve(NaN), 10000);
    a.load();
})))"""


def _console(message: object) -> str | None:
    if message.type != "error":  # type: ignore[attr-defined]
        return None
    where = (message.location or {}).get("url", "")  # type: ignore[attr-defined]
    return f"console error: {message.text}" + (f" ({where})" if where else "")  # type: ignore[attr-defined]


#: Screenshots are JPEG at this quality: Chromium encodes a long page's full-page PNG in about 2 s,
#: a JPEG in under 1 s, and at 90 the text reads as well.
SHOT_QUALITY = 90


def _shot_name(page: str) -> str:
    return page.removesuffix(".html").replace("/", "__") + ".jpg"


class _Requests:
    """The tab's requests not answered yet (Playwright's ``request``, ``requestfinished`` and
    ``requestfailed`` events)."""

    def __init__(self) -> None:
        self.open: dict[int, str] = {}

    def started(self, request: object) -> None:
        self.open[id(request)] = request.url  # type: ignore[attr-defined]

    def ended(self, request: object) -> None:
        self.open.pop(id(request), None)

    def wait_until_answered(self, tab: object, timeout_ms: int = LOAD_MS) -> None:
        """Return once every request of the tab has its answer (or its failure), else fail naming them."""
        deadline = time.monotonic() + timeout_ms / 1000
        while self.open:
            if time.monotonic() > deadline:
                raise AssertionError(f"requests unanswered after {timeout_ms / 1000:.0f} s: {list(self.open.values())[:5]}")
            tab.wait_for_timeout(20)  # type: ignore[attr-defined] - Playwright delivers the events meanwhile


@pytest.mark.parametrize("page", PAGES)
def test_page_as_a_reader_sees_it(page: str, server: str, window: _Window) -> None:
    problems: list[str] = []
    tab = window.open()
    requests = _Requests()
    listeners = {
        "console": lambda m: problems.append(_console(m)) if _console(m) else None,
        "pageerror": lambda e: problems.append(f"uncaught: {e}"),
        "response": lambda r: problems.append(f"HTTP {r.status}: {r.url}") if r.status >= 400 else None,
        "request": requests.started,
        "requestfinished": requests.ended,
        "requestfailed": lambda r: (requests.ended(r), problems.append(f"request failed ({r.failure}): {r.url}")),
    }
    for event, listener in listeners.items():
        tab.on(event, listener)  # type: ignore[attr-defined]
    try:
        # the conditions the page's late work ends on, not a fixed quiet time (Playwright's "networkidle"
        # waits for 500 ms without a request): the requests made so far answered, MathJax's typesetting,
        # the fonts and two frames, every widget of the page's state drawn (its scripts loaded), and
        # again every request answered; then the layout is measured
        tab.goto(server + page, wait_until="load", timeout=LOAD_MS)
        requests.wait_until_answered(tab)
        tab.evaluate(TYPESET_JS)
        tab.evaluate(SETTLED_JS)
        widgets = tab.evaluate(WIDGETS_JS)
        requests.wait_until_answered(tab)
        tab.evaluate(SETTLED_JS)
        layout = tab.evaluate(OVERFLOW_JS, SLACK)
        unlabelled = tab.evaluate(UNLABELLED_AUDIO_JS)
        durations = tab.evaluate(AUDIO_DURATIONS_JS)
        printed = tab.evaluate(STDERR_JS)
        wrapped = tab.evaluate(WRAPPED_TEXT_JS)
        SCREENSHOTS.mkdir(parents=True, exist_ok=True)
        tab.screenshot(path=str(SCREENSHOTS / _shot_name(page)), full_page=True, type="jpeg",
                       quality=SHOT_QUALITY)
    finally:
        for event, listener in listeners.items():
            tab.remove_listener(event, listener)  # type: ignore[attr-defined]
        window.leave()
    problems += [f"wider than the content column: {o}" for o in layout["offenders"]]
    if widgets["drawn"] < widgets["views"]:
        problems.append(f"{widgets['views'] - widgets['drawn']} of {widgets['views']} widget(s) of the page's state not drawn")
    if widgets["manager"] != widgets["state"]:
        problems.append("the widget manager is loaded on a page without widget state" if widgets["manager"]
                        else "widget state without the widget manager to draw it")
    if unlabelled:
        problems.append(f"{unlabelled} <audio> element(s) without aria-label or figcaption")
    problems += [f"printed to stderr under a cell: {p!r}" for p in printed]
    problems += [f"a text drawing wider than the column wraps: {w!r}" for w in wrapped]
    silent = [i for i, d in enumerate(durations) if not (d is not None and d == d and d > 0)]
    if silent:
        problems.append(f"<audio> element(s) {silent} (in page order) do not decode")
    assert not problems, f"{page} ({len(problems)} problems):\n  " + "\n  ".join(problems[:40])
