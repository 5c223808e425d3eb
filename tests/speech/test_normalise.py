"""Speaker normalisation (Chapter 12): Nearey's log-mean against the book's voice, MAP online."""

from __future__ import annotations

import numpy as np
import pytest

from amd.speech import voices
from amd.speech.normalise import (MILLER_EXPONENT, Prior, VoiceNormaliser, estimate_map, estimate_offset, own_posture,
                                  prior, voice_features)
from amd.speech.vowels import VOWEL_ALIASES, VOWELS, vowel_table
from amd.speech.mouth import from_normalized
from amd.speech.audible import NEUTRAL_VOWEL


def _table(name: str) -> np.ndarray:
    t = vowel_table(name)
    return np.log(np.array([[t[VOWEL_ALIASES[v]][k] for k in ("f0", "f1", "f2", "f3")] for v in VOWELS]))


MEN, WOMEN = _table("hillenbrand_men"), _table("hillenbrand_women")
FLAT = Prior(prior().within, 1e3, 1e3, 1e3)  # a prior too wide to matter


def test_a_uniformly_scaled_voice_is_found_exactly_with_a_flat_prior():
    # Nearey's log-mean (and VTLN) of a voice whose formants are the men's times e^c is c
    for c in (-0.2, 0.0, 0.137, 0.3):
        delta = estimate_offset(MEN + [0.4, c, c, c], MEN, FLAT)
        assert delta[1:] == pytest.approx([c, c, c], abs=1e-9)
        assert delta[0] == pytest.approx(0.4, abs=1e-6)


def test_hillenbrand_women_give_neareys_log_mean_difference_shrunk_by_the_prior():
    # the women's five means against the men's: every vowel assigned to itself, and the offset is the
    # closed form of the MAP step: (n W + P)^-1 (W sum(y - r) + P mu), mu = f0 offset / 3 (Miller)
    p = prior()
    delta = estimate_offset(WOMEN, MEN)
    n = len(VOWELS)
    w0 = 1 / p.within[0] ** 2
    f0 = w0 * np.sum(WOMEN[:, 0] - MEN[:, 0].mean()) / (n * w0 + 1 / p.f0 ** 2)
    mu = np.full(3, MILLER_EXPONENT * f0)
    precision = np.linalg.inv(p.uniform ** 2 * np.ones((3, 3)) + p.each ** 2 * np.eye(3))
    w = np.diag(1 / p.within[1:] ** 2)
    expected = np.linalg.solve(n * w + precision, w @ (WOMEN[:, 1:] - MEN[:, 1:]).sum(axis=0) + precision @ mu)
    assert delta[0] == pytest.approx(f0) and delta[1:] == pytest.approx(expected)
    # ... which lies between the prior's mean and Nearey's log-mean difference, near the latter
    nearey = (WOMEN[:, 1:] - MEN[:, 1:]).mean(axis=0)
    assert np.all(np.abs(delta[1:] - nearey) < np.abs(mu - nearey))
    assert np.all(np.abs(delta[1:] - nearey) < 0.02)
    # normalised, every woman's vowel is nearest the man's same vowel
    d = (((WOMEN[:, None, 1:] - delta[1:] - MEN[None, :, 1:]) / p.within[1:]) ** 2).sum(-1)
    assert np.array_equal(np.argmin(d, axis=1), np.arange(n))


def test_the_prior_comes_from_the_tables():
    p = prior()
    men = vowel_table("hillenbrand_men")
    assert p.within[1] == pytest.approx(np.mean([men[VOWEL_ALIASES[v]]["f1_sd"] / men[VOWEL_ALIASES[v]]["f1"]
                                                 for v in VOWELS]))
    assert p.uniform == pytest.approx(p.within[1:].mean()) and p.each == pytest.approx(p.within[3])
    assert 0.4 < p.f0 < 0.8  # children's f0 lies ~ 0.58 (log) above the men's


def test_a_voice_with_a_larger_vowel_space_is_mapped_exactly_with_a_flat_prior():
    # the men's vowels spread (1 + beta) times as far about their centre, then shifted: the map
    # recovers the shift and the scale, and maps every token onto the man's same vowel
    flat = FLAT._replace(size=1e3)
    centre = MEN[:, 1:].mean(axis=0)
    beta, shift = np.array([0.5, -0.1, 0.2]), np.array([0.3, -0.05, 0.1, 0.02])
    voice = MEN.copy()
    voice[:, 1:] = centre + (1 + beta) * (MEN[:, 1:] - centre)
    voice += shift
    m = estimate_map(voice, MEN, flat)
    assert m.size == pytest.approx(beta, abs=1e-6) and m.offset[1:] == pytest.approx(shift[1:], abs=1e-6)
    assert m.apply(voice)[:, 1:] == pytest.approx(MEN[:, 1:], abs=1e-6)
    # an offset alone leaves the space as large as it was: the closed vowels fall outside the men's
    alone = voice[:, 1:] - estimate_offset(voice, MEN, FLAT)[1:]
    assert np.max(np.abs(alone - MEN[:, 1:])) > 0.1


def test_without_a_prior_on_the_scale_the_map_is_the_offset():
    m = estimate_map(WOMEN[:3], MEN, prior()._replace(size=0.0))
    assert np.array_equal(m.offset, estimate_offset(WOMEN[:3], MEN)) and np.array_equal(m.size, np.zeros(3))
    assert np.array_equal(m.apply(WOMEN)[:, 1:], WOMEN[:, 1:] - m.offset[1:])


def test_the_scales_prior_is_how_much_the_women_and_children_spread_unlike_the_men():
    # sigma_beta: RMS over groups and formants of (slope of the group's centred log means on the men's) - 1
    from amd.core.tables import read_csv
    children = {r["vowel"]: r for r in read_csv("vowels_hillenbrand_children.csv")}
    child = np.log(np.array([[children[VOWEL_ALIASES[v]][k] for k in ("f1", "f2", "f3")] for v in VOWELS], dtype=float))
    slopes = []
    for g in (WOMEN[:, 1:], child):
        x, y = MEN[:, 1:] - MEN[:, 1:].mean(0), g - g.mean(0)
        slopes.extend(np.polyfit(x[:, j], y[:, j], 1)[0] for j in range(3))
    assert prior().size == pytest.approx(np.sqrt(np.mean((np.array(slopes) - 1) ** 2)))
    # the women's map stays near Nearey's offset: their space is nearly the men's size
    m = estimate_map(WOMEN, MEN)
    assert np.all(np.abs(m.size) < 0.1)
    d = (((m.apply(WOMEN)[:, None, 1:] - MEN[None, :, 1:]) / prior().within[1:]) ** 2).sum(-1)
    assert np.array_equal(np.argmin(d, axis=1), np.arange(len(VOWELS)))


def test_without_tokens_or_references_the_offset_is_zero():
    assert np.array_equal(estimate_offset(np.zeros((0, 4)), MEN), np.zeros(4))
    assert np.array_equal(estimate_offset(WOMEN, np.zeros((0, 4))), np.zeros(4))
    assert np.array_equal(estimate_offset(np.full((3, 4), np.nan), MEN), np.zeros(4))


def test_the_same_recording_twice_adds_nothing():
    v = VoiceNormaliser()
    v.add(WOMEN[0])
    v.add(WOMEN[0])
    v.add(WOMEN[1])
    assert len(v.tokens) == 2
    assert np.array_equal(v.offset(MEN), estimate_map(WOMEN[:2], MEN).offset)
    with pytest.raises(ValueError):
        VoiceNormaliser(np.full((2, 4), 1e9))


def test_features_of_a_stored_voice_agree_with_praat():
    for row in voices.recordings("klatt_children", "a") + voices.recordings("vtl_jd3", "u"):
        f = np.exp(voice_features(*voices.load(row)))
        praat = np.array([row["praat_f0"], row["praat_f1"], row["praat_f2"], row["praat_f3"]])
        assert np.all(np.abs(f[1:] / praat[1:] - 1) < 0.06), (f, praat)
        assert abs(f[0] / praat[0] - 1) < 0.06


def test_own_posture_says_the_normalised_formants_within_the_mouths_bounds():
    hl = from_normalized(own_posture(np.log([120.0, 700.0, 1200.0, 2500.0]), np.array(NEUTRAL_VOWEL)))
    assert hl[:4] == pytest.approx([120.0, 700.0, 1200.0, 2500.0])
    far = from_normalized(own_posture(np.log([300.0, 1000.0, 3100.0, 3700.0]), np.array(NEUTRAL_VOWEL)))
    assert far[0] == 200.0 and far[1] == 900.0 and far[2] == 2600.0 and far[2] < far[3] < far[4]
