"""The cheaper hearing pipeline computes the same bits as before (Chapter 10's listener, Chapters 11-12's robot).

Each fast path of :mod:`amd.speech.steady` and :mod:`amd.speech.lpc` (but the roots: the Aberth
iteration is a new algorithm, compared with LAPACK's eigenvalues within rounding in ``test_lpc.py``) is compared with the plain copy of
the function it replaced (``tests/oracles.py``) on random batches of 1 point to more than 200 points (the
old code's paths changed at 64 and 200), with shared and unshared sections,
at several sampling rates. Equality is of the bits (the float64 words as integers: ``-0.0`` differs from
``0.0``), not within a tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest

from amd.speech.audible import NEUTRAL_VOWEL
from amd.speech.klatt import antiresonator, klatt_parameters, klatt_sections, resonator
from amd.speech.lpc import frame_formants, levinson, polynomial_roots
from amd.speech.perception import heard_formants
from amd.speech._kernels import filter_held
from amd.speech.steady import held_sounds, held_sources
from tests.oracles import (frame_formants_reference, heard_formants_reference, held_sounds_by_lfilter,
                           held_sources_floor, klatt_sections_one_by_one, levinson_checked,
                           polynomial_roots_reference, resonator_cascade_stepwise)


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if a.dtype == bool:
        return bool(np.array_equal(a, b))
    return bool(np.array_equal(np.ascontiguousarray(a).view(np.uint8), np.ascontiguousarray(b).view(np.uint8)))


def _points(kind: str, n: int, rng: np.random.Generator) -> np.ndarray:
    """``shared``: the neutral vowel with f0-f3 drawn (one group of shared sections); ``unshared``: all ten
    coordinates drawn; ``mixed``: half of each, with repeated groups."""
    shared = np.tile(np.array(NEUTRAL_VOWEL), (n, 1))
    shared[:, :4] = rng.random((n, 4))
    if kind == "shared":
        return shared
    full = rng.random((n, 10))
    if kind == "unshared":
        return full
    pick = rng.random(n) < 0.5
    out = np.where(pick[:, None], full, shared)
    if n >= 4:  # a second group of two: the same f4 and areas, another f0-f3
        out[1, 4:] = out[2, 4:] = full[0, 4:]
    return out


def test_same_bits_tells_the_sign_of_zero_and_one_ulp():
    assert _same_bits(np.array([0.0, 1.0]), np.array([0.0, 1.0]))
    assert not _same_bits(np.array([0.0]), np.array([-0.0]))
    assert not _same_bits(np.array([1.0]), np.array([np.nextafter(1.0, 2.0)]))


@pytest.mark.parametrize("n", [1, 2, 20, 63, 64, 199, 210])
@pytest.mark.parametrize("kind", ["shared", "unshared", "mixed"])
def test_held_sounds_are_the_lfilter_versions_bits(n, kind):
    rng = np.random.default_rng([n, len(kind)])
    points = _points(kind, n, rng)
    fs = 16000
    assert _same_bits(held_sounds(points, 1120, fs), held_sounds_by_lfilter(points, 1120, fs))


@pytest.mark.parametrize("fs", [8000, 11025, 22050, 44100, 48000])
def test_held_sounds_bits_at_other_rates_and_seeds(fs):
    rng = np.random.default_rng(fs)
    samples = int(round(0.07 * fs))
    for kind, n in (("mixed", 9), ("shared", 201)):
        points = _points(kind, n, rng)
        for seed in (0, 7):
            assert _same_bits(held_sounds(points, samples, fs, seed), held_sounds_by_lfilter(points, samples, fs, seed))


def test_held_sounds_repeated_calls_share_the_noise_but_not_its_memory():
    points = _points("mixed", 5, np.random.default_rng(2))
    first = held_sounds(points, 900)
    first[:] = 0.0  # the caller owns its result: the remembered noise is untouched
    assert _same_bits(held_sounds(points, 900), held_sounds_by_lfilter(points, 900))
    assert _same_bits(held_sounds(points[0], 900), held_sounds_by_lfilter(points[0], 900))


def test_held_sources_are_the_floor_versions_bits():
    rng = np.random.default_rng(3)
    f0, oq, amp = rng.uniform(50, 500, 2000), rng.uniform(0.1, 0.95, 2000), rng.uniform(0, 1, 2000)
    f0[:4] = (100.0, 160.0, 80.0, 200.0)  # whole periods in samples: starts land on samples exactly
    amp[::17] = 0.0
    for fs, samples in ((16000, 1120), (8000, 333), (44100, 3087), (11025, 700)):
        flow, open_phase = held_sources(f0, oq, amp, fs, samples)
        want_flow, want_open = held_sources_floor(f0, oq, amp, fs, samples)
        assert _same_bits(flow, want_flow) and _same_bits(open_phase, want_open)


@pytest.mark.parametrize("rows,sections", [(1, 1), (1, 3), (5, 2), (70, 3), (3, 5)])
def test_the_oracles_resonator_cascade_is_lfilter_section_by_section(rows, sections):
    from scipy.signal import lfilter

    rng = np.random.default_rng([rows, sections])
    x = rng.standard_normal((rows, 257))
    f = rng.uniform(100, 7000, (rows, sections))
    coef = resonator(f, rng.uniform(40, 400, (rows, sections)), 16000)
    b0, a1, a2 = coef[..., 0], coef[..., 3], coef[..., 4]
    got = resonator_cascade_stepwise(x, b0, a1, a2)
    for r in range(rows):
        want = x[r]
        for s in range(sections):
            want = lfilter([b0[r, s]], [1.0, a1[r, s], a2[r, s]], want)
        assert _same_bits(got[r], want)


@pytest.mark.parametrize("rows", [1, 4, 33])
def test_filter_held_is_lfilter_call_by_call(rows):
    """The compiled chain against the calls it stands for, on its own inputs: any tilt, aspiration on
    or off, voiced or not, resonators, antiresonators and the radiation difference, some skipped."""
    from scipy.signal import lfilter

    rng = np.random.default_rng([rows, 9])
    n = 500
    flow = rng.standard_normal((rows, n))
    flow[:, :40] = 0.0  # a silent start: the signs of the zeros count
    open_phase = rng.random((rows, n)) < 0.6
    pole = rng.uniform(0.0, 0.9, rows)
    tilt = np.stack([1.0 - pole, 0 * pole, 0 * pole, -pole, 0 * pole], axis=-1)
    aspiration = np.where(rng.random(rows) < 0.5, rng.uniform(0.0, 0.3, rows), 0.0)
    voiced = rng.random(rows) < 0.7
    noise = rng.standard_normal(n)
    sections = np.concatenate([antiresonator(rng.uniform(200, 3000, (rows, 1)), rng.uniform(50, 300, (rows, 1)), 16000),
                               resonator(rng.uniform(200, 7000, (rows, 4)), rng.uniform(40, 400, (rows, 4)), 16000),
                               np.tile([1.0, -1.0, 0.0, 0.0, 0.0], (rows, 1, 1))], axis=1)
    used = rng.random(sections.shape[:2]) < 0.8
    fade = 0.5 - 0.5 * np.cos(np.pi * (np.arange(80) + 0.5) / 80)
    got = filter_held(flow, open_phase, tilt, aspiration, voiced, noise, 0.5, sections, used, 3.0, fade)
    for r in range(rows):
        want = lfilter([tilt[r, 0]], [1.0, tilt[r, 3]], flow[r])
        if aspiration[r] > 0:
            want = want + aspiration[r] * np.where(voiced[r] & ~open_phase[r], 0.5, 1.0) * noise
        for b, use in zip(sections[r], used[r]):
            if use:
                want = lfilter(b[:3], [1.0, b[3], b[4]], want)
        want = want * 3.0
        want[:80] *= fade
        assert _same_bits(got[r], want)


def test_sosfilt_is_lfilter_section_by_section_for_the_mouths_sections():
    """The identity :func:`held_sounds` rests on: ``sosfilt`` of resonators (no feed-forward part),
    antiresonators and the radiation difference (no feedback) is ``lfilter`` section by section."""
    from scipy.signal import lfilter, sosfilt

    rng = np.random.default_rng(4)
    x = rng.standard_normal((6, 800))
    x[:, :50] = 0.0  # a silent start: the signs of the zeros count
    sections = np.concatenate([antiresonator([1500.0], [100.0], 16000), resonator([300.0, 3500.0, 7000.0],
                               [90.0, 200.0, 300.0], 16000), [[1.0, -1.0, 0.0, 0.0, 0.0]]])
    want = x
    for b in sections:
        want = lfilter(b[:3], [1.0, b[3], b[4]], want, axis=1)
    assert _same_bits(sosfilt(np.insert(sections, 3, 1.0, axis=-1), x, axis=1), want)


def _autocorrelations(rng: np.random.Generator, frames: int, order: int) -> np.ndarray:
    x = rng.standard_normal((frames, 400)) * rng.uniform(0.01, 10, (frames, 1))
    x = x * np.hamming(400)
    r = np.stack([np.einsum("...n,...n->...", x[..., k:], x[..., :400 - k]) for k in range(order + 1)], axis=-1)
    return r


@pytest.mark.parametrize("frames", [1, 20, 300])
def test_levinson_is_the_checked_versions_bits(frames):
    rng = np.random.default_rng(frames)
    r = _autocorrelations(rng, frames, 18)
    for rr in (r, np.concatenate([r, np.zeros((2, 19))])):  # with silent frames too
        a, e = levinson(rr)
        want_a, want_e = levinson_checked(rr)
        assert _same_bits(a, want_a) and _same_bits(e, want_e)
    a, e = levinson(r.reshape(-1, 1, 19)[:, :, :11], order=6)
    want_a, want_e = levinson_checked(r.reshape(-1, 1, 19)[:, :, :11], order=6)
    assert _same_bits(a, want_a) and _same_bits(e, want_e)


@pytest.mark.parametrize("bad,m", [([1.0, 1.5, 0.2, 0.1], 1), ([1.0, 0.9, 0.9, 0.0], 3)])
def test_levinson_reports_the_first_bad_reflection_as_before(bad, m):
    r = np.array([[1.0, 0.5, 0.2, 0.1], bad, [1.0, 0.2, 0.1, 0.05]])
    with pytest.raises(ValueError) as got:
        levinson(r)
    with pytest.raises(ValueError) as want:
        levinson_checked(r)
    assert str(got.value) == str(want.value) and f"|k_{m}|" in str(got.value)


def test_roots_aberth_gives_up_on_are_the_references_bits():
    """A row the Aberth iteration does not settle gets LAPACK's eigenvalues, as before (a zero constant
    term: a zero root; a silent frame's polynomial z^p; a root of multiplicity 3)."""
    rng = np.random.default_rng(5)
    a = rng.standard_normal((4, 19))
    a[:, 0] = 1.0
    a[1, -1] = 0.0
    a[2, 1:] = 0.0
    a[3] = 0.0
    a[3, :4] = np.poly([0.5, 0.5, 0.5])
    got = polynomial_roots(a)
    want = polynomial_roots_reference(a)  # complex: row 0 has complex roots
    for row in (1, 2, 3):
        assert _same_bits(got[row], want[row])
    assert not _same_bits(got[0], want[0])  # row 0 is the iteration's


def _outcome(fn, *args, **kwargs):
    """What ``fn`` returns, or the message of the ``ValueError`` it raises (an LPC of a frame whose
    autocorrelation is not positive definite in floating point)."""
    try:
        return fn(*args, **kwargs)
    except ValueError as exc:
        return str(exc)


def _same_outcome(got, want) -> bool:
    if isinstance(got, str) or isinstance(want, str):
        return got == want
    return all(_same_bits(g, w) for g, w in zip(got, want))


@pytest.mark.parametrize("fs", [8000, 16000, 22050, 44100])
def test_frame_and_heard_formants_are_the_references_bits(fs):
    rng = np.random.default_rng(fs)
    samples = int(round(0.07 * fs))
    sounds = held_sounds(_points("mixed", 70, rng), samples, fs)
    sounds[5] = 0.0  # a silent sound: no formants, level -inf
    heard = heard_formants(sounds, fs)
    want_formants, want_level = heard_formants_reference(sounds, fs, roots=polynomial_roots)
    assert _same_bits(heard.formants, want_formants) and _same_bits(heard.level_db, want_level)
    assert _same_bits(heard_formants(sounds[3], fs).formants, want_formants[3:4])
    compared = 0
    for options in ({}, {"order": 10, "window": "hann", "preemphasis": 0.0, "n_formants": 12},
                    {"window": "rectangular"}):
        frames = sounds[:, -int(0.04 * fs):]
        got = _outcome(frame_formants, frames, fs, **options)
        assert _same_outcome(got, _outcome(frame_formants_reference, frames, fs, roots=polynomial_roots,
                                           **options))
        compared += not isinstance(got, str)
    assert compared >= 2


@pytest.mark.parametrize("kind", ["shared", "unshared"])
def test_heard_formants_are_those_of_lapacks_roots_within_a_microhertz(kind):
    """The hearing with the Aberth roots against the hearing before it (LAPACK's eigenvalues): the
    same formants found, each within 1e-6 Hz (a limen is tens of Hz), the same level bits."""
    rng = np.random.default_rng(11)
    sounds = held_sounds(_points(kind, 300, rng), 1120, 16000)
    heard = heard_formants(sounds, 16000)
    want_formants, want_level = heard_formants_reference(sounds, 16000)
    assert np.array_equal(np.isnan(heard.formants), np.isnan(want_formants))
    assert np.nanmax(np.abs(heard.formants - want_formants)) <= 1e-6
    assert _same_bits(heard.level_db, want_level)


def test_frame_formants_reports_bad_input_as_before():
    with pytest.raises(ValueError, match="frame must have shape"):
        frame_formants(np.zeros(1), 16000)
    with pytest.raises(ValueError, match="window"):
        frame_formants(np.ones((2, 100)), 16000, window="kaiser")
    with pytest.raises(ValueError, match="order"):
        frame_formants(np.ones((2, 10)), 16000)


@pytest.mark.parametrize("fs", [8000, 10000, 16000, 44100])
def test_klatt_sections_as_one_batch_are_each_sections_own_bits(fs):
    """The seven resonators made as one batch are those of one call each (the nasal pair and F5 at
    or above 0.95 of the Nyquist frequency left out), on the mouth's own parameters and on random
    ones crossing that edge."""
    from amd.speech.hl import from_normalized

    rng = np.random.default_rng(fs)
    mouth = klatt_parameters(np.array([from_normalized(p) for p in rng.random((40, 10))]))
    for got, want in zip(klatt_sections(mouth, fs), klatt_sections_one_by_one(mouth, fs)):
        assert _same_bits(got, want)
    for n in (1, 3, 50):
        k = {f"F{s}": rng.uniform(50, 0.6 * fs, n) for s in ("NZ", "NP", "5", "4", "3", "2", "1")}
        k.update({f"B{s}": rng.uniform(0, 800, n) for s in ("NZ", "NP", "5", "4", "3", "2", "1")})
        k["F1"][0] = fs / 4  # the cosine of a quarter turn: b at its smallest
        k["TL"] = rng.uniform(-5, 30, n)
        for got, want in zip(klatt_sections(k, fs), klatt_sections_one_by_one(k, fs)):
            assert _same_bits(got, want)


@pytest.mark.parametrize("samples", [1, 2, 3, 1120, 8000])
def test_linear_filter_is_lfilters_bits(samples):
    """:func:`amd.speech._kernels.linear_filter` (compiled, so that speaking and hearing never load
    ``scipy.signal``) against ``lfilter`` on the filters the mouth runs: the aspiration noise's one
    pole, constant biquads, an all-pole pair, with zeros, signed zeros and a leading ``a[0] != 1``."""
    from scipy.signal import lfilter

    from amd.speech._kernels import linear_filter
    from amd.speech.klatt import NOISE_POLE

    rng = np.random.default_rng(samples)
    x = rng.standard_normal(samples)
    x[::7] = 0.0
    x[1::11] = -0.0
    filters = [([float(np.sqrt(1.0 - NOISE_POLE ** 2))], [1.0, -NOISE_POLE]), ([1.0], [1.0, -1.8, 0.9]),
               ([0.3, -0.2, 0.1], [1.0, 0.5, 0.25]), ([1.0, -1.0, 0.0], [1.0, 0.0, 0.0]),
               (list(rng.standard_normal(3)), [2.0, 0.4, -0.3]), ([0.5, 0.5], [1.0, 0.2, 0.1])]
    for b, a in filters:
        assert _same_bits(linear_filter(b, a, x), lfilter(b, a, x)), (b, a)
    with pytest.raises(ValueError, match="at least two"):
        linear_filter([1.0], [1.0], x)
