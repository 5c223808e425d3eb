"""The microphone widget (Chapter 12): its kernel half, and its browser half in Chromium.

The browser tests render ``amd/app/microphone.js`` on a page of their own (served from 127.0.0.1, a
secure context) with a stand-in for the widget model: every message the browser half sends reaches
the real :class:`amd.app.microphone.Microphone` in this process, and its traits go back to the page,
as the widget manager would carry them. Chromium's fake microphone plays a stored voice
(``--use-file-for-fake-audio-capture``); the recording that arrives must still be that vowel.
"""

from __future__ import annotations

import base64
import contextlib
import functools
import http.server
import threading
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import pytest

from amd.app.microphone import Microphone
from amd.speech import voices
from amd.speech.recording import EAR_RATE, Recording, wav_bytes
from amd.speech.lpc import lpc_formants
from chromium import AUTOPLAY, launch, require_chromium  # tests/chromium.py

APP = Path(__file__).resolve().parents[2] / "amd" / "app"
ARTIFACTS = Path(__file__).resolve().parents[2] / "artifacts"

PAGE = """<!doctype html><html><head><meta charset="utf-8"><title>microphone</title>
<link rel="stylesheet" href="microphone.css"></head><body><main id="root"></main>
<script type="module">
import widget from "./microphone.js";
const state = JSON.parse(decodeURIComponent(location.hash.slice(1)));
const handlers = {};
const model = {
  get: (k) => state[k],
  set: (k, v) => { state[k] = v; (handlers["change:" + k] || []).forEach((f) => f()); },
  save_changes: () => window.pyTraits(JSON.stringify({status: state.status, error: state.error})),
  on: (ev, f) => { (handlers[ev] = handlers[ev] || []).push(f); },
  off: () => {},
  send: (content, callbacks, buffers) => {
    const b = (buffers || []).map((buf) => {
      const u = new Uint8Array(buf); let s = "";
      for (let i = 0; i < u.length; i += 0x8000) s += String.fromCharCode.apply(null, u.subarray(i, i + 0x8000));
      return btoa(s);
    });
    window.pySend(JSON.stringify(content), b);
  },
};
window.__model = model;
window.__update = (traits) => { for (const [k, v] of Object.entries(traits)) model.set(k, v); };
widget.render({ model, el: document.getElementById("root") });
window.__ready = true;
</script></body></html>"""


def test_a_recording_reaches_the_callback_checked():
    got: list[Recording] = []
    mic = Microphone(on_recording=lambda rec: got.append(rec) or "the robot heard it")
    x, fs = voices.load("klatt_women_a_1.wav")
    assert mic.receive(wav_bytes(x, fs)) and mic.heard == 1 and mic.error == ""
    assert mic.status == "the robot heard it" and got[0].fs == EAR_RATE
    mic._message(mic, {"kind": "recording", "source": "microphone"}, [memoryview(wav_bytes(x, fs))])
    assert mic.heard == 2 and len(got) == 2


@pytest.mark.parametrize("bad, reason", [(b"not a sound at all", "not a sound file"),
                                         (np.zeros(16000), "silent"), (np.ones(160) * 0.2, "shorter")])
def test_refusals_are_shown_and_nothing_is_heard(bad, reason):
    got: list[Recording] = []
    mic = Microphone(on_recording=got.append)
    data = bad if isinstance(bad, bytes) else wav_bytes(bad, 16000)
    assert not mic.receive(data)
    assert reason in mic.error.lower() and mic.status == "" and mic.refused == 1 and not got
    assert mic.error[0].isupper()


def test_a_refusal_by_the_robot_is_shown_too():
    from amd.speech.recording import RecordingError

    def refuse(_rec: Recording) -> None:
        raise RecordingError("the robot awaits a reward first")

    mic = Microphone(on_recording=refuse)
    x, fs = voices.load("klatt_men_o_1.wav")
    assert not mic.receive(wav_bytes(x, fs)) and mic.error == "The robot awaits a reward first"


def test_the_browser_reports_a_missing_microphone():
    mic = Microphone()
    mic._message(mic, {"kind": "problem", "message": "No microphone was found."}, [])
    assert mic.error == "No microphone was found." and mic.refused == 1


# -- the browser half ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Path]]:
    """The widget's page on a free 127.0.0.1 port, and a folder of sound files."""
    require_chromium()
    root = tmp_path_factory.mktemp("microphone-page")
    (root / "index.html").write_text(PAGE)
    for name in ("microphone.js", "microphone.css"):
        (root / name).write_bytes((APP / name).read_bytes())
    x, fs = voices.load("klatt_children_i_1.wav")
    gap = np.zeros(int(0.3 * fs))
    (root / "fake_mic.wav").write_bytes(wav_bytes(np.concatenate([gap, x, gap]), fs))
    (root / "upload.wav").write_bytes(wav_bytes(voices.load("espeak_f1_u_1.wav")[0], fs))
    (root / "upload.txt").write_text("this is not a sound")
    handler = functools.partial(_QuietHandler, directory=str(root))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/index.html", root
    finally:
        server.shutdown()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args: Any) -> None:  # noqa: D102
        pass


@contextlib.contextmanager
def _page(url: str, mic: Microphone, flags: list[str], grant: bool) -> Iterator[Any]:
    """The widget's page wired to ``mic`` (messages in, traits back) in a fresh Chromium."""
    import json
    import urllib.parse

    from playwright.sync_api import sync_playwright

    state = {k: getattr(mic, k) for k in ("status", "error", "busy", "disabled", "max_seconds", "max_bytes",
                                          "accept", "speak_label", "stop_label", "upload_label")}
    with sync_playwright() as pw:
        browser = launch(pw, AUTOPLAY, *flags)
        try:
            context = browser.new_context(viewport={"width": 700, "height": 300})
            if grant:
                context.grant_permissions(["microphone"], origin=url.rsplit("/", 1)[0])
            page = context.new_page()
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))

            def traits_back() -> None:
                page.evaluate("t => window.__update(t)", {"status": mic.status, "error": mic.error,
                                                         "busy": mic.busy})

            def py_send(content: str, buffers: list[str]) -> None:
                mic._message(mic, json.loads(content), [base64.b64decode(b) for b in buffers])

            def py_traits(traits: str) -> None:
                t = json.loads(traits)
                mic.status, mic.error = t["status"], t["error"]

            page.expose_function("pySend", py_send)
            page.expose_function("pyTraits", py_traits)
            page.goto(url + "#" + urllib.parse.quote(json.dumps(state)))
            page.wait_for_function("window.__ready === true")
            yield page, traits_back
            assert not errors, errors
        finally:
            browser.close()


def _formants(rec: Recording) -> np.ndarray:
    return lpc_formants(rec.samples, rec.fs, n_formants=3).frequencies


@pytest.mark.browser
def test_speak_records_the_fake_microphone_and_the_vowel_arrives(site):
    url, root = site
    got: list[Recording] = []
    mic = Microphone(on_recording=lambda rec: got.append(rec) or f"heard {rec.end - rec.start:.2f} s")
    flags = ["--use-fake-ui-for-media-stream", "--use-fake-device-for-media-stream",
             f"--use-file-for-fake-audio-capture={root / 'fake_mic.wav'}"]
    with _page(url, mic, flags, grant=True) as (page, traits_back):
        speak = page.get_by_role("button", name="Speak")
        speak.click()
        page.get_by_role("button", name="Stop").wait_for(timeout=10_000)
        page.wait_for_timeout(1800)
        page.get_by_role("button", name="Stop").click()
        page.wait_for_function("() => document.querySelector('.amd-mic-status').textContent.startsWith('Sent')")
        for _ in range(100):
            if got or mic.error:
                break
            page.wait_for_timeout(50)
        traits_back()
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "microphone_spoken.png"))
        assert mic.error == "" and len(got) == 1, mic.error
        assert page.locator(".amd-mic-status").text_content().startswith("heard")
    rec = got[0]
    assert rec.rate in (44100, 48000, 16000) and rec.channels == 1
    row = [r for r in voices.recordings("klatt_children", "i") if r["token"] == 1][0]
    expected = np.array([row["praat_f1"], row["praat_f2"]])  # what Praat measured on the file played
    measured = _formants(rec)[:2]
    assert np.all(np.abs(measured / expected - 1) < 0.1), measured


@pytest.mark.browser
def test_upload_sends_a_file_and_refuses_one_that_is_not_audio(site):
    url, root = site
    got: list[Recording] = []
    mic = Microphone(on_recording=got.append)
    with _page(url, mic, [], grant=False) as (page, traits_back):
        page.locator("input[type=file]").set_input_files(str(root / "upload.wav"))
        page.wait_for_function("() => document.querySelector('.amd-mic-status').textContent.startsWith('Sent')")
        for _ in range(100):
            if got or mic.error:
                break
            page.wait_for_timeout(50)
        assert len(got) == 1 and mic.error == ""
        row = [r for r in voices.recordings("espeak_f1", "u") if r["token"] == 1][0]
        assert np.all(np.abs(_formants(got[0])[:2] / [row["praat_f1"], row["praat_f2"]] - 1) < 0.1)
        page.locator("input[type=file]").set_input_files(str(root / "upload.txt"))
        for _ in range(100):
            if mic.error:
                break
            page.wait_for_timeout(50)
        traits_back()
        alert = page.get_by_role("alert")
        assert "not a sound file" in alert.text_content() and alert.is_visible()
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "microphone_refused.png"))
    assert len(got) == 1


@pytest.mark.browser
@pytest.mark.parametrize("setup, message", [
    ("deny", "did not allow the microphone"),
    ("none", "No microphone was found"),
])
def test_without_a_microphone_the_page_says_so(site, setup, message):
    url, _ = site
    mic = Microphone()
    with _page(url, mic, [], grant=False) as (page, traits_back):
        if setup == "none":
            page.evaluate("""() => { navigator.mediaDevices.getUserMedia = () =>
                Promise.reject(new DOMException('no device', 'NotFoundError')); }""")
        else:
            page.evaluate("""() => { navigator.mediaDevices.getUserMedia = () =>
                Promise.reject(new DOMException('denied', 'NotAllowedError')); }""")
        page.get_by_role("button", name="Speak").click()
        page.get_by_role("alert").filter(has_text=message).wait_for(timeout=10_000)
        assert message in mic.error
        upload = page.get_by_role("button", name="Upload a sound")
        assert upload.is_enabled()  # the rest keeps working
