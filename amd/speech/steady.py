"""Held postures, many at once: the mouth's sound of a batch of points of the action space [JW03, Sec. 5.1].

A listener judges an attempt by a short steady stretch of its sound (Chapter 10). The mouth
(:class:`amd.speech.mouth.Mouth`) speaks one posture at a time; :func:`held_sounds` speaks the
*beginning* of the utterance of many held postures at once, with the mouth's own parameters and
sections (:func:`~amd.speech.mouth.klatt_parameters`, :func:`~amd.speech.mouth.klatt_sections`), its
KLGLOTT88 source and its seeded aspiration noise. For a posture held still every section is a
time-invariant filter, and time-invariant filters commute, so the cascade runs in this order:

.. math::

    y = G \\cdot w \\cdot H_{F_1} H_{F_2} H_{F_3} \\; \\big(H_{NZ} H_{NP} H_{F_5} H_{F_4} H_{rad}
        (H_{tilt}\\, u + a\\, m\\, \\nu)\\big),

where :math:`u` is the glottal flow, :math:`a\\,m\\,\\nu` the aspiration (level, open-phase
modulation, low-passed noise), :math:`G` the output gain and :math:`w` the fade-in. Each posture's
chain runs in one compiled pass (:func:`amd.speech._kernels.filter_held`) that computes what
``scipy.signal.lfilter`` computes section by section, bit for bit, however the postures are batched
(``tests/speech/test_hearing_bits.py``): a batch of one costs what a row of a batch of many costs.

The samples are those of ``Mouth.speak_normalized(point, duration)`` for every ``duration`` longer
than ``samples / fs`` plus the mouth's 5 ms fade-out, up to rounding and up to the utterance's overall
gain: the mouth scales an utterance whose peak would exceed :data:`~amd.speech.mouth.PEAK_LIMIT`
down as a whole, which no formant measurement (LPC is scale-invariant) and no loudness comparison
between such loud sounds notices. Chapter 10.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

from amd.core.streams import stream
from amd.core.validation import check_array, check_int
from amd.speech._kernels import filter_held, held_flow
from amd.speech.hl import from_normalized
from amd.speech.klatt import (_IDENTITY, CLOSED_PHASE_NOISE, KLGLOTT88_SCALE, aspiration_noise, klatt_parameters,
                              klatt_sections)
from amd.speech.mouth import DEFAULT_FS, OUTPUT_GAIN

__all__ = ["held_sounds", "held_sources", "SHARED_SECTIONS", "FORMANT_SECTIONS"]

#: Rows of :func:`~amd.speech.mouth.klatt_sections`' tract that do not depend on f1–f3: nasal zero,
#: nasal pole, F5, F4, radiation.
SHARED_SECTIONS = (0, 1, 2, 3, 7)
#: Rows of the tract run per posture: F3, F2, F1.
FORMANT_SECTIONS = (4, 5, 6)
_SOURCE_KEYS = ("F0", "OQ", "voicing", "aspiration")
_FADE_SECONDS = 0.005


def held_sources(f0: np.ndarray, open_quotient: np.ndarray, amplitude: np.ndarray, fs: float,
                 samples: int) -> tuple[np.ndarray, np.ndarray]:
    """KLGLOTT88 flow and open phase of held postures, one row per posture.

    :func:`amd.speech.mouth.klglott88_source` for parameters that do not change, vectorised over the
    postures: the period starts :math:`t_k` are the same running sums of :math:`f_s / F_0`
    (``numpy.cumsum`` adds in the same order as the mouth's loop), and sample ``n`` belongs to the
    last period with :math:`t_k \\le n`, i.e. period ``k`` holds the samples
    :math:`\\lceil t_k \\rceil … \\lceil t_{k+1} \\rceil − 1` (the mouth's ``searchsorted``), so the
    samples are the mouth's: :math:`\\tau = (n − t_k) / (OQ\\,(t_{k+1} − t_k))`.
    """
    f0, oq, amp = (np.asarray(x, dtype=float) for x in (f0, open_quotient, amplitude))
    rows = len(f0)
    period = fs / f0
    count = int(np.ceil(samples / period.min())) + 2
    starts = np.concatenate([np.zeros((rows, 1)),
                             np.cumsum(np.broadcast_to(period[:, None], (rows, count)), axis=1)], axis=1)
    first = np.minimum(np.ceil(starts), samples).astype(np.int64)  # first sample of each period
    scale = oq[:, None] * (starts[:, 1:] - starts[:, :-1])
    scale = np.concatenate([scale, scale[:, -1:]], axis=1)       # the last period holds no sample
    return held_flow(starts, first, scale, amp, samples, KLGLOTT88_SCALE)  # each sample's period, tau, flow


@lru_cache(maxsize=8)
def _fixed(samples: int, fs: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The aspiration noise (seed ``seed``) and the fade-in of ``samples`` samples at ``fs``, computed
    once per triple for the last few triples (read-only)."""
    noise = aspiration_noise(stream(seed).standard_normal(samples))
    ramp = int(round(_FADE_SECONDS * fs))
    fade = 0.5 - 0.5 * np.cos(np.pi * (np.arange(ramp) + 0.5) / ramp)
    for a in (noise, fade):
        a.flags.writeable = False
    return noise, fade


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
    The parameters and sections are computed for all postures at once
    (:func:`~amd.speech.mouth.klatt_parameters`, :func:`~amd.speech.mouth.klatt_sections`), the sources
    too (:func:`held_sources`); then each posture's tilt, aspiration, sections (the shared ones that are
    not the identity, then F3, F2, F1), gain and fade run in one compiled pass per posture
    (:func:`amd.speech._kernels.filter_held`), with the arithmetic of ``lfilter`` and ``sosfilt``.
    """
    pts = check_array("points", points, low=0.0, high=1.0)
    pts = pts.reshape(1, -1) if pts.ndim == 1 else pts
    if pts.ndim != 2 or pts.shape[1] != 10:
        raise ValueError(f"points must have shape (n, 10) or (10,), got {np.shape(points)}")
    fs = check_int("fs", fs, low=8000, high=48000)
    ramp = int(round(_FADE_SECONDS * fs))
    samples = check_int("samples", samples, low=2 * ramp)
    seed = check_int("seed", seed, low=0)
    noise, fade = _fixed(samples, fs, seed)
    klatt = klatt_parameters(from_normalized(pts))
    tilt, tract = klatt_sections(klatt, fs)
    flow, open_phase = held_sources(klatt["F0"], klatt["OQ"], klatt["voicing"], fs, samples)
    sections = tract[:, SHARED_SECTIONS + FORMANT_SECTIONS]
    used = np.ones(sections.shape[:2], dtype=bool)
    used[:, :len(SHARED_SECTIONS)] = np.any(tract[:, SHARED_SECTIONS] != _IDENTITY, axis=-1)
    return filter_held(flow, open_phase, tilt[:, 0], klatt["aspiration"], klatt["voicing"] > 0, noise,
                       CLOSED_PHASE_NOISE, sections, used, OUTPUT_GAIN, fade)
