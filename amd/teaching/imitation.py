"""Imitation by ear: the robot finds by its own ear how to say a vowel it heard, and takes that as
prior evidence of what the person wants (Chapter 12, *Speak to it*).

Hearing a vowel, the robot can practise alone (:meth:`amd.teaching.robot.Robot.imitate`). It does
two things, neither of which needs the teacher:

1. **Goal babbling toward the heard vowel** (Rolf, Steil & Gienger 2010; the auditory targets of
   DIVA, Guenther 2006). The goal is what it heard, normalised to its own voice
   (:mod:`amd.speech.normalise`): ``(ln f0, ln F1, ln F2, ln F3)``. Each attempt it says, it hears
   through its own ear (its voice is the book's, so nothing is normalised, :func:`own_features`),
   and it moves its next attempt by the *auditory error* — what it heard minus what it wanted — as
   DIVA's auditory feedback controller does (Guenther 2006, Eq. 7: the error mapped back through the
   inverse of the motor-to-auditory map). The robot's motor coordinates are its mouth's formant
   frequencies f1–f3 (Chapter 11), so that map is one to one on the log scale and its inverse the
   identity: ``ln f_{k+1} = ln f_k + (ln F* − ln F_k)``, each formant kept in the mouth's range and
   :data:`~amd.speech.mouth.MIN_FORMANT_GAP` above the one below. Distances are the listener's
   (Chapter 10): F1–F3 on the Bark scale in an untrained listener's difference limens
   (:func:`heard_limens`); the attempt heard nearest the goal is the robot's imitation. A goal
   outside the mouth's range stays out of reach: its imitation is the nearest the mouth can say
   (the correspondence problem).
2. **The imitation as prior evidence.** What the robot heard is evidence of what the person wants,
   not the person's word: a vowel of another voice, normalised, still lies where that voice says
   it, about the book voice's vowel with the spread of one vowel across talkers (the men's
   between-talker SDs of Hillenbrand et al. 1995, :func:`amd.speech.normalise.prior`). So a state
   no teacher has rewarded yet takes as its belief (:mod:`amd.algorithms.particles`) the imitation
   with that spread, in the belief's own units (:func:`shape_belief`): its particles a normal
   sample about the imitation, its guesses of the person's "sounds right" radius untouched (the
   robot's own ear says nothing of the person's). The person's rewards then only correct it, with
   the belief's usual likelihood. A state a teacher has rewarded keeps its belief: the person's
   answers outweigh the robot's own.

This is goal babbling, not Elija's way (Howard & Messum 2014), where a caregiver reformulates the
infant's sounds and the infant learns the correspondence between its voice and the caregiver's
from those reformulations: here the correspondence comes from the normaliser, and the teacher's
rewards correct what it gets wrong. What the normaliser gets wrong cannot be learnt from the voice's
other vowels: on the stored voices, what the best map leaves of a token belongs to that voice's own
way of saying that vowel, hardly to the voice as a whole (Chapter 12, *Where imitation alone goes
wrong*, measures the shares), so the residuals of the vowels the robot already knows from a voice
(Elija's correspondences) say little of the next one's; used as a correction of the goal, their
mean was no better in four measurements (three seeds at the chapter's size, one at a smaller one).

Each attempt is still judged as the person would (:func:`self_reward`: **Good** within
:data:`SELF_GOOD` limens of the goal; **No reward** closer than the attempt before, or within
:data:`SELF_BAND` of it; **Bad** worse), for the record only.

Its attempts are heard as :func:`amd.speech.steady.held_sounds` (the mouth's own samples) from
:data:`OWN_SEGMENT`, measured like every other heard vowel (:func:`amd.speech.normalise.voice_features`).
"""

from __future__ import annotations

from typing import Any, NamedTuple, Sequence

import numpy as np

from amd.core.validation import check_array
from amd.speech.normalise import prior, voice_features
from amd.speech.perception import jnd_distance, limens_bark, relative_limens
from amd.speech.steady import held_sounds

__all__ = ["SELF_GOOD", "SELF_BAND", "OWN_SEGMENT", "Imitation", "own_features", "heard_limens", "self_reward",
           "corrected", "shape_belief", "imitate_together"]

#: The robot's own "sounds right": within two limens of what it heard (the listener's Good is three;
#: the robot hears its own sound without the person's noise, and aims a little inside it).
SELF_GOOD = 2.0
#: A difference below one limen is "the same" (the listener's band, Chapter 10).
SELF_BAND = 1.0
#: The stretch of each held attempt the robot hears (s from its start: past the onset).
OWN_SEGMENT = (0.03, 0.15)


class Imitation(NamedTuple):
    """What :meth:`~amd.teaching.robot.Robot.imitate` did: the state practised, the target heard
    (``(ln f0, ln F1, ln F2, ln F3)``, normalised or not), per turn the limens of the attempt from
    the target and the reward the robot would give it, the attempt heard nearest (a point of
    ``[0, 1]^10``), and whether the state's belief took it as its prior."""

    state: int
    target: np.ndarray
    limens: np.ndarray
    rewards: np.ndarray
    best: np.ndarray
    shaped: bool


def own_features(points: Any, fs: int) -> np.ndarray:
    """How the robot hears its own held postures ``(n, 10)``: features ``(n, 4)``."""
    pts = np.atleast_2d(check_array("points", points, low=0.0, high=1.0))
    a, b = (int(round(t * fs)) for t in OWN_SEGMENT)
    sounds = held_sounds(pts, b, fs)[:, a:]
    return np.stack([voice_features(s, fs, steady=False) for s in sounds])


def heard_limens(features: Any, target: Any) -> np.ndarray:
    """Limens (F1–F3, Bark, untrained listener) of features ``(n, 4)`` from the target ``(4,)``;
    a sound without three formants lies infinitely far."""
    f = np.exp(np.atleast_2d(np.asarray(features, dtype=float))[:, 1:])
    t = np.exp(np.asarray(target, dtype=float)[1:])
    d = jnd_distance(f, t, limens_bark(t, relative_limens("untrained")))
    return np.where(np.isfinite(d), d, np.inf)


def self_reward(limens: float, before: float | None, good: float = SELF_GOOD, band: float = SELF_BAND) -> int:
    """The reward the person's rules give an attempt ``limens`` from its target, the attempt before
    ``before`` from it (``None``: no attempt before, judged by its Good alone): +1, 0 or −1."""
    if limens <= good:
        return 1
    if before is None:
        return 0
    return 0 if limens - before < band else -1


def corrected(learner: Any, points: Any, heard: Any, target: Any) -> np.ndarray:
    """The learner's next attempts ``(n, D)`` (cube) after ``points`` ``(n, D)`` were heard as
    ``heard`` ``(n, 4)`` and ``target`` ``(n, 4)`` was wanted: each log-formant moved by its auditory
    error (module docstring, step 1; a formant not heard or not wanted stays), kept in the learner's
    bounds and ``gap`` apart."""
    error = np.asarray(target, dtype=float)[:, 1:] - np.asarray(heard, dtype=float)[:, 1:]
    s = learner.to_heard(points) + np.where(np.isfinite(error), error, 0.0) / learner.config.unit
    low, high = learner.physical_bounds
    q = np.exp(s * learner.config.unit).clip(low, high)
    gap = learner.config.gap or 0.0
    for k in range(1, q.shape[1]):
        q[:, k] = np.maximum(q[:, k], q[:, k - 1] + gap)
    for k in range(q.shape[1] - 2, -1, -1):  # the top formant at its bound pushes those below down
        q[:, k] = np.minimum(q[:, k], q[:, k + 1] - gap)
    return ((q - low) / (high - low)).clip(0.0, 1.0)


def shape_belief(learner: Any, point: Any, rng: np.random.Generator) -> None:
    """Make ``learner``'s belief (a one-run :class:`~amd.algorithms.particles.ParticleBelief` on a log
    scale) the imitation ``point`` ``(D,)`` with the between-talker spread of a vowel (module
    docstring, step 2): particles drawn from the normal about it inside the bounds, equal weights;
    the tolerance guesses and the reference stay."""
    cfg = learner.config
    if not cfg.log or learner.runs != 1:
        raise ValueError("shape_belief needs a belief of one run on a log scale")
    centre = learner.to_heard(np.asarray(point, dtype=float))
    sd = prior().within[1:1 + learner.dim] / cfg.unit
    out = np.repeat(centre[None], cfg.particles, axis=0)
    todo = np.ones(cfg.particles, dtype=bool)
    for _ in range(200):
        draw = rng.normal(centre, sd, (int(todo.sum()), learner.dim))
        ok = learner.inside(draw)
        idx = np.flatnonzero(todo)[ok]
        out[idx] = draw[ok]
        todo[idx] = False
        if not todo.any():
            break
    learner.set_particles(out[None])


def imitate_together(robots: Sequence[Any], sounds: Sequence[Any], turns: int, voice: str | None = None,
                     label: str | None = None, normalise: bool = True, hear: bool = True) -> list[Imitation]:
    """Each robot hears its sound and practises ``turns`` attempts toward it alone, all in lockstep
    (one held-sound synthesis per turn for all of them), and a state no teacher has rewarded takes
    the imitation as its belief; :meth:`amd.teaching.robot.Robot.imitate` is this for one robot
    (module docstring). ``hear=False``: each robot has just heard its sound (its ``heard_state``)."""
    if len(robots) != len(sounds):
        raise ValueError(f"sounds must give one sound per robot ({len(robots)}), got {len(sounds)}")
    if not robots:
        return []
    fs = robots[0].ear.config.fs
    dims = list(robots[0].robot_dims)
    states, targets, learners = [], [], []
    for robot, sound in zip(robots, sounds):
        if hear:
            state = robot.hear(sound, label=label, voice=voice).state
        elif robot.heard_state is None:
            raise RuntimeError("the robot has heard nothing yet: hear=False needs the sound just heard")
        else:
            state = robot.heard_state
        states.append(state)
        targets.append(robot.features_of(sound) if voice is None or not normalise
                       else robot.normalised(sound, voice, False))
        learners.append(robot.learner(state))
    n = len(robots)
    before: list[float | None] = [None] * n
    had = [i for i, r in enumerate(robots) if r.last_attempt is not None]
    if had:
        heard_before = own_features(np.array([robots[i].last_attempt for i in had]), fs)
        for j, i in enumerate(had):
            before[i] = float(heard_limens(heard_before[j], targets[i])[0])
    limens = np.zeros((n, turns))
    rewards = np.zeros((n, turns), dtype=np.int64)
    best = [robot.answer_point(s) for robot, s in zip(robots, states)]
    best_limens = np.full(n, np.inf)
    u = np.array([b[dims] for b in best])
    for k in range(turns):
        points = [robot.embed(u[i]) for i, robot in enumerate(robots)]
        heard = own_features(np.array(points), fs)
        for i, robot in enumerate(robots):
            limens[i, k] = heard_limens(heard[i], targets[i])[0]
            rewards[i, k] = self_reward(limens[i, k], before[i])
            if limens[i, k] < best_limens[i]:
                best[i], best_limens[i] = points[i], limens[i, k]
            robot.last_attempt, robot.last_number, before[i] = points[i], robot.attempts, limens[i, k]
            robot.attempts += 1
            robot.imitations += 1
        u = np.stack([corrected(learners[i], u[i:i + 1], heard[i:i + 1], targets[i][None])[0] for i in range(n)])
    out = []
    for i, robot in enumerate(robots):
        shaped = bool(turns) and states[i] not in set(robot.log_state)
        if shaped:
            shape_belief(learners[i], best[i][dims], robot.rng)
        out.append(Imitation(states[i], targets[i], limens[i], rewards[i], best[i], shaped))
    return out
