"""The ear: cepstral parameters of 20 ms windows, kept in a frame queue [JW03, Sec. 5.1, 5.3, Fig. 7].

"A set of cepstral parameters corresponds to the sound acquired in a time window of 20 ms. The ear
continuously keeps converting the incoming raw speech into the cepstral parameters and maintains a
queue" [JW03, Sec. 5.3]. Frames are 20 ms long every 10 ms, vectorised over frames. The paper does
not say which cepstrum; both common ones are offered (Chapter 6, *Vowel learning*):

**LPC cepstrum** (default): each pre-emphasised, Hamming-windowed frame is fitted with
:math:`H(z) = G / A(z)`, :math:`A(z) = 1 + \\sum_{k=1}^{p} a_k z^{-k}` (:mod:`amd.speech.lpc`), and
:math:`\\ln H(z) = \\sum_{n\\ge 0} c_n z^{-n}` follows from ``a`` by the recursion

.. math::

    c_0 = \\ln G, \\qquad
    c_n = -a_n - \\sum_{k=1}^{n-1} \\frac{k}{n}\\, c_k\\, a_{n-k} \\quad (n \\ge 1,\\; a_j = 0
    \\text{ for } j > p),

i.e. :math:`c_n = \\sum_i z_i^n / n` for the poles :math:`z_i` (the tests' analytic oracle).

**MFCC** (Davis & Mermelstein 1980): power spectrum :math:`|X_k|^2 / N_{fft}`, triangular filters
equally spaced on the mel scale :math:`m = 2595 \\log_{10}(1 + f/700)`, log, orthonormal DCT-II,
sinusoidal lifter :math:`1 + \\tfrac{L}{2}\\sin(\\pi n / L)`.

The brain and the acoustic teacher listen with :data:`LISTENING_EAR` (MFCC of Hann-windowed frames).
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from amd.core.validation import check_array, check_choice, check_int, check_real
from amd.speech import lpc as _lpc
from amd.speech.mouth import DEFAULT_FS

__all__ = ["EarConfig", "Ear", "FrameQueue", "EAR_KINDS", "TAPERS", "LISTENING_EAR", "check_signal",
           "frame_signal", "pre_emphasize", "lpc_to_cepstrum", "lpc_cepstra", "hz_to_mel", "mel_to_hz",
           "mel_filterbank", "mfcc"]

#: The two cepstra the ear can compute.
EAR_KINDS = ("lpc", "mfcc")
#: Analysis windows applied to each frame (those of :mod:`amd.speech.lpc`).
TAPERS = _lpc.WINDOWS

#: Relative white-noise correction added to ``r[0]`` so a silent frame gives a flat spectrum
#: (``a = (1, 0, …, 0)``) instead of a division by zero.
_WHITE_NOISE = 1e-9
_TINY = 1e-300


@dataclass(frozen=True)
class EarConfig:
    """Parameters of the ear [JW03, Sec. 5.3] (unstated in the paper except the 20 ms window).

    Parameters
    ----------
    fs : int
        Sampling rate in Hz (≥ 1000; the mouth speaks at 16 000).
    window : float
        Analysis window in seconds (paper: 0.020).
    hop : float
        Hop between windows in seconds (adopted 0.010), ``0 < hop ≤ window``.
    kind : {"lpc", "mfcc"}
        Which cepstrum.
    order : int
        LPC order ``p`` (1 … 40; adopted 12, Chapter 6).
    n_ceps : int
        Number of cepstral coefficients returned (≥ 1): ``c_1 … c_n``, or ``c_0 … c_{n-1}`` with
        ``include_c0``.
    include_c0 : bool
        Return ``c_0`` (log gain / log energy) as the first coefficient. Off by default: it only
        measures loudness.
    preemphasis : float
        First-difference coefficient ``x_n − α x_{n−1}`` in ``[0, 1)`` (0 disables; adopted 0.97).
    taper : {"hamming", "hann", "rectangular"}
        Window applied to each frame.
    n_filters : int
        MFCC: number of mel filters (≥ 2; adopted 26).
    nfft : int
        MFCC: FFT length (≥ the window length in samples; adopted 512).
    lifter : float
        MFCC: lifter ``L`` (0 disables; adopted 22).
    low_freq, high_freq : float or None
        MFCC: band of the filterbank in Hz (default 0 … fs/2).
    energy_c0 : bool
        MFCC: replace ``c_0`` by the log of the frame's total power (as in HTK and
        ``python_speech_features``); only matters with ``include_c0``.
    queue_frames : int
        Capacity of the frame queue (≥ 1; adopted 100 = one 1 s tick).
    """

    fs: int = DEFAULT_FS
    window: float = 0.020
    hop: float = 0.010
    kind: str = "lpc"
    order: int = 12
    n_ceps: int = 12
    include_c0: bool = False
    preemphasis: float = _lpc.DEFAULT_PREEMPHASIS
    taper: str = "hamming"
    n_filters: int = 26
    nfft: int = 512
    lifter: float = 22.0
    low_freq: float = 0.0
    high_freq: float | None = None
    energy_c0: bool = False
    queue_frames: int = 100

    def __post_init__(self) -> None:
        check_int("fs", self.fs, low=1000)
        check_real("window", self.window, low=0.0, low_open=True)
        check_real("hop", self.hop, low=0.0, high=self.window, low_open=True)
        check_choice("kind", self.kind, EAR_KINDS)
        check_int("order", self.order, low=1, high=40)
        check_int("n_ceps", self.n_ceps, low=1)
        check_real("preemphasis", self.preemphasis, low=0.0, high=1.0, high_open=True)
        check_choice("taper", self.taper, TAPERS)
        check_int("n_filters", self.n_filters, low=2)
        check_int("nfft", self.nfft, low=self.frame_length)
        check_real("lifter", self.lifter, low=0.0)
        high = self.fs / 2 if self.high_freq is None else check_real(
            "high_freq", self.high_freq, low=0.0, high=self.fs / 2, low_open=True)
        check_real("low_freq", self.low_freq, low=0.0, high=high, high_open=True)
        check_int("queue_frames", self.queue_frames, low=1)
        for flag in ("include_c0", "energy_c0"):
            if not isinstance(getattr(self, flag), bool):
                raise TypeError(f"{flag} must be a bool")
        if self.kind == "mfcc" and self.n_ceps + (0 if self.include_c0 else 1) > self.n_filters:
            raise ValueError(f"n_ceps must be at most n_filters ({self.n_filters}) for MFCC, "
                             f"got {self.n_ceps}")
        if self.frame_length < 2 or self.hop_length < 1:
            raise ValueError("window and hop must span at least 2 and 1 samples at this fs")

    @property
    def frame_length(self) -> int:
        """Window length in samples (320 at 16 kHz)."""
        return int(round(self.window * self.fs))

    @property
    def hop_length(self) -> int:
        """Hop in samples (160 at 16 kHz)."""
        return int(round(self.hop * self.fs))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (stored beside the normalisation statistics)."""
        return asdict(self)


def check_signal(signal: Any, min_length: int = 1, name: str = "signal") -> np.ndarray:
    """Return ``signal`` as a 1-D float array after checking it is non-empty, finite and long enough.

    Raises
    ------
    ValueError
        For an empty, multi-dimensional, non-finite or too short signal.
    TypeError
        For non-numeric input.
    """
    x = check_array(name, signal)
    if x.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional (samples), got shape {x.shape}")
    if x.size == 0:
        raise ValueError(f"{name} must not be empty")
    if x.size < min_length:
        raise ValueError(f"{name} must hold at least one window of {min_length} samples, got {x.size}")
    return x


def frame_signal(signal: np.ndarray, frame_length: int, hop_length: int) -> np.ndarray:
    """Complete frames of ``signal``, shape ``(n_frames, frame_length)`` (a read-only view).

    ``n_frames = 1 + ⌊(N − frame_length)/hop_length⌋``; a trailing partial window is dropped.
    """
    frame_length = check_int("frame_length", frame_length, low=1)
    hop_length = check_int("hop_length", hop_length, low=1)
    x = check_signal(signal, frame_length)
    return sliding_window_view(x, frame_length)[::hop_length]


def pre_emphasize(signal: np.ndarray, coefficient: float = _lpc.DEFAULT_PREEMPHASIS) -> np.ndarray:
    """First-order pre-emphasis ``y_n = x_n − α x_{n−1}`` (``y_0 = x_0``), flattening the −6 dB/oct
    tilt of voiced speech."""
    alpha = check_real("coefficient", coefficient, low=0.0, high=1.0, high_open=True)
    x = np.asarray(signal, dtype=float)
    if alpha == 0.0:
        return x.copy()
    return np.concatenate((x[:1], x[1:] - alpha * x[:-1]))


def lpc_to_cepstrum(a: Any, n_ceps: int, error: Any = None) -> np.ndarray:
    """Cepstrum of the all-pole model ``G / A(z)`` from its predictor polynomial [JW03, Sec. 5.3].

    Parameters
    ----------
    a : array_like, shape (..., p + 1)
        Predictor polynomials with ``a[..., 0] = 1`` (the convention of :func:`amd.speech.lpc.levinson`),
        ``A(z) = Σ_k a_k z^{-k}``; leading axes are frames.
    n_ceps : int
        Number of coefficients ``c_1 … c_{n_ceps}`` (may exceed ``p``).
    error : array_like, shape (...), optional
        Prediction-error power ``G²``; when given, ``c_0 = ½ ln G²`` is prepended.

    Returns
    -------
    numpy.ndarray, shape (..., n_ceps) or (..., n_ceps + 1)
        ``c_n = −a_n − Σ_{k=1}^{n−1} (k/n) c_k a_{n−k}``.
    """
    n_ceps = check_int("n_ceps", n_ceps, low=1)
    a = check_array("a", a)
    if a.ndim < 1 or a.shape[-1] < 2:
        raise ValueError(f"a must have shape (..., p + 1) with p >= 1, got {a.shape}")
    if not np.allclose(a[..., 0], 1.0):
        raise ValueError("a[..., 0] must be 1 (monic predictor polynomial)")
    p = a.shape[-1] - 1
    coef = np.zeros(a.shape[:-1] + (max(n_ceps, p) + 1,))
    coef[..., :p + 1] = a
    c = np.zeros(a.shape[:-1] + (n_ceps + 1,))
    for n in range(1, n_ceps + 1):
        k = np.arange(1, n)
        c[..., n] = -coef[..., n] - np.sum((k / n) * c[..., 1:n] * coef[..., n - k], axis=-1)
    if error is None:
        return c[..., 1:]
    g2 = check_array("error", error, low=0.0)
    c[..., 0] = 0.5 * np.log(np.maximum(g2, _TINY))
    return c


def _taper(config: EarConfig) -> np.ndarray:
    return _lpc.taper(config.taper, config.frame_length)


def _frames(signal: Any, config: EarConfig) -> np.ndarray:
    x = check_signal(signal, config.frame_length)
    x = pre_emphasize(x, config.preemphasis)
    return frame_signal(x, config.frame_length, config.hop_length) * _taper(config)


def lpc_cepstra(frames: np.ndarray, order: int, n_ceps: int, include_c0: bool = False) -> np.ndarray:
    """LPC cepstra of windowed frames, shape ``(n_frames, n_ceps)`` [JW03, Sec. 5.3].

    Autocorrelation LPC of order ``p`` (:func:`amd.speech.lpc.autocorrelation`, :func:`amd.speech.lpc.levinson`)
    then :func:`lpc_to_cepstrum`. A white-noise correction of ``1e-9·r_0`` keeps silent frames
    finite (they get ``c_n = 0``).
    """
    frames = np.atleast_2d(np.asarray(frames, dtype=float))
    r = _lpc.autocorrelation(frames, order)
    r[..., 0] = r[..., 0] * (1.0 + _WHITE_NOISE) + _TINY
    a, err = _lpc.levinson(r, order)
    if include_c0:  # c_0 … c_{n_ceps-1}
        return lpc_to_cepstrum(a, n_ceps, err)[..., :n_ceps]
    return lpc_to_cepstrum(a, n_ceps)


def hz_to_mel(hz: Any) -> np.ndarray:
    """Mel scale ``m = 2595 log10(1 + f/700)``."""
    return 2595.0 * np.log10(1.0 + np.asarray(hz, dtype=float) / 700.0)


def mel_to_hz(mel: Any) -> np.ndarray:
    """Inverse of :func:`hz_to_mel`."""
    return 700.0 * (10.0 ** (np.asarray(mel, dtype=float) / 2595.0) - 1.0)


def mel_filterbank(n_filters: int, nfft: int, fs: int, low_freq: float = 0.0,
                   high_freq: float | None = None) -> np.ndarray:
    """Triangular mel filters on FFT bins, shape ``(n_filters, nfft//2 + 1)``.

    ``n_filters + 2`` edges equally spaced in mel between ``low_freq`` and ``high_freq`` are placed
    on the bins ``⌊(nfft + 1) f / fs⌋`` (the classic integer-bin convention of HTK-style front
    ends); filter ``j`` rises linearly from edge ``j`` to ``j+1`` and falls to ``j+2``.
    """
    high = fs / 2 if high_freq is None else high_freq
    edges_mel = np.linspace(hz_to_mel(low_freq), hz_to_mel(high), n_filters + 2)
    edges = np.floor((nfft + 1) * mel_to_hz(edges_mel) / fs)
    bins = np.arange(nfft // 2 + 1)[None, :]
    lo, mid, hi = edges[:-2, None], edges[1:-1, None], edges[2:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        rise = np.where((bins >= lo) & (bins < mid), (bins - lo) / (mid - lo), 0.0)
        fall = np.where((bins >= mid) & (bins < hi), (hi - bins) / (hi - mid), 0.0)
    return rise + fall


@functools.lru_cache(maxsize=16)
def _cached_filterbank(n_filters: int, nfft: int, fs: int, low_freq: float,
                       high_freq: float | None) -> np.ndarray:
    bank = mel_filterbank(n_filters, nfft, fs, low_freq, high_freq)
    bank.flags.writeable = False
    return bank


@functools.lru_cache(maxsize=16)
def _dct2_ortho(n_in: int, n_out: int) -> np.ndarray:
    """Orthonormal DCT-II matrix, shape ``(n_in, n_out)``: ``y = x @ M``."""
    k = np.arange(n_out)[None, :]
    n = np.arange(n_in)[:, None]
    m = np.cos(np.pi * k * (2 * n + 1) / (2 * n_in)) * np.sqrt(2.0 / n_in)
    m[:, 0] /= np.sqrt(2.0)
    m.flags.writeable = False
    return m


def mfcc(frames: np.ndarray, config: EarConfig) -> np.ndarray:
    """MFCC of windowed frames, shape ``(n_frames, n_ceps)`` (see the module docstring)."""
    frames = np.atleast_2d(np.asarray(frames, dtype=float))
    power = np.abs(np.fft.rfft(frames, config.nfft, axis=-1)) ** 2 / config.nfft
    bank = _cached_filterbank(config.n_filters, config.nfft, config.fs, config.low_freq, config.high_freq)
    # einsum, not BLAS: a threaded GEMM of this size stalls for milliseconds on a busy machine.
    energies = np.einsum("fk,jk->fj", power, bank)
    tiny = np.finfo(float).eps
    log_e = np.log(np.where(energies == 0, tiny, energies))
    first = 0 if config.include_c0 else 1
    c = np.einsum("fj,jc->fc", log_e, _dct2_ortho(config.n_filters, first + config.n_ceps))
    if config.lifter > 0:
        n = np.arange(c.shape[-1])
        c = c * (1.0 + config.lifter / 2.0 * np.sin(np.pi * n / config.lifter))
    if config.include_c0 and config.energy_c0:
        total = power.sum(axis=-1)
        c[:, 0] = np.log(np.where(total == 0, tiny, total))
    return c[:, first:]


#: The ear the brain and the acoustic teacher listen with: MFCC c1–c12 of Hann-windowed frames.
#: Its window falls to zero at both ends, so the cepstra do not jump when a glottal pulse enters or
#: leaves the frame (with the Hamming window's 8 % pedestal they do, which makes two tokens of one
#: vowel at slightly different f0 differ, and LPC distances non-monotonic in F1; measured in the
#: notebook).
LISTENING_EAR = EarConfig(kind="mfcc", taper="hann")


class FrameQueue:
    """The ear's queue of the most recent cepstral frames [JW03, Sec. 5.3, Fig. 7].

    Parameters
    ----------
    capacity : int
        Frames kept (≥ 1); the oldest are dropped first.
    dim : int
        Coefficients per frame (≥ 1).
    """

    def __init__(self, capacity: int, dim: int) -> None:
        self.capacity = check_int("capacity", capacity, low=1)
        self.dim = check_int("dim", dim, low=1)
        self._buffer = np.zeros((0, self.dim))

    def __len__(self) -> int:
        return int(self._buffer.shape[0])

    def push(self, frames: Any) -> None:
        """Append frames (shape ``(n, dim)`` or ``(dim,)``), dropping the oldest beyond capacity."""
        f = check_array("frames", frames)
        f = f.reshape(1, -1) if f.ndim == 1 else f
        if f.ndim != 2 or f.shape[1] != self.dim:
            raise ValueError(f"frames must have shape (n, {self.dim}), got {np.shape(frames)}")
        self._buffer = np.concatenate((self._buffer, f))[-self.capacity:]

    def latest(self, n: int) -> np.ndarray:
        """The ``n`` most recent frames, oldest first, shape ``(n, dim)``."""
        n = check_int("n", n, low=1, high=self.capacity)
        if n > len(self):
            raise ValueError(f"n must be at most the {len(self)} frames in the queue, got {n}")
        return self._buffer[-n:].copy()

    def frames(self) -> np.ndarray:
        """All queued frames, oldest first."""
        return self._buffer.copy()

    def clear(self) -> None:
        """Empty the queue."""
        self._buffer = np.zeros((0, self.dim))


class Ear:
    """Cepstral analysis of incoming sound plus the frame queue [JW03, Sec. 5.3, Fig. 7].

    Parameters
    ----------
    config : EarConfig, optional
        Analysis parameters; default LPC cepstra c1…c12 of order 12, 20 ms / 10 ms.
    **overrides
        Fields of :class:`EarConfig` to change (``Ear(kind="mfcc")``).

    Examples
    --------
    >>> ear = Ear()
    >>> feats = ear.hear(np.sin(np.arange(8000) * 0.3))   # 0.5 s at 16 kHz -> 49 frames
    >>> feats.shape, len(ear.queue)
    ((49, 12), 49)
    """

    def __init__(self, config: EarConfig | None = None, **overrides: Any) -> None:
        if config is None:
            config = EarConfig(**overrides)
        elif not isinstance(config, EarConfig):
            raise TypeError(f"config must be an EarConfig, got {type(config).__name__}")
        elif overrides:
            config = EarConfig(**{**config.to_dict(), **overrides})
        self.config = config
        self.queue = FrameQueue(config.queue_frames, config.n_ceps)

    @property
    def dim(self) -> int:
        """Coefficients per frame."""
        return self.config.n_ceps

    def n_frames(self, n_samples: int) -> int:
        """Frames the ear produces from ``n_samples`` samples (0 if shorter than one window)."""
        cfg = self.config
        n_samples = check_int("n_samples", n_samples, low=0)
        return 0 if n_samples < cfg.frame_length else 1 + (n_samples - cfg.frame_length) // cfg.hop_length

    def features(self, signal: Any) -> np.ndarray:
        """Cepstra of every complete window of ``signal``, shape ``(n_frames, n_ceps)``; no queueing.

        Raises
        ------
        ValueError
            For an empty or non-finite signal, or one shorter than a window.
        """
        cfg = self.config
        frames = _frames(signal, cfg)
        if cfg.kind == "lpc":
            return lpc_cepstra(frames, cfg.order, cfg.n_ceps, cfg.include_c0)
        return mfcc(frames, cfg)

    def hear(self, signal: Any) -> np.ndarray:
        """Analyse ``signal``, push its frames into the queue and return them."""
        feats = self.features(signal)
        self.queue.push(feats)
        return feats
