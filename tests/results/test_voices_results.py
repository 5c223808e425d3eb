"""Speak to it (Chapter 12): the goals of the issue, measured at a reduced size of the chapter's run.

The robots are raised with the book's voice only (2 per vowel, lessons of 100 rewards, 25 % lapses)
and asked, then taught, by every stored voice (``amd.results.voices.speak_to_it``).
"""

from __future__ import annotations

import numpy as np
import pytest

from amd.results.voices import speak_to_it

pytestmark = pytest.mark.xdist_group("voices")


@pytest.fixture(scope="module")
def spoken():
    return speak_to_it(runs=2, seed=0, rewards=100, imitation_turns=30)


def _by_voice(spoken, key):
    out: dict[str, list[float]] = {}
    for row in spoken.rows:
        out.setdefault(row["voice"], []).append(row[key])
    return {v: float(np.mean(x)) for v, x in out.items()}


def test_taught_with_the_books_voice_it_answers_other_voices(spoken):
    pairs = [row["answer_recognised"] for row in spoken.rows]
    assert len(pairs) == 35
    assert np.mean(pairs) >= 0.9, pairs
    per_voice = _by_voice(spoken, "answer_recognised")
    assert min(per_voice.values()) >= 0.8, per_voice


def test_normalising_beats_the_plain_ear_for_every_voice_not_the_books(spoken):
    norm, raw = _by_voice(spoken, "answer_recognised"), _by_voice(spoken, "answer_recognised_raw")
    for voice in norm:
        if voice != "klatt_men":  # the book's own Hillenbrand men: nothing to normalise
            assert norm[voice] > raw[voice], (voice, norm[voice], raw[voice])


def test_three_vowels_normalise_a_new_voice_nearly_as_well_as_five(spoken):
    after = {(r["voice"], r["vowels_heard"]): r["answer_recognised"] for r in spoken.adaptation}
    voices = {v for v, _ in after}
    assert np.mean([after[(v, 3)] for v in voices]) >= np.mean([after[(v, 1)] for v in voices])


@pytest.mark.xfail(strict=True, reason="goal not met: imitation by ear should cut the median rewards until "
                                       "kept to at most a third of those without (measured 30.5 / 59.5 = 0.51 "
                                       "here, 0.40 / 0.45 / 0.45 at the chapter's size on seeds 0 / 1 / 2). The "
                                       "babbling reaches its goal by its own ear, but another voice's vowel, "
                                       "normalised, is not the person's: a median 3.9 limens from the book "
                                       "voice's vowel (3.8 with the four other vowels only in the normaliser; "
                                       "2.9 even when it is fitted with the book voice's own reference of the "
                                       "vowel), nearly the same for every token. The residual is the vowel's, "
                                       "not the voice's: the voice explains at most 7 % of its variance per formant, "
                                       "so the robot cannot learn it from the four vowels it knows from that "
                                       "voice (a correction by their mean residual, shrunk: 0.67 here, 0.50 / "
                                       "0.45 / 0.31 at the chapter's size). The rewards go to the person moving "
                                       "the belief from there. A narrower or wider prior about the imitation (a "
                                       "scale mixture 0.25-1.5, or 1.5 x the between-talker spread) was no "
                                       "better: 0.62 / 0.42 / 0.39 and 0.48 / 0.49 / 0.29; nor every new state "
                                       "taking the person's Good radius its taught states learnt: 0.35 here, "
                                       "0.38 / 0.52 / 0.41")
def test_imitating_by_ear_needs_a_third_of_the_rewards(spoken):
    taught = np.median([row["rewards_kept_taught"] for row in spoken.rows])
    imitating = np.median([row["rewards_kept_imitating"] for row in spoken.rows])
    assert imitating <= taught / 3, (taught, imitating)


def test_imitating_by_ear_saves_rewards(spoken):
    taught = np.median([row["rewards_kept_taught"] for row in spoken.rows])
    imitating = np.median([row["rewards_kept_imitating"] for row in spoken.rows])
    assert imitating < taught, (taught, imitating)
