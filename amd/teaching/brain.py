"""The brain: the developmental loop of ear, context, memory, learner and mouth [JW03, Sec. 2, 5, Fig. 1, 7].

One tick (1 s in the paper, Sec. 5.1) of :meth:`Brain.tick`: the teacher speaks a vowel token; the
ear turns the sound into cepstral frames (:mod:`amd.speech.ear`); the context joins the last
``F = 20`` frames and the somatic sense, each block normalised by its babbling variance
(:mod:`amd.speech.context`); the memory (:mod:`amd.memory`) retrieves the state of a situation met
before or creates a new state with a fresh learner; that state's learner proposes a point of
``[0, 1]^10`` (the HL parameters), the mouth speaks it and the teacher rewards it
(:func:`amd.core.loop.step`). Nothing task-specific is programmed [JW03, Sec. 5.2]: the brain never
sees a target. The choices the paper leaves open are parameters of :class:`Brain`; Chapter 6
measures them. :func:`tick_together` ticks many brains in lockstep, their listeners hearing all the
brains' attempts in one batch (Fig. 9, Chapters 6 and 10).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from amd.algorithms.registry import learner_names
from amd.core.learner import BatchedLearner
from amd.core.loop import Proposal, answer, propose
from amd.core.teacher import DistanceTeacher
from amd.core.streams import generator
from amd.core.validation import check_array, check_choice, check_int, check_real
from amd.memory import IHDR, BruteForceMemory
from amd.speech.context import SOMATIC_DIM, Context, load_context_stats
from amd.speech.ear import LISTENING_EAR, Ear
from amd.speech.mouth import Mouth
from amd.teaching.listener import Listener, hear_together
from amd.teaching.person import default_config, make_learner
from amd.teaching.vowel_teacher import REST_POSTURE, VowelTeacher

__all__ = ["CONTEXT_MODES", "MEMORIES", "BRAIN_MEMORY", "BRAIN_IHDR_PARAMS", "NOVELTY_RADIUS", "HEARD_CACHE",
           "Tick", "Turn", "Brain", "tick_together"]

#: How the brain forms its context: the full ear + somatic context, or the heard vowel's HL
#: parameters (the paper's Fig. 9 used "the direct internal sensory information").
CONTEXT_MODES = ("ear", "hl")
#: The associative memories the brain can use, and its default: IHDR with nodes frozen at their
#: split (stable routing: a state is found again wherever the tree has grown since), the exact
#: nearest-prototype memory, or IHDR with still-learning nodes (spurious states; Chapter 6).
MEMORIES = ("ihdr", "brute", "ihdr_plastic")
BRAIN_MEMORY = "ihdr"
#: IHDR's parameters in the brain besides ``delta_x``: nodes frozen at birth, so that prototype ids
#: (the states) are stable.
BRAIN_IHDR_PARAMS: dict[str, Any] = {"freeze_depth": 0}
#: How many heard sounds' cepstra the brain remembers (the teacher repeats its tokens).
HEARD_CACHE = 64
#: Default memory merge radius per context mode (normalised context units). For the ear context it
#: lies between the largest distance of a teacher's token to its vowel's mean and the smallest to
#: another vowel's mean (measured in Chapter 6).
NOVELTY_RADIUS = {"ear": 0.3, "hl": 0.15}


@dataclass
class Tick:
    """What happened in one tick of the loop.

    Attributes
    ----------
    state : int
        Index of the retrieved (or created) state.
    created : bool
        Whether the state was created in this tick.
    context : numpy.ndarray
        The context vector.
    point, step_length : numpy.ndarray, float or None
        The state's learner before the attempt (reference point and step).
    attempt : numpy.ndarray
        The proposed HL parameters, a point of ``[0, 1]^10``.
    sound : numpy.ndarray or None
        The mouth's utterance of the attempt (``None`` unless spoken).
    reward : int
        The teacher's reward.
    """

    state: int
    created: bool
    context: np.ndarray
    point: np.ndarray
    step_length: float | None
    attempt: np.ndarray
    sound: np.ndarray | None
    reward: int


@dataclass
class Turn:
    """A tick under way (:meth:`Brain.begin`): heard, its state retrieved, the attempt proposed.

    Attributes
    ----------
    state, created, context :
        As in :class:`Tick`.
    judge : amd.core.teacher.DistanceTeacher
        Who judges the attempt (the vowel teacher's teacher for the heard vowel).
    duration : float
        Seconds the mouth says the attempt if it is spoken.
    proposal : amd.core.loop.Proposal
        The learner's point, step length and pending attempt.
    """

    state: int
    created: bool
    context: np.ndarray
    judge: DistanceTeacher
    duration: float
    proposal: Proposal


class Brain:
    """The developmental loop of Fig. 1 and 7 [JW03, Sec. 2, 5.1–5.4].

    Parameters
    ----------
    context : {"ear", "hl"}
        What the brain senses as context (module docstring); ``"hl"`` is the paper's Fig. 9.
    learner : str
        A learner of :data:`amd.algorithms.registry.LEARNERS` (default ``"dudc"``).
    learner_config : optional
        Its configuration; default its configuration for the brain
        (:func:`amd.teaching.person.default_config`; DUDC: ``d0 = 0.2``).
    memory : {"ihdr", "brute", "ihdr_plastic"}
        The associative memory (default :data:`BRAIN_MEMORY`): IHDR (the paper's, with
        :data:`BRAIN_IHDR_PARAMS`; see the module docstring), the exact nearest-prototype memory,
        or IHDR with its default, still-learning nodes (for comparison).
    novelty_radius : float, optional
        The memory's merge radius ``delta_x`` (≥ 0): a context farther than this from the nearest
        micro-cluster of its leaf is a new situation and creates a new state. Default
        :data:`NOVELTY_RADIUS` of the mode.
    beam : int
        Beam width ``k`` of the memory's retrieval (≥ 1; default 1, the greedy route that updates
        follow, so that :meth:`answer` finds the state the context was stored in).
    inherit : bool
        A new state's learner starts from the answer of the most similar known situation (default)
        instead of the rest posture.
    ear : Ear, optional
        Default ``Ear(LISTENING_EAR)`` (MFCC).
    context_builder : Context, optional
        Default: a :class:`~amd.speech.context.Context` with the stored babbling statistics of the ear.
    rest_posture : array_like, optional
        Somatic sense while listening and start of every new state (default the centre).
    mouth : amd.speech.mouth.Mouth, optional
        The robot's mouth.
    rng : numpy.random.Generator or int, optional
        Shared by the learners.
    """

    def __init__(self, context: str = "ear", learner: str = "dudc", learner_config: Any = None,
                 memory: str | None = None, novelty_radius: float | None = None, beam: int = 1,
                 inherit: bool = True, ear: Ear | None = None,
                 context_builder: Context | None = None, rest_posture: Any = None, mouth: Any = None,
                 rng: np.random.Generator | int | None = None) -> None:
        self.context_mode = check_choice("context", context, CONTEXT_MODES)
        self.learner_name = check_choice("learner", learner, learner_names())
        self.learner_config = default_config(learner, "brain") if learner_config is None else learner_config
        self.rng = generator(rng)
        self.ear = Ear(LISTENING_EAR) if ear is None else ear
        self.context = (Context(load_context_stats(self.ear.config)) if context_builder is None
                        else context_builder)
        if self.context.stats.ear_config.n_ceps != self.ear.dim:
            raise ValueError("context_builder's statistics were measured with another ear (n_ceps)")
        self.rest_posture = (REST_POSTURE.copy() if rest_posture is None else
                             check_array("rest_posture", rest_posture, shape=(SOMATIC_DIM,), low=0, high=1))
        self.mouth = Mouth(fs=self.ear.config.fs) if mouth is None else mouth
        radius = NOVELTY_RADIUS[self.context_mode] if novelty_radius is None else novelty_radius
        self.novelty_radius = check_real("novelty_radius", radius, low=0.0)
        dim = self.context.dim if self.context_mode == "ear" else SOMATIC_DIM
        kind = check_choice("memory", BRAIN_MEMORY if memory is None else memory, MEMORIES)
        self.memory_kind = kind
        factory: Callable[..., Any] = BruteForceMemory if kind == "brute" else IHDR
        self.beam = check_int("beam", beam, low=1)
        if not isinstance(inherit, bool):
            raise TypeError("inherit must be a bool")
        self.inherit = inherit
        params = BRAIN_IHDR_PARAMS if kind == "ihdr" else {}
        self.memory = factory(dim, dim, delta_x=self.novelty_radius, **params)
        #: One learner per state; ``state_of`` maps each memory prototype to its state.
        self.learners: list[BatchedLearner] = []
        self.state_of: dict[int, int] = {}
        self.ticks = 0
        self._heard: OrderedDict[tuple[tuple[int, ...], bytes], np.ndarray] = OrderedDict()

    @property
    def n_states(self) -> int:
        """Number of states (learners) created so far."""
        return len(self.learners)

    def sense(self, sound: Any = None, heard_hl: Any = None) -> np.ndarray:
        """The context of what was just heard (step 2–3 of the loop).

        ``context="ear"``: the ear hears ``sound`` and the context is built from its queue and the
        rest posture. ``context="hl"``: the context is ``heard_hl``, the heard vowel's normalised HL
        parameters (Fig. 9 of the paper).
        """
        if self.context_mode == "hl":
            if heard_hl is None:
                raise ValueError("heard_hl is required with context='hl'")
            return check_array("heard_hl", heard_hl, shape=(SOMATIC_DIM,), low=0.0, high=1.0)
        if sound is None:
            raise ValueError("sound is required with context='ear'")
        self.ear.queue.push(self.cepstra(sound))
        return self.context.from_queue(self.ear.queue, self.rest_posture)

    def cepstra(self, sound: Any) -> np.ndarray:
        """The ear's frames of ``sound`` (``Ear.features``), remembered for the teacher's repeated
        tokens (:data:`HEARD_CACHE` sounds, keyed by their samples)."""
        samples = np.ascontiguousarray(sound, dtype=float)
        key = (samples.shape, samples.tobytes())  # the samples themselves: no digest to compute, no collision
        if key in self._heard:
            self._heard.move_to_end(key)
            return self._heard[key]
        feats = self.ear.features(samples)
        feats.flags.writeable = False
        self._heard[key] = feats
        if len(self._heard) > HEARD_CACHE:
            self._heard.popitem(last=False)
        return feats

    def state_for(self, x: np.ndarray) -> tuple[int, bool]:
        """Retrieve the state of context ``x`` or create it (step 4): ``(state, created)``.

        The memory stores the context: it joins the nearest micro-cluster of its leaf if it lies
        within ``novelty_radius`` (the memory's ``delta_x``) — a situation met before, whose state
        it is — or becomes a new micro-cluster: a new situation, which gets a new state and a fresh
        learner. The fresh learner starts from the current answer of the most similar known
        situation (the state the memory retrieves for ``x``), or from the rest posture when
        ``inherit`` is off or the memory is empty.

        The memory is autoassociative (it stores ``x`` as its own output): it recalls situations,
        while each state's learner holds the answer. (Storing the learners' changing answers as
        IHDR's outputs would move its virtual labels while the learners learn, and later contexts
        would be routed away from where earlier ones are stored.)
        """
        nearest = None
        if self.inherit and len(self.memory):
            _, nearest, _ = self.memory.retrieve(x, k=self.beam, return_id=True)
        prototype = self.memory.update(x, x)
        created = prototype not in self.state_of
        if created:
            start = self.rest_posture if nearest is None else self.learners[self.state_of[nearest]].point[0]
            self.state_of[prototype] = len(self.learners)
            self.learners.append(make_learner(self.learner_name, SOMATIC_DIM, 1, self.rng,
                                              start[None, :], self.learner_config, use="brain"))
        return self.state_of[prototype], created

    def learner(self, state: int) -> BatchedLearner:
        """The learner of a state."""
        state = check_int("state", state, low=0, high=self.n_states - 1)
        return self.learners[state]

    def answer(self, x: np.ndarray) -> np.ndarray:
        """What the brain answers in context ``x`` now (the retrieved state's point), without learning."""
        if not len(self.memory):
            return self.rest_posture.copy()
        _, near, _ = self.memory.retrieve(x, k=self.beam, return_id=True)
        return self.learners[self.state_of[near]].point[0]

    def tick(self, teacher: VowelTeacher, vowel: str, speak: bool = False) -> Tick:
        """One tick of the loop (steps 1–7) with the teacher speaking ``vowel``: :meth:`begin`, then
        :meth:`finish`."""
        return self.finish(self.begin(teacher, vowel), speak)

    def begin(self, teacher: VowelTeacher, vowel: str) -> Turn:
        """Steps 1–5 of a tick: the teacher speaks ``vowel``, the brain hears it, retrieves the state
        and its learner proposes the attempt, which :meth:`finish` has judged."""
        sound, heard_hl = teacher.speak(vowel)
        x = self.sense(sound, heard_hl)
        state, created = self.state_for(x)
        return Turn(state, created, x, teacher.teacher_for(vowel), teacher.duration,
                    propose(self.learners[state]))

    def finish(self, turn: Turn, speak: bool = False) -> Tick:
        """Steps 6–7 of the tick :meth:`begin` started: the teacher judges the attempt, the state's
        learner learns; ``speak``: the mouth says the attempt (:attr:`Tick.sound`)."""
        s = answer(self.learners[turn.state], turn.judge, turn.proposal)
        utterance = self.mouth.speak_normalized(s.attempt[0], duration=turn.duration) if speak else None
        self.ticks += 1
        return Tick(turn.state, turn.created, turn.context, s.point[0],
                    None if s.step_length is None else float(s.step_length[0]), s.attempt[0], utterance,
                    int(s.reward[0]))


def tick_together(brains: Sequence[Brain], teachers: Sequence[VowelTeacher], vowels: Sequence[str],
                  speak: Sequence[bool] | None = None) -> list[Tick]:
    """One tick of many brains in lockstep, each with its own teacher and vowel [JW03, Sec. 2, Fig. 7].

    Every brain begins its tick (:meth:`Brain.begin`: hearing, memory, proposal, in its own order of
    draws from its own generator); the listeners among the judges then hear all the attempts and
    reference points they have not heard yet in one batch (:func:`amd.teaching.listener.hear_together`,
    the same numbers as one by one); then every brain finishes its tick (:meth:`Brain.finish`). The
    ticks are those of ``brain.tick(teacher, vowel)`` for each brain in turn, bit for bit, as long as
    no brain shares its teacher, its generator, its ear or its mouth with another (the brains and
    teachers are checked to be distinct and their generators to be each pair's own) (Chapter 10's
    Fig. 9 by ear, Chapter 6's Fig. 9).
    """
    if not len(brains) == len(teachers) == len(vowels):
        raise ValueError("brains, teachers and vowels must have the same length")
    owner: dict[int, int] = {}
    for k, (b, t) in enumerate(zip(brains, teachers)):
        for shared in {id(b), id(t), id(b.rng), id(t.rng)}:
            if owner.setdefault(shared, k) != k:
                raise ValueError(f"brains {owner[shared]} and {k} share a brain, a teacher or a generator: "
                                 "in lockstep their draws would interleave")
    speak = [False] * len(brains) if speak is None else list(speak)
    if len(speak) != len(brains):
        raise ValueError(f"speak must have one entry per brain ({len(brains)}), got {len(speak)}")
    turns = [b.begin(t, v) for b, t, v in zip(brains, teachers, vowels)]
    heard = [(t.judge, np.concatenate([t.proposal.attempt, t.proposal.point])) for t in turns
             if isinstance(t.judge, Listener)]
    if heard:
        hear_together(*zip(*heard))
    return [b.finish(t, s) for b, t, s in zip(brains, turns, speak)]
