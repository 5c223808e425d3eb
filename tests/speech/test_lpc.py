"""Autocorrelation LPC (amd.speech.lpc): Levinson–Durbin against a direct Toeplitz solve, a known AR
process, and formants from the roots of a known all-pole filter."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import solve_toeplitz, toeplitz
from scipy.signal import lfilter

from amd.speech import lpc


def _ar_signal(a: np.ndarray, n: int, seed: int, sigma: float = 1.0) -> np.ndarray:
    """White noise of variance sigma² through 1 / A(z)."""
    e = np.random.default_rng(seed).normal(0.0, sigma, n + 1000)
    return lfilter([1.0], a, e)[1000:]  # drop the start-up transient


def _poles_polynomial(freqs: list[float], bws: list[float], fs: float) -> np.ndarray:
    poly = np.array([1.0])
    for f, b in zip(freqs, bws):
        r = np.exp(-np.pi * b / fs)
        poly = np.convolve(poly, [1.0, -2 * r * np.cos(2 * np.pi * f / fs), r * r])
    return poly


def test_autocorrelation_matches_numpy_correlate_and_is_batched():
    x = np.random.default_rng(0).standard_normal((3, 50))
    r = lpc.autocorrelation(x, 8)
    for row, rr in zip(x, r):
        full = np.correlate(row, row, mode="full")[49:49 + 9]
        np.testing.assert_allclose(rr, full, rtol=1e-12)


def test_levinson_solves_the_toeplitz_normal_equations():
    rng = np.random.default_rng(1)
    for order in (1, 2, 5, 12):
        x = rng.standard_normal(400) * np.hamming(400)
        r = lpc.autocorrelation(x, order)
        a, err = lpc.levinson(r, order)
        assert a[0] == 1.0
        direct = solve_toeplitz(r[:order], -r[1:order + 1])
        np.testing.assert_allclose(a[1:], direct, rtol=1e-9, atol=1e-12)
        # E_p = r_0 + sum_k a_k r_k (the minimum of the quadratic form)
        assert err == pytest.approx(r[0] + a[1:] @ r[1:order + 1], rel=1e-10)


def test_levinson_is_batched_like_a_loop():
    x = np.random.default_rng(2).standard_normal((4, 2, 160))
    r = lpc.autocorrelation(x, 10)
    a, err = lpc.levinson(r)
    assert a.shape == (4, 2, 11) and err.shape == (4, 2)
    a0, e0 = lpc.levinson(r[3, 1])
    np.testing.assert_allclose(a[3, 1], a0, rtol=1e-13)
    assert err[3, 1] == pytest.approx(float(e0), rel=1e-13)


def test_lpc_recovers_a_known_ar_process_within_its_sampling_error():
    # A stable AR(4): two resonances (500 Hz / 80 Hz wide, 1800 Hz / 150 Hz wide at 8 kHz).
    a_true = _poles_polynomial([500.0, 1800.0], [80.0, 150.0], 8000.0)
    n = 2 ** 16
    x = _ar_signal(a_true, n, seed=3)
    a_hat, err = lpc.lpc(x, 4, window="rectangular", preemphasis=0.0)
    # Yule–Walker estimates are asymptotically normal with covariance sigma² R⁻¹ / N, where R is the
    # p×p Toeplitz matrix of the true autocorrelation (estimated here from the long record).
    r = lpc.autocorrelation(x, 4) / n
    se = np.sqrt(np.diag(np.linalg.inv(toeplitz(r[:4]))) / n)
    assert np.all(np.abs(a_hat[1:] - a_true[1:]) < 5 * se)
    # Error power per sample estimates the innovation variance 1 (relative SE sqrt(2/N)).
    assert err / n == pytest.approx(1.0, abs=5 * np.sqrt(2.0 / n))


def test_lpc_formants_of_a_known_all_pole_filter():
    # Four formant-like resonances spread over the band (a tract-like, not too peaky spectrum:
    # the autocorrelation method needs a moderate spectral dynamic range).
    fs = 8000.0
    freqs, bws = [500.0, 1500.0, 2500.0, 3500.0], [60.0, 90.0, 120.0, 150.0]
    x = _ar_signal(_poles_polynomial(freqs, bws, fs), 8000, seed=4)
    found = lpc.lpc_formants(x, fs, order=8, n_formants=4, preemphasis=0.0)
    # Each estimate lies within a quarter of its own bandwidth of the true frequency.
    assert np.all(np.abs(found.frequencies - freqs) < 0.25 * np.array(bws))
    assert np.all(np.abs(found.bandwidths - bws) < 0.5 * np.array(bws))
    assert found.tracks.shape[1] == 4


def test_poles_to_formants_reads_frequency_and_bandwidth_from_a_root():
    fs = 10000.0
    poly = _poles_polynomial([1234.0], [77.0], fs)
    f, b = lpc.poles_to_formants(poly, fs)
    assert f[0] == pytest.approx(1234.0, rel=1e-12)
    assert b[0] == pytest.approx(77.0, rel=1e-10)
    # too wide or too low candidates are dropped
    assert len(lpc.poles_to_formants(poly, fs, max_bandwidth=50.0)[0]) == 0
    assert len(lpc.poles_to_formants(poly, fs, min_frequency=2000.0)[0]) == 0


def test_polynomial_roots_are_numpy_roots_for_every_row():
    rng = np.random.default_rng(3)
    a = np.concatenate([np.ones((6, 1)), rng.standard_normal((6, 7))], axis=1)
    a[5, -1] = 0.0  # a zero trailing coefficient is a zero root
    roots = lpc.polynomial_roots(a)
    for row, got in zip(a, roots):
        want = np.roots(row)
        assert len(got) == 7
        # every root of numpy's is one of ours (and the counts agree)
        assert max(np.min(np.abs(got - w)) for w in want) < 1e-10
        assert max(np.min(np.abs(want - g)) for g in got) < 1e-10 or not row[-1]
    with pytest.raises(ValueError, match="leading"):
        lpc.polynomial_roots([0.0, 1.0, 2.0])


def _matched(got: np.ndarray, want: np.ndarray) -> float:
    """The largest distance, relative to max(1, |root|), between a root of ``want`` and the nearest
    unmatched root of ``got`` (each root matched once, nearest first)."""
    left = list(got)
    worst = 0.0
    for w in sorted(want, key=abs):
        d = np.abs(np.array(left) - w)
        j = int(np.argmin(d))
        worst = max(worst, d[j] / max(1.0, abs(w)))
        left.pop(j)
    return worst


def _residual(roots: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``|P(z)| / Σ |a_k| |z|^(p-k)`` of each root: its backward error, in units of the coefficients."""
    return np.abs(np.polyval(a, roots)) / np.polyval(np.abs(a), np.abs(roots))


@pytest.mark.parametrize("degree", [1, 2, 3, 7, 12, 18, 24])
def test_the_aberth_roots_are_lapacks_within_rounding(degree):
    """Random polynomials (roots inside and outside the unit circle) and polynomials of resonances as
    LPC finds them: every root is one to working precision (a backward error of a few ulps, as LAPACK's
    are), and the roots are those of ``numpy.roots``, one for one, to 1e-8 of their modulus (two correct
    answers to rounding differ by up to the condition number times the rounding: up to 2e-10 here,
    for 12 resonances crowded into 200-3800 Hz)."""
    from amd.speech._kernels import aberth_roots

    rng = np.random.default_rng(degree)
    a = np.concatenate([rng.uniform(0.5, 2.0, (30, 1)), rng.standard_normal((30, degree))], axis=1)
    speech = [_poles_polynomial(list(rng.uniform(200, 3800, (degree + 1) // 2)),
                                list(rng.uniform(30, 400, (degree + 1) // 2)), 8000.0)[:degree + 1]
              for _ in range(10)]
    a = np.concatenate([a, np.array(speech)])
    roots = lpc.polynomial_roots(a)
    _, found = aberth_roots(a[:, 1:] / a[:, :1])
    assert found.all()  # the iteration, not the fallback, is what is compared
    eps = np.finfo(float).eps
    for row, got in zip(a, roots):
        want = np.roots(row)
        assert _residual(got, row).max() <= 8 * (degree + 1) * eps
        assert _matched(got, want) < 1e-8
        if degree <= 18:  # the hearing's orders
            assert _matched(got, want) < 1e-10


def test_every_lpc_polynomial_of_the_hearing_mix_is_found_by_the_iteration():
    """The speed of the hearing rests on the iteration settling every frame it hears that has a sound
    (Chapter 10's mix: postures of the audible subspace around the neutral vowel, and of the whole
    cube; a silent posture's polynomial is z^p, for LAPACK)."""
    from amd.speech._kernels import aberth_roots
    from amd.speech.audible import NEUTRAL_VOWEL
    from amd.speech.steady import held_sounds

    rng = np.random.default_rng(0)
    points = np.tile(np.array(NEUTRAL_VOWEL), (400, 1))
    points[:, :4] = rng.random((400, 4))
    points = np.concatenate([points, rng.random((400, 10))])
    frames = held_sounds(points, 1120, 16000)[:, 480:1120]
    a, _ = lpc.lpc(frames, lpc.default_order(16000), preemphasis=lpc.DEFAULT_PREEMPHASIS)
    _, found = aberth_roots(a[:, 1:] / a[:, :1])
    silent = np.all(frames == 0.0, axis=1)
    assert 0 < silent.sum() < 100  # the cube has silent postures: they are not asked of the iteration
    assert found[~silent].all(), np.flatnonzero(~found & ~silent)


def test_frame_formants_are_the_lowest_candidates_of_each_frame():
    fs = 8000.0
    polys = [_poles_polynomial(f, b, fs) for f, b in (([500.0, 1500.0, 2500.0], [60.0, 90.0, 120.0]),
                                                      ([700.0, 1100.0, 2900.0], [80.0, 80.0, 150.0]))]
    frames = np.stack([_ar_signal(p, 512, seed=i) for i, p in enumerate(polys)])
    freq, bw = lpc.frame_formants(frames, fs, order=8, n_formants=5, preemphasis=0.0)
    assert freq.shape == bw.shape == (2, 5)
    for k, frame in enumerate(frames):
        a, _ = lpc.lpc(frame, 8, preemphasis=0.0)
        f, b = lpc.poles_to_formants(a, fs)
        n = min(5, len(f))
        np.testing.assert_allclose(freq[k, :n], f[:n], rtol=1e-9)
        np.testing.assert_allclose(bw[k, :n], b[:n], rtol=1e-7)
        assert np.all(np.isnan(freq[k, n:]))  # fewer candidates than asked for: NaN
    silent, _ = lpc.frame_formants(np.zeros((1, 64)), fs, order=4)
    assert np.all(np.isnan(silent))


def test_silent_frame_gets_the_trivial_predictor():
    a, err = lpc.levinson(np.zeros(5))
    np.testing.assert_array_equal(a, [1, 0, 0, 0, 0])
    assert err == 0.0
    a, err = lpc.lpc(np.zeros((2, 64)), 4)
    np.testing.assert_array_equal(a[:, 1:], 0.0)


def test_default_order_rule():
    assert lpc.default_order(16000) == 18
    assert lpc.default_order(10000) == 12


@pytest.mark.parametrize("call, match", [
    (lambda: lpc.autocorrelation(np.ones(10), 10), "order"),
    (lambda: lpc.autocorrelation([1.0, np.nan, 2.0], 1), "frame"),
    (lambda: lpc.levinson([-1.0, 0.5]), r"r\[..., 0\]"),
    (lambda: lpc.levinson([0.0, 0.5]), "not an autocorrelation"),
    (lambda: lpc.levinson([1.0, 2.0]), "positive definite"),
    (lambda: lpc.levinson([1.0]), "M >= 2"),
    (lambda: lpc.lpc(np.ones(32), 4, window="kaiser"), "window"),
    (lambda: lpc.lpc(np.ones(32), 4, preemphasis=1.0), "preemphasis"),
    (lambda: lpc.lpc_formants(np.zeros(8000), 16000), "silent"),
    (lambda: lpc.lpc_formants(np.ones(100), 16000), "steady part"),
    (lambda: lpc.lpc_formants(np.ones(8000), 16000, steady=(0.8, 0.2)), r"steady\[1\]"),
])
def test_bad_input_is_reported(call, match):
    with pytest.raises((ValueError, TypeError), match=match):
        call()
