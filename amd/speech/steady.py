"""Held postures, many at once: the mouth's sound of a batch of points of the action space [JW03, Sec. 5.1].

A listener judges an attempt by a short steady stretch of its sound (Chapter 9). The mouth
(:class:`amd.speech.mouth.Mouth`) speaks one posture at a time; :func:`held_sounds` speaks the
*beginning* of the utterance of many held postures at once, with the mouth's own parameters and
sections (:func:`~amd.speech.mouth.klatt_parameters`, :func:`~amd.speech.mouth.klatt_sections`), its
KLGLOTT88 source and its seeded aspiration noise. For a posture held still every section is a
time-invariant filter, and time-invariant filters commute, so the cascade is split in two:

.. math::

    y = G \\cdot w \\cdot H_{F_1} H_{F_2} H_{F_3} \\; \\big(H_{NZ} H_{NP} H_{F_5} H_{F_4} H_{rad}
        (H_{tilt}\\, u + a\\, m\\, \\nu)\\big),

where :math:`u` is the glottal flow, :math:`a\\,m\\,\\nu` the aspiration (level, open-phase
modulation, low-passed noise), :math:`G` the output gain and :math:`w` the fade-in. The bracket
depends only on f0, f4 and the five areas and flows; postures that share them (a learner that
searches f1–f3 only, Chapter 9) share it, and only the three lowest formant resonators are run per
posture.

The samples are those of ``Mouth.speak_normalized(point, duration)`` for every ``duration`` longer
than ``samples / fs`` plus the mouth's 5 ms fade-out, up to rounding and up to the utterance's overall
gain: the mouth scales an utterance whose peak would exceed :data:`~amd.speech.mouth.PEAK_LIMIT`
down as a whole, which no formant measurement (LPC is scale-invariant) and no loudness comparison
between such loud sounds notices. Chapter 9.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from amd.core.validation import check_array, check_int
from amd.speech.mouth import (CLOSED_PHASE_NOISE, DEFAULT_FS, FRAME_SECONDS, NOISE_POLE, OUTPUT_GAIN,
                              from_normalized, klatt_parameters, klatt_sections, klglott88_source)

__all__ = ["held_sounds", "SHARED_SECTIONS", "FORMANT_SECTIONS", "BRACKET_CACHE"]

#: Rows of :func:`~amd.speech.mouth.klatt_sections`' tract that do not depend on f1–f3: nasal zero,
#: nasal pole, F5, F4, radiation.
SHARED_SECTIONS = (0, 1, 2, 3, 7)
#: Rows of the tract run per posture: F3, F2, F1.
FORMANT_SECTIONS = (4, 5, 6)
_SOURCE_KEYS = ("F0", "OQ", "voicing", "aspiration")
_FADE_SECONDS = 0.005


def held_sounds(points: Any, samples: int, fs: int = DEFAULT_FS, seed: int = 0) -> np.ndarray:
    """The first ``samples`` samples of the mouth's utterance of each held posture.

    Parameters
    ----------
    points : array_like, shape (n, 10) or (10,)
        Points of the action space ``[0, 1]^10`` (:func:`amd.speech.mouth.from_normalized`).
    samples : int
        Samples per utterance (≥ 2 · the 5 ms fade-in).
    fs : int
        Sampling rate (8000–48000 Hz, as the mouth's).
    seed : int
        Aspiration-noise seed (the mouth's default 0).

    Returns
    -------
    numpy.ndarray, shape (n, samples)
        One utterance per row (a single point gives one row).

    Notes
    -----
    The bracket of the module docstring is computed once per distinct set of shared parameters and
    remembered (:data:`BRACKET_CACHE` of them).
    """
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
    shared = np.concatenate([tilt[:, 0], tract[:, SHARED_SECTIONS].reshape(len(pts), -1),
                             np.stack([klatt[k] for k in _SOURCE_KEYS], axis=1)], axis=1)
    keys = [row.tobytes() for row in shared]
    out = np.empty((len(pts), samples))
    formants = tract[:, FORMANT_SECTIONS]
    for r, key in enumerate(keys):
        signal = _bracket(key, samples, fs, seed)
        for b0, _, _, a1, a2 in formants[r]:
            signal = lfilter([b0], [1.0, a1, a2], signal)
        out[r] = signal
    out *= OUTPUT_GAIN
    if ramp > 0:
        out[:, :ramp] *= 0.5 - 0.5 * np.cos(np.pi * (np.arange(ramp) + 0.5) / ramp)
    return out


#: How many brackets (shared parts of the cascade) :func:`held_sounds` remembers.
BRACKET_CACHE = 256


@functools.lru_cache(maxsize=BRACKET_CACHE)
def _bracket(key: bytes, samples: int, fs: int, seed: int) -> np.ndarray:
    """The shared part of the cascade for one row of shared parameters (module docstring)."""
    from scipy.signal import lfilter

    row = np.frombuffer(key, dtype=float)
    tilt = row[:5]
    sections = row[5:5 + 5 * len(SHARED_SECTIONS)].reshape(len(SHARED_SECTIONS), 5)
    f0, oq, voicing, aspiration = row[5 + 5 * len(SHARED_SECTIONS):]
    frame_length = int(round(fs * FRAME_SECONDS))
    n_frames = -(-samples // frame_length)
    flow, open_phase = klglott88_source(np.full(n_frames, f0), np.full(n_frames, oq), np.full(n_frames, voicing),
                                        fs, frame_length, samples)
    signal = lfilter([tilt[0]], [1.0, tilt[3]], flow)
    if aspiration > 0:
        noise = lfilter([math.sqrt(1.0 - NOISE_POLE ** 2)], [1.0, -NOISE_POLE],
                        np.random.default_rng(seed).standard_normal(samples))
        closed = (voicing > 0) & ~open_phase
        signal = signal + aspiration * np.where(closed, CLOSED_PHASE_NOISE, 1.0) * noise
    for b in sections:
        if not np.array_equal(b, (1.0, 0.0, 0.0, 0.0, 0.0)):
            signal = lfilter(b[:3], [1.0, b[3], b[4]], signal)
    signal.flags.writeable = False
    return signal
