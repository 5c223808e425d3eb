"""Slow, obviously correct reference implementations the tests and benchmarks compare against."""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

import math

from amd.core.streams import stream
from amd.core.validation import check_array, check_choice, check_int, check_real
from amd.speech.hl import from_normalized
from amd.speech.klatt import (CLOSED_PHASE_NOISE, NOISE_POLE, _check_cascade, klatt_parameters, klatt_sections,
                              klglott88_flow)
from amd.speech.lpc import DEFAULT_PREEMPHASIS, WINDOWS, _candidates, autocorrelation, default_order, taper
from amd.speech.mouth import DEFAULT_FS, OUTPUT_GAIN
from amd.speech.steady import _FADE_SECONDS, FORMANT_SECTIONS, SHARED_SECTIONS

__all__ = ["tv_cascade_per_sample", "fig9_points_per_brain", "resonator_cascade_stepwise", "held_sources_floor",
           "held_sounds_by_lfilter", "levinson_checked", "lpc_reference", "polynomial_roots_reference",
           "frame_formants_reference", "heard_formants_reference"]


def tv_cascade_per_sample(x: Any, sections: Any, frame_length: int) -> np.ndarray:
    """Reference implementation of :func:`tv_cascade`: the direct-form-I recursion sample by sample
    in plain Python (about 100 times slower; used by the tests and the benchmark)."""
    x, sections, length = _check_cascade(x, sections, frame_length)
    coeffs = sections.tolist()
    state = [[0.0, 0.0, 0.0, 0.0] for _ in range(sections.shape[1])]  # x1, x2, y1, y2
    out = np.empty(len(x))
    for i, value in enumerate(x.tolist()):
        frame = coeffs[i // length]
        for (b0, b1, b2, a1, a2), st in zip(frame, state):
            x1, x2, y1, y2 = st
            y = b0 * value + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2
            st[0], st[1], st[2], st[3] = value, x1, y, y1
            value = y
        out[i] = value
    return out


def fig9_points_per_brain(iterations: int = 600, runs: int = 10, seed: int = 0, context: str = "ear",
                          vowels: tuple[str, ...] = ("a", "e", "i", "o", "u"), learner: str = "dudc",
                          learner_config: Any = None, token_sd: float = 0.25, voice: str = "male",
                          judge: str = "hl", record: tuple[int, ...] = (), memory: str | None = None,
                          listener: Any = None) -> dict[str, Any]:
    """Reference implementation of :func:`amd.results.vowels.fig9_points`: each brain ticked alone to
    the end (``Brain.tick``, its listener hearing one point at a time), one after the other — the
    loop before the brains stepped in lockstep (used by the tests and ``benchmarks/bench_fig9.py``)."""
    from amd.teaching.brain import Brain
    from amd.teaching.vowel_teacher import VowelTeacher

    out: dict[str, Any] = {"vowels": tuple(vowels)}
    for vi, vowel in enumerate(vowels):
        points = np.empty((runs, iterations + 1, 10))
        n_states = np.empty(runs, dtype=np.int64)
        sounds = []
        for r in range(runs):
            rng = stream(seed, 9, vi, r)
            teacher = VowelTeacher({vowel: vowel}, voice=voice, token_sd=token_sd, judge=judge, rng=rng,
                                   listener=listener)
            brain = Brain(context=context, learner=learner, learner_config=learner_config, memory=memory, rng=rng)
            points[r, 0] = brain.rest_posture
            for n in range(1, iterations + 1):
                speak = r == 0 and n in record
                tick = brain.tick(teacher, vowel, speak=speak)
                points[r, n] = brain.learner(tick.state).point[0]
                if speak:
                    sounds.append(tick.sound)
            n_states[r] = brain.n_states
        out[vowel] = points
        out[f"{vowel}/target"] = teacher.target(vowel)
        out[f"{vowel}/states"] = n_states
        if record:
            out[f"{vowel}/sounds"] = np.array(sounds)
    return out


def resonator_cascade_stepwise(x: np.ndarray, b0: np.ndarray, a1: np.ndarray, a2: np.ndarray) -> np.ndarray:
    """Reference of :func:`amd.speech.steady.resonator_cascade`: the pipeline as first written, a fresh
    array per operation (nine NumPy calls per step)."""
    rows, n = x.shape
    sections = b0.shape[1]
    b, c1, c2 = (np.ascontiguousarray(v.T) for v in (b0, -a1, -a2))
    z1 = np.zeros((sections, rows))
    z2 = np.zeros((sections, rows))
    v = np.zeros((sections, rows))
    xt = np.ascontiguousarray(x.T)
    out = np.empty((n, rows))
    last = sections - 1
    for step in range(n + last):
        v[1:] = v[:-1].copy() if sections > 1 else v[1:]
        v[0] = xt[step] if step < n else 0.0
        y = b * v + z1
        z1 = c1 * y + z2
        z2 = c2 * y
        v = y
        if step >= last:
            out[step - last] = y[last]
    return np.ascontiguousarray(out.T)


def held_sources_floor(f0: np.ndarray, open_quotient: np.ndarray, amplitude: np.ndarray, fs: float,
                       samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Reference of :func:`amd.speech.steady.held_sources`: each sample's period by ``floor(n / P)``,
    fixed next to a period start (the first vectorised version)."""
    f0, oq, amp = (np.asarray(x, dtype=float) for x in (f0, open_quotient, amplitude))
    period = fs / f0
    count = int(np.ceil(samples / period.min())) + 2
    starts = np.concatenate([np.zeros((len(f0), 1)),
                             np.cumsum(np.broadcast_to(period[:, None], (len(f0), count)), axis=1)], axis=1)
    n = np.arange(samples, dtype=float)[None, :]
    k = np.clip(np.floor(n / period[:, None]).astype(np.int64), 0, count - 1)
    begin = np.take_along_axis(starts, k, axis=1)
    end = np.take_along_axis(starts, k + 1, axis=1)
    # n / P and the running sums round differently only next to a period start: fix those samples
    early, late = np.nonzero(begin > n), np.nonzero(end <= n)
    for (r, c), shift in ((early, -1), (late, 1)):
        k[r, c] += shift
        begin[r, c], end[r, c] = starts[r, k[r, c]], starts[r, k[r, c] + 1]
    tau = (n - begin) / (oq[:, None] * (end - begin))
    return amp[:, None] * klglott88_flow(tau), (tau < 1.0) & (amp[:, None] > 0)


def held_sounds_by_lfilter(points: Any, samples: int, fs: int = DEFAULT_FS, seed: int = 0) -> np.ndarray:
    """Reference of :func:`amd.speech.steady.held_sounds`: groups by ``numpy.unique(axis=0)``, one
    ``lfilter`` call per group and section, the formants by ``lfilter`` per row (below 64 rows) or
    :func:`resonator_cascade_stepwise` (the version before the hearing was made cheaper)."""
    from scipy.signal import lfilter  # scipy.signal loads on first use (~1 s)

    pts = check_array("points", points, low=0.0, high=1.0)
    pts = pts.reshape(1, -1) if pts.ndim == 1 else pts
    if pts.ndim != 2 or pts.shape[1] != 10:
        raise ValueError(f"points must have shape (n, 10) or (10,), got {np.shape(points)}")
    fs = check_int("fs", fs, low=8000, high=48000)
    ramp = int(round(_FADE_SECONDS * fs))
    samples = check_int("samples", samples, low=2 * ramp)
    seed = check_int("seed", seed, low=0)
    klatt = klatt_parameters(from_normalized(pts))
    tilt, tract = klatt_sections(klatt, fs)
    flow, open_phase = held_sources_floor(klatt["F0"], klatt["OQ"], klatt["voicing"], fs, samples)
    noise = lfilter([math.sqrt(1.0 - NOISE_POLE ** 2)], [1.0, -NOISE_POLE],
                    stream(seed).standard_normal(samples))
    chain = np.concatenate([tilt[:, 0], tract[:, SHARED_SECTIONS].reshape(len(pts), -1),
                            klatt["aspiration"][:, None]], axis=1)
    _, first, group = np.unique(chain, axis=0, return_index=True, return_inverse=True)
    out = np.empty((len(pts), samples))
    for g, r in enumerate(first):
        rows = np.flatnonzero(group.ravel() == g)
        b0, _, _, a1, _ = tilt[r, 0]
        signal = lfilter([b0], [1.0, a1], flow[rows], axis=1)
        if klatt["aspiration"][r] > 0:
            closed = (klatt["voicing"][rows, None] > 0) & ~open_phase[rows]
            signal = signal + klatt["aspiration"][r] * np.where(closed, CLOSED_PHASE_NOISE, 1.0) * noise
        for s in SHARED_SECTIONS:
            b = tract[r, s]
            if not np.array_equal(b, (1.0, 0.0, 0.0, 0.0, 0.0)):
                signal = lfilter(b[:3], [1.0, b[3], b[4]], signal, axis=1)
        out[rows] = signal
    formants = tract[:, FORMANT_SECTIONS]
    if len(pts) >= 64:
        out = resonator_cascade_stepwise(out, formants[..., 0], formants[..., 3], formants[..., 4])
    else:
        for r in range(len(pts)):
            signal = out[r]
            for b0, _, _, a1, a2 in formants[r]:
                signal = lfilter([b0], [1.0, a1, a2], signal)
            out[r] = signal
    out *= OUTPUT_GAIN
    if ramp > 0:
        out[:, :ramp] *= 0.5 - 0.5 * np.cos(np.pi * (np.arange(ramp) + 0.5) / ramp)
    return out


def levinson_checked(r: Any, order: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Reference of :func:`amd.speech.lpc.levinson`: every reflection coefficient checked as it is
    computed, ``numpy.where`` for silent frames at every order."""
    r = check_array("r", r)
    if r.ndim < 1 or r.shape[-1] < 2:
        raise ValueError(f"r must have shape (..., M) with M >= 2, got {r.shape}")
    order = r.shape[-1] - 1 if order is None else check_int("order", order, low=1, high=r.shape[-1] - 1)
    if np.any(r[..., 0] < 0):
        raise ValueError("r[..., 0] (the frame energy) must be >= 0")
    silent = r[..., 0] == 0
    if np.any(silent & np.any(r[..., 1:order + 1] != 0, axis=-1)):
        raise ValueError("r is not an autocorrelation: r[..., 0] = 0 but another lag is non-zero")
    a = np.zeros(r.shape[:-1] + (order + 1,))
    a[..., 0] = 1.0
    error = r[..., 0].copy()
    safe_error = np.where(silent, 1.0, error)
    for m in range(1, order + 1):
        acc = r[..., m] + np.einsum("...j,...j->...", a[..., 1:m], r[..., m - 1:0:-1])
        k = np.where(silent, 0.0, -acc / safe_error)
        if np.any(np.abs(k) >= 1.0):
            raise ValueError(f"r is not positive definite: reflection coefficient |k_{m}| >= 1")
        a[..., 1:m] = a[..., 1:m] + k[..., None] * a[..., m - 1:0:-1]
        a[..., m] = k
        error = error * (1.0 - k * k)
        safe_error = np.where(silent, 1.0, error)
    return a, error


def lpc_reference(frame: Any, order: int, window: str = "hamming",
        preemphasis: float = DEFAULT_PREEMPHASIS) -> tuple[np.ndarray, np.ndarray]:
    """Reference of :func:`amd.speech.lpc.lpc` (calls :func:`levinson_checked`)."""
    x = check_array("frame", frame)
    if x.ndim < 1 or x.shape[-1] < 2:
        raise ValueError(f"frame must have shape (..., N) with N >= 2, got {x.shape}")
    window = check_choice("window", window, WINDOWS)
    alpha = check_real("preemphasis", preemphasis, low=0.0, high=1.0, high_open=True)
    order = check_int("order", order, low=1, high=x.shape[-1] - 1)
    if alpha:
        x = np.concatenate((x[..., :1], x[..., 1:] - alpha * x[..., :-1]), axis=-1)
    x = x * taper(window, x.shape[-1])
    return levinson_checked(autocorrelation(x, order), order)


def polynomial_roots_reference(a: Any) -> np.ndarray:
    """Reference of :func:`amd.speech.lpc.polynomial_roots`: the companion matrices built by fancy indexing."""
    a = check_array("a", a)
    if a.ndim < 1 or a.shape[-1] < 2:
        raise ValueError(f"a must have shape (..., p + 1) with p >= 1, got {a.shape}")
    if np.any(a[..., 0] == 0):
        raise ValueError("a[..., 0] (the leading coefficient) must be non-zero")
    p = a.shape[-1] - 1
    companion = np.zeros(a.shape[:-1] + (p, p))
    companion[..., 0, :] = -a[..., 1:] / a[..., :1]
    companion[..., np.arange(1, p), np.arange(p - 1)] = 1.0
    return np.linalg.eigvals(companion)


def frame_formants_reference(frames: Any, fs: float, order: int | None = None, n_formants: int = 4,
                   window: str = "hamming", preemphasis: float = DEFAULT_PREEMPHASIS,
                   min_frequency: float = 90.0, max_bandwidth: float = 600.0,
                   roots: Callable[[np.ndarray], np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Reference of :func:`amd.speech.lpc.frame_formants` (calls :func:`lpc_reference` and ``roots``:
    by default :func:`polynomial_roots_reference`, LAPACK's eigenvalues, the code before the roots were
    found by the Aberth iteration; :func:`amd.speech.lpc.polynomial_roots` to compare the rest bit for bit)."""
    roots = polynomial_roots_reference if roots is None else roots
    x = check_array("frames", frames)
    fs = check_real("fs", fs, low=0.0, low_open=True)
    order = default_order(fs) if order is None else check_int("order", order, low=1)
    n_formants = check_int("n_formants", n_formants, low=1)
    min_frequency = check_real("min_frequency", min_frequency, low=0.0)
    max_bandwidth = check_real("max_bandwidth", max_bandwidth, low=0.0, low_open=True)
    a, _ = lpc_reference(x, order, window=window, preemphasis=preemphasis)
    freq, bandwidth = _candidates(roots(a), fs, min_frequency, max_bandwidth)
    pad = max(0, n_formants - freq.shape[-1])
    freq = np.concatenate([freq, np.full(freq.shape[:-1] + (pad,), np.inf)], axis=-1)[..., :n_formants]
    bandwidth = np.concatenate([bandwidth, np.full(bandwidth.shape[:-1] + (pad,), np.inf)],
                               axis=-1)[..., :n_formants]
    missing = ~np.isfinite(freq)
    return np.where(missing, np.nan, freq), np.where(missing, np.nan, bandwidth)


def heard_formants_reference(sounds: Any, fs: int = DEFAULT_FS,
                             segment: tuple[float, float] = (0.030, 0.070),
                             roots: Callable[[np.ndarray], np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Reference of :func:`amd.speech.perception.heard_formants` (calls :func:`frame_formants_reference`
    with ``roots``): F1-F3 and the level of each sound's steady frame."""
    x = check_array("sounds", sounds)
    x = x.reshape(1, -1) if x.ndim == 1 else x
    fs = int(check_real("fs", fs, low=1000.0))
    a, b = int(round(segment[0] * fs)), int(round(segment[1] * fs))
    frame = x[:, a:b]
    freq, _ = frame_formants_reference(frame, fs, n_formants=3, roots=roots)
    power = np.mean(frame ** 2, axis=1)
    with np.errstate(divide="ignore"):
        level = 10.0 * np.log10(power)
    return freq, level


def klatt_sections_one_by_one(klatt: Any, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """Reference of :func:`amd.speech.klatt.klatt_sections`: the tilt, and each tract section by its own
    :func:`~amd.speech.klatt.resonator` call, the nasal zero inverted as ``antiresonator`` inverted it
    before the two shared a helper (the code before the sections were made as one batch)."""
    from amd.speech.klatt import _IDENTITY, resonator, tilt_pole

    def antiresonator(frequency: Any, bandwidth: Any, fs: float) -> np.ndarray:
        res = resonator(frequency, bandwidth, fs)
        a = res[..., 0]
        z = np.zeros_like(a)
        return np.stack([1.0 / a, res[..., 3] / a, res[..., 4] / a, z, z], axis=-1)

    p = tilt_pole(klatt["TL"], fs)
    tilt = np.stack([1.0 - p, 0 * p, 0 * p, -p, 0 * p], axis=-1)[:, None, :]
    sections = [antiresonator(klatt["FNZ"], klatt["BNZ"], fs), resonator(klatt["FNP"], klatt["BNP"], fs)]
    sections += [resonator(klatt[f"F{k}"], klatt[f"B{k}"], fs) for k in (5, 4, 3, 2, 1)]
    for i, key in ((0, "FNZ"), (1, "FNP"), (2, "F5")):
        sections[i][klatt[key] >= 0.95 * 0.5 * fs] = _IDENTITY
    sections.append(np.tile([1.0, -1.0, 0.0, 0.0, 0.0], (len(p), 1)))
    return tilt, np.stack(sections, axis=1)


def pbo_scaled_duels_reference(e: np.ndarray, s: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Reference of :func:`amd.algorithms._kernels.scaled_duels`: the NumPy product that
    :class:`~amd.algorithms.pbo.PreferenceBO` wrote before it was compiled."""
    return np.multiply(e, s[:, :, None] * s[:, None, :], out=out)


def pbo_back_substitution_reference(low: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Reference of :func:`amd.algorithms._kernels.back_substitution`: the learner's NumPy back
    substitution before it was compiled, one row of every run at a time with ``numpy.einsum``."""
    k = u.shape[1]
    out = np.empty_like(u)
    for i in range(k - 1, -1, -1):
        out[:, i] = (u[:, i] - np.einsum("rj,rj->r", low[:, i + 1:k, i], out[:, i + 1:])) / low[:, i, i]
    return out
