"""Linear prediction: autocorrelation LPC by Levinson–Durbin, and formants from the LPC roots.

A frame :math:`x_0 … x_{N-1}` is modelled as the output of the all-pole filter
:math:`H(z) = G / A(z)`, :math:`A(z) = \\sum_{k=0}^{p} a_k z^{-k}`, :math:`a_0 = 1`. The
autocorrelation method solves the normal equations

.. math::

    \\sum_{k=1}^{p} a_k\\, r_{|i-k|} = -r_i \\quad (i = 1 … p), \\qquad
    r_k = \\sum_{n=k}^{N-1} x_n x_{n-k},

by the Levinson–Durbin recursion (order :math:`m = 1 … p`, from :math:`E_0 = r_0`)

.. math::

    k_m = -\\frac{r_m + \\sum_{j=1}^{m-1} a_j^{(m-1)} r_{m-j}}{E_{m-1}}, \\quad
    a_j^{(m)} = a_j^{(m-1)} + k_m a_{m-j}^{(m-1)}, \\quad a_m^{(m)} = k_m, \\quad
    E_m = E_{m-1}(1 - k_m^2),

with :math:`E_p = G^2` and :math:`|k_m| < 1` (``A`` minimum phase) for a positive definite ``r``. A
root :math:`z_i = \\rho_i e^{j\\theta_i}` of :math:`A` gives a formant :math:`F_i = \\theta_i f_s / 2\\pi`
of bandwidth :math:`B_i = -\\ln(\\rho_i) f_s / \\pi`. Vectorised over leading axes (frames). Used by
the ear's LPC cepstra [JW03, Sec. 5.3] and to check the mouth [JW03, Sec. 5.1]; Chapter 6, *Vowel
learning*.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np

from amd.core.validation import check_array, check_choice, check_int, check_real
from amd.speech._kernels import aberth_roots, levinson_frames

__all__ = ["WINDOWS", "DEFAULT_PREEMPHASIS", "autocorrelation", "levinson", "lpc", "taper", "default_order",
           "poles_to_formants", "polynomial_roots", "frame_formants", "Formants", "lpc_formants"]

#: Analysis windows accepted by :func:`lpc` and :func:`lpc_formants`.
WINDOWS = ("hamming", "hann", "rectangular")
#: Default pre-emphasis ``y_n = x_n - 0.97 x_{n-1}``: removes most of the −6 dB/octave slope of
#: voiced speech so that the upper formants weigh in the fit (the usual value in speech analysis).
DEFAULT_PREEMPHASIS = 0.97


def autocorrelation(frame: Any, order: int) -> np.ndarray:
    """Biased autocorrelation :math:`r_k = \\sum_{n=k}^{N-1} x_n x_{n-k}`, :math:`k = 0 … p`.

    Parameters
    ----------
    frame : array_like, shape (..., N)
        One frame or a stack of frames (last axis = time); already windowed if wanted.
    order : int
        Highest lag ``p`` (``0 <= p < N``).

    Returns
    -------
    numpy.ndarray, shape (..., p + 1)
    """
    x = check_array("frame", frame)
    if x.ndim < 1 or x.shape[-1] < 1:
        raise ValueError(f"frame must have shape (..., N) with N >= 1, got {x.shape}")
    n = x.shape[-1]
    order = check_int("order", order, low=0, high=n - 1)
    r = np.empty(x.shape[:-1] + (order + 1,))
    for k in range(order + 1):
        r[..., k] = np.einsum("...n,...n->...", x[..., k:], x[..., :n - k])
    return r


def levinson(r: Any, order: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Solve the autocorrelation normal equations by the Levinson–Durbin recursion.

    Parameters
    ----------
    r : array_like, shape (..., M)
        Autocorrelation sequences ``r_0 … r_{M-1}`` (leading axes are independent frames).
    order : int, optional
        Predictor order ``p`` (``1 <= p <= M - 1``); default ``M - 1``.

    Returns
    -------
    a : numpy.ndarray, shape (..., p + 1)
        Prediction-error polynomial with ``a[..., 0] = 1``.
    error : numpy.ndarray, shape (...)
        Final prediction-error power :math:`E_p`.

    Notes
    -----
    A frame with ``r_0 = 0`` (silence) gets the trivial predictor ``(1, 0, …, 0)`` and error 0.
    The recursion runs compiled, frame by frame (:func:`amd.speech._kernels.levinson_frames`), with
    the arithmetic of its NumPy version. The reflection coefficients of all orders are checked once the recursion is done (the error names
    the lowest bad order, as a check at every order would); the arithmetic of each order is the same
    whether or not some frame is silent.

    Raises
    ------
    ValueError
        If ``r_0 < 0``, or if some :math:`|k_m| \\ge 1` (``r`` is not positive definite, which a
        biased autocorrelation of a non-zero frame never is in exact arithmetic).
    """
    r = check_array("r", r)
    if r.ndim < 1 or r.shape[-1] < 2:
        raise ValueError(f"r must have shape (..., M) with M >= 2, got {r.shape}")
    order = r.shape[-1] - 1 if order is None else check_int("order", order, low=1, high=r.shape[-1] - 1)
    if np.any(r[..., 0] < 0):
        raise ValueError("r[..., 0] (the frame energy) must be >= 0")
    silent = r[..., 0] == 0
    if np.any(silent & np.any(r[..., 1:order + 1] != 0, axis=-1)):
        raise ValueError("r is not an autocorrelation: r[..., 0] = 0 but another lag is non-zero")
    lead = r.shape[:-1]
    a, error, reflection = levinson_frames(r[..., :order + 1].reshape(-1, order + 1), order)
    a, error = a.reshape(lead + (order + 1,)), error.reshape(lead)
    invalid = np.abs(reflection) >= 1.0
    if np.any(invalid):
        m = int(np.flatnonzero(np.any(invalid.reshape(order, -1), axis=1))[0]) + 1
        raise ValueError(f"r is not positive definite: reflection coefficient |k_{m}| >= 1")
    return a, error


def taper(name: str, n: int) -> np.ndarray:
    """The analysis window ``name`` (one of :data:`WINDOWS`) of length ``n``."""
    if name == "hamming":
        return np.hamming(n)
    if name == "hann":
        return np.hanning(n)
    return np.ones(n)


@lru_cache(maxsize=16)
def _taper(name: str, n: int) -> np.ndarray:
    """:func:`taper`, computed once per ``(name, n)`` (read-only)."""
    window = taper(name, n)
    window.flags.writeable = False
    return window


def lpc(frame: Any, order: int, window: str = "hamming",
        preemphasis: float = DEFAULT_PREEMPHASIS) -> tuple[np.ndarray, np.ndarray]:
    """Autocorrelation LPC of one frame or a stack of frames.

    The frame is pre-emphasised (``y_0 = x_0``, ``y_n = x_n - α x_{n-1}``), tapered by the window,
    and fitted by :func:`autocorrelation` + :func:`levinson`.

    Parameters
    ----------
    frame : array_like, shape (..., N)
        Raw samples (last axis = time).
    order : int
        Predictor order ``p`` (``1 <= p < N``). For formants, about 2 poles per kHz of bandwidth
        plus 2 (see :func:`default_order`).
    window : {"hamming", "hann", "rectangular"}
        Taper applied after pre-emphasis (default Hamming: low leakage, the usual choice).
    preemphasis : float
        α in ``[0, 1)``; ``0`` disables it. Default :data:`DEFAULT_PREEMPHASIS`.

    Returns
    -------
    a : numpy.ndarray, shape (..., p + 1)
        ``a[..., 0] = 1``.
    error : numpy.ndarray, shape (...)
        Prediction-error power of the windowed frame.
    """
    x = check_array("frame", frame)
    return _lpc(x, *_lpc_arguments(x, order, window, preemphasis))


def _lpc_arguments(x: np.ndarray, order: Any, window: Any, preemphasis: Any) -> tuple[int, str, float]:
    """The checked ``order``, ``window`` and ``preemphasis`` of :func:`lpc` for the frames ``x``."""
    if x.ndim < 1 or x.shape[-1] < 2:
        raise ValueError(f"frame must have shape (..., N) with N >= 2, got {x.shape}")
    window = check_choice("window", window, WINDOWS)
    alpha = check_real("preemphasis", preemphasis, low=0.0, high=1.0, high_open=True)
    order = check_int("order", order, low=1, high=x.shape[-1] - 1)
    return order, window, alpha


def _lpc(x: np.ndarray, order: int, window: str, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`lpc` of checked arguments."""
    if alpha:
        x = np.concatenate((x[..., :1], x[..., 1:] - alpha * x[..., :-1]), axis=-1)
    x = x * _taper(window, x.shape[-1])
    return levinson(autocorrelation(x, order), order)


def default_order(fs: float) -> int:
    """``2 + fs/1000`` rounded: two poles per kHz of the band (one resonance per kHz of a 17.5 cm
    tract) plus two for the glottal source and radiation slope. 18 at 16 kHz."""
    fs = check_real("fs", fs, low=0.0, low_open=True)
    return int(round(2 + fs / 1000.0))


def polynomial_roots(a: Any) -> np.ndarray:
    """Roots of many polynomials ``a[..., 0] z^p + … + a[..., p]`` at once, shape ``(..., p)``, unordered.

    Each row's roots by the Aberth–Ehrlich iteration (:func:`amd.speech._kernels.aberth_roots`: all
    estimates at once, cubic convergence, about 6 sweeps for an LPC polynomial of order 18); a row it
    does not settle (a zero trailing coefficient gives a zero root, a multiple root converges slowly)
    gets the eigenvalues of its companion matrix, as :func:`numpy.roots` computes them for one
    polynomial. Both are correct to rounding: the roots agree with LAPACK's to about 1e-13 of their
    modulus (``tests/speech/test_lpc.py``), in about a quarter of the time (``benchmarks/bench_hearing.py``).
    ``a[..., 0]`` must be non-zero. Chapter 6.
    """
    a = check_array("a", a)
    if a.ndim < 1 or a.shape[-1] < 2:
        raise ValueError(f"a must have shape (..., p + 1) with p >= 1, got {a.shape}")
    if np.any(a[..., 0] == 0):
        raise ValueError("a[..., 0] (the leading coefficient) must be non-zero")
    p = a.shape[-1] - 1
    flat = a.reshape(-1, p + 1)
    roots, found = aberth_roots(flat[:, 1:] / flat[:, :1])
    if not found.all():
        roots[~found] = _companion_eigenvalues(flat[~found])
    return roots.reshape(a.shape[:-1] + (p,))


def _companion_eigenvalues(a: np.ndarray) -> np.ndarray:
    """The eigenvalues of each row's companion matrix (LAPACK's ``geev``, as :func:`numpy.roots`)."""
    p = a.shape[-1] - 1
    companion = np.empty(a.shape[:-1] + (p, p))
    companion[...] = np.eye(p, k=-1)
    companion[..., 0, :] = -a[..., 1:] / a[..., :1]
    return np.linalg.eigvals(companion)


def _candidates(roots: np.ndarray, fs: float, min_frequency: float,
                max_bandwidth: float) -> tuple[np.ndarray, np.ndarray]:
    """Formant candidates of each row of roots, sorted by frequency; the rest of a row is ``inf``."""
    freq = np.angle(roots) * fs / (2 * np.pi)
    bandwidth = -np.log(np.maximum(np.abs(roots), 1e-300)) * fs / np.pi
    keep = ((np.imag(roots) > 0) & (freq >= min_frequency) & (freq < 0.99 * fs / 2)
            & (bandwidth <= max_bandwidth))
    freq, bandwidth = np.where(keep, freq, np.inf), np.where(keep, bandwidth, np.inf)
    order = np.argsort(freq, axis=-1, kind="stable")
    return np.take_along_axis(freq, order, axis=-1), np.take_along_axis(bandwidth, order, axis=-1)


def poles_to_formants(a: Any, fs: float, min_frequency: float = 90.0,
                      max_bandwidth: float = 600.0) -> tuple[np.ndarray, np.ndarray]:
    """Formant candidates of one polynomial ``A(z)``: frequencies and bandwidths, sorted by frequency.

    Roots in the upper half plane give :math:`F = \\theta f_s / 2\\pi` and
    :math:`B = -\\ln(\\rho) f_s / \\pi`; candidates below ``min_frequency`` (source/tilt poles
    near DC), at or above ``0.99 fs/2`` or wider than ``max_bandwidth`` are dropped.
    """
    a = check_array("a", a, shape=(None,))
    fs = check_real("fs", fs, low=0.0, low_open=True)
    min_frequency = check_real("min_frequency", min_frequency, low=0.0)
    max_bandwidth = check_real("max_bandwidth", max_bandwidth, low=0.0, low_open=True)
    freq, bandwidth = _candidates(np.roots(a), fs, min_frequency, max_bandwidth)
    found = np.isfinite(freq)
    return freq[found], bandwidth[found]


def frame_formants(frames: Any, fs: float, order: int | None = None, n_formants: int = 4,
                   window: str = "hamming", preemphasis: float = DEFAULT_PREEMPHASIS,
                   min_frequency: float = 90.0, max_bandwidth: float = 600.0) -> tuple[np.ndarray, np.ndarray]:
    """The ``n_formants`` lowest formant candidates of every frame (:func:`lpc`, then the roots).

    The per-frame step of :func:`lpc_formants`, vectorised over frames: the ``i``-th lowest
    candidate of :func:`poles_to_formants` is the frame's ``F_{i+1}``.

    Parameters
    ----------
    frames : array_like, shape (..., N)
        Raw samples (last axis = time); a silent frame has no candidates.
    fs, order, n_formants, window, preemphasis, min_frequency, max_bandwidth :
        As in :func:`lpc_formants`.

    Returns
    -------
    frequencies, bandwidths : numpy.ndarray, shape (..., n_formants)
        Hz; NaN where a frame has fewer candidates.
    """
    x = check_array("frames", frames)
    fs = check_real("fs", fs, low=0.0, low_open=True)
    order = default_order(fs) if order is None else check_int("order", order, low=1)
    n_formants = check_int("n_formants", n_formants, low=1)
    min_frequency = check_real("min_frequency", min_frequency, low=0.0)
    max_bandwidth = check_real("max_bandwidth", max_bandwidth, low=0.0, low_open=True)
    order, window, preemphasis = _lpc_arguments(x, order, window, preemphasis)
    return _frame_formants(x, fs, order, n_formants, window, preemphasis, min_frequency, max_bandwidth)


def _frame_formants(x: np.ndarray, fs: float, order: int, n_formants: int, window: str, preemphasis: float,
                    min_frequency: float, max_bandwidth: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`frame_formants` of checked arguments (finite frames, ``1 <= order < N``)."""
    a, _ = _lpc(x, order, window, preemphasis)
    freq, bandwidth = _candidates(polynomial_roots(a), fs, min_frequency, max_bandwidth)
    pad = max(0, n_formants - freq.shape[-1])
    freq = np.concatenate([freq, np.full(freq.shape[:-1] + (pad,), np.inf)], axis=-1)[..., :n_formants]
    bandwidth = np.concatenate([bandwidth, np.full(bandwidth.shape[:-1] + (pad,), np.inf)],
                               axis=-1)[..., :n_formants]
    missing = ~np.isfinite(freq)
    return np.where(missing, np.nan, freq), np.where(missing, np.nan, bandwidth)


class Formants(NamedTuple):
    """Formants measured by :func:`lpc_formants` (median over the analysed frames).

    ``frequencies[i]`` and ``bandwidths[i]`` are NaN when no frame had an ``i``-th candidate;
    ``tracks`` holds the per-frame frequencies, shape ``(n_frames, n_formants)``.
    """

    frequencies: np.ndarray
    bandwidths: np.ndarray
    tracks: np.ndarray


def lpc_formants(signal: Any, fs: float, order: int | None = None, n_formants: int = 4,
                 frame_duration: float = 0.04, hop_duration: float = 0.01,
                 steady: tuple[float, float] = (0.25, 0.75), window: str = "hamming",
                 preemphasis: float = DEFAULT_PREEMPHASIS, min_frequency: float = 90.0,
                 max_bandwidth: float = 600.0) -> Formants:
    """Formant frequencies and bandwidths over the steady part of a signal, from LPC roots.

    The part ``steady`` (fractions of the duration; default the middle half) is cut into frames of
    ``frame_duration`` every ``hop_duration``; each frame gets :func:`lpc` and
    :func:`poles_to_formants`; the ``i``-th lowest candidate of each frame is the frame's ``F_{i+1}``
    and the median over frames is returned.

    Parameters
    ----------
    signal : array_like, shape (N,)
        Samples (finite, not all zero in the steady part).
    fs : float
        Sampling rate in Hz.
    order : int, optional
        LPC order; default :func:`default_order` ``(fs)``.
    n_formants : int
        How many formants to report (``>= 1``).
    frame_duration, hop_duration : float
        Seconds; default 40 ms frames (over three periods down to f0 = 80 Hz) every 10 ms.
    steady : (float, float)
        Start and end of the analysed part as fractions of the duration.
    window, preemphasis
        As in :func:`lpc`.
    min_frequency, max_bandwidth : float
        Candidate filter of :func:`poles_to_formants` (Hz).

    Returns
    -------
    Formants
        ``(frequencies, bandwidths, tracks)``.
    """
    x = check_array("signal", signal, shape=(None,))
    fs = check_real("fs", fs, low=0.0, low_open=True)
    order = default_order(fs) if order is None else check_int("order", order, low=1)
    n_formants = check_int("n_formants", n_formants, low=1)
    frame_duration = check_real("frame_duration", frame_duration, low=0.0, low_open=True)
    hop_duration = check_real("hop_duration", hop_duration, low=0.0, low_open=True)
    if not (isinstance(steady, (tuple, list)) and len(steady) == 2):
        raise TypeError("steady must be a pair (start, end) of fractions of the duration")
    start = check_real("steady[0]", steady[0], low=0.0, high=1.0)
    end = check_real("steady[1]", steady[1], low=start, high=1.0, low_open=True)
    frame_length = int(round(frame_duration * fs))
    hop = max(1, int(round(hop_duration * fs)))
    part = x[int(start * len(x)):int(round(end * len(x)))]
    if frame_length <= order or len(part) < frame_length:
        raise ValueError(f"signal: the steady part ({len(part)} samples) must hold at least one frame "
                         f"of {frame_length} samples longer than order {order}")
    starts = np.arange(0, len(part) - frame_length + 1, hop)
    frames = np.stack([part[s:s + frame_length] for s in starts])
    frames = frames[np.any(frames != 0, axis=1)]
    if len(frames) == 0:
        raise ValueError("signal is silent in its steady part: no formants to measure")
    tracks, widths = frame_formants(frames, fs, order, n_formants, window, preemphasis, min_frequency,
                                    max_bandwidth)
    found = np.any(np.isfinite(tracks), axis=0)
    frequencies = np.full(n_formants, np.nan)
    bandwidths = np.full(n_formants, np.nan)
    frequencies[found] = np.nanmedian(tracks[:, found], axis=0)
    bandwidths[found] = np.nanmedian(widths[:, found], axis=0)
    return Formants(frequencies, bandwidths, tracks)
