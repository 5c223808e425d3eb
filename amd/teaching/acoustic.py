"""The acoustic teacher: rewards from what the robot's answer *sounds* like (beyond [JW03]).

The paper's synthetic teacher reads the robot's HL parameters [JW03, Sec. 5.5]. :class:`AcousticTeacher`
hears the utterance of an attempt instead, through :data:`amd.speech.ear.LISTENING_EAR`, and applies
the reward rules of [JW03, Sec. 3.4] to its acoustic distance to the teacher's vowel ``s*``: the
distance of their mean cepstra over the last ``F`` frames, expressed in units of the normalised HL
space by the babbling variances of the somatic and the ear block (:mod:`amd.speech.context`),

.. math::

    \\delta(s) = \\lVert \\bar c(s) - \\bar c(s^*) \\rVert \\,
                 \\sqrt{\\frac{\\sum_j \\sigma^2_{\\mathrm{som},j}}{\\sum_k \\sigma^2_{\\mathrm{ear},k}}} .

With the learner's step length ``d``: **Good** if :math:`\\delta(\\text{attempt}) \\le \\beta d`, else
**Bad** if the attempt does not sound closer than the current point, else **No reward** — the rules
of :class:`amd.core.teacher.SyntheticTeacher` with the HL distance replaced by δ. Chapter 6,
*Vowel learning*.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

import numpy as np

from amd.core.teacher import DistanceTeacher
from amd.core.validation import check_array, check_int, check_real
from amd.speech.context import DEFAULT_FRAMES, ContextStats, load_context_stats
from amd.speech.ear import LISTENING_EAR, Ear
from amd.speech.mouth import Mouth

__all__ = ["AcousticTeacher"]


class AcousticTeacher(DistanceTeacher):
    """A teacher that listens to the robot [JW03, Sec. 3.4 rules on an acoustic distance].

    Parameters
    ----------
    target_sound : array_like
        The teacher's own utterance of the wanted vowel (1-D, at the ear's rate).
    ear : Ear, optional
        The teacher's ear (default ``Ear(LISTENING_EAR)``, the brain's).
    stats : ContextStats, optional
        Babbling statistics converting cepstral distance to HL units (default the stored ones).
    mouth : amd.speech.mouth.Mouth, optional
        The robot's mouth, which the teacher hears speak each attempt.
    duration : float
        Seconds the robot speaks each attempt (> 0, long enough for ``frames`` frames).
    frames : int
        Frames averaged for the mean cepstrum (the last ``frames`` of each utterance, ≥ 1).
    error_rate, beta, not_better_is_bad, error_model :
        As in :class:`amd.core.teacher.SyntheticTeacher`.
    rng : numpy.random.Generator or int, optional
        Source of the reward errors.
    cache : int
        How many utterances' distances are remembered (≥ 1): the current point's sound is not
        re-synthesised at every step.
    """

    def __init__(self, target_sound: Any, ear: Ear | None = None, stats: ContextStats | None = None,
                 mouth: Any = None, duration: float = 0.3, frames: int = DEFAULT_FRAMES,
                 error_rate: float = 0.0, beta: float = 1.0, not_better_is_bad: bool = True,
                 error_model: str = "uniform", rng: np.random.Generator | int | None = None,
                 cache: int = 64) -> None:
        self.ear = Ear(LISTENING_EAR) if ear is None else ear
        self.stats = load_context_stats(self.ear.config) if stats is None else stats
        if self.stats.ear_config.n_ceps != self.ear.dim:
            raise ValueError("stats were measured with another ear (n_ceps differs)")
        self.mouth = Mouth(fs=self.ear.config.fs) if mouth is None else mouth
        self.duration = check_real("duration", duration, low=0.0, low_open=True)
        self.frames = check_int("frames", frames, low=1)
        check_real("error_rate", error_rate, low=0.0, high=1.0)
        super().__init__(error_rate, beta, not_better_is_bad, error_model, None, rng)
        self.cache_size = check_int("cache", cache, low=1)
        self._cache: OrderedDict[bytes, float] = OrderedDict()
        self.template = self.mean_cepstrum(target_sound)
        self.scale = float(np.sqrt(self.stats.somatic_var.sum() / self.stats.ear_var.sum()))

    def mean_cepstrum(self, sound: Any) -> np.ndarray:
        """Mean cepstrum over the last ``frames`` frames of ``sound``."""
        feats = self.ear.features(sound)
        if feats.shape[0] < self.frames:
            raise ValueError(f"sound must give at least {self.frames} frames, got {feats.shape[0]}")
        return feats[-self.frames:].mean(axis=0)

    def sound_distance(self, sound: Any) -> float:
        """Acoustic distance δ of an utterance to the teacher's vowel, in HL units."""
        return float(np.linalg.norm(self.mean_cepstrum(sound) - self.template) * self.scale)

    no_radius_message = "the acoustic teacher needs a learner with a step length"

    def _check_points(self, points: Any) -> np.ndarray:
        return np.atleast_2d(check_array("points", points, low=0.0, high=1.0))

    def _distance(self, points: np.ndarray) -> np.ndarray:
        """δ of the robot's utterance of each point (rows of ``[0, 1]^10``), shape ``(runs,)``."""
        out = np.empty(points.shape[0])
        for i, p in enumerate(points):
            key = p.tobytes()
            if key in self._cache:
                self._cache.move_to_end(key)
                out[i] = self._cache[key]
                continue
            out[i] = self.sound_distance(self.mouth.speak_normalized(p, duration=self.duration))
            self._cache[key] = out[i]
            if len(self._cache) > self.cache_size:
                self._cache.popitem(last=False)
        return out
