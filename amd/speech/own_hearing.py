"""How the mouth's formant settings sound: the robot hearing its own voice (Chapter 11).

The mouth's f1–f3 are resonances of its tract; what a listener *hears* of them is the formants an
analysis of the sound finds (:func:`amd.speech.perception.heard_formants`, LPC), and the two part
where a harmonic of the voice lies near a resonance: held at the neutral vowel's f0 of 140 Hz, a
mouth F1 anywhere from 240 to 320 Hz is heard at 276–296 Hz (the second harmonic, 280 Hz, pulls
it), so a vowel with a low F1 (/i/, /u/) sounds the same over a long stretch of settings below its
own. A learner that measures the teacher's "sounds right" region in settings sees a tube where the
teacher hears a ball.

:class:`OwnHearing` is the map from settings to what is heard, measured once on a grid by speaking
every grid posture (the neutral vowel with those f1–f3, :func:`amd.speech.steady.held_sounds`) and
hearing it, then read by trilinear interpolation — the robot's model of its own voice, the auditory
side of babbling (Guenther 2006's auditory feedback; here a forward map, learnt in one pass).
Coordinates on both sides are log-frequencies in units of one difference limen
(:data:`amd.speech.audible.AUDIBLE_LIMEN`): ``s = ln f / limen``. A grid posture whose formants are
not ordered by the mouth's least gap, or where the analysis finds no three formants, is heard as set.
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

import numpy as np

from amd.core.tables import DATA_DIR
from amd.core.validation import check_real
from amd.speech.audible import AUDIBLE_LIMEN, NEUTRAL_VOWEL
from amd.speech.mouth import DEFAULT_FS, HL_BOUNDS, HL_NAMES, MIN_FORMANT_GAP, from_normalized, to_normalized
from amd.speech.perception import HEARING_SEGMENT, heard_formants
from amd.speech.steady import held_sounds

__all__ = ["OwnHearing", "own_hearing", "OWN_HEARING_STEP", "OWN_HEARING_FILE", "HEARD_FORMANTS"]

#: The formants heard and set: f1–f3 of the HL vector.
HEARD_FORMANTS = ("f1", "f2", "f3")
#: Grid step of the map, in limens (finer than the harmonics' spacing at F1: 140 Hz is ≥ 4 limens).
OWN_HEARING_STEP = 1.0
#: The stored map (``scripts/make_own_hearing.py`` measures it; ``tests/speech`` checks it).
OWN_HEARING_FILE = DATA_DIR / "own_hearing.npz"


class OwnHearing:
    """The heard formants of the mouth's f1–f3 settings on a grid (module docstring).

    Parameters
    ----------
    origin : array_like, shape (3,)
        The grid's first point, log-limens of f1–f3.
    step : float
        Grid step in limens.
    heard_hz : array_like, shape (n1, n2, n3, 3)
        The formants heard at each grid point in Hz (0: heard as set).
    """

    def __init__(self, origin, step: float, heard_hz) -> None:
        self.unit = AUDIBLE_LIMEN
        self.step = check_real("step", step, low=0.0, low_open=True)
        self.origin = np.array(origin, dtype=float)
        heard_hz = np.asarray(heard_hz, dtype=float)
        if self.origin.shape != (3,) or heard_hz.ndim != 4 or heard_hz.shape[-1] != 3:
            raise ValueError(f"origin must have shape (3,) and heard_hz (n1, n2, n3, 3), got "
                             f"{self.origin.shape} and {heard_hz.shape}")
        if not np.all(np.isfinite(heard_hz) & (heard_hz >= 0.0)):
            raise ValueError("heard_hz must hold finite frequencies (0: heard as set)")
        self.shape = heard_hz.shape[:3]
        self.heard_hz = heard_hz
        set_as = self.grid()
        with np.errstate(divide="ignore"):
            heard = np.log(heard_hz) / self.unit
        self.values = np.where(heard_hz > 0.0, heard, set_as)
        self._flat = self.values.reshape(-1, 3)
        self._strides = np.array([self.shape[1] * self.shape[2], self.shape[2], 1], dtype=np.intp)
        self._corners = np.array([a * self._strides[0] + b * self._strides[1] + c
                                  for a in (0, 1) for b in (0, 1) for c in (0, 1)], dtype=np.intp)
        self._top = np.array(self.shape, dtype=float) - 1.000001

    @classmethod
    def measure(cls, step: float = OWN_HEARING_STEP, fs: int = DEFAULT_FS) -> "OwnHearing":
        """Speak every grid posture (the neutral vowel with its f1–f3) and hear it (about 35 000
        postures at the default step: seconds)."""
        step = check_real("step", step, low=0.0, low_open=True)
        low, shape = _origin(), _shape(step)
        grid = _grid(low, step, shape).reshape(-1, 3)
        hz = np.exp(grid * AUDIBLE_LIMEN)
        for k, n in enumerate(HEARD_FORMANTS):
            hz[:, k] = np.clip(hz[:, k], *HL_BOUNDS[n])
        heard = np.zeros_like(hz)
        ordered = np.flatnonzero(np.all(np.diff(hz, axis=1) >= MIN_FORMANT_GAP, axis=1))
        points = np.broadcast_to(np.array(NEUTRAL_VOWEL), (len(ordered), len(NEUTRAL_VOWEL))).copy()
        dims = [HL_NAMES.index(n) for n in HEARD_FORMANTS]
        hl = from_normalized(points)
        hl[:, dims] = hz[ordered]
        points[:, dims] = to_normalized(hl)[:, dims]
        samples = int(np.ceil(HEARING_SEGMENT[1] * fs)) + 1
        for start in range(0, len(ordered), 4096):  # a batch of sounds at a time (memory)
            rows = slice(start, start + 4096)
            found = heard_formants(held_sounds(points[rows], samples, fs), fs).formants[:, :3]
            ok = np.all(np.isfinite(found) & (found > 0.0), axis=1)
            heard[ordered[rows][ok]] = found[ok]
        return cls(low, step, heard.astype(np.float32).reshape(shape + (3,)))  # as stored

    def grid(self) -> np.ndarray:
        """The grid's settings, ``(n1, n2, n3, 3)`` log-limens."""
        return _grid(self.origin, self.step, self.shape)

    def __call__(self, s: np.ndarray) -> np.ndarray:
        """What settings ``s`` (``(..., 3)``, log-limens) sound like, in the same units (trilinear)."""
        s = np.asarray(s, dtype=float)
        u = ((s - self.origin) / self.step).clip(0.0, self._top)
        i = u.astype(np.intp)  # u >= 0: truncation is the floor
        f = u - i
        flat = (i @ self._strides)[..., None] + self._corners  # (..., 8) flat indices of the corners
        g = 1.0 - f
        w = (np.stack([g[..., 0], f[..., 0]], axis=-1)[..., :, None, None]
             * np.stack([g[..., 1], f[..., 1]], axis=-1)[..., None, :, None]
             * np.stack([g[..., 2], f[..., 2]], axis=-1)[..., None, None, :]).reshape(s.shape[:-1] + (8,))
        return np.einsum("...c,...cd->...d", w, self._flat[flat])

    # -- the stored map --------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str] = OWN_HEARING_FILE) -> None:
        """Write the map (``.npz``, no pickle; atomically)."""
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, origin=self.origin, step=np.array(self.step), heard_hz=self.heard_hz.astype(np.float32))
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: str | os.PathLike[str] = OWN_HEARING_FILE) -> "OwnHearing":
        """Read a stored map, checked against the grid of :meth:`measure` at its step."""
        with np.load(Path(path), allow_pickle=False) as doc:
            if set(doc.files) != {"origin", "step", "heard_hz"}:
                raise ValueError(f"{Path(path).name} must hold origin, step and heard_hz, got {sorted(doc.files)}")
            origin, step = doc["origin"], float(doc["step"])
            if doc["heard_hz"].shape != _shape(step) + (3,) or not np.allclose(origin, _origin(), rtol=0, atol=1e-9):
                raise ValueError(f"{Path(path).name} is not the map of the mouth's bounds at step {step:g}: "
                                 "run scripts/make_own_hearing.py")
            return cls(origin, step, doc["heard_hz"].astype(float))


def _origin() -> np.ndarray:
    """The grid's first point: the mouth's lower bounds of f1–f3 in log-limens."""
    return np.log([HL_BOUNDS[n][0] for n in HEARD_FORMANTS]) / AUDIBLE_LIMEN


def _shape(step: float) -> tuple[int, ...]:
    """Grid points per formant from the lower to (at least) the upper bound at ``step``."""
    high = np.log([HL_BOUNDS[n][1] for n in HEARD_FORMANTS]) / AUDIBLE_LIMEN
    return tuple(int(np.ceil((h - lo) / step)) + 1 for lo, h in zip(_origin(), high))


def _grid(origin: np.ndarray, step: float, shape: tuple[int, ...]) -> np.ndarray:
    axes = [lo + step * np.arange(n) for lo, n in zip(origin, shape)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)


@lru_cache(maxsize=1)
def own_hearing() -> OwnHearing:
    """The robot's map of its own voice: the stored one (``data/own_hearing.npz``), made once per
    process; measured afresh (seconds) if it is missing."""
    if OWN_HEARING_FILE.is_file():
        return OwnHearing.load()
    return OwnHearing.measure()
