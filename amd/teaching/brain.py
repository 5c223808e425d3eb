"""The brain: the developmental loop of ear, context, memory, learner and mouth [JW03, Sec. 2, 5, Fig. 1, 7].

One **tick** (1 s in the paper, Sec. 5.1) of :meth:`Brain.tick`:

1. the teacher speaks (a vowel token, :class:`VowelTeacher`);
2. the **ear** converts the sound into cepstral frames and queues them (:mod:`amd.speech.ear`);
3. the **context** joins the last ``F = 20`` frames (240 values) and the somatic sense (10 values),
   each block normalised by its babbling variance (:mod:`amd.speech.context`);
4. the **memory** (:mod:`amd.memory.ihdr`) stores the context: within ``novelty_radius`` of a stored
   micro-cluster it is a situation met before and retrieves that micro-cluster's **state**;
   otherwise it creates a new micro-cluster — a new state with a fresh learner;
5. that state's **learner** (DUDC, or any registered learner such as HCGS) proposes an action, a
   point of ``[0, 1]^10`` = the 10 HL parameters;
6. the **mouth** speaks it (:mod:`amd.speech.mouth`);
7. the teacher rewards Good / No reward / Bad and the learner learns [JW03, Sec. 3.4].

Nothing task-specific is programmed [JW03, Sec. 5, 5.2]: the brain never sees a target or a label.
Whether it should repeat the vowel it heard or answer /e/ to /o/ is only in the teacher's rewards;
the memory merely separates the situations (contexts) so that each gets its own learner.

Choices the paper leaves open (parameters of :class:`Brain`; the notebook measures them):

* **Somatic sense while listening.** The mouth is at rest (the neutral posture, the centre of
  ``[0, 1]^10``, a schwa-like vowel) while the teacher speaks, so in these listening tasks the
  somatic block is constant and the state is selected by what was heard. It varies in the babbling
  sample (:func:`amd.speech.context.babble`), where the robot hears itself.
* **The ear** of the brain is MFCC with a Hann window (:data:`amd.speech.ear.LISTENING_EAR`): with LPC
  cepstra of 20 ms Hamming frames two tokens of one vowel said at different f0 differ more than
  /o/ and /u/ do (the frames follow where the glottal pulses fall), so no radius separates the
  situations.
* **The memory** is autoassociative: it stores each context as its own output, and the state's
  learner holds the answer (with the learners' changing answers as IHDR's outputs, its virtual
  labels move while the learners learn, and later contexts of a known situation are routed to
  leaves that do not hold it). Its merge radius ``novelty_radius`` = 0.3 (normalised context
  units) lies between the spread of one vowel's tokens around their mean and the distance to the
  other vowels. The memory is the paper's IHDR (:data:`BRAIN_MEMORY`) with nodes frozen at their
  split (``freeze_depth=0``, :data:`BRAIN_IHDR_PARAMS`): its routing then never moves under stored
  contexts, every prototype stays in the leaf its own context reaches, and a state is found again
  wherever the tree has grown since (:class:`amd.memory.ihdr.IHDR`, *Stable routing*). With nodes that
  keep learning, contexts of a known situation reach leaves that do not hold it and create spurious
  states (``memory="ihdr_plastic"``: IHDR's default ``freeze_depth=2``; measured in the notebook).
  ``memory="brute"`` is the exact nearest-prototype memory.
* **New states** start their learner from the current answer of the most similar known situation
  (``inherit=True``; the first state starts at the rest posture): a generic generalisation, not a
  task rule. A token that falls just outside the radius then does not restart from scratch.
* **Fig. 9 context.** The paper's Fig. 9 used "the direct internal sensory information in the form
  of HL parameter" as the context; ``context="hl"`` does the same (the heard token's normalised HL
  parameters), ``context="ear"`` (default) uses the full cepstral context.
* **DUDC step size** ``d0 = 0.2`` (:data:`BRAIN_DUDC_D0`) instead of Table 1's 4: the target is
  about 1 away from rest in the 10-D cube; a small first step makes DUDC climb with No-reward moves
  and shrink only near the target (the notebook compares d0 = 4, 0.5, 0.2).
* **The attempt's sound** is synthesised only when someone listens (``speak=True``, or the acoustic
  teacher); the synthetic teacher judges the HL parameters [JW03, Sec. 5.5].

Experiments: :func:`fig9` (learning each vowel with the synthetic teacher, Fig. 9) and
:func:`context_learning` (Sec. 5.2). Notebook: ``notebooks/06_vowel_learning.ipynb``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

from amd import data
from amd.speech.context import SOMATIC_DIM, Context, load_context_stats
from amd.core.dudc import DUDCConfig
from amd.speech.ear import LISTENING_EAR, Ear
from amd.results.table1 import make_learner
from amd.core.learner import BatchedLearner
from amd.memory import IHDR, BruteForceMemory
from amd.speech.mouth import HL_BOUNDS, HL_NAMES, Mouth, to_normalized
from amd.core.teacher import SyntheticTeacher
from amd.core.validation import check_array, check_choice, check_int, check_real

__all__ = ["VOWELS", "CONTEXT_MODES", "BRAIN_DUDC_D0", "REST_POSTURE", "DEFAULT_MAPPING",
           "Tick", "Brain", "VowelTeacher", "vowel_point", "vowel_tokens", "JUDGES", "fig9",
           "fig9_points", "fig9_rows", "FIG9_COLUMNS", "context_trace", "context_rows",
           "context_learning", "CONTEXT_COLUMNS", "NOVELTY_RADIUS",
           "MEMORIES", "BRAIN_MEMORY", "BRAIN_IHDR_PARAMS", "vowel_contexts", "separation"]

#: The vowels of Fig. 9.
VOWELS = ("a", "e", "i", "o", "u")
#: How the brain forms its context: the full ear + somatic context, or the heard vowel's HL
#: parameters (the paper's Fig. 9).
CONTEXT_MODES = ("ear", "hl")
#: Who judges the answers: the synthetic teacher (HL distance) or the acoustic teacher.
JUDGES = ("hl", "acoustic")
#: DUDC's initial step size in the brain (see the module docstring).
BRAIN_DUDC_D0 = 0.2
#: The mouth's rest posture: the centre of the normalised HL space (a neutral vowel).
REST_POSTURE = np.full(SOMATIC_DIM, 0.5)
#: The context task of Sec. 5.2: imitate /a e i u/, answer /e/ to /o/.
DEFAULT_MAPPING = {"a": "a", "e": "e", "i": "i", "o": "e", "u": "u"}
#: The associative memories the brain can use, and its default (see the module docstring).
MEMORIES = ("ihdr", "brute", "ihdr_plastic")
BRAIN_MEMORY = "ihdr"
#: IHDR's parameters in the brain besides ``delta_x``: nodes frozen at birth, so that prototype ids
#: (the states) are stable (see the module docstring).
BRAIN_IHDR_PARAMS: dict[str, Any] = {"freeze_depth": 0}
#: Default memory merge radius per context mode (normalised context units). For the ear context it
#: lies between the largest distance of a teacher's token to its vowel's mean and the smallest to
#: another vowel's mean (:func:`separation`, measured in the notebook).
NOVELTY_RADIUS = {"ear": 0.3, "hl": 0.15}

FIG9_COLUMNS = ("vowel", "iteration", "distance", "runs")
CONTEXT_COLUMNS = ("task", "context", "iteration", "distance")


def vowel_point(vowel: str, voice: str = "male") -> np.ndarray:
    """A vowel's HL parameters as a point of ``[0, 1]^10`` (the synthetic teacher's target)."""
    targets = data.vowel_targets(voice=voice)
    if vowel not in targets:
        raise ValueError(f"vowel must be one of {tuple(targets)}, got {vowel!r}")
    return np.asarray(to_normalized(targets[vowel]), dtype=float)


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


class VowelTeacher:
    """A synthetic teacher that speaks vowels and rewards what the robot answers [JW03, Sec. 5.2, 5.5].

    The teacher speaks vowel tokens with the Klatt mouth: each token's f0 and F1–F4 are drawn from
    normal distributions around the reference means with ``token_sd ×`` the reference SDs (one
    speaker repeats a vowel with less spread than 45 speakers do), clipped into the HL bounds. It
    rewards the robot's answer to a heard vowel ``v`` like the synthetic teacher of Table 1
    (:class:`amd.core.teacher.SyntheticTeacher`): by the distance, in normalised HL space, between the
    answer and the HL parameters of ``mapping[v]``.

    Parameters
    ----------
    mapping : mapping of str to str
        Heard vowel → wanted answer (default: imitate each of /a e i o u/).
    voice : {"male", "female"}
        The voice of both the teacher's tokens and the targets (reference data of ``amd.data``).
    token_sd : float
        Spread of the tokens in units of the reference SDs, ≥ 0 (default 0.25).
    tokens : int
        Size of each vowel's repertoire (≥ 1); tokens are drawn once and then picked at random.
    duration : float
        Seconds per token (> 0; default 0.3).
    error_rate, beta :
        As in :class:`amd.core.teacher.SyntheticTeacher` (a learner without a step length gets Good
        within a twentieth of the distance from rest to the target, Table 1's convergence radius).
    judge : {"hl", "acoustic"}
        Reward by the HL distance (the paper's synthetic teacher) or by listening
        (:class:`amd.teaching.acoustic.AcousticTeacher`, whose template is the teacher's own utterance of the
        wanted vowel's reference parameters).
    rng : numpy.random.Generator or int, optional
        Draws the repertoire, the token choice and the reward errors.
    mouth : amd.speech.mouth.Mouth, optional
        The teacher's synthesiser.
    """

    def __init__(self, mapping: Mapping[str, str] | None = None, voice: str = "male",
                 token_sd: float = 0.25, tokens: int = 8, duration: float = 0.3,
                 error_rate: float = 0.0, beta: float = 1.0, judge: str = "hl",
                 rng: np.random.Generator | int | None = None, mouth: Any = None) -> None:
        self.mapping = dict({v: v for v in VOWELS} if mapping is None else mapping)
        targets = data.vowel_targets(voice=voice)
        for heard, wanted in self.mapping.items():
            for v in (heard, wanted):
                if v not in targets:
                    raise ValueError(f"mapping vowels must be among {tuple(targets)}, got {v!r}")
        self.voice = voice
        self.token_sd = check_real("token_sd", token_sd, low=0.0)
        self.n_tokens = check_int("tokens", tokens, low=1)
        self.duration = check_real("duration", duration, low=0.0, low_open=True)
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self.mouth = Mouth() if mouth is None else mouth
        self._targets = {v: vowel_point(v, voice) for v in set(self.mapping.values())}
        self.judge = check_choice("judge", judge, JUDGES)
        if self.judge == "hl":
            # learners without a step length (HCGS) get Good within the convergence radius of
            # Table 1: a twentieth of the distance from rest to the target
            self._teachers = {v: SyntheticTeacher(p, error_rate=error_rate, beta=beta, rng=self.rng,
                                                  fallback_radius=np.linalg.norm(p - REST_POSTURE) / 20)
                              for v, p in self._targets.items()}
        else:
            from amd.teaching.acoustic import AcousticTeacher

            self._teachers = {v: AcousticTeacher(self.mouth.speak_normalized(p, duration=self.duration),
                                                 mouth=self.mouth, duration=self.duration,
                                                 error_rate=error_rate, beta=beta, rng=self.rng)
                              for v, p in self._targets.items()}
        self.repertoire = {v: vowel_tokens(v, self.n_tokens, self.rng, voice, self.token_sd)
                           for v in self.mapping}
        self._sounds: dict[tuple[str, int], np.ndarray] = {}

    @property
    def vowels(self) -> tuple[str, ...]:
        """The vowels the teacher speaks."""
        return tuple(self.mapping)

    def target(self, heard: str) -> np.ndarray:
        """The wanted answer to ``heard`` as a point of ``[0, 1]^10``."""
        return self._targets[self._wanted(heard)].copy()

    def _wanted(self, heard: str) -> str:
        if heard not in self.mapping:
            raise ValueError(f"heard must be one of {self.vowels}, got {heard!r}")
        return self.mapping[heard]

    def speak(self, vowel: str, token: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """A token of ``vowel``: ``(sound, hl_point)``; a random one of the repertoire by default."""
        self._wanted(vowel)
        token = int(self.rng.integers(self.n_tokens)) if token is None else check_int(
            "token", token, low=0, high=self.n_tokens - 1)
        point = self.repertoire[vowel][token]
        key = (vowel, token)
        if key not in self._sounds:
            self._sounds[key] = self.mouth.speak_normalized(point, duration=self.duration)
        return self._sounds[key], point.copy()

    def reward(self, heard: str, point: np.ndarray, attempt: np.ndarray,
               step_length: np.ndarray | None) -> int:
        """Good / No reward / Bad for the answer ``attempt`` to ``heard`` (Sec. 3.4 rules)."""
        teacher = self._teachers[self._wanted(heard)]
        r = teacher(np.atleast_2d(point), np.atleast_2d(attempt), step_length)
        return int(r[0])

    def distance(self, heard: str, point: np.ndarray) -> float:
        """Distance in normalised HL space from ``point`` to the wanted answer."""
        return float(np.linalg.norm(np.asarray(point, dtype=float).ravel() - self.target(heard)))


def vowel_tokens(vowel: str, n: int, rng: np.random.Generator, voice: str = "male",
                 sd_scale: float = 1.0) -> np.ndarray:
    """``n`` tokens of ``vowel`` as points of ``[0, 1]^10``, shape ``(n, 10)`` [JW03, Sec. 5.3, Fig. 8].

    Each HL parameter with a reference SD (f0, f1–f4) is drawn ``N(mean, (sd_scale · SD)²)``
    (``amd.data.vowel_sds``) and clipped into its bounds; the others keep the vowel's values. The
    mouth keeps ``f1 < f2 < f3 < f4`` when it speaks the point (:func:`amd.speech.mouth.from_normalized`).
    """
    n = check_int("n", n, low=1)
    sd_scale = check_real("sd_scale", sd_scale, low=0.0)
    mean = data.vowel_targets(voice=voice)[vowel]
    sds = data.vowel_sds(voice=voice)[vowel] if sd_scale > 0 else {}
    names = [k for k in HL_NAMES if k in sds]
    draws = rng.standard_normal((n, len(names)))
    out = np.tile(to_normalized(mean), (n, 1))
    for j, name in enumerate(names):
        i = HL_NAMES.index(name)
        low, high = HL_BOUNDS[name]
        value = mean[name] + sd_scale * sds[name] * draws[:, j]
        out[:, i] = (np.clip(value, low, high) - low) / (high - low)
    return out


class Brain:
    """The developmental loop of Fig. 1 and 7 [JW03, Sec. 2, 5.1–5.4].

    Parameters
    ----------
    context : {"ear", "hl"}
        What the brain senses as context (module docstring); ``"hl"`` is the paper's Fig. 9.
    learner : str
        A registered learner (``"dudc"``; ``"hcgs"`` where available).
    learner_config : optional
        Its configuration; DUDC defaults to ``DUDCConfig(d0=BRAIN_DUDC_D0)``.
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
        self.learner_name = learner
        if learner_config is None and learner == "dudc":
            learner_config = DUDCConfig(d0=BRAIN_DUDC_D0)
        self.learner_config = learner_config
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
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
        self.ear.hear(sound)
        return self.context.from_queue(self.ear.queue, self.rest_posture)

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
                                              start[None, :], self.learner_config))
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
        """One tick of the loop (steps 1–7) with the teacher speaking ``vowel``."""
        sound, heard_hl = teacher.speak(vowel)
        x = self.sense(sound, heard_hl)
        state, created = self.state_for(x)
        lrn = self.learners[state]
        point, step = lrn.point, lrn.step_length
        attempt = lrn.propose()
        utterance = self.mouth.speak_normalized(attempt[0], duration=teacher.duration) if speak else None
        reward = teacher.reward(vowel, point, attempt, step)
        lrn.learn(np.array([reward]))
        self.ticks += 1
        return Tick(state, created, x, point[0], None if step is None else float(step[0]),
                    attempt[0], utterance, reward)


def _rng(seed: int, *key: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), *key])


def fig9(iterations: int = 600, runs: int | None = None, seed: int = 0, context: str = "ear",
         vowels: tuple[str, ...] = VOWELS, learner: str = "dudc", learner_config: Any = None,
         token_sd: float = 0.25, voice: str = "male", memory: str | None = None) -> list[dict[str, Any]]:
    """Fig. 9: learning each vowel with the synthetic teacher [JW03, Sec. 5.5, Fig. 9].

    For every vowel and run a fresh brain hears the teacher say the vowel each tick and answers;
    the teacher rewards by the distance of the answer to the vowel in normalised HL space.

    Parameters
    ----------
    iterations : int
        Ticks per run (paper: 600).
    runs : int, optional
        Independent brains per vowel (default 10).
    seed : int
        Seed; run ``r`` of vowel ``v`` uses the stream ``(seed, 9, v, r)``.
    context : {"ear", "hl"}
        The brain's context (``"hl"`` is what the paper used for Fig. 9).
    vowels, learner, learner_config, token_sd, voice, memory :
        The vowels, the learner of each state, the teacher's token spread and voice, the memory.

    Returns
    -------
    list of dict
        Rows ``vowel, iteration, distance, runs`` (:data:`FIG9_COLUMNS`) for iterations ``0 …
        iterations``: the mean over runs of the distance from the learner's point (the brain's
        current answer to the vowel) to the target; iteration 0 is the rest posture.
    """
    runs = 10 if runs is None else check_int("runs", runs, low=1)
    return fig9_rows(fig9_points(iterations, runs, seed, context, vowels, learner, learner_config,
                                 token_sd, voice, memory=memory))


def fig9_rows(points: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The rows of :func:`fig9` from the result of :func:`fig9_points`."""
    rows = []
    for vowel in points["vowels"]:
        dist = np.linalg.norm(points[vowel] - points[f"{vowel}/target"], axis=-1)
        rows.extend({"vowel": vowel, "iteration": n, "distance": float(d), "runs": dist.shape[0]}
                    for n, d in enumerate(dist.mean(axis=0)))
    return rows


def fig9_points(iterations: int = 600, runs: int = 10, seed: int = 0, context: str = "ear",
                vowels: tuple[str, ...] = VOWELS, learner: str = "dudc", learner_config: Any = None,
                token_sd: float = 0.25, voice: str = "male", judge: str = "hl",
                record: tuple[int, ...] = (), memory: str | None = None) -> dict[str, Any]:
    """The runs behind :func:`fig9`: the brain's answer to each vowel at every iteration.

    Returns ``{vowel: (runs, iterations + 1, 10)}`` points (iteration 0 = the rest posture),
    ``"vowels"``, ``"<vowel>/target"`` (the target point) and ``"<vowel>/states"`` (``(runs,)``
    states created).
    ``judge="acoustic"`` lets :class:`amd.teaching.acoustic.AcousticTeacher` reward instead of the
    synthetic teacher. ``record`` lists iterations at which run 0's attempt is spoken and kept, in
    ``"<vowel>/sounds"`` (``(len(record), samples)``), for listening to the robot learn.
    """
    iterations = check_int("iterations", iterations, low=1)
    runs = check_int("runs", runs, low=1)
    seed = check_int("seed", seed, low=0)
    out: dict[str, Any] = {"vowels": tuple(vowels)}
    for vi, vowel in enumerate(vowels):
        points = np.empty((runs, iterations + 1, SOMATIC_DIM))
        n_states = np.empty(runs, dtype=np.int64)
        sounds = []
        for r in range(runs):
            rng = _rng(seed, 9, vi, r)
            teacher = VowelTeacher({vowel: vowel}, voice=voice, token_sd=token_sd, judge=judge, rng=rng)
            brain = Brain(context=context, learner=learner, learner_config=learner_config,
                          memory=memory, rng=rng)
            points[r, 0] = brain.rest_posture
            for n in range(1, iterations + 1):
                speak = r == 0 and n in record
                tick = brain.tick(teacher, vowel, speak=speak)
                points[r, n] = brain.learner(tick.state).point[0]
                if speak:
                    sounds.append(tick.sound)
            n_states[r] = brain.n_states
        out[vowel] = points
        out[f"{vowel}/target"] = teacher.target(vowel)
        out[f"{vowel}/states"] = n_states
        if record:
            out[f"{vowel}/sounds"] = np.array(sounds)
    return out


def context_learning(iterations: int | None = None, seed: int = 0,
                     mapping: Mapping[str, str] | None = None, context: str = "ear",
                     learner: str = "dudc", learner_config: Any = None, token_sd: float = 0.25,
                     voice: str = "male", memory: str | None = None) -> list[dict[str, Any]]:
    """Context-based learning: one brain, several tasks taught interleaved [JW03, Sec. 5.2].

    The teacher says the vowels of ``mapping`` in a random order each round and rewards the answer
    by its distance to ``mapping[heard]`` (default :data:`DEFAULT_MAPPING`: imitate /a e i u/ and
    answer /e/ to /o/). The brain is the same as in :func:`fig9`: it has to find out from the
    rewards alone that the contexts need different answers.

    Parameters
    ----------
    iterations : int, optional
        Presentations of each context (default 600).
    seed : int
        Seed.
    mapping, context, learner, learner_config, token_sd, voice, memory :
        The task, and as in :func:`fig9`.

    Returns
    -------
    list of dict
        Rows ``task, context, iteration, distance`` (:data:`CONTEXT_COLUMNS`): ``task`` is
        ``"imitate"`` or ``"<heard>-><wanted>"``; ``iteration`` counts the presentations of that
        context (0 = before the first); ``distance`` is from the brain's answer to the context (the
        point of the state it retrieved) to the wanted vowel.
    """
    return context_rows(context_trace(iterations, seed, mapping, context, learner, learner_config,
                                      token_sd, voice, memory))


def context_rows(trace: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The rows of :func:`context_learning` from the result of :func:`context_trace`."""
    rows = []
    for heard, dist in trace["distance"].items():
        wanted = trace["mapping"][heard]
        task = "imitate" if heard == wanted else f"{heard}->{wanted}"
        rows.extend({"task": task, "context": heard, "iteration": n, "distance": float(d)}
                    for n, d in enumerate(dist))
    return rows


def context_trace(iterations: int | None = None, seed: int = 0,
                  mapping: Mapping[str, str] | None = None, context: str = "ear",
                  learner: str = "dudc", learner_config: Any = None, token_sd: float = 0.25,
                  voice: str = "male", memory: str | None = None) -> dict[str, Any]:
    """The run behind :func:`context_learning`: per-context distances, states and the brain.

    Returns a dict with ``distance`` (``{heard: (iterations + 1,)}``), ``states`` (``{heard: state ids
    retrieved at each presentation}``), ``mapping``, ``brain`` and ``teacher``.
    """
    iterations = 600 if iterations is None else check_int("iterations", iterations, low=1)
    seed = check_int("seed", seed, low=0)
    mapping = dict(DEFAULT_MAPPING if mapping is None else mapping)
    rng = _rng(seed, 52)
    teacher = VowelTeacher(mapping, voice=voice, token_sd=token_sd, rng=rng)
    brain = Brain(context=context, learner=learner, learner_config=learner_config, memory=memory,
                  rng=rng)
    heard_order = list(mapping)
    dist = {v: [teacher.distance(v, brain.rest_posture)] for v in heard_order}
    states: dict[str, list[int]] = {v: [] for v in heard_order}
    for _ in range(iterations):
        for i in rng.permutation(len(heard_order)):
            heard = heard_order[i]
            tick = brain.tick(teacher, heard)
            states[heard].append(tick.state)
            dist[heard].append(teacher.distance(heard, brain.learner(tick.state).point))
    return {"distance": {v: np.asarray(d) for v, d in dist.items()},
            "states": {v: np.asarray(s) for v, s in states.items()},
            "mapping": mapping, "brain": brain, "teacher": teacher}


def vowel_contexts(vowels: tuple[str, ...] = VOWELS, tokens: int = 30, sd_scale: float = 1.0,
                   seed: int = 0, ear_config: Any = None, duration: float = 0.3,
                   voice: str = "male") -> dict[str, np.ndarray]:
    """Contexts of vowel tokens as the brain senses them [JW03, Sec. 5.3, Fig. 8].

    ``tokens`` tokens per vowel are drawn with ``sd_scale ×`` the reference SDs
    (:func:`vowel_tokens`), spoken by the mouth, heard by an ear (default
    :data:`amd.speech.ear.LISTENING_EAR`) and turned into context vectors with the stored babbling
    statistics and the rest posture.

    Returns
    -------
    dict
        ``contexts`` ``(n, dim)``, ``labels`` ``(n,)`` (vowel names), ``points`` ``(n, 10)`` (the
        tokens' HL parameters, normalised).
    """
    tokens = check_int("tokens", tokens, low=1)
    ear = Ear(LISTENING_EAR if ear_config is None else ear_config)
    ctx = Context(load_context_stats(ear.config))
    mouth = Mouth(fs=ear.config.fs)
    rng = _rng(check_int("seed", seed, low=0), 8)
    points = np.concatenate([vowel_tokens(v, tokens, rng, voice, sd_scale) for v in vowels])
    frames = np.stack([ear.features(mouth.speak_normalized(p, duration=duration))[-ctx.frames:]
                       for p in points])
    contexts = ctx.vector(frames, np.tile(REST_POSTURE, (len(points), 1)))
    return {"contexts": contexts, "labels": np.repeat(np.array(vowels), tokens), "points": points}


def separation(contexts: np.ndarray, labels: np.ndarray) -> dict[str, float]:
    """How far apart the contexts of different vowels are (what the memory's radius must do).

    Token to token: the largest distance between two tokens of one vowel (``within_max``), the
    smallest between tokens of two vowels (``between_min``). Token to vowel mean — what a radius
    around a prototype (an amnesic mean of its tokens) sees: the largest distance from a token to
    its own vowel's mean (``own_mean_max``) and the smallest to another vowel's mean
    (``other_mean_min``). Also the leave-one-out nearest-neighbour accuracy (``nn_accuracy``).
    A radius between ``own_mean_max`` and ``other_mean_min`` keeps every token with its vowel.
    """
    x = check_array("contexts", contexts, shape=(None, None))
    labels = np.asarray(labels)
    if labels.shape != (len(x),):
        raise ValueError(f"labels must have shape ({len(x)},), got {labels.shape}")
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=-1)
    same = labels[:, None] == labels[None, :]
    off = ~np.eye(len(x), dtype=bool)
    names = list(dict.fromkeys(labels.tolist()))
    means = np.stack([x[labels == v].mean(axis=0) for v in names])
    to_mean = np.linalg.norm(x[:, None, :] - means[None, :, :], axis=-1)
    own = np.array([names.index(v) for v in labels.tolist()])
    is_own = np.arange(len(names))[None, :] == own[:, None]
    return {"within_max": float(d[same & off].max()), "between_min": float(d[~same].min()),
            "own_mean_max": float(to_mean[is_own].max()),
            "other_mean_min": float(to_mean[~is_own].min()),
            "nn_accuracy": float(np.mean(labels[np.argmin(np.where(off, d, np.inf), axis=1)] == labels))}
