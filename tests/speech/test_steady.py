"""Held postures many at once (amd.speech.steady): the mouth's own samples, up to the utterance's gain."""

from __future__ import annotations

import numpy as np
import pytest

from amd.speech.audible import NEUTRAL_VOWEL
from amd.speech.mouth import Mouth
from amd.speech.steady import held_sounds


def _proportional(a: np.ndarray, b: np.ndarray) -> float:
    """Largest deviation of ``a`` from the best multiple of ``b``, relative to ``a``'s peak."""
    g = (a @ b) / (b @ b)
    return float(np.max(np.abs(a - g * b)) / np.max(np.abs(a)))


def test_held_sounds_are_the_beginning_of_the_mouths_utterances():
    rng = np.random.default_rng(5)
    points = rng.random((6, 10))
    points[:, 5] = rng.uniform(0.1, 0.7, 6)  # voiced (ag between 2 and 14 mm²)
    sounds = held_sounds(points, 1120)
    mouth = Mouth()
    for p, s in zip(points, sounds):
        full = mouth.speak_normalized(p, duration=0.5)[:1120]
        assert _proportional(full, s) < 1e-11


def test_postures_that_share_their_source_share_its_computation_and_match_one_by_one():
    points = np.tile(np.array(NEUTRAL_VOWEL), (5, 1))
    points[:, 1:4] = np.random.default_rng(1).random((5, 3))
    together = held_sounds(points, 800)
    alone = np.concatenate([held_sounds(p, 800) for p in points])
    np.testing.assert_allclose(together, alone, rtol=0, atol=1e-14)
    mouth = Mouth()
    assert _proportional(mouth.speak_normalized(points[2], duration=0.3)[:800], together[2]) < 1e-11


def test_a_silent_posture_is_silent_and_bad_input_is_reported():
    silent = np.array(NEUTRAL_VOWEL)
    silent[5] = 0.0  # ag = 0: no voicing, no aspiration
    assert np.all(held_sounds(silent, 400) == 0.0)
    with pytest.raises(ValueError, match="points"):
        held_sounds(np.full(10, 1.5), 400)
    with pytest.raises(ValueError, match="shape"):
        held_sounds(np.zeros((2, 9)), 400)
    with pytest.raises(ValueError, match="samples"):
        held_sounds(silent, 100)


def test_held_sources_are_the_mouths_klglott88_sources_bit_for_bit():
    from amd.speech.mouth import klglott88_source
    from amd.speech.steady import held_sources

    rng = np.random.default_rng(0)
    f0, oq, amp = rng.uniform(80, 200, 40), rng.uniform(0.3, 0.9, 40), rng.uniform(0, 1, 40)
    f0[:3] = (100.0, 160.0, 80.0)  # whole periods in samples: starts land on samples exactly
    flow, open_phase = held_sources(f0, oq, amp, 16000, 1120)
    for i in range(40):
        want = klglott88_source(np.full(14, f0[i]), np.full(14, oq[i]), np.full(14, amp[i]), 16000, 80, 1120)
        np.testing.assert_array_equal(flow[i], want[0])
        np.testing.assert_array_equal(open_phase[i], want[1])
