"""Held postures, many at once: the mouth's sound of a batch of points of the action space [JW03, Sec. 5.1].

A listener judges an attempt by a short steady stretch of its sound (Chapter 10). The mouth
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
depends only on f0, f4 and the five areas and flows, and every filter in it only on f4 and the
areas and flows: postures that share those (a learner that searches f0–f3, Chapter 10) are filtered
together, and only the three lowest formant resonators are run posture by posture. Every filter
computes what ``scipy.signal.lfilter`` computes section by section, bit for bit, however the
postures are batched (``tests/speech/test_hearing_bits.py``).

The samples are those of ``Mouth.speak_normalized(point, duration)`` for every ``duration`` longer
than ``samples / fs`` plus the mouth's 5 ms fade-out, up to rounding and up to the utterance's overall
gain: the mouth scales an utterance whose peak would exceed :data:`~amd.speech.mouth.PEAK_LIMIT`
down as a whole, which no formant measurement (LPC is scale-invariant) and no loudness comparison
between such loud sounds notices. Chapter 10.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np

from amd.core.streams import stream
from amd.core.validation import check_array, check_int
from amd.speech.hl import from_normalized
from amd.speech.klatt import CLOSED_PHASE_NOISE, NOISE_POLE, klatt_parameters, klatt_sections, klglott88_flow
from amd.speech.mouth import DEFAULT_FS, OUTPUT_GAIN

__all__ = ["held_sounds", "held_sources", "resonator_cascade", "SHARED_SECTIONS", "FORMANT_SECTIONS",
           "VECTOR_RESONATORS"]

#: Rows of :func:`~amd.speech.mouth.klatt_sections`' tract that do not depend on f1–f3: nasal zero,
#: nasal pole, F5, F4, radiation.
SHARED_SECTIONS = (0, 1, 2, 3, 7)
#: Rows of the tract run per posture: F3, F2, F1.
FORMANT_SECTIONS = (4, 5, 6)
_SOURCE_KEYS = ("F0", "OQ", "voicing", "aspiration")
_FADE_SECONDS = 0.005


#: From this many postures that share their shared sections with others on, the formant resonators
#: run as one recursion over all of them (:func:`resonator_cascade`) instead of one ``lfilter`` call
#: per posture and section (the recursion costs a few milliseconds whatever the rows, the calls about
#: 40 µs a row: they break even near 200 rows on the book's machine).
VECTOR_RESONATORS = 200
_IDENTITY = (1.0, 0.0, 0.0, 0.0, 0.0)


def resonator_cascade(x: np.ndarray, b0: np.ndarray, a1: np.ndarray, a2: np.ndarray) -> np.ndarray:
    """A cascade of all-pole second-order sections per row: ``y_n = b0 v_n − a1 y_{n−1} − a2 y_{n−2}``.

    Row ``r`` of ``x`` (shape ``(R, N)``) passes through its sections ``s = 0, 1, …`` (coefficients
    ``(R, S)``), each from rest, with the arithmetic of ``scipy.signal.lfilter([b0], [1, a1, a2])``
    (direct form II transposed: ``y = b0 v + z_1``, ``z_1 ← (−a_1) y + z_2``, ``z_2 ← (−a_2) y``).
    The sections run as a pipeline, section ``s`` one sample behind section ``s − 1``, so each step
    is three vector operations over all rows and sections: one product of the new outputs with every
    coefficient that multiplies them (``−a_1``, ``−a_2`` and the next section's ``b_0``), and two sums.
    """
    rows, n = x.shape
    sections = b0.shape[1]
    last = sections - 1
    steps = n + last
    # the products of section 0's input, b0 · x, and b0 · 0 while the pipeline drains
    head = np.zeros((steps, rows))
    np.multiply(x.T, b0[:, 0], out=head[:n])
    head[n:] *= b0[:, 0]
    # coefficients multiplying a step's outputs: −a1, −a2 and the b0 of the section each output feeds
    coef = np.zeros((3, sections, rows))
    coef[0], coef[1] = -a1.T, -a2.T
    coef[2, :last] = b0.T[1:]
    # products[:, 1:] = coef · y; products[2, :S] is then b0 · v of the next step (its row 0 the head)
    products = [np.zeros((3, sections + 1, rows)) for _ in range(2)]
    y = np.zeros((sections, rows))
    z1 = np.zeros((sections, rows))
    out = np.empty((steps, rows))
    views = [(old[2, 0], old[2, :sections], new[:, 1:], new[0, 1:], old[1, 1:])
             for old, new in (products, products[::-1])]
    add, multiply, y_last = np.add, np.multiply, y[last]
    for step in range(steps):
        head_slot, bv, products_out, c1y, z2 = views[step & 1]
        head_slot[...] = head[step]
        add(bv, z1, out=y)                   # y = b0·v + z1
        multiply(coef, y, out=products_out)
        add(c1y, z2, out=z1)                 # z1 = (−a1)·y + z2, z2 = (−a2)·y of the step before
        out[step] = y_last
    return out[last:].T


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
    per_period = np.diff(first, axis=1, append=samples).ravel()   # its samples (0 past the end)
    scale = oq[:, None] * (starts[:, 1:] - starts[:, :-1])
    scale = np.concatenate([scale, scale[:, -1:]], axis=1)       # the last period holds no sample
    begin, scale = (np.repeat(v.ravel(), per_period).reshape(rows, samples) for v in (starts, scale))
    tau = (np.arange(samples, dtype=float)[None, :] - begin) / scale
    return amp[:, None] * klglott88_flow(tau), (tau < 1.0) & (amp[:, None] > 0)


@lru_cache(maxsize=8)
def _fixed(samples: int, fs: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The aspiration noise (seed ``seed``) and the fade-in of ``samples`` samples at ``fs``, computed
    once per triple for the last few triples (read-only)."""
    from scipy.signal import lfilter

    noise = lfilter([math.sqrt(1.0 - NOISE_POLE ** 2)], [1.0, -NOISE_POLE], stream(seed).standard_normal(samples))
    ramp = int(round(_FADE_SECONDS * fs))
    fade = 0.5 - 0.5 * np.cos(np.pi * (np.arange(ramp) + 0.5) / ramp)
    for a in (noise, fade):
        a.flags.writeable = False
    return noise, fade


def _groups(chain: np.ndarray) -> list[np.ndarray]:
    """The rows of each distinct row of ``chain`` (equal as numbers, as ``numpy.unique(axis=0)``
    sees them), each group's first row first."""
    if np.all(chain == chain[0]):
        return [np.arange(len(chain))]
    _, group = np.unique(chain, axis=0, return_inverse=True)
    order = np.argsort(group.ravel(), kind="stable")
    cuts = np.flatnonzero(np.diff(group.ravel()[order])) + 1
    return np.split(order, cuts)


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
    Postures whose shared sections (the bracket of the module docstring, all but the source) agree
    are filtered together: one ``lfilter`` call for the tilt and one ``sosfilt`` call for the shared
    sections of the whole group (a posture alone in its group also runs its three formant resonators
    in that call); the sources are computed for all postures at once (:func:`held_sources`). The
    formant resonators of the postures in groups run one ``lfilter`` call per posture and section,
    or as one recursion over all of them (:func:`resonator_cascade`) from
    :data:`VECTOR_RESONATORS` postures on. Each of these computes what ``lfilter`` computes section
    by section, bit for bit: ``sosfilt`` adds and multiplies in the same order wherever a section
    has no feed-forward part (``b1 = b2 = 0``) or no feedback (``a1 = a2 = 0``), as every section
    here has.
    """
    from scipy.signal import lfilter, sosfilt  # scipy.signal loads on first use (~1 s)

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
    chain = np.concatenate([tilt[:, 0], tract[:, SHARED_SECTIONS].reshape(len(pts), -1),
                            klatt["aspiration"][:, None]], axis=1)
    # every section as (b0, b1, b2, 1, a1, a2) for sosfilt: the shared ones, then F3, F2, F1
    sos = np.insert(tract[:, SHARED_SECTIONS + FORMANT_SECTIONS], 3, 1.0, axis=-1)
    needed = np.ones(sos.shape[:2], dtype=bool)
    needed[:, :len(SHARED_SECTIONS)] = np.any(tract[:, SHARED_SECTIONS] != _IDENTITY, axis=-1)
    out = np.empty((len(pts), samples))
    grouped = []
    for rows in _groups(chain):
        r = rows[0]
        b0, _, _, a1, _ = tilt[r, 0]
        signal = lfilter([b0], [1.0, a1], flow[rows], axis=1)
        if klatt["aspiration"][r] > 0:
            closed = (klatt["voicing"][rows, None] > 0) & ~open_phase[rows]
            signal = signal + klatt["aspiration"][r] * np.where(closed, CLOSED_PHASE_NOISE, 1.0) * noise
        use = needed[r].copy()
        if len(rows) > 1:  # the formants row by row, below
            use[len(SHARED_SECTIONS):] = False
            grouped.append(rows)
        out[rows] = sosfilt(sos[r, use], signal, axis=1) if use.any() else signal
    grouped_rows = np.sort(np.concatenate(grouped)) if grouped else np.zeros(0, dtype=np.int64)
    every = len(grouped_rows) == len(pts)  # then grouped_rows is 0, 1, ..., n - 1
    formants = tract[:, FORMANT_SECTIONS] if every else tract[grouped_rows][:, FORMANT_SECTIONS]
    if len(grouped_rows) >= VECTOR_RESONATORS:
        filtered = resonator_cascade(out if every else out[grouped_rows], formants[..., 0], formants[..., 3],
                                     formants[..., 4])
        if every:
            out[...] = filtered
        else:
            out[grouped_rows] = filtered
    else:
        for r, sections in zip(grouped_rows, formants):
            signal = out[r]
            for b0, _, _, a1, a2 in sections:
                signal = lfilter([b0], [1.0, a1, a2], signal)
            out[r] = signal
    out *= OUTPUT_GAIN
    if ramp > 0:
        out[:, :ramp] *= fade
    return out
