"""The robot's map of its own voice (amd.speech.own_hearing, Chapter 11)."""

from __future__ import annotations

import numpy as np
import pytest

from amd.speech.audible import AUDIBLE_LIMEN, NEUTRAL_VOWEL
from amd.speech.mouth import DEFAULT_FS, HL_BOUNDS
from amd.speech.own_hearing import HEARD_FORMANTS, OWN_HEARING_STEP, OwnHearing, own_hearing
from amd.speech.perception import HEARING_SEGMENT, heard_formants
from amd.speech.steady import held_sounds


def _heard_now(hz: np.ndarray) -> np.ndarray:
    """F1-F3 heard of the neutral vowel with f1-f3 ``hz`` (rows), measured here."""
    points = np.tile(np.array(NEUTRAL_VOWEL), (len(hz), 1))
    for k, n in enumerate(HEARD_FORMANTS):
        lo, hi = HL_BOUNDS[n]
        points[:, 1 + k] = (np.clip(hz[:, k], lo, hi) - lo) / (hi - lo)
    samples = int(np.ceil(HEARING_SEGMENT[1] * DEFAULT_FS)) + 1
    return heard_formants(held_sounds(points, samples, DEFAULT_FS), DEFAULT_FS).formants[:, :3]


def test_the_stored_map_is_what_the_mouth_sounds_like_at_its_grid_points():
    h = own_hearing()
    assert h.step == OWN_HEARING_STEP
    grid = h.grid().reshape(-1, 3)
    stored = h.heard_hz.reshape(-1, 3)
    rng = np.random.default_rng(0)
    rows = rng.choice(np.flatnonzero(stored[:, 0] > 0), 300, replace=False)
    fresh = _heard_now(np.exp(grid[rows] * AUDIBLE_LIMEN))
    np.testing.assert_array_equal(stored[rows], fresh.astype(np.float32))


def test_grid_points_are_read_back_exactly_and_between_them_linearly():
    h = own_hearing()
    i = (10, 20, 12)
    s = h.grid()[i]
    np.testing.assert_allclose(h(s), h.values[i], atol=1e-9)
    mid = (h.grid()[i] + h.grid()[(11, 20, 12)]) / 2
    np.testing.assert_allclose(h(mid), (h.values[i] + h.values[(11, 20, 12)]) / 2, atol=1e-9)


def test_below_the_low_vowels_f1_a_stretch_of_settings_sounds_alike():
    # at f0 = 140 Hz the second harmonic (280 Hz) holds the heard F1: mouth F1 of 250 and 310 Hz
    # are set more than five limens apart and heard less than two apart (measured on the audio here)
    f1 = np.array([250.0, 310.0])
    hz = np.c_[f1, [2290.0, 2290.0], [3010.0, 3010.0]]
    fresh = _heard_now(hz)
    set_apart = np.log(310 / 250) / AUDIBLE_LIMEN
    heard_apart = np.log(fresh[1, 0] / fresh[0, 0]) / AUDIBLE_LIMEN
    assert set_apart > 5 and heard_apart < 2, (set_apart, heard_apart)
    heard_map = own_hearing()(np.log(hz) / AUDIBLE_LIMEN)
    assert abs((heard_map[1, 0] - heard_map[0, 0]) - heard_apart) < 1.0


def test_a_map_of_another_grid_is_refused_with_what_to_do(tmp_path):
    h = own_hearing()
    bad = OwnHearing(h.origin, h.step, h.heard_hz[:-1])
    path = tmp_path / "own_hearing.npz"
    bad.save(path)
    with pytest.raises(ValueError, match="make_own_hearing"):
        OwnHearing.load(path)
    h.save(path)
    again = OwnHearing.load(path)
    np.testing.assert_array_equal(again.values, h.values)
