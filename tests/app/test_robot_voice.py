"""A person's own voice reaches the robot in the app (Chapters 11 and 12; Voilà on 127.0.0.1, Chromium).

A robot raised beforehand by the scripted person with the book's voice (a classroom of one, saved in the
sessions folder) is continued in the page. Chromium's fake microphone plays a stored voice nobody here
wrote (the Praat KlattGrid woman's /ɑ/, with silence around it): **Speak**, **Stop**, and the robot's
answer — the ``<audio>`` labelled ``answer to what you said`` — must be heard by the book's listener as
/a/. The same through **Upload a sound** with her /i/. Then recordings the robot cannot use — silence,
a clipped one, 10 ms, ten minutes, a file that is not audio — are uploaded: each gets a message on the
page, and the robot file stays byte for byte what it was.
"""

from __future__ import annotations

import base64
import hashlib
import io
import re
import wave
from pathlib import Path
from typing import TYPE_CHECKING, Iterator

import numpy as np
import pytest

from amd.speech import voices
from amd.speech.recording import wav_bytes
from amd.teaching.classroom import Classroom
from amd.teaching.knows import what_it_heard

if TYPE_CHECKING:
    from playwright.sync_api import Locator, Page

pytestmark = pytest.mark.browser

from chromium import AUTOPLAY, launch  # noqa: E402
from test_browser import ARTIFACTS, STARTUP_MS, STEP_MS, served  # noqa: E402

ROBOT = "robot-raised-by-the-book.robot.npz"


@pytest.fixture(scope="module")
def voice_app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Path, Path, Path]]:
    """The robot's page with a taught robot in its folder, and the sounds the test plays."""
    sounds = tmp_path_factory.mktemp("voice-sounds")
    room = Classroom(1, 3, lapse=0.1)
    for v in ("a", "e", "i", "o", "u"):
        room.lesson(v, rewards=80)
    a, fs = voices.load("klatt_women_a_1.wav")
    gap = np.zeros(int(0.4 * fs))
    (sounds / "mic.wav").write_bytes(wav_bytes(np.concatenate([gap, a, gap]), fs))
    (sounds / "i.wav").write_bytes(wav_bytes(voices.load("klatt_women_i_1.wav")[0], fs))
    (sounds / "silence.wav").write_bytes(wav_bytes(np.zeros(fs), fs))
    t = np.arange(fs) / fs
    (sounds / "clipped.wav").write_bytes(wav_bytes(np.clip(4 * np.sin(2 * np.pi * 150 * t), -1, 1), fs))
    (sounds / "short.wav").write_bytes(wav_bytes(a[: fs // 100], fs))
    (sounds / "long.wav").write_bytes(wav_bytes(np.tile(a, int(600 / (len(a) / fs)) + 1), fs))
    (sounds / "text.wav").write_text("this is not a sound")
    for url, folder, log in served(tmp_path_factory, "voice-app"):
        folder.mkdir(parents=True, exist_ok=True)
        room.robots[0].save(folder / ROBOT)
        yield url, folder, log, sounds


def _browser_with_microphone(pw: object, wav: Path) -> object:
    return launch(pw, "--use-fake-ui-for-media-stream", "--use-fake-device-for-media-stream",
                  f"--use-file-for-fake-audio-capture={wav}", AUTOPLAY)


def _decode(src: str) -> tuple[np.ndarray, int]:
    with wave.open(io.BytesIO(base64.b64decode(src.split(",", 1)[1]))) as w:
        return np.frombuffer(w.readframes(w.getnframes()), dtype="<i2").astype(float) / 32768.0, w.getframerate()


def _answer(panel: "Locator", previous: str | None) -> str:
    """The ``answer to what you said`` sound once it is a new one."""
    from playwright.sync_api import expect

    audio = panel.locator('.amd-speak-audio audio[data-label="answer to what you said"]')
    expect(audio).to_have_count(1, timeout=STEP_MS)
    for _ in range(200):
        src = audio.get_attribute("src")
        if src != previous:
            return src
        panel.page.wait_for_timeout(100)
    raise AssertionError("no new answer to what you said")


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_speak_and_upload_reach_the_robot_and_bad_recordings_change_nothing(voice_app) -> None:
    from playwright.sync_api import expect, sync_playwright

    url, folder, log, sounds = voice_app
    ARTIFACTS.mkdir(exist_ok=True)
    with sync_playwright() as pw:
        browser = _browser_with_microphone(pw, sounds / "mic.wav")
        page = browser.new_page(viewport={"width": 1100, "height": 1400})
        try:
            page.goto(url, timeout=STARTUP_MS)
            panel = page.locator(".amd-robot-panel")
            expect(panel.get_by_text(re.compile(r"^\d+ rewards \("))).to_have_count(1, timeout=STARTUP_MS)
            panel.get_by_role("button", name="Continue", exact=True).click()
            expect(panel.get_by_text(re.compile(rf"^Continuing {re.escape(ROBOT)}"))).to_have_count(1, timeout=STEP_MS)
            # Speak: the fake microphone plays her /a/
            panel.get_by_role("button", name="Speak").click()
            panel.get_by_role("button", name="Stop").wait_for(timeout=10_000)
            page.wait_for_timeout(2200)
            panel.get_by_role("button", name="Stop").click()
            spoken = _answer(panel, None)
            page.screenshot(path=str(ARTIFACTS / "robot_voice_spoken.png"), full_page=True)
            assert what_it_heard(*_decode(spoken)) == "/a/", panel.locator(".amd-mic-error").text_content()
            # Upload a sound: her /i/
            panel.locator("input[type=file]").set_input_files(str(sounds / "i.wav"))
            uploaded = _answer(panel, spoken)
            assert what_it_heard(*_decode(uploaded)) == "/i/"
            # Recordings it cannot use: a message each, nothing learnt, the file unchanged
            page.wait_for_timeout(1500)  # the autosave after the last accepted one has landed
            saved = folder / ROBOT
            before = _digest(saved)
            error = panel.locator(".amd-mic-error")
            for name, words in (("silence.wav", "silent"), ("clipped.wav", "clipped"), ("short.wav", "shorter"),
                                ("long.wav", "MB"), ("text.wav", "not a sound file")):
                panel.locator("input[type=file]").set_input_files(str(sounds / name))
                expect(error).to_contain_text(words, timeout=STEP_MS)
                page.screenshot(path=str(ARTIFACTS / f"robot_voice_refused_{name[:-4]}.png"))
                panel.locator("input[type=file]").set_input_files([])
            assert _digest(saved) == before, "a refused recording changed the robot file"
        except Exception as exc:
            page.screenshot(path=str(ARTIFACTS / "robot_voice_failure.png"), full_page=True)
            raise AssertionError(f"{exc}\nserver log:\n{log.read_text(errors='replace')[-3000:]}") from exc
        finally:
            browser.close()
