"""The Klatt synthesizer the mouth drives: HL → Klatt parameters, sections, cascade, voicing
(Chapter 6, *Vowel learning*).

:func:`klatt_parameters` maps HL vectors (:mod:`amd.speech.hl`) onto Klatt parameters, e.g.
:math:`F_1 = 180 + (f_1 - 180) \\sqrt{a_c/30}` Hz for a constriction :math:`a_c = \\min(a_l, a_b) < 30`
mm² and the voicing amplitude :math:`AV = 30 \\log_{10}(p_s - p_m) + 33` dB (Klatt 1980; Klatt &
Klatt 1990). The voicing source is KLGLOTT88, :math:`U(\\tau) = \\tfrac{27}{4} \\tau^2 (1 - \\tau)`,
:math:`\\tau = t / (OQ\\,T_0)` (:func:`klglott88_source`); the tract is the cascade of nasal zero,
nasal pole and :math:`F_5 … F_1` resonators

.. math::

    y_n = A x_n + B y_{n-1} + C y_{n-2}, \\quad C = -e^{-2\\pi B_w T}, \\quad
    B = 2 e^{-\\pi B_w T}\\cos(2\\pi F T), \\quad A = 1 - B - C

(antiresonators are their exact inverses; :func:`klatt_sections`). Sections run in direct form I, so
coefficients change at frame boundaries without clicks; :func:`tv_cascade` vectorises that recursion
over frames (the tests' per-sample oracle checks it). :class:`amd.speech.mouth.Mouth` puts them
together. Every choice of the mapping: Chapter 6.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from amd.core.validation import check_array, check_int
from amd.speech._kernels import linear_filter
from amd.speech.hl import HL_BOUNDS, check_hl

__all__ = ["klatt_parameters", "klglott88_flow", "klglott88_source", "resonator", "antiresonator", "tilt_pole",
           "klatt_sections", "tv_cascade", "MODAL_AG", "SUBGLOTTAL_PRESSURE", "VOICING_AG", "OPEN_AREA",
           "F1_CLOSED", "BANDWIDTHS", "BANDWIDTH_SLOPES", "TILT_FREQUENCY", "ASPIRATION_LEVEL", "NOISE_POLE", "aspiration_noise",
           "CLOSED_PHASE_NOISE", "KLGLOTT88_SCALE"]

_AG, _AL, _AB, _AN, _UE = 5, 6, 7, 8, 9

# -- HL -> Klatt constants (the mapping is stated in Chapter 6) ------------------------------------
MODAL_AG = 4.0                      # mm²
SUBGLOTTAL_PRESSURE = 8.0           # cm H2O
VOICING_AG = (1.0, 15.0)            # voicing only between these glottal areas (mm²)
OPEN_AREA = 30.0                    # lip/blade areas at or above this do not affect the sound (mm²)
F1_CLOSED = 180.0                   # F1 at a complete closure (Hz)
BANDWIDTHS = (80.0, 90.0, 150.0, 350.0, 500.0)       # B1..B5 at modal ag (Hz)
BANDWIDTH_SLOPES = (10.0, 5.0, 0.0, 0.0, 0.0)        # Hz per mm² of ag above modal
F5_DEFAULT, F5_ABOVE_F4 = 4500.0, 500.0              # Hz
NASAL_POLE, NASAL_ZERO_SPAN, NASAL_BANDWIDTH = 270.0, 180.0, 100.0   # Hz
TILT_FREQUENCY = 3000.0             # Hz at which TL is the attenuation
ASPIRATION_LEVEL = 0.055            # aspiration RMS (flow units) at ag = 20, open tract
NOISE_POLE = 0.9                    # low-pass of the noise source
CLOSED_PHASE_NOISE = 0.5            # aspiration factor while the glottis is closed (voicing on)
KLGLOTT88_SCALE = 6.75              # 27/4: the KLGLOTT88 flow's peak is 1 (at tau = 2/3)


# -- HL -> Klatt ------------------------------------------------------------------------------
def klatt_parameters(hl_frames: Any) -> dict[str, np.ndarray]:
    """Klatt synthesis parameters of each frame from its HL vector (the mapping of the module doc).

    Parameters
    ----------
    hl_frames : array_like, shape (n_frames, 10) or (10,)
        Valid HL vectors (:func:`check_hl`).

    Returns
    -------
    dict of numpy.ndarray, each shape (n_frames,)
        ``F0``, ``F1``–``F5``, ``B1``–``B5``, ``FNP``, ``BNP``, ``FNZ``, ``BNZ`` (Hz); ``OQ``
        (fraction); ``TL`` (dB at 3 kHz); ``AV`` (dB, −inf when the pressure drop vanishes);
        ``voicing`` and ``aspiration`` (linear amplitudes of the source, flow units);
        ``pressure_drop`` (cm H₂O).
    """
    hl = np.atleast_2d(check_hl(hl_frames, name="hl_frames"))
    f0, f1, f2, f3, f4 = (hl[:, i] for i in range(5))
    ag, al, ab, an, ue = (hl[:, i] for i in (_AG, _AL, _AB, _AN, _UE))
    area = np.minimum(al, ab)
    closure = np.clip(1.0 - area / OPEN_AREA, 0.0, 1.0)
    oral_pressure = np.minimum(SUBGLOTTAL_PRESSURE,
                               SUBGLOTTAL_PRESSURE * closure * (1.0 - ue / 200.0))
    drop = SUBGLOTTAL_PRESSURE - oral_pressure
    pressure_gain = (drop / SUBGLOTTAL_PRESSURE) ** 1.5
    with np.errstate(divide="ignore"):
        av_db = 30.0 * np.log10(drop) + 33.0
    lo, hi = VOICING_AG
    voicing_window = np.clip(ag - lo, 0.0, 1.0) * np.clip(hi - ag, 0.0, 1.0)
    extra = np.maximum(0.0, ag - MODAL_AG)
    out: dict[str, np.ndarray] = {"F0": f0.copy()}
    out["F1"] = F1_CLOSED + (f1 - F1_CLOSED) * np.sqrt(np.minimum(area, OPEN_AREA) / OPEN_AREA)
    out["F2"], out["F3"], out["F4"] = f2.copy(), f3.copy(), f4.copy()
    out["F5"] = np.maximum(F5_DEFAULT, f4 + F5_ABOVE_F4)
    for k, (b, slope) in enumerate(zip(BANDWIDTHS, BANDWIDTH_SLOPES), start=1):
        out[f"B{k}"] = b + slope * extra
    out["FNP"] = np.full_like(f0, NASAL_POLE)
    out["FNZ"] = NASAL_POLE + NASAL_ZERO_SPAN * an / HL_BOUNDS["an"][1]
    out["BNP"] = np.full_like(f0, NASAL_BANDWIDTH)
    out["BNZ"] = np.full_like(f0, NASAL_BANDWIDTH)
    out["OQ"] = np.clip(0.50 + 0.033 * (ag - MODAL_AG), 0.10, 0.95)
    out["TL"] = np.clip(5.0 + 1.5 * (ag - MODAL_AG), 0.0, 40.0)
    out["AV"] = av_db
    out["pressure_drop"] = drop
    out["voicing"] = voicing_window * pressure_gain
    out["aspiration"] = ASPIRATION_LEVEL * (ag / HL_BOUNDS["ag"][1]) ** 2 * pressure_gain
    return out


# -- sections ---------------------------------------------------------------------------------
def resonator(frequency: Any, bandwidth: Any, fs: float) -> np.ndarray:
    """Klatt resonator coefficients ``(b0, b1, b2, a1, a2)`` (shape (..., 5)).

    :math:`H(z) = A / (1 - B z^{-1} - C z^{-2})`, poles at radius :math:`e^{-\\pi B_w / f_s}` and
    angle :math:`2\\pi F / f_s`, unit gain at DC: ``b0 = A``, ``a1 = -B``, ``a2 = -C``.
    """
    f = np.asarray(frequency, dtype=float)
    bw = np.asarray(bandwidth, dtype=float)
    r = np.exp(-np.pi * bw / fs)
    c = -r * r
    b = 2.0 * r * np.cos(2.0 * np.pi * f / fs)
    a = 1.0 - b - c
    z = np.zeros(np.broadcast(f, bw).shape)
    return np.stack([a + z, z, z, -b + z, -c + z], axis=-1)


def antiresonator(frequency: Any, bandwidth: Any, fs: float) -> np.ndarray:
    """Klatt antiresonator ``(b0, b1, b2, a1, a2)``: the inverse of :func:`resonator`,
    :math:`H(z) = (1 - B z^{-1} - C z^{-2}) / A` (zeros where the resonator has its poles)."""
    return _inverse(resonator(frequency, bandwidth, fs))


def _inverse(res: np.ndarray) -> np.ndarray:
    """The antiresonator ``(1/A, -B/A, -C/A, 0, 0)`` of resonator coefficients ``res (..., 5)``
    ``(A, 0, 0, -B, -C)`` (:func:`resonator`); :func:`antiresonator` and :func:`klatt_sections`."""
    a = res[..., 0]
    out = np.zeros_like(res)
    out[..., 0] = 1.0 / a
    out[..., 1] = res[..., 3] / a
    out[..., 2] = res[..., 4] / a
    return out


def tilt_pole(tilt_db: Any, fs: float, frequency: float = TILT_FREQUENCY) -> np.ndarray:
    """Pole ``p`` of the one-pole low-pass :math:`(1 - p)/(1 - p z^{-1})` that attenuates
    ``tilt_db`` dB at ``frequency`` relative to DC.

    With :math:`g = 10^{-TL/10}` and :math:`c = \\cos(2\\pi f / f_s)`, :math:`|H|^2 = g` gives
    :math:`(1-g)p^2 - 2(1 - g c)p + (1 - g) = 0`, whose root in :math:`[0, 1)` is returned.
    """
    tl = np.asarray(tilt_db, dtype=float)
    g = 10.0 ** (-tl / 10.0)
    c = math.cos(2.0 * math.pi * frequency / fs)
    one_minus_g = 1.0 - g
    half_b = 1.0 - g * c
    with np.errstate(invalid="ignore", divide="ignore"):
        p = (half_b - np.sqrt(np.maximum(half_b ** 2 - one_minus_g ** 2, 0.0))) / one_minus_g
    return np.where(tl > 0, p, 0.0)


_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0, 0.0])


def klatt_sections(klatt: Mapping[str, np.ndarray], fs: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame coefficients of the source tilt and of the tract cascade.

    Returns
    -------
    tilt : numpy.ndarray, shape (n_frames, 1, 5)
        The one-pole spectral-tilt low-pass.
    tract : numpy.ndarray, shape (n_frames, 8, 5)
        Nasal zero, nasal pole, F5, F4, F3, F2, F1, radiation (``b0, b1, b2, a1, a2`` each).
        Derived resonators (F5, nasal pair) at or above ``0.95 fs/2`` are left out (identity).
    """
    nyquist = 0.5 * fs
    p = tilt_pole(klatt["TL"], fs)
    n = len(p)
    tilt = np.stack([1.0 - p, 0 * p, 0 * p, -p, 0 * p], axis=-1)[:, None, :]
    # the nasal zero, the nasal pole and F5 to F1 as one batch of resonators (elementwise: the same
    # numbers as one call each), the zero then inverted
    keys = ("NZ", "NP", "5", "4", "3", "2", "1")
    frequency, bandwidth = np.empty((n, 7)), np.empty((n, 7))
    for j, k in enumerate(keys):
        frequency[:, j], bandwidth[:, j] = klatt[f"F{k}"], klatt[f"B{k}"]
    tract = np.empty((n, 8, 5))
    tract[:, :7] = resonator(frequency, bandwidth, fs)
    tract[:, 0] = _inverse(tract[:, 0])
    tract[:, 7] = (1.0, -1.0, 0.0, 0.0, 0.0)
    tract[:, :3][frequency[:, :3] >= 0.95 * nyquist] = _IDENTITY
    return tilt, tract


# -- the time-varying cascade -----------------------------------------------------------------
def aspiration_noise(white: Any) -> np.ndarray:
    """The aspiration's noise source: white noise through the one-pole low-pass of :data:`NOISE_POLE`,
    scaled to keep its variance (``lfilter([sqrt(1 - p²)], [1, -p], white)``, the same bits)."""
    return linear_filter([math.sqrt(1.0 - NOISE_POLE ** 2)], [1.0, -NOISE_POLE], white)


def _check_cascade(x: Any, sections: Any, frame_length: int) -> tuple[np.ndarray, np.ndarray, int]:
    x = check_array("x", x, shape=(None,))
    sections = check_array("sections", sections, shape=(None, None, 5))
    frame_length = check_int("frame_length", frame_length, low=3)
    n_frames = -(-len(x) // frame_length)
    if len(sections) != n_frames:
        raise ValueError(f"sections must have one row per frame: ceil({len(x)}/{frame_length}) = "
                         f"{n_frames}, got {len(sections)}")
    return x, sections, frame_length


def tv_cascade(x: Any, sections: Any, frame_length: int) -> np.ndarray:
    """Cascade of second-order sections whose coefficients change every frame, each section
    carrying its own past inputs and outputs (direct form I), vectorised over frames.

    Section ``s`` in frame ``f`` computes
    :math:`y_n = b_0 x_n + b_1 x_{n-1} + b_2 x_{n-2} - a_1 y_{n-1} - a_2 y_{n-2}` with the actual
    previous samples, whichever frame they belong to. A section whose coefficients never change is
    one ``scipy.signal.lfilter`` call (the same recursion). Otherwise the FIR part is computed for
    all samples at once, and the output of frame :math:`f` of the recursive part is the frame's
    zero-state response (its truncated impulse response :math:`g_f` convolved with the input, by
    FFT) plus the response to the carried outputs :math:`(y_{-1}, y_{-2})`, which equals the
    response to the extra input :math:`e_0 \\delta_n + e_1 \\delta_{n-1}` with
    :math:`e_0 = -a_1 y_{-1} - a_2 y_{-2}`, :math:`e_1 = -a_2 y_{-1}`; only these two numbers
    pass from frame to frame (a short loop over frames).

    Parameters
    ----------
    x : array_like, shape (N,)
        Input signal.
    sections : array_like, shape (n_frames, n_sections, 5)
        ``(b0, b1, b2, a1, a2)`` of every section in every frame; ``n_frames = ceil(N / L)``.
    frame_length : int
        ``L`` samples per frame (``>= 3``).

    Returns
    -------
    numpy.ndarray, shape (N,)
        Equal to :func:`tv_cascade_per_sample` up to rounding.
    """
    import scipy.fft as sfft  # scipy.fft loads on first use (~0.6 s)
    x, sections, length = _check_cascade(x, sections, frame_length)
    n = len(x)
    n_frames = len(sections)
    constant = np.all(sections == sections[:1], axis=(0, 2))
    varying_pole = ~constant & np.any(sections[:, :, 3:] != 0, axis=(0, 2))
    a1 = sections[:, varying_pole, 3].T
    a2 = sections[:, varying_pole, 4].T
    g = _impulse_responses(a1, a2, length)
    g_spectra = sfft.rfft(g, 2 * length, axis=-1)
    signal = x
    j = 0
    for s in range(sections.shape[1]):
        b0, b1, b2, c1, c2 = sections[0, s]
        if constant[s]:
            if (b0, b1, b2, c1, c2) != (1.0, 0.0, 0.0, 0.0, 0.0):
                signal = linear_filter([b0, b1, b2], [1.0, c1, c2], signal)
            continue
        b = sections[:, s, :3]
        if np.any(b[:, 1:] != 0):
            padded = np.zeros(n_frames * length + 2)
            padded[2:n + 2] = signal
            v = (b[:, :1] * padded[2:].reshape(n_frames, length)
                 + b[:, 1:2] * padded[1:-1].reshape(n_frames, length)
                 + b[:, 2:3] * padded[:-2].reshape(n_frames, length))
        else:
            padded = np.zeros(n_frames * length)
            padded[:n] = signal
            v = b[:, :1] * padded.reshape(n_frames, length)
        if varying_pole[s]:
            v = _all_pole(v, a1[j], a2[j], g[j], g_spectra[j])
            j += 1
        else:
            v = _all_pole_constant(v, c1, c2)
        signal = v.ravel()[:n]
    return np.array(signal, dtype=float)


def _all_pole_constant(v: np.ndarray, a1: float, a2: float) -> np.ndarray:
    if a1 == 0 and a2 == 0:
        return v
    return linear_filter([1.0], [1.0, a1, a2], v.ravel())


def _impulse_responses(a1: np.ndarray, a2: np.ndarray, length: int) -> np.ndarray:
    """``g[..., n]``, ``n < length``: impulse responses of ``1 / (1 + a1 z^-1 + a2 z^-2)``.

    Built by doubling with :math:`g_{m+n} = g_m g_n - a_2 g_{m-1} g_{n-1}` (``g_{-1} = 0``), the
    ``[0, 0]`` entry of :math:`M^{m} M^{n}` for the companion matrix ``M`` of the recursion.
    """
    g = np.empty((length,) + a1.shape)  # time first: each step works on contiguous blocks
    g[0] = 1.0
    g[1] = -a1
    known = 2  # g[0 .. known-1] are filled
    while known < length:
        m = known - 1
        count = min(m, length - known)  # fill g[m+1 .. m+count]
        g[known:known + count] = g[m] * g[1:count + 1] - (a2 * g[m - 1]) * g[:count]
        known += count
    return np.moveaxis(g, 0, -1).copy()


def _all_pole(v: np.ndarray, a1: np.ndarray, a2: np.ndarray, g: np.ndarray,
              g_spectrum: np.ndarray) -> np.ndarray:
    import scipy.fft as sfft
    n_frames, length = v.shape
    out = sfft.irfft(sfft.rfft(v, 2 * length, axis=-1) * g_spectrum, 2 * length,
                     axis=-1)[:, :length]
    # State (y_{L-1}, y_{L-2}) at the end of frame f: u_f + M_f @ (state at the end of frame f-1)
    gl1, gl2, gl3 = g[:, -1], g[:, -2], g[:, -3]
    m00 = (-a1 * gl1 - a2 * gl2).tolist()
    m01 = (-a2 * gl1).tolist()
    m10 = (-a1 * gl2 - a2 * gl3).tolist()
    m11 = (-a2 * gl2).tolist()
    u0, u1 = out[:, -1].tolist(), out[:, -2].tolist()
    prev0, prev1 = [0.0] * n_frames, [0.0] * n_frames
    y1 = y2 = 0.0
    for f in range(n_frames):
        prev0[f] = y1
        prev1[f] = y2
        y1, y2 = u0[f] + m00[f] * y1 + m01[f] * y2, u1[f] + m10[f] * y1 + m11[f] * y2
    c1, c2 = np.array(prev0), np.array(prev1)
    e0 = (-a1 * c1 - a2 * c2)[:, None]
    e1 = (-a2 * c1)[:, None]
    out += e0 * g
    out[:, 1:] += e1 * g[:, :-1]
    return out


# -- voicing source ---------------------------------------------------------------------------
def klglott88_flow(tau: Any) -> np.ndarray:
    """KLGLOTT88 glottal flow over one period in normalised time :math:`\\tau = t / (OQ\\,T_0)`:
    :math:`U = \\tfrac{27}{4}\\tau^2(1 - \\tau)` for :math:`0 \\le \\tau \\le 1` (peak 1 at
    :math:`\\tau = 2/3`; derivative :math:`\\tfrac{27}{4}(2\\tau - 3\\tau^2)`), 0 otherwise."""
    t = np.asarray(tau, dtype=float)
    return np.where((t >= 0) & (t <= 1), KLGLOTT88_SCALE * t * t * (1.0 - t), 0.0)


def klglott88_source(f0: Any, open_quotient: Any, amplitude: Any, fs: float, frame_length: int,
                     n_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Pitch-synchronous KLGLOTT88 flow from per-frame ``f0`` (Hz), ``OQ`` and amplitude.

    Periods start at :math:`t_0 = 0`, :math:`t_{k+1} = t_k + f_s / F_0` (in samples, fractional),
    with ``F0``, ``OQ`` and the amplitude of the frame in which the period starts.

    Returns
    -------
    flow : numpy.ndarray, shape (n_samples,)
    open_phase : numpy.ndarray of bool, shape (n_samples,)
        True while the glottis is open (and the period voiced).
    """
    f0 = np.asarray(f0, dtype=float).tolist()
    last = len(f0) - 1
    starts = []
    t = 0.0
    while t < n_samples:
        starts.append(t)
        t += fs / f0[min(int(t) // frame_length, last)]
    starts_arr = np.array(starts)
    frame_of = np.minimum(starts_arr.astype(int) // frame_length, last)
    periods = np.diff(np.append(starts_arr, t))
    open_len = np.asarray(open_quotient, dtype=float)[frame_of] * periods
    amp = np.asarray(amplitude, dtype=float)[frame_of]
    n = np.arange(n_samples)
    k = np.searchsorted(starts_arr, n, side="right") - 1
    tau = (n - starts_arr[k]) / open_len[k]
    open_phase = (tau < 1.0) & (amp[k] > 0)
    return amp[k] * klglott88_flow(tau), open_phase
