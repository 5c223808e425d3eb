"""The speech layer's compiled loops: the held sounds' filter chain and the Levinson–Durbin recursion.

The listener of Chapters 10–12 hears thousands of attempts, most of them one to a few dozen at a
time, and at that size the NumPy versions of these two loops cost their calls' overhead, not their
arithmetic. Both are written here as plain loops compiled by Numba (``nopython``, no ``fastmath``:
every product and sum is rounded as written, in the order written; ``error_model="numpy"``: a
division by zero gives ``inf`` as NumPy's does), with the arithmetic of the calls they replace, so
their results are the same bits (``tests/speech/test_hearing_bits.py``). The compiled code is cached
on disk next to this module (Numba's ``cache=True``): the first process of a fresh clone compiles it
in a few seconds, later ones load it. Numba itself (and the SciPy it loads) is imported at the first
call, not with the module, so that a process that hears nothing never pays for it.

**The held sounds** (:func:`filter_held`, for :func:`amd.speech.steady.held_sounds`). A held posture's utterance is its KLGLOTT88 flow through the spectral tilt, plus the aspiration,
through the tract's sections, times the output gain and the fade-in. ``held_sounds`` used to run
these as ``scipy.signal.lfilter`` and ``sosfilt`` calls, one set per group of postures and three
calls per posture for F1–F3, about 40 µs of call overhead each for a 70 ms sound. Here the whole
chain of every posture is one loop, with the arithmetic of those calls:

- the tilt, ``lfilter([b0], [1, a1])`` (direct form II transposed, coefficients padded to equal
  length): :math:`y_n = z_n + b_0 x_n`, :math:`z_{n+1} = x_n \\cdot 0 - y_n a_1`;
- the aspiration, added as ``y + (level · w_n) · noise_n`` with :math:`w_n` the closed-phase factor
  while the glottis is closed and voicing is on, 1 otherwise;
- each section, as ``sosfilt`` computes it: :math:`v = b_0 x + z_1`,
  :math:`z_1 \\leftarrow (b_1 x - a_1 v) + z_2`, :math:`z_2 \\leftarrow b_2 x - a_2 v` (the same
  numbers as ``lfilter`` for the sections here, which have no feed-forward part or no feedback);
- then ``· gain`` and, over the first samples, ``· fade``.

**The Levinson–Durbin recursion** (:func:`levinson_frames`, for :func:`amd.speech.lpc.levinson`):
frame by frame, order by order, the sum :math:`\\sum_{j=1}^{m-1} a_j r_{m-j}` accumulated from
:math:`j = 1` up as ``numpy.einsum`` accumulates it for these strided operands, then
:math:`k_m = -(r_m + \\Sigma) / E_{m-1}` (a silent frame's :math:`k_m = 0`), the new coefficients from the
old ones, and :math:`E_m = E_{m-1}(1 - k_m^2)`. Chapter 6.
"""

from __future__ import annotations

import functools
from typing import Callable

import numpy as np

__all__ = ["filter_held", "levinson_frames"]


def _compiled(loop: Callable[..., None]) -> Callable[..., None]:
    """``loop`` compiled by Numba at its first call (``nopython``, no ``fastmath``, NumPy's division by
    zero, cached on disk), and the compiled function called from then on."""
    compiled: list[Callable[..., None]] = []

    @functools.wraps(loop)
    def call(*args: object) -> None:
        if not compiled:
            from numba import njit  # here, not at import: Numba loads SciPy and LLVM (about 0.5 s)

            compiled.append(njit(cache=True, nogil=True, error_model="numpy")(loop))
        compiled[0](*args)

    return call


@_compiled
def _chain(flow: np.ndarray, open_phase: np.ndarray, tilt_b0: np.ndarray, tilt_a1: np.ndarray,
           aspiration: np.ndarray, voiced: np.ndarray, noise: np.ndarray, closed_factor: float,
           sos: np.ndarray, used: np.ndarray, gain: float, fade: np.ndarray, out: np.ndarray) -> None:
    rows, n = flow.shape
    sections = sos.shape[1]
    ramp = fade.shape[0]
    z1 = np.empty(sections)
    z2 = np.empty(sections)
    for r in range(rows):
        b0, a1 = tilt_b0[r], tilt_a1[r]
        level = aspiration[r]
        z = 0.0
        for i in range(n):  # the tilt, then the aspiration
            x = flow[r, i]
            y = z + b0 * x
            z = x * 0.0 - y * a1
            if level > 0.0:
                w = closed_factor if (voiced[r] and not open_phase[r, i]) else 1.0
                y = y + (level * w) * noise[i]
            out[r, i] = y
        for s in range(sections):
            z1[s] = 0.0
            z2[s] = 0.0
        for i in range(n):  # the sections, sample by sample as sosfilt runs them
            x = out[r, i]
            for s in range(sections):
                if used[r, s]:
                    v = sos[r, s, 0] * x + z1[s]
                    z1[s] = (sos[r, s, 1] * x - sos[r, s, 3] * v) + z2[s]
                    z2[s] = sos[r, s, 2] * x - sos[r, s, 4] * v
                    x = v
            x = x * gain
            if i < ramp:
                x = x * fade[i]
            out[r, i] = x


def filter_held(flow: np.ndarray, open_phase: np.ndarray, tilt: np.ndarray, aspiration: np.ndarray,
                voiced: np.ndarray, noise: np.ndarray, closed_factor: float, sections: np.ndarray,
                used: np.ndarray, gain: float, fade: np.ndarray) -> np.ndarray:
    """The held postures' utterances from their flows: tilt, aspiration, sections, gain and fade.

    Parameters
    ----------
    flow, open_phase : numpy.ndarray, shape (R, N)
        The glottal flow and where the glottis is open (:func:`amd.speech.steady.held_sources`).
    tilt : numpy.ndarray, shape (R, 5)
        The tilt's ``(b0, b1, b2, a1, a2)`` (only ``b0`` and ``a1`` are used: it has one pole).
    aspiration : numpy.ndarray, shape (R,)
        The aspiration level per posture.
    voiced : numpy.ndarray of bool, shape (R,)
        Whether voicing is on (then the aspiration is ``closed_factor`` times weaker while the
        glottis is closed).
    noise : numpy.ndarray, shape (N,)
        The low-passed aspiration noise.
    closed_factor : float
        The aspiration's factor in the closed phase.
    sections : numpy.ndarray, shape (R, S, 5)
        Each posture's sections in order, ``(b0, b1, b2, a1, a2)`` each.
    used : numpy.ndarray of bool, shape (R, S)
        Which sections to run (an identity section may be skipped).
    gain : float
        The output gain.
    fade : numpy.ndarray, shape (M,)
        The fade-in's factors of the first ``M`` samples.

    Returns
    -------
    numpy.ndarray, shape (R, N)
    """
    rows, n = flow.shape
    out = np.empty((rows, n))
    _chain(np.ascontiguousarray(flow, dtype=np.float64), np.ascontiguousarray(open_phase, dtype=np.bool_),
           np.ascontiguousarray(tilt[:, 0], dtype=np.float64), np.ascontiguousarray(tilt[:, 3], dtype=np.float64),
           np.ascontiguousarray(aspiration, dtype=np.float64), np.ascontiguousarray(voiced, dtype=np.bool_),
           np.ascontiguousarray(noise, dtype=np.float64), float(closed_factor),
           np.ascontiguousarray(sections, dtype=np.float64), np.ascontiguousarray(used, dtype=np.bool_),
           float(gain), np.ascontiguousarray(fade, dtype=np.float64), out)
    return out


@_compiled
def _levinson(r: np.ndarray, order: int, a: np.ndarray, error: np.ndarray, reflection: np.ndarray) -> None:
    frames = r.shape[0]
    new = np.empty(order + 1)
    for f in range(frames):
        e = r[f, 0]
        silent = e == 0.0
        safe = 1.0 if silent else e
        a[f, 0] = 1.0
        for j in range(1, order + 1):
            a[f, j] = 0.0
        for m in range(1, order + 1):
            total = 0.0
            for j in range(1, m):
                total += a[f, j] * r[f, m - j]
            acc = r[f, m] + (total + 0.0)
            k = 0.0 if silent else -acc / safe
            reflection[m - 1, f] = k
            for j in range(1, m):  # every new coefficient from the old ones
                new[j] = a[f, j] + k * a[f, m - j]
            for j in range(1, m):
                a[f, j] = new[j]
            a[f, m] = k
            e = e * (1.0 - k * k)
            safe = 1.0 if silent else e
        error[f] = e


def levinson_frames(r: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Levinson–Durbin recursion of every frame (no checks: :func:`amd.speech.lpc.levinson` does them).

    Parameters
    ----------
    r : numpy.ndarray, shape (F, M)
        Autocorrelations, ``M > order``; a frame with ``r_0 = 0`` is silent.
    order : int
        Predictor order ``p >= 1``.

    Returns
    -------
    a : numpy.ndarray, shape (F, p + 1)
    error : numpy.ndarray, shape (F,)
    reflection : numpy.ndarray, shape (p, F)
        :math:`k_m` of every order (``inf`` or ``nan`` past a non-positive-definite order).
    """
    frames = r.shape[0]
    a = np.empty((frames, order + 1))
    error = np.empty(frames)
    reflection = np.empty((order, frames))
    _levinson(np.ascontiguousarray(r, dtype=np.float64), int(order), a, error, reflection)
    return a, error, reflection
