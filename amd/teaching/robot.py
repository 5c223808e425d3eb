"""The robot a person raises: it hears, responds, is rewarded, and keeps what it learnt [JW03, Sec. 2, 5.2].

The paper's teacher speaks a vowel, the robot responds, the teacher rewards, and the robot's memory
maps what it heard to what it says — "entirely in the hands of the teacher" [JW03, Sec. 5.2]. A turn
of :class:`Robot` is exactly that:

1. :meth:`Robot.hear` — the teacher speaks (one of the teacher's example vowels, or any recording).
   The ear (:mod:`amd.speech.ear`, MFCC) turns the sound's steady middle into ``F`` cepstral frames;
   the context joins them with the resting somatic sense, each block normalised by its babbling
   variance (:mod:`amd.speech.context`); the memory (IHDR, :mod:`amd.memory`) stores the context and
   finds the *state* of a situation met before, or creates one. A new state's belief starts afresh
   (from the prior) unless its context lies within :data:`INHERIT_FACTOR` merge radii of a known
   one, whose belief it then copies (another token of a vowel it already knows).
2. :meth:`Robot.respond` — the state's learner (:class:`amd.algorithms.particles.ParticleBelief`)
   makes a practice attempt, a point of the mouth's formants f1–f3 (the rest of the posture is the
   neutral vowel of :mod:`amd.algorithms.subspace`), and the mouth says it.
3. :meth:`Robot.reward` — Good / No reward / Bad for that attempt, read as a person means it:
   **Good**, it sounds right; **No reward**, closer than *the attempt before* (or the same);
   **Bad**, worse than the attempt before. The attempt before is whatever the robot last said in
   practice, for any vowel: what the person heard last. The belief weighs these answers by the
   distances between the sounds *as heard* — the robot's map of its own voice
   (:mod:`amd.speech.own_hearing`): below /i/'s and /u/'s F1 a long stretch of settings sounds the
   same (a harmonic pulls the heard F1), where the settings alone would suggest a ball.

:meth:`Robot.answer` says what it has learnt for a heard sound without exploring and without
learning: the belief's mean of the state the memory retrieves. Each state has its own belief, so
what it learnt for /a/ survives teaching /i/; context learning is the teacher's to choose (reward /e/
when saying /o/); a teacher who changes their mind surprises the belief, which then searches again
(:mod:`amd.algorithms.particles`).

**Other voices** (Chapter 12, *Speak to it*). ``hear``, ``answer`` and :meth:`Robot.imitate` take a
``voice``: any name but ``None`` (the book's own voice). The robot measures the vowel's f0 and F1–F3,
removes that voice's offset from the book's voice — estimated from everything the voice has said so
far against what the book's voice said in the robot's states (:mod:`amd.speech.normalise`) — and
hears the result as the state of the nearest of those, or, for a vowel it never heard from the
book's voice, in its own voice through the memory (:mod:`amd.teaching.voice_ear`). With
``voice=None`` nothing changes, except that the robot remembers, per state, the mean features of
what the book's voice said there (the references). :meth:`Robot.imitate` practises
alone toward a heard vowel (:mod:`amd.teaching.imitation`). The file keeps the voices' features, never
their sound.

Everything a sitting changes — the memory, the states and their beliefs, the one random generator,
the log of turns and what the teacher called each state — is in the robot file
(:mod:`amd.teaching.robot_file`); :meth:`Robot.save` / :meth:`Robot.load` continue bit-exactly.
Chapter 11, *Raising the robot*.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections import OrderedDict
from typing import Any, NamedTuple

import numpy as np

from amd.algorithms.particles import ParticleBelief, ParticleConfig
from amd.core.learner import rng_from_state, rng_state
from amd.speech.audible import AUDIBLE_LIMEN, NEUTRAL_VOWEL
from amd.core.rewards import parse_reward
from amd.core.streams import stream
from amd.core.validation import check_choice, check_int, check_real
from amd.memory import IHDR, BruteForceMemory
from amd.memory.snapshot import memory_from_state, memory_state
from amd.speech.context import SOMATIC_DIM, Context, load_context_stats
from amd.speech.ear import LISTENING_EAR, Ear
from amd.speech.mouth import HL_BOUNDS, MIN_FORMANT_GAP, Mouth
from amd.speech.own_hearing import own_hearing
from amd.teaching.brain import BRAIN_IHDR_PARAMS, NOVELTY_RADIUS
from amd.teaching.imitation import Imitation, imitate_together
from amd.teaching.voice_ear import VoiceEar, cached, keyed
from amd.teaching.listener import THURSTONE_SD
from amd.teaching.robot_file import RobotFileError, read_robot_file, write_robot_file

__all__ = ["Robot", "Heard", "Attempt", "ROBOT_DIMS", "ROBOT_LEARNER", "ROBOT_MEMORIES", "INHERIT_FACTOR",
           "INHERIT_OPEN", "MAX_TURNS", "DEFAULT_DURATION", "MAX_IMITATION", "robot_learner_config", "hearing_for",
           "embed"]

#: The coordinates of the HL vector the robot's learners move: the formant frequencies f1–f3
#: (``amd.speech.mouth.HL_NAMES``); f0 and the rest stay at the neutral vowel.
ROBOT_DIMS = (1, 2, 3)
#: The memories a robot can have: IHDR with nodes frozen at their split (stable states) or the exact
#: nearest-prototype memory (Chapter 5).
ROBOT_MEMORIES = ("ihdr", "brute")
#: A new state copies the belief of the nearest known state if its context lies within this many
#: merge radii of it (another token of a known vowel), and starts afresh otherwise.
INHERIT_FACTOR = 2.0
#: The fraction of an inherited belief drawn afresh from the prior: the new situation may be another
#: vowel (a token of /i/ can lie as near /e/'s context as some tokens of /e/ do, Chapter 10's Fig. 8).
INHERIT_OPEN = 0.5
#: The most turns a robot file holds (a month of teaching at one reward per second, an hour a day).
MAX_TURNS = 100_000
#: Arrays of the beliefs that robot files may lack (written before the array existed), with the
#: value they then start from: answers since the particles last moved.
LATER_ARRAYS = {"unmoved": 0.0}
#: The most states, and particles per state, a robot file may hold.
MAX_STATES = 10_000
MAX_PARTICLES = 8192
#: Seconds of each attempt and answer the mouth says.
DEFAULT_DURATION = 0.5
#: The most turns of one imitation.
MAX_IMITATION = 1000


def robot_learner_config(particles: int = 256) -> ParticleConfig:
    """The belief a person teaches (Chapter 11): the mouth's formant ranges and least gap
    (:data:`amd.speech.mouth.HL_BOUNDS`, :data:`~amd.speech.mouth.MIN_FORMANT_GAP`), heard on a log
    scale in difference limens (:data:`amd.speech.audible.AUDIBLE_LIMEN`, an untrained listener's);
    one hearing's noise of a limen (Thurstone's 75 % point), a band of
    a limen, lapses of 20 %, a "sounds right" radius between 1.5 and 6 limens to be learnt, a
    practice spread of 0.6 (attempts drawn from the belief, pulled 40 % towards its mean) and a drift
    of 0.03 limens per answer (Chapter 11 compares 0.1: a belief that forgets faster keeps vowels
    later)."""
    return ParticleConfig(particles=particles,
                          bounds=tuple(HL_BOUNDS[f"f{k}"] for k in ROBOT_DIMS), log=True, unit=AUDIBLE_LIMEN,
                          gap=MIN_FORMANT_GAP, noise=THURSTONE_SD,
                          band=1.0, lapse=0.2, tolerance=(1.5, 6.0), practice_spread=0.6,
                          drift=0.03)


#: The default learner configuration of every state.
ROBOT_LEARNER = robot_learner_config()


def hearing_for(config: ParticleConfig):
    """The map of the robot's own voice (:func:`amd.speech.own_hearing.own_hearing`) for beliefs of
    ``config``, or ``None`` (distances as set) when ``config`` does not measure f1–f3 as that map
    does: on the log scale in :data:`~amd.speech.audible.AUDIBLE_LIMEN`, within the mouth's bounds."""
    bounds = tuple(HL_BOUNDS[f"f{k}"] for k in ROBOT_DIMS)
    same = config.log and config.unit == AUDIBLE_LIMEN and config.bounds == bounds
    return own_hearing() if same else None


def embed(u: Any) -> np.ndarray:
    """Learner points ``(..., 3)`` as postures of ``[0, 1]^10``: f1–f3 from ``u``, the rest neutral."""
    u = np.asarray(u, dtype=float)
    out = np.broadcast_to(np.array(NEUTRAL_VOWEL), u.shape[:-1] + (SOMATIC_DIM,)).copy()
    out[..., list(ROBOT_DIMS)] = u
    return out


class Heard(NamedTuple):
    """What :meth:`Robot.hear` did: the state of the sound, whether it is new, its context."""

    state: int
    created: bool
    context: np.ndarray


class Attempt(NamedTuple):
    """A practice attempt: its number (0 first; every attempt made, rewarded or withdrawn, has its
    own), the state it answers, the posture and its sound."""

    number: int
    state: int
    point: np.ndarray
    sound: np.ndarray | None


class Robot(VoiceEar):
    """The brain a person raises over many sittings (module docstring; Chapter 11).

    Parameters
    ----------
    seed : int
        Seed (≥ 0) of the robot's one random generator: same seed, same robot.
    memory : {"ihdr", "brute"}
        The associative memory (:data:`ROBOT_MEMORIES`).
    novelty_radius : float, optional
        The memory's merge radius (default the brain's for the ear context, Chapter 6).
    learner_config : ParticleConfig, optional
        Every state's belief (default :data:`ROBOT_LEARNER`).
    duration : float
        Seconds of each utterance, in (0, 5].

    Examples
    --------
    >>> from amd.teaching.vowel_teacher import VowelTeacher
    >>> teacher = VowelTeacher(rng=0)
    >>> robot = Robot(seed=0)
    >>> sound, _ = teacher.speak("a")
    >>> robot.hear(sound).state
    0
    >>> attempt = robot.respond()
    >>> robot.reward("No reward")
    >>> robot.turns
    1
    """

    def __init__(self, seed: int = 0, *, memory: str = "ihdr", novelty_radius: float | None = None,
                 learner_config: ParticleConfig | None = None, duration: float = DEFAULT_DURATION) -> None:
        self.seed = check_int("seed", seed, low=0)
        self.rng = stream(self.seed)
        self.memory_kind = check_choice("memory", memory, ROBOT_MEMORIES)
        self.novelty_radius = check_real("novelty_radius", NOVELTY_RADIUS["ear"] if novelty_radius is None
                                         else novelty_radius, low=0.0, low_open=True)
        config = ROBOT_LEARNER if learner_config is None else learner_config
        if not isinstance(config, ParticleConfig):
            raise TypeError(f"learner_config must be a ParticleConfig, got {type(config).__name__}")
        self.learner_config = config
        self.duration = check_real("duration", duration, low=0.0, high=5.0, low_open=True)
        self.ear = Ear(LISTENING_EAR)
        self.context = Context(load_context_stats(self.ear.config))
        self.mouth = Mouth(fs=self.ear.config.fs)
        dim = self.context.dim
        self.memory: IHDR | BruteForceMemory = (
            IHDR(dim, dim, delta_x=self.novelty_radius, **BRAIN_IHDR_PARAMS) if memory == "ihdr"
            else BruteForceMemory(dim, dim, delta_x=self.novelty_radius))
        self.rest = np.array(NEUTRAL_VOWEL)
        #: One belief per state, made when the state first responds (``None`` until then: a state
        #: only heard holds no particles); ``parents[s]`` is the state whose belief it copies then
        #: (−1: none); ``state_of`` maps each memory prototype to its state.
        self.learners: list[ParticleBelief | None] = []
        self.parents: list[int] = []
        self.state_of: dict[int, int] = {}
        #: What the teacher called each state (for the view only; the robot never reads it).
        self.labels: dict[int, str] = {}
        #: The log of turns: the state, the attempt and the reward of each.
        self.log_state: list[int] = []
        self.log_attempt: list[np.ndarray] = []
        self.log_reward: list[int] = []
        #: The state of the last sound heard, and the attempt awaiting its reward.
        self.heard_state: int | None = None
        self.pending: Attempt | None = None
        #: What the robot last said in practice (the person compares the next attempt with it), and
        #: that attempt's number; attempts made so far (rewarded or withdrawn).
        self.last_attempt: np.ndarray | None = None
        self.last_number: int | None = None
        self.attempts = 0
        self._contexts: OrderedDict[bytes, np.ndarray] = OrderedDict()
        self._init_voices()
        #: Attempts the robot rewarded itself (:meth:`imitate`).
        self.imitations = 0

    # -- what it knows ---------------------------------------------------------------------------
    @property
    def n_states(self) -> int:
        """States (situations) the robot has met."""
        return len(self.learners)

    @property
    def turns(self) -> int:
        """Rewards received so far."""
        return len(self.log_reward)

    def context_of(self, sound: Any) -> np.ndarray:
        """The context of a heard sound: its middle ``F`` frames and the resting posture (the
        contexts of the last :data:`HEARD_CACHE` sounds are remembered: a teacher repeats tokens)."""
        return cached(self._contexts, sound, self._context)

    def _context(self, samples: np.ndarray) -> np.ndarray:
        cfg, frames = self.ear.config, self.context.frames
        need = cfg.frame_length + (frames - 1) * cfg.hop_length
        if samples.ndim != 1 or len(samples) < need:
            raise ValueError(f"the sound is too short: the ear needs at least {need / cfg.fs:.2f} s "
                             f"({need} samples at {cfg.fs} Hz) of one channel, got {samples.shape}")
        feats = self.ear.features(samples)
        start = (len(feats) - frames) // 2
        return self.context.vector(feats[start:start + frames], self.rest)

    def state_of_context(self, x: np.ndarray) -> tuple[int | None, float]:
        """The state the memory retrieves for context ``x`` and its distance (``None`` if empty)."""
        if not len(self.memory):
            return None, float("inf")
        _, prototype, distance = self.memory.retrieve(x, return_id=True)
        return self.state_of[int(prototype)], float(distance)

    def answer_point(self, state: int) -> np.ndarray:
        """The posture a state answers with (its belief's mean), a point of ``[0, 1]^10``; a state
        that has not practised yet answers with the belief it would copy (or the resting vowel)."""
        state = check_int("state", state, low=0, high=self.n_states - 1)
        while self.learners[state] is None and self.parents[state] >= 0:
            state = self.parents[state]
        learner = self.learners[state]
        return self.rest.copy() if learner is None else embed(learner.answer[0])

    def learner(self, state: int) -> ParticleBelief:
        """The belief of ``state``, made now if the state has not practised yet: a copy of its
        parent's (with :data:`INHERIT_OPEN` of it drawn afresh) or the prior."""
        state = check_int("state", state, low=0, high=self.n_states - 1)
        if self.learners[state] is None:
            learner = ParticleBelief(len(ROBOT_DIMS), 1, self.learner_config, rng=self.rng,
                                     start=self.rest[list(ROBOT_DIMS)])
            learner.hearing = hearing_for(self.learner_config)
            parent = self.parents[state]
            while parent >= 0 and self.learners[parent] is None:
                parent = self.parents[parent]
            if parent >= 0:
                source = self.learners[parent]
                for name in ParticleBelief._run_arrays:
                    setattr(learner, name, np.array(getattr(source, name)))
                learner.renew(INHERIT_OPEN)
            self.learners[state] = learner
        return self.learners[state]

    # -- a turn ----------------------------------------------------------------------------------
    def hear(self, sound: Any, label: str | None = None, voice: str | None = None) -> Heard:
        """The teacher speaks: store what was heard and find (or create) its state.

        ``label`` is what the teacher calls the sound (kept for the view of what the robot knows);
        ``voice`` names the speaker (``None``: the book's voice; another voice is normalised, see the
        module docstring). Raises :class:`RuntimeError` while an attempt awaits its reward.
        """
        if self.pending is not None:
            raise RuntimeError("the robot's attempt awaits a reward: reward it before speaking again")
        sound = keyed(sound)  # keyed once: its context and its features are remembered
        x, known = self._voice_context(sound, voice, adapt=True)
        if known is not None:
            self.heard_state = known
            if label is not None:
                self.labels[known] = str(label)[:40]
            return Heard(known, False, x)
        nearest, distance = self.state_of_context(x)
        prototype = int(self.memory.update(x, x))
        created = prototype not in self.state_of
        if created:
            inherit = nearest is not None and distance <= INHERIT_FACTOR * self.novelty_radius
            self.state_of[prototype] = len(self.learners)
            self.learners.append(None)
            self.parents.append(int(nearest) if inherit else -1)
            self._new_reference()
        state = self.state_of[prototype]
        if voice is None:
            self._reference(state, sound)
        if label is not None:
            self.labels[state] = str(label)[:40]
        self.heard_state = state
        return Heard(state, created, x)

    def respond(self, speak: bool = True) -> Attempt:
        """The robot's practice attempt for the sound it heard last (its sound unless ``speak=False``)."""
        if self.heard_state is None:
            raise RuntimeError("the robot has heard nothing yet: let the teacher speak first (hear)")
        if self.pending is not None:
            return self.pending if (self.pending.sound is not None or not speak) else self._spoken(self.pending)
        return self._attempted(self._practising().propose()[0], speak)

    def _practising(self) -> ParticleBelief:
        """The belief that makes the next attempt (of the state heard last, no attempt pending), told
        the attempt before (:meth:`respond`)."""
        learner = self.learner(self.heard_state)
        if self.last_attempt is not None:
            learner.set_reference(self.last_attempt[list(ROBOT_DIMS)])
        return learner

    def _attempted(self, u: np.ndarray, speak: bool) -> Attempt:
        """The attempt of the belief's point ``u`` (``(3,)``), now pending (:meth:`respond`)."""
        attempt = Attempt(self.attempts, self.heard_state, embed(u), None)
        self.attempts += 1
        self.pending = self._spoken(attempt) if speak else attempt
        return self.pending

    def _spoken(self, attempt: Attempt) -> Attempt:
        return attempt._replace(sound=self.mouth.speak_normalized(attempt.point, duration=self.duration))

    def reward(self, reward: Any) -> int:
        """Good / No reward / Bad (or +1 / 0 / −1) for the pending attempt; returns the reward."""
        if self.pending is None:
            raise RuntimeError("no attempt awaits a reward: let the robot respond first")
        r = int(parse_reward(reward))
        self.learners[self.pending.state].learn(np.array([r]))
        return self._rewarded(r)

    def _rewarded(self, r: int) -> int:
        """Log the reward ``r`` of the pending attempt, whose belief has learnt it (:meth:`reward`)."""
        attempt, self.pending = self.pending, None
        self.last_attempt = attempt.point.copy()
        self.last_number = attempt.number
        self.log_state.append(attempt.state)
        self.log_attempt.append(attempt.point.copy())
        self.log_reward.append(r)
        if self.turns > MAX_TURNS:
            raise RuntimeError(f"the robot has had {MAX_TURNS} turns, the most its file holds")
        return r

    def withdraw(self) -> None:
        """Forget the pending attempt without a reward (the teacher said something else instead of
        judging it); nothing is learnt from it, and the attempt before stays what it was."""
        if self.pending is not None:
            self.learners[self.pending.state].withdraw()
            self.pending = None

    def answer(self, sound: Any, speak: bool = True, voice: str | None = None,
               adapt: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """What the robot has learnt to say for ``sound``: ``(posture, its sound)``, without exploring
        or learning (the memory is not changed). Before it has heard anything: the resting vowel.
        ``voice``: who said it (``None``: the book's voice); ``adapt``: the voice's normaliser takes
        in what it heard (it changes no answer already given)."""
        x, state = self._voice_context(sound, voice, adapt)
        if state is None:
            state, _ = self.state_of_context(x)
        point = self.rest.copy() if state is None else self.answer_point(state)
        return point, (self.mouth.speak_normalized(point, duration=self.duration) if speak else None)

    def imitate(self, sound: Any, turns: int, voice: str | None = None, label: str | None = None,
                normalise: bool = True) -> Imitation:
        """Hear ``sound`` and practise ``turns`` attempts toward it alone, rewarding itself
        (:func:`amd.teaching.imitation.imitate_together`; ``normalise=False``: toward the voice's
        formants as they are). The attempts are the robot's (the person hears them: the next attempt
        is compared with the last); no teacher's reward is logged."""
        turns = check_int("turns", turns, low=0, high=MAX_IMITATION)
        if self.pending is not None:
            raise RuntimeError("the robot's attempt awaits a reward: reward it before it practises alone")
        return imitate_together([self], [sound], turns, voice, label, normalise)[0]

    #: The learners' coordinates of the HL vector, and their embedding (for the imitation).
    robot_dims = ROBOT_DIMS

    @staticmethod
    def embed(u: Any) -> np.ndarray:
        """:func:`embed`."""
        return embed(u)

    # -- files -----------------------------------------------------------------------------------
    def state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """Everything needed to continue exactly, as ``(JSON meta, arrays)`` (no pickle)."""
        mem_meta, mem_arrays = memory_state(self.memory)
        arrays = {f"memory.{k}": v for k, v in mem_arrays.items()}
        learned = [s for s, lrn in enumerate(self.learners) if lrn is not None]
        learners = [self.learners[s].state() for s in learned]
        for name in ParticleBelief._run_arrays:
            arrays[f"learner.{name}"] = (np.stack([st[name] for st in learners]) if learners
                                         else np.zeros((0,)))
        arrays["learner.states"] = np.array(learned, dtype=np.int64)
        arrays["parents"] = np.array(self.parents, dtype=np.int64)
        pending = [st.get("_pending") is not None for st in learners]
        n = self.turns
        arrays.update({"log.state": np.array(self.log_state, dtype=np.int64).reshape(n),
                       "log.attempt": np.array(self.log_attempt, dtype=float).reshape(n, SOMATIC_DIM),
                       "log.reward": np.array(self.log_reward, dtype=np.int64).reshape(n)})
        if self.last_attempt is not None:
            arrays["last_attempt"] = self.last_attempt.copy()
        if self.pending is not None:
            arrays["pending.point"] = self.pending.point.copy()
        meta = {"robot": self.config(), "rng": rng_state(self.rng), "memory": mem_meta,
                "states": self.n_states, "state_of": sorted([int(k), int(v)] for k, v in self.state_of.items()),
                "labels": {str(k): v for k, v in self.labels.items()}, "turns": n,
                "heard_state": self.heard_state, "attempts": self.attempts, "last_number": self.last_number,
                "imitations": self.imitations,
                "pending_state": None if self.pending is None else self.pending.state,
                "learner_pending": pending}
        self._voices_state(meta, arrays)
        return meta, arrays

    @classmethod
    def from_state(cls, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> "Robot":
        """Rebuild a robot from :meth:`state`; :class:`ValueError` names the first field that is wrong."""
        cfg = meta.get("robot")
        if not isinstance(cfg, dict):
            raise ValueError("the robot's 'robot' field must be a JSON object")
        lc = cfg.get("learner_config")
        if not isinstance(lc, dict):
            raise ValueError("the robot's learner_config must be a JSON object")
        _check_learner_sizes(lc)
        robot = cls(seed=cfg.get("seed"), memory=cfg.get("memory"), novelty_radius=cfg.get("novelty_radius"),
                    learner_config=ParticleConfig.from_dict(lc), duration=cfg.get("duration"))
        robot.rng = rng_from_state(meta.get("rng"))
        mem_arrays = {k[len("memory."):]: v for k, v in arrays.items() if k.startswith("memory.")}
        robot.memory = memory_from_state(meta.get("memory"), mem_arrays)
        if robot.memory.input_dim != robot.context.dim:
            raise ValueError(f"the robot's memory holds {robot.memory.input_dim}-D contexts, its ear makes "
                             f"{robot.context.dim}-D ones")
        n_states = _whole(meta, "states", MAX_STATES)
        learned = arrays.get("learner.states", np.arange(n_states))  # older files: every state has one
        parents = arrays.get("parents", np.full(n_states, -1))
        if (learned.ndim != 1 or learned.dtype.kind not in "iu" or len(learned) > n_states
                or np.any(np.diff(learned) <= 0) or (len(learned) and (learned[0] < 0 or learned[-1] >= n_states))):
            raise ValueError("the robot's learner.states must list states in increasing order")
        if (parents.shape != (n_states,) or parents.dtype.kind not in "iu"
                or np.any((parents < -1) | (parents >= n_states)) or np.any(parents == np.arange(n_states))):
            raise ValueError("the robot's parents must name one state (or -1) per state, never itself")
        pending = meta.get("learner_pending")
        if not (isinstance(pending, list) and len(pending) == len(learned)):
            raise ValueError("the robot's learner_pending must list one flag per learnt state")
        config_json = json.dumps(dataclasses.asdict(robot.learner_config))
        robot.learners = [None] * n_states
        robot.parents = [int(p) for p in parents]
        for k, s in enumerate(learned.tolist()):
            st: dict[str, Any] = {"learner": ParticleBelief.name, "dim": len(ROBOT_DIMS), "runs": 1,
                                  "config": config_json, "rng": meta.get("rng")}
            for name in ParticleBelief._run_arrays:
                stacked = arrays.get(f"learner.{name}")
                if stacked is None and name in LATER_ARRAYS:  # a file from before the array existed
                    stacked = np.full((len(learned), 1), LATER_ARRAYS[name])
                if stacked is None or stacked.ndim < 1 or len(stacked) != len(learned):
                    raise ValueError(f"the robot's learner array {name!r} must hold {len(learned)} states")
                st[name] = stacked[k]
            if pending[k] is True:
                if "pending.point" not in arrays:
                    raise ValueError("a state awaits a reward but the robot file has no pending attempt")
                st["_pending"] = np.asarray(arrays["pending.point"], dtype=float)[list(ROBOT_DIMS)][None, :]
            learner = ParticleBelief.from_state(st)
            learner.rng = robot.rng  # one generator for the whole robot
            learner.hearing = hearing_for(robot.learner_config)
            robot.learners[s] = learner
        pairs = meta.get("state_of")
        if not isinstance(pairs, list) or len(pairs) != len(robot.memory):
            raise ValueError("the robot's state_of must map every prototype of its memory to a state")
        for pair in pairs:
            if not (isinstance(pair, list) and len(pair) == 2 and all(type(v) is int for v in pair)
                    and 0 <= pair[0] < len(robot.memory) and 0 <= pair[1] < n_states):
                raise ValueError(f"the robot's state_of holds a bad entry {pair!r}")
            robot.state_of[pair[0]] = pair[1]
        labels = meta.get("labels", {})
        if not isinstance(labels, dict) or not all(isinstance(v, str) and len(v) <= 40 for v in labels.values()):
            raise ValueError("the robot's labels must map states to short names")
        robot.labels = {int(k): v for k, v in labels.items() if k.isdigit() and int(k) < n_states}
        n = _whole(meta, "turns", MAX_TURNS)
        log_state = _log(arrays, "log.state", (n,), "i")
        log_reward = _log(arrays, "log.reward", (n,), "i")
        log_attempt = _log(arrays, "log.attempt", (n, SOMATIC_DIM), "f")
        if n and (log_state.min() < 0 or log_state.max() >= n_states or not np.isin(log_reward, (-1, 0, 1)).all()
                  or log_attempt.min() < 0 or log_attempt.max() > 1):
            raise ValueError("the robot's log holds states, rewards or attempts out of range")
        robot.log_state, robot.log_reward = log_state.tolist(), log_reward.tolist()
        robot.log_attempt = list(log_attempt)
        if "last_attempt" in arrays:
            robot.last_attempt = _log(arrays, "last_attempt", (SOMATIC_DIM,), "f").clip(0.0, 1.0)
        heard = meta.get("heard_state")
        if heard is not None and not (type(heard) is int and 0 <= heard < n_states):
            raise ValueError("the robot's heard_state is out of range")
        robot.heard_state = heard
        # files from before attempts were counted apart from rewards: every attempt was rewarded
        robot.attempts = _whole({"attempts": meta.get("attempts", n + (meta.get("pending_state") is not None))},
                                "attempts", 10 * MAX_TURNS)
        last = meta.get("last_number")
        if last is not None and not (type(last) is int and 0 <= last < robot.attempts):
            raise ValueError("the robot's last_number is out of range")
        robot.last_number = last
        ps = meta.get("pending_state")
        if ps is not None:
            if not (type(ps) is int and 0 <= ps < n_states and robot.learners[ps] is not None
                    and robot.learners[ps].pending is not None):
                raise ValueError("the robot's pending_state does not name a state awaiting a reward")
            point = _log(arrays, "pending.point", (SOMATIC_DIM,), "f")
            if robot.attempts < 1:
                raise ValueError("the robot's pending attempt has no number")
            robot.pending = Attempt(robot.attempts - 1, ps, point, None)
        robot._voices_from_state(meta, arrays, n_states)
        imitations = meta.get("imitations", 0)
        if type(imitations) is not int or not 0 <= imitations <= MAX_TURNS * MAX_IMITATION:
            raise ValueError("the robot's imitations must be a whole number")
        robot.imitations = imitations
        return robot

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the whole robot to ``path`` (:mod:`amd.teaching.robot_file`: atomic, no pickle)."""
        meta, arrays = self.state()
        write_robot_file(path, meta, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> "Robot":
        """Read a robot written by :meth:`save`; :class:`~amd.teaching.robot_file.RobotFileError`
        names what is wrong with a file that cannot be read."""
        meta, arrays = read_robot_file(path)
        try:
            return cls.from_state(meta, arrays)
        except RobotFileError:
            raise
        except (ValueError, TypeError, KeyError, IndexError, AttributeError) as exc:
            raise RobotFileError(f"the robot file is inconsistent: {exc}") from exc

    def config(self) -> dict[str, Any]:
        """The robot's construction parameters, as JSON values."""
        return {"seed": self.seed, "memory": self.memory_kind, "novelty_radius": self.novelty_radius,
                "duration": self.duration, "learner_config": dataclasses.asdict(self.learner_config)}


def _whole(meta: dict[str, Any], key: str, high: int) -> int:
    v = meta.get(key)
    if type(v) is not int or not 0 <= v <= high:
        raise ValueError(f"the robot's {key!r} must be a whole number in [0, {high}], got {v!r}")
    return v


def _log(arrays: dict[str, np.ndarray], key: str, shape: tuple[int, ...], kind: str) -> np.ndarray:
    a = arrays.get(key)
    if a is None or a.shape != shape or a.dtype.kind not in (("iu") if kind == "i" else "f"):
        raise ValueError(f"the robot's array {key!r} must have shape {shape}")
    if kind == "f" and not np.all(np.isfinite(a)):
        raise ValueError(f"the robot's array {key!r} must be finite")
    return a


def _check_learner_sizes(fields: dict[str, Any]) -> None:
    """Refuse a belief so large that building it would exhaust memory (before it is built)."""
    p = fields.get("particles")
    if type(p) is not int or not 16 <= p <= MAX_PARTICLES:
        raise ValueError(f"learner_config.particles must be a whole number in [16, {MAX_PARTICLES}], got {p!r}")
