"""The robot's ear for voices other than the book's (Chapter 12, *Speak to it*): the part of
:class:`amd.teaching.robot.Robot` that hears who is speaking.

Per state the robot remembers the mean features (``ln f0, ln F1, ln F2, ln F3``,
:func:`amd.speech.normalise.voice_features`) of what the book's voice said there: the *references*.
Per other voice it keeps that voice's features so far (:class:`amd.speech.normalise.VoiceNormaliser`)
and from them and the references the voice's map onto the book's (its offset and the size of its
vowel space, :func:`amd.speech.normalise.estimate_map`). A vowel of another voice, mapped, is heard
as the state whose reference it lies nearest — in the normaliser's metric (each formant's
log-frequency over its between-talker SD) and within :data:`SAME_VOWEL` of it — unless it lies
nearer still to a vowel of the language that none of the references is (:func:`other_vowels`: the
men's means of Hillenbrand et al. 1995's twelve American English vowels, each reference standing
for the one nearest it). A vowel farther from every reference, or nearer such another vowel, is
one the robot has not heard from the book's voice, and the robot hears it in its
own voice: its mouth says the normalised vowel (:func:`amd.speech.normalise.own_posture`) and its ear
makes the context of that, which goes through the memory like any context (a new state, or one met
before). Why not always the memory: IHDR's retrieval descends its tree by the nearest node centres
and is exact only near the contexts it has stored; the normalised vowels of other voices lie between
them (Chapter 12 measures it).

The robot file keeps the references and each voice's features, never a sound.
"""

from __future__ import annotations

import functools
import hashlib
from collections import OrderedDict
from typing import Any, NamedTuple

import numpy as np

from amd.speech.normalise import (MAX_VOICE_TOKENS, VoiceMap, VoiceNormaliser, estimate_map, own_posture, prior,
                                  voice_features)
from amd.speech.vowels import vowel_table
from amd.teaching.brain import HEARD_CACHE

__all__ = ["VoiceEar", "Sound", "keyed", "cached", "SAME_VOWEL", "OWN_VOICE_SECONDS", "MAX_VOICES", "language_vowels",
           "other_vowels"]

#: A normalised vowel within this squared distance (in between-talker SDs, F1–F3) of a reference is
#: that state's vowel: the 99 % point of the χ² distribution with three degrees of freedom.
SAME_VOWEL = 11.34
#: Seconds of the robot's own rendering of another voice's vowel (the book teacher's tokens' length).
OWN_VOICE_SECONDS = 0.3
#: The most voices a robot file holds.
MAX_VOICES = 64


#: Sounds whose features, and normalised vowels whose own-voice contexts, one process remembers
#: (they depend on the sound alone, not on the robot: robots raised side by side share them).
SHARED_CACHE = 4096
_FEATURES: OrderedDict[bytes, np.ndarray] = OrderedDict()
_OWN: OrderedDict[bytes, np.ndarray] = OrderedDict()


@functools.lru_cache(maxsize=1)
def language_vowels() -> np.ndarray:
    """``ln F1, ln F2, ln F3`` of the men's means of every vowel of Hillenbrand et al. (1995,
    ``data/vowels_hillenbrand_men.csv``: twelve American English vowels), ``(12, 3)``."""
    rows = list(vowel_table("hillenbrand_men").values())
    out = np.log(np.array([[r["f1"], r["f2"], r["f3"]] for r in rows], dtype=float))
    out.flags.writeable = False
    return out


def other_vowels(references: Any) -> np.ndarray:
    """The vowels of :func:`language_vowels` that none of ``references`` (``(k, 4)``, log f0, F1–F3)
    stands for, each reference standing for the vowel nearest it (the normaliser's metric)."""
    lang = language_vowels()
    refs = np.asarray(references, dtype=float).reshape(-1, 4)[:, 1:]
    scale = prior().within[1:]
    d2 = np.sum(((refs[:, None, :] - lang[None]) / scale) ** 2, axis=-1)
    taken = np.zeros(len(lang), dtype=bool)
    taken[np.argmin(d2, axis=1)] = True
    return lang[~taken]


class Sound(NamedTuple):
    """A sound's samples (contiguous float64) and the key its cached results are remembered by
    (:func:`keyed`): a sound heard once is keyed once, whatever is remembered of it."""

    samples: np.ndarray
    key: bytes


def keyed(samples: Any) -> Sound:
    """``samples`` (a sound, or a :class:`Sound`) with its key: a digest of its bytes and its shape."""
    if isinstance(samples, Sound):
        return samples
    x = np.ascontiguousarray(samples, dtype=float)
    return Sound(x, hashlib.sha256(x).digest()[:16] + bytes(str(x.shape), "ascii"))


def cached(cache: OrderedDict[bytes, np.ndarray], samples: Any, compute: Any, size: int = HEARD_CACHE,
           salt: bytes = b"") -> np.ndarray:
    """``compute(samples)`` of a sound (or a :class:`Sound`), remembered (read-only) for the last
    ``size`` sounds (:data:`~amd.teaching.brain.HEARD_CACHE`: a teacher repeats tokens)."""
    heard = keyed(samples)
    key = heard.key + salt
    if key in cache:
        cache.move_to_end(key)
        return cache[key]
    x = compute(heard.samples)
    x.flags.writeable = False
    cache[key] = x
    if len(cache) > size:
        cache.popitem(last=False)
    return x


class VoiceEar:
    """Hearing other voices; a base of :class:`~amd.teaching.robot.Robot` (module docstring).

    It uses the robot's ``ear``, ``mouth``, ``rest`` and ``context_of``.
    """

    ear: Any
    mouth: Any
    rest: np.ndarray

    def context_of(self, sound: Any) -> np.ndarray:  # pragma: no cover - the robot's
        raise NotImplementedError

    def _context(self, samples: np.ndarray) -> np.ndarray:  # pragma: no cover - the robot's
        raise NotImplementedError

    def _init_voices(self) -> None:
        self._set_references(np.zeros((0, 4)), np.zeros(0, dtype=np.int64))
        #: The other voices heard: name → their features so far.
        self.voices: dict[str, VoiceNormaliser] = {}

    def _set_references(self, total: np.ndarray, count: np.ndarray) -> None:
        #: Per state, the summed features of the book voice's sounds heard there, and their count
        #: (:attr:`reference_sum`, :attr:`reference_count`); the sounds heard but not measured yet
        #: — ``(state, key)`` in the order heard, and each sound's samples once.
        self._reference_sum, self._reference_count = total, count
        self._unmeasured: list[tuple[int, bytes]] = []
        self._unmeasured_sounds: dict[bytes, np.ndarray] = {}

    @property
    def reference_sum(self) -> np.ndarray:
        """Per state, the summed features of the book voice's sounds heard there ``(states, 4)``."""
        self._measure()
        return self._reference_sum

    @property
    def reference_count(self) -> np.ndarray:
        """Per state, how many of the book voice's sounds heard there have all four features."""
        self._measure()
        return self._reference_count

    def features_of(self, sound: Any) -> np.ndarray:
        """``(ln f0, ln F1, ln F2, ln F3)`` of a heard sound (remembered like the contexts)."""
        return cached(_FEATURES, sound, lambda x: voice_features(x, self.ear.config.fs), SHARED_CACHE,
                      str(self.ear.config.fs).encode())

    @property
    def reference_states(self) -> np.ndarray:
        """The states the book's voice was heard in."""
        return np.flatnonzero(self.reference_count > 0)

    @property
    def references(self) -> np.ndarray:
        """The mean features the book's voice had in each of :attr:`reference_states`, ``(k, 4)``."""
        s = self.reference_states
        return self.reference_sum[s] / self.reference_count[s, None]

    def offset(self, voice: str) -> np.ndarray:
        """Voice ``voice``'s offset from the book's voice (4 log units; zero for a voice not heard): the
        shift of :meth:`voice_map`."""
        return self.voice_map(voice).offset.copy()

    def voice_map(self, voice: str) -> VoiceMap:
        """Voice ``voice``'s map onto the book's voice (:func:`amd.speech.normalise.estimate_map`; for a
        voice not heard, none: no offset, no scale)."""
        known = self.voices.get(str(voice)[:40])
        return estimate_map(np.zeros((0, 4)), self.references) if known is None else known.map(self.references)

    def normalised(self, sound: Any, voice: str, adapt: bool = True) -> np.ndarray:
        """The features of ``sound`` said by ``voice`` heard in the book's voice (the voice's
        :meth:`voice_map`); ``adapt`` first adds them to what the voice has said (the voice is heard)."""
        name = str(voice)[:40]
        f = self.features_of(sound)
        if adapt:
            if name not in self.voices and len(self.voices) >= MAX_VOICES:
                raise ValueError(f"the robot knows {MAX_VOICES} voices, the most its file holds")
            self.voices.setdefault(name, VoiceNormaliser()).add(f)
        return self.voice_map(name).apply(f)

    def same_vowel(self, features: Any) -> tuple[int | None, float]:
        """The state whose reference normalised ``features`` lie nearest, if within :data:`SAME_VOWEL`
        and no nearer one of :func:`other_vowels` (else ``None``), and the squared distance."""
        refs, f = self.references, np.asarray(features, dtype=float)
        if not len(refs) or not np.all(np.isfinite(f[1:])):
            return None, float("inf")
        scale = prior().within[1:]
        d2 = np.sum(((f[None, 1:] - refs[:, 1:]) / scale) ** 2, axis=1)
        best = int(np.argmin(d2))
        others = other_vowels(refs)
        nearer = len(others) and np.min(np.sum(((f[None, 1:] - others) / scale) ** 2, axis=1)) < d2[best]
        known = d2[best] <= SAME_VOWEL and not nearer
        return (int(self.reference_states[best]) if known else None), float(d2[best])

    def _voice_context(self, sound: Any, voice: str | None, adapt: bool) -> tuple[np.ndarray, int | None]:
        """The context of a sound (``None`` voice: the book's) and the state it is heard as, if known
        without the memory (module docstring)."""
        if voice is None:
            return self.context_of(sound), None
        f = self.normalised(sound, voice, adapt)
        known, _ = self.same_vowel(f)
        own = own_posture(f, self.rest)
        salt = repr((self.ear.config, self.rest.tobytes())).encode()
        return cached(_OWN, own, lambda p: self._context(self.mouth.speak_normalized(p, duration=OWN_VOICE_SECONDS)),
                      SHARED_CACHE, salt), known

    def _new_reference(self) -> None:
        self._reference_sum = np.concatenate([self._reference_sum, np.zeros((1, 4))])
        self._reference_count = np.append(self._reference_count, 0)

    def _reference(self, state: int, sound: Any) -> None:
        """Add a sound of the book's voice heard in ``state`` to its reference — measured when a
        reference is next read (a robot that never hears another voice never measures them: Chapter
        11's robots), in the order heard, so that the sums are the same either way."""
        heard = keyed(sound)
        if heard.key not in self._unmeasured_sounds:
            if len(self._unmeasured_sounds) >= HEARD_CACHE:
                self._measure()
            self._unmeasured_sounds[heard.key] = np.array(heard.samples)  # the caller may reuse its array
        self._unmeasured.append((state, heard.key))

    def _measure(self) -> None:
        """Measure the sounds :meth:`_reference` has been given, in the order heard."""
        todo, sounds = self._unmeasured, self._unmeasured_sounds
        if not todo:
            return
        self._unmeasured, self._unmeasured_sounds = [], {}
        for state, key in todo:
            f = self.features_of(Sound(sounds[key], key))
            if np.all(np.isfinite(f)):
                self._reference_sum[state] += f
                self._reference_count[state] += 1

    # -- the robot file --------------------------------------------------------------------------
    def _voices_state(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        meta["voices"] = list(self.voices)
        arrays["reference.sum"], arrays["reference.count"] = self.reference_sum.copy(), self.reference_count.copy()
        for i, known in enumerate(self.voices.values()):
            arrays[f"voice.{i}"] = known.tokens.copy()

    def _voices_from_state(self, meta: dict[str, Any], arrays: dict[str, np.ndarray], n_states: int) -> None:
        """The references and voices of a robot file (absent in files saved before Chapter 12)."""
        if "reference.sum" in arrays or "reference.count" in arrays:
            total, count = arrays.get("reference.sum"), arrays.get("reference.count")
            if (total is None or count is None or total.shape != (n_states, 4) or count.shape != (n_states,)
                    or total.dtype.kind != "f" or count.dtype.kind not in "iu" or not np.all(np.isfinite(total))
                    or count.min(initial=0) < 0):
                raise ValueError(f"the robot's references must be {n_states} finite rows of 4 and their counts")
            self._set_references(total.astype(float), count.astype(np.int64))
        else:
            self._set_references(np.zeros((n_states, 4)), np.zeros(n_states, dtype=np.int64))
        names = meta.get("voices", [])
        if not (isinstance(names, list) and len(names) <= MAX_VOICES and len(set(map(str, names))) == len(names)
                and all(isinstance(v, str) and 0 < len(v) <= 40 for v in names)):
            raise ValueError(f"the robot's voices must be at most {MAX_VOICES} distinct short names")
        for i, name in enumerate(names):
            tokens = arrays.get(f"voice.{i}")
            if (tokens is None or tokens.dtype.kind != "f" or tokens.ndim != 2 or tokens.shape[1] != 4
                    or len(tokens) > MAX_VOICE_TOKENS):
                raise ValueError(f"the robot's array 'voice.{i}' must hold at most {MAX_VOICE_TOKENS} rows of 4")
            self.voices[name] = VoiceNormaliser(tokens)
