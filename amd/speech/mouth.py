"""The mouth: a Klatt cascade formant synthesizer driven by 10 HLsyn-style high-level parameters.

"The mouth is implemented with HL parameters obtained from the Klatt model" [JW03, Sec. 5.1]. A point
of :math:`[0, 1]^{10}` is an HL vector (:mod:`amd.speech.hl`: f0, the natural frequencies f1–f4, the
glottal, lip, blade and nasal areas and the rate of increase of the tract volume); the Klatt
parameters, sections, cascade and KLGLOTT88 voicing it drives are :mod:`amd.speech.klatt`.
:class:`Mouth` synthesizes at 16 kHz (:data:`DEFAULT_FS`, the sampling rate every layer above reads
from here) with parameters updated every 5 ms (:data:`FRAME_SECONDS`): voicing, spectral tilt,
low-passed aspiration noise (seeded), the tract, radiation :math:`y_n = x_n - x_{n-1}` and a fixed gain
(:data:`OUTPUT_GAIN`) with 5 ms fades, scaled down as a whole above :data:`PEAK_LIMIT`.
:func:`write_wav` and :func:`read_wav` keep mono 16-bit PCM. This module re-exports the HL and Klatt
names it was once the home of (``amd.mouth`` re-exports this module). Chapter 6, *Vowel learning*.
"""

from __future__ import annotations

import os
import wave
from pathlib import Path
from typing import Any

import numpy as np

from amd.core.atomic import atomic_write
from amd.core.streams import stream
from amd.core.validation import check_array, check_int, check_real
from amd.speech.hl import (FORMANT_NAMES, HL_BOUNDS, HL_NAMES, HL_UNITS, MIN_FORMANT_GAP, _as_hl_array,
                           check_hl, from_normalized, to_normalized)
from amd.speech.klatt import (CLOSED_PHASE_NOISE, antiresonator, aspiration_noise, klatt_parameters, klatt_sections,
                              klglott88_flow, klglott88_source, resonator, tilt_pole, tv_cascade)

__all__ = ["HL_NAMES", "HL_UNITS", "HL_BOUNDS", "FORMANT_NAMES", "MIN_FORMANT_GAP", "FRAME_SECONDS",
           "DEFAULT_FS", "check_hl", "to_normalized", "from_normalized", "klatt_parameters",
           "klglott88_flow", "klglott88_source", "resonator", "antiresonator", "tilt_pole",
           "klatt_sections", "tv_cascade", "Mouth",
           "write_wav", "read_wav"]

#: Parameter update interval (Klatt: 5 ms).
FRAME_SECONDS = 0.005
#: Sampling rate of the mouth (Hz).
DEFAULT_FS = 16000
#: Output scale: the modal /ɑ/ of the men's table peaks near 0.4 (RMS about 0.14).
OUTPUT_GAIN = 1.7
#: Utterances that would exceed this peak are scaled down as a whole (a gain, not a clipper).
PEAK_LIMIT = 0.99


# -- the mouth --------------------------------------------------------------------------------
class Mouth:
    """The robot's mouth: speaks HL parameters as a 16 kHz waveform [JW03, Sec. 5.1].

    Parameters
    ----------
    fs : int
        Sampling rate in Hz, 8000–48000 (default 16000). Every point of the action space is
        speakable when ``fs > 9000`` (the top of the f4 range is 4500 Hz).
    seed : int
        Seed of the aspiration noise; every call starts a fresh generator from it (or from the
        call's own ``seed``), so the same input always gives the same samples.

    Attributes
    ----------
    frame_length : int
        Samples per parameter frame, ``round(fs * 5 ms)`` (80 at 16 kHz).

    Examples
    --------
    >>> from amd.data import vowel_targets
    >>> mouth = Mouth()
    >>> x = mouth.speak(vowel_targets()["a"], duration=0.5)
    >>> x.shape, bool(abs(x).max() <= 1)
    ((8000,), True)
    """

    def __init__(self, fs: int = DEFAULT_FS, seed: int = 0) -> None:
        self.fs = check_int("fs", fs, low=8000, high=48000)
        self.seed = check_int("seed", seed, low=0)
        self.frame_length = int(round(self.fs * FRAME_SECONDS))

    def __repr__(self) -> str:
        return f"Mouth(fs={self.fs}, seed={self.seed})"

    @property
    def nyquist(self) -> float:
        """Half the sampling rate (Hz)."""
        return 0.5 * self.fs

    def check(self, hl: Any) -> np.ndarray:
        """:func:`check_hl` with this mouth's Nyquist limit."""
        return check_hl(hl, fs=self.fs)

    def speak(self, hl: Any, duration: float = 0.5, seed: int | None = None,
              fade: float = 0.005) -> np.ndarray:
        """Speak one HL vector held for ``duration`` seconds.

        Parameters
        ----------
        hl : mapping or array_like, shape (10,)
            Physical HL values (:data:`HL_NAMES`, units :data:`HL_UNITS`).
        duration : float
            Seconds, in (0, 60].
        seed : int, optional
            Aspiration-noise seed (default the mouth's).
        fade : float
            Raised-cosine fade-in and fade-out (seconds, at most half the duration) so the
            utterance starts and ends without a click.

        Returns
        -------
        numpy.ndarray, shape (round(duration * fs),)
            Float samples with ``|x| <= 1``.
        """
        arr = _as_hl_array(hl)
        if arr.ndim != 1:
            raise ValueError(f"hl must have length 10 (one HL vector), got shape {arr.shape}; "
                             "use speak_trajectory for one vector per frame")
        arr = self.check(arr)
        duration = check_real("duration", duration, low=0.0, high=60.0, low_open=True)
        n = max(1, int(round(duration * self.fs)))
        n_frames = -(-n // self.frame_length)
        return self._synthesize(np.tile(arr, (n_frames, 1)), n, seed, fade)

    def speak_normalized(self, a: Any, duration: float = 0.5, seed: int | None = None,
                         fade: float = 0.005) -> np.ndarray:
        """Speak a point of the action space :math:`[0, 1]^{10}` (:func:`from_normalized`)."""
        point = check_array("a", a, shape=(len(HL_NAMES),), low=0.0, high=1.0)
        return self.speak(from_normalized(point), duration=duration, seed=seed, fade=fade)

    def speak_trajectory(self, hl_frames: Any, seed: int | None = None,
                         fade: float = 0.005) -> np.ndarray:
        """Speak one HL vector per 5 ms frame (shape ``(n_frames, 10)``); returns
        ``n_frames * frame_length`` samples. Parameters change at the frame boundaries."""
        arr = _as_hl_array(hl_frames, "hl_frames")
        if arr.ndim != 2:
            raise ValueError(f"hl_frames must have shape (n_frames, 10), got {arr.shape}")
        arr = check_hl(arr, fs=self.fs, name="hl_frames")
        return self._synthesize(arr, len(arr) * self.frame_length, seed, fade)

    def _synthesize(self, hl_frames: np.ndarray, n: int, seed: int | None, fade: float) -> np.ndarray:
        seed = self.seed if seed is None else check_int("seed", seed, low=0)
        fade = check_real("fade", fade, low=0.0)
        k = klatt_parameters(hl_frames)
        tilt, tract = klatt_sections(k, self.fs)
        length = self.frame_length
        flow, open_phase = klglott88_source(k["F0"], k["OQ"], k["voicing"], self.fs, length, n)
        excitation = tv_cascade(flow, tilt, length)
        aspiration = k["aspiration"]
        if np.any(aspiration > 0):
            rng = stream(seed)
            noise = aspiration_noise(rng.standard_normal(n))
            voiced = np.repeat(k["voicing"] > 0, length)[:n]
            modulation = np.where(voiced & ~open_phase, CLOSED_PHASE_NOISE, 1.0)
            excitation = excitation + np.repeat(aspiration, length)[:n] * modulation * noise
        out = OUTPUT_GAIN * tv_cascade(excitation, tract, length)
        ramp = min(int(round(fade * self.fs)), n // 2)
        if ramp > 0:
            window = 0.5 - 0.5 * np.cos(np.pi * (np.arange(ramp) + 0.5) / ramp)
            out[:ramp] *= window
            out[n - ramp:] *= window[::-1]
        peak = float(np.max(np.abs(out))) if n else 0.0
        if peak > PEAK_LIMIT:
            out *= PEAK_LIMIT / peak
        return out


# -- WAV files --------------------------------------------------------------------------------
def write_wav(path: str | os.PathLike[str], signal: Any, fs: int = DEFAULT_FS) -> Path:
    """Write a mono 16-bit PCM WAV file atomically (temporary file + rename).

    ``signal`` must be finite with ``|x| <= 1``; samples are rounded to ``round(32767 x)``.
    """
    x = check_array("signal", signal, shape=(None,), low=-1.0, high=1.0)
    fs = check_int("fs", fs, low=1, high=384000)
    path = Path(path)
    pcm = np.round(x * 32767.0).astype("<i2")
    with atomic_write(path, "wb") as fh, wave.open(fh, "wb") as wav:
        wav.setnchannels(1)
        wav.setsampwidth(2)
        wav.setframerate(fs)
        wav.writeframes(pcm.tobytes())
    return path


def read_wav(path: str | os.PathLike[str]) -> tuple[np.ndarray, int]:
    """Read a mono 16-bit PCM WAV file as floats in [-1, 1] and its sampling rate."""
    with wave.open(str(path), "rb") as wav:
        if wav.getnchannels() != 1 or wav.getsampwidth() != 2:
            raise ValueError(f"{path}: only mono 16-bit PCM is supported, got "
                             f"{wav.getnchannels()} channel(s) of {8 * wav.getsampwidth()} bits")
        fs = wav.getframerate()
        data = np.frombuffer(wav.readframes(wav.getnframes()), dtype="<i2")
    return data.astype(float) / 32767.0, fs
