"""A person raises the robot in the app, in a real browser (Chapter 11; Voilà on 127.0.0.1, Chromium).

The person is scripted but hears only what the page plays: each ``<audio>`` element's WAV is decoded
and its formants measured by Praat (Burg, through ``parselmouth``: a tracker nobody here wrote),
judged on the Bark scale. An attempt *sounds right* within :data:`RIGHT_BARK` of the target vowel as
the person remembers it (the target the page played); otherwise it is compared with **the attempt
before** — closer by more than :data:`BAND_BARK` is No reward, not closer is Bad — and a quarter of the
answers are lapses (replaced by one of the two others). The person teaches /a e i o u/ in turn; each
vowel until it is *kept* (16 of the next 20 attempts right) and then :data:`AFTER_KEPT` more rewards
(:data:`AFTER_KEPT_FULL`, the issue's 100, with ``AMD_ROBOT_APP_FULL=1``: about 760 clicks, five minutes);
then asks every vowel, reloads the page, continues the robot, and asks again.
:func:`test_the_same_person_through_the_panel_keeps_every_vowel` runs the same person through the same
panel in this process (no browser) for the full 100 rewards after kept.
"""

from __future__ import annotations

import base64
import io
import os
import json
import re
import wave
from pathlib import Path
from typing import TYPE_CHECKING, Iterator

import numpy as np
import pytest

from amd.speech.perception import bark
from amd.speech.vowels import VOWELS
from amd.teaching.classroom import kept_at

if TYPE_CHECKING:
    from playwright.sync_api import Locator, Page

pytestmark = pytest.mark.browser

from test_browser import ARTIFACTS, STARTUP_MS, STEP_MS, _browser, served  # noqa: E402

RIGHT_BARK = 0.6
#: Praat's tracker set for the robot's voice: 4 formants below 4000 Hz. Its usual male setting (5
#: below 5000 Hz) finds a spurious formant in the mouth's weak spectrum above F3 and reads the
#: teacher's /e/ with F2 at 864 Hz instead of 2090 (4 of 5 vowels off by up to 60 %); 4 below 4000
#: reads all five within 4.7 % of the mouth's formant parameters.
PRAAT_FORMANTS = 4
PRAAT_CEILING = 4000.0
BAND_BARK = 0.1
LAPSE = 0.25
AFTER_KEPT_FULL = 100
AFTER_KEPT = AFTER_KEPT_FULL if os.environ.get("AMD_ROBOT_APP_FULL") == "1" else 20
CAP = 250  # rewards per vowel at most (a robot that never keeps a vowel fails the test)


@pytest.fixture(scope="module")
def robot_app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Path, Path]]:
    """The app (the robot's page) on a free 127.0.0.1 port: URL with token, robots folder, log."""
    yield from served(tmp_path_factory, "robot-app")


def _decode(src: str) -> tuple[np.ndarray, int]:
    assert src.startswith("data:audio/wav;base64,"), src[:40]
    with wave.open(io.BytesIO(base64.b64decode(src.split(",", 1)[1]))) as w:
        data = np.frombuffer(w.readframes(w.getnframes()), dtype="<i2").astype(float) / 32768.0
        return data, w.getframerate()


class PraatPerson:
    """The scripted person of the module docstring."""

    def __init__(self, seed: int = 0, lapse: float = LAPSE) -> None:
        self.rng = np.random.default_rng(seed)
        self.lapse = lapse
        self.remembered: dict[str, np.ndarray] = {}

    @staticmethod
    def heard(src: str) -> np.ndarray:
        """F1–F3 in Bark of a page's sound: Praat's Burg formants (:data:`PRAAT_FORMANTS` below
        :data:`PRAAT_CEILING`), median over its middle half."""
        import parselmouth

        samples, rate = _decode(src)
        sound = parselmouth.Sound(samples, sampling_frequency=rate)
        formant = sound.to_formant_burg(time_step=0.01, max_number_of_formants=PRAAT_FORMANTS,
                                        maximum_formant=PRAAT_CEILING)
        times = np.linspace(0.25, 0.75, 11) * sound.duration
        f = np.array([[formant.get_value_at_time(k, t) for k in (1, 2, 3)] for t in times])
        return bark(np.nanmedian(f, axis=0))

    def distance(self, heard: np.ndarray, vowel: str) -> float:
        return float(np.linalg.norm(heard - self.remembered[vowel]))

    def answer(self, attempt: np.ndarray, before: np.ndarray | None, vowel: str) -> str:
        d = self.distance(attempt, vowel)
        if d <= RIGHT_BARK:
            meant = "Good"
        elif before is None:
            meant = "No reward"
        else:
            meant = "No reward" if d < self.distance(before, vowel) - BAND_BARK else "Bad"
        if self.rng.random() < self.lapse:
            meant = str(self.rng.choice([a for a in ("Good", "No reward", "Bad") if a != meant]))
        return meant

    def recognised(self, heard: np.ndarray) -> str:
        """The remembered vowel nearest what was heard."""
        return min(self.remembered, key=lambda v: self.distance(heard, v))


def _audio(panel: "Locator", label: str) -> "Locator":
    return panel.locator(f'audio[data-label="{label}"]').first


def _open(page: "Page", url: str) -> "Locator":
    from playwright.sync_api import expect

    page.bring_to_front()
    page.goto(url, timeout=STARTUP_MS)
    panel = page.locator(".amd-robot-panel")
    expect(panel.get_by_text(re.compile(r"^\d+ rewards \("))).to_have_count(1, timeout=STARTUP_MS)
    return panel


def _ask(panel: "Locator", page: "Page", vowel: str) -> str:
    from playwright.sync_api import expect

    panel.locator("select").first.select_option(label=f"/{vowel}/")
    panel.get_by_role("button", name="Ask", exact=True).click()
    expect(panel.get_by_text(re.compile(rf"^Asked /{vowel}/"))).to_have_count(1, timeout=STEP_MS)
    return panel.locator(f'.amd-robot-audio audio[data-label="answer to /{vowel}/"]').get_attribute("src")


def _teach(page: "Page", panel: "Locator", person: PraatPerson, vowel: str, before: np.ndarray | None,
           log: dict) -> np.ndarray | None:
    from playwright.sync_api import expect

    panel.locator("select").first.select_option(label=f"/{vowel}/")
    panel.get_by_role("button", name="Play target", exact=True).click()
    target = _audio(panel, f"target /{vowel}/")
    expect(target).to_have_count(1, timeout=STEP_MS)
    person.remembered[vowel] = person.heard(target.get_attribute("src"))
    expect(panel.get_by_text(re.compile(rf"^The robot heard /{vowel}/"))).to_have_count(1, timeout=STEP_MS)
    number = int(re.search(r"attempt (\d+)", panel.get_by_text(re.compile(rf"^The robot heard")).inner_text())[1])
    right: list[bool] = []
    kept = -1
    for _ in range(CAP):
        heard = person.heard(panel.locator(f'.amd-robot-audio audio[data-label="attempt {number}"]').get_attribute("src"))
        right.append(person.distance(heard, vowel) <= RIGHT_BARK)
        label = person.answer(heard, before, vowel)
        panel.get_by_role("button", name=label, exact=True).click()
        expect(panel.locator(f'.amd-robot-audio audio[data-label="attempt {number + 1}"]')).to_have_count(
            1, timeout=STEP_MS)
        before, number = heard, number + 1
        found = kept_at(np.array([right]))[0]
        if kept < 0 and found >= 0:
            kept = int(found)
        if kept >= 0 and len(right) >= kept + AFTER_KEPT:
            break
    first = right.index(True) + 1 if any(right) else CAP
    after = right[kept:kept + AFTER_KEPT] if kept >= 0 else []
    log[vowel] = {"first": first, "kept": kept, "after_kept_right": float(np.mean(after)) if after else None,
                  "rewards": len(right)}
    return before


def test_a_person_raises_the_robot_through_five_vowels_asks_reloads_and_continues(robot_app) -> None:
    from playwright.sync_api import expect, sync_playwright

    url, folder, log_path = robot_app
    ARTIFACTS.mkdir(exist_ok=True)
    person = PraatPerson(seed=0)
    log: dict = {}
    with sync_playwright() as pw:
        browser = _browser(pw)
        page = browser.new_page(viewport={"width": 1100, "height": 1300})
        try:
            panel = _open(page, url)
            before = None
            for v in VOWELS:
                before = _teach(page, panel, person, v, before, log)
            page.screenshot(path=str(ARTIFACTS / "robot_app_taught.png"), full_page=True)
            answers = {v: _ask(panel, page, v) for v in VOWELS}
            page.screenshot(path=str(ARTIFACTS / "robot_app_asked.png"), full_page=True)
            page.reload()
            panel = _open(page, url.split("#")[0])
            panel.get_by_role("button", name="Continue", exact=True).click()
            expect(panel.get_by_text(re.compile(r"^Continuing robot-"))).to_have_count(1, timeout=STEP_MS)
            again = {v: _ask(panel, page, v) for v in VOWELS}
            page.screenshot(path=str(ARTIFACTS / "robot_app_continued.png"), full_page=True)
        except Exception:
            page.screenshot(path=str(ARTIFACTS / "robot_app_failure.png"), full_page=True)
            raise AssertionError(f"failed after {log}; server log:\n{log_path.read_text(errors='replace')[-3000:]}")
        finally:
            browser.close()
    heard_as = {v: person.recognised(person.heard(src)) for v, src in answers.items()}
    log["asked"] = heard_as
    (ARTIFACTS / "robot_app.json").write_text(json.dumps(log, indent=1))
    assert again == answers, "after a reload, Continue must bring back the same answers"
    assert all(heard_as[v] == v for v in VOWELS), f"the answers are heard as {heard_as}"
    firsts = [log[v]["first"] for v in VOWELS]
    kept = [log[v]["kept"] for v in VOWELS]
    assert all(k >= 0 for k in kept), f"every vowel kept: {log}"
    assert np.median(firsts) <= 40, log
    assert np.median(kept) <= 80, log
    assert all(log[v]["after_kept_right"] >= 0.8 for v in VOWELS), log


def _src(html_value: str) -> str:
    return re.search(r'src="([^"]+)"', html_value)[1]


def test_the_same_person_through_the_panel_keeps_every_vowel(tmp_path) -> None:
    """The panel of the app, in this process: the Praat person teaches /a e i o u/, each until kept and
    then :data:`AFTER_KEPT_FULL` rewards; at least 80 % of those attempts sound right, per vowel. The panel
    draws no chart and does not autosave: neither changes an attempt, and writing the robot's file after
    every reward was 40 % of this test's time (the browser test above autosaves, reloads and continues)."""
    from amd.app.robot_panel import RobotPanel, speak_target

    person = PraatPerson(seed=1)
    panel = RobotPanel(seed=1, folder=tmp_path, knows=False, autosave=False)
    before = None
    results = {}
    for v in VOWELS:
        panel.target_choice.value = v
        speak_target(panel)
        person.remembered[v] = person.heard(_src(panel.teacher_audio.value))
        right: list[bool] = []
        kept = -1
        for _ in range(CAP + AFTER_KEPT_FULL):
            heard = person.heard(_src(panel.robot_audio.value))
            right.append(person.distance(heard, v) <= RIGHT_BARK)
            panel.buttons[person.answer(heard, before, v)].click()
            before = heard
            found = kept_at(np.array([right]))[0]
            kept = int(found) if kept < 0 <= found else kept
            if 0 <= kept and len(right) >= kept + AFTER_KEPT_FULL:
                break
        results[v] = (kept, float(np.mean(right[kept:kept + AFTER_KEPT_FULL])) if kept >= 0 else 0.0)
    (ARTIFACTS / "robot_panel_praat.json").write_text(json.dumps(results))
    assert all(k >= 0 for k, _ in results.values()), results
    assert all(f >= 0.8 for _, f in results.values()), results
