"""Robots raised side by side by scripted persons: the runs of Chapter 11 [JW03, Sec. 5.2].

A :class:`Classroom` holds ``runs`` robots (:class:`amd.teaching.robot.Robot`), each with its own
teacher who speaks vowel tokens (:class:`amd.teaching.vowel_teacher.VowelTeacher`) and one scripted
person who judges every robot's attempts as a listener does (:class:`amd.teaching.listener.Listener`):
the attempt's sound heard through the project's LPC, in limens of F1–F3 on the Bark scale, compared
with **the attempt before** — the last thing that robot said in practice, the only thing a person can
compare with — with Thurstonian noise, an indifference band of a limen, lapses, and Good when it
sounds within the tolerance of the wanted vowel. The robots never see the person's template, limens
or tolerance; the person never sees the robots' beliefs.

Every turn all robots hear a token of the vowel the teachers speak, respond, and are rewarded, in
lockstep, so that one listener hears the whole batch of attempts at once, and the robots' beliefs
step side by side (:func:`respond_together`, :func:`reward_together`: each robot's numbers exactly
those it would have alone). Whether an attempt *sounds
right* is the person's noise-free judgement (:meth:`~amd.teaching.listener.Listener.taught`:
recognised as the wanted vowel and within the tolerance). Chapter 11, *Raising the robot*.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Sequence

import numpy as np

from amd.algorithms.particles import learn_together, propose_together
from amd.core.streams import stream, streams
from amd.core.validation import check_choice, check_int, check_real
from amd.speech.perception import jnd_distance, limens_bark, relative_limens
from amd.speech.vowels import VOWELS
from amd.teaching.listener import DEFAULT_TOLERANCE, PROTOCOLS, Listener, template_points
from amd.teaching.robot import Robot
from amd.teaching.vowel_teacher import VowelTeacher

__all__ = ["Classroom", "Lesson", "kept_at", "respond_together", "reward_together", "KEPT_WINDOW", "KEPT_RIGHT",
           "AFTER_KEPT"]

#: A vowel is *kept* once at least :data:`KEPT_RIGHT` of the next :data:`KEPT_WINDOW` practice
#: attempts sound right (Chapter 11).
KEPT_WINDOW = 20
KEPT_RIGHT = 16
#: Once kept, the fraction of practice attempts that sound right is counted over this many rewards.
AFTER_KEPT = 100


class Lesson(NamedTuple):
    """What one lesson (a vowel taught for a number of rewards) did, per run.

    Attributes
    ----------
    right : numpy.ndarray, shape (runs, rewards)
        Whether each practice attempt sounded right (noise-free).
    rewards : numpy.ndarray, shape (runs, rewards)
        The rewards the person gave.
    answers : numpy.ndarray, shape (runs, checkpoints, 10), or None
        With ``every``: each robot's answer (to its teacher's token 0) before the lesson and after
        every ``every`` rewards, and at the end.
    checkpoints : tuple of int
        The rewards given at each of those answers.
    """

    right: np.ndarray
    rewards: np.ndarray
    answers: np.ndarray | None = None
    checkpoints: tuple[int, ...] = ()


def kept_at(right: np.ndarray, window: int = KEPT_WINDOW, need: int = KEPT_RIGHT) -> np.ndarray:
    """Rewards until kept, per run: the least ``n`` such that at least ``need`` of attempts
    ``n + 1 … n + window`` sounded right (``right`` is ``(runs, attempts)``); ``-1`` if never."""
    right = np.asarray(right, dtype=bool)
    runs, n = right.shape
    if n < window:
        return np.full(runs, -1)
    c = np.concatenate([np.zeros((runs, 1), dtype=int), np.cumsum(right, axis=1)], axis=1)
    sums = c[:, window:] - c[:, :-window]  # sums[:, k] = right[k : k + window].sum()
    ok = sums >= need
    return np.where(ok.any(axis=1), np.argmax(ok, axis=1), -1)


def _side_by_side(robots: Sequence[Robot]) -> bool:
    """Whether the robots' beliefs can step together: distinct robots of one learner config."""
    return len({id(r) for r in robots}) == len(robots) and len({r.learner_config for r in robots}) == 1


def respond_together(robots: Sequence[Robot]) -> np.ndarray:
    """Every robot's practice attempt (``respond(speak=False)``, no attempt pending), ``(runs, 10)``:
    exactly the attempts they make one by one, their beliefs stepped side by side
    (:func:`amd.algorithms.particles.propose_together`; robots of different learner configs one by one)."""
    for robot in robots:
        if robot.heard_state is None:
            raise RuntimeError("the robot has heard nothing yet: let the teacher speak first (hear)")
        if robot.pending is not None:
            raise RuntimeError("respond_together: a robot's attempt awaits its reward")
    if not _side_by_side(robots):
        return np.array([robot.respond(speak=False).point for robot in robots])
    u = propose_together([robot._practising() for robot in robots])
    return np.array([robot._attempted(ui[0], speak=False).point for robot, ui in zip(robots, u)])


def reward_together(robots: Sequence[Robot], rewards: Any) -> None:
    """:meth:`Robot.reward` of every robot's pending attempt (``rewards`` whole numbers in {−1, 0, 1},
    one per robot), their beliefs stepped side by side (:func:`amd.algorithms.particles.learn_together`)."""
    rewards = [int(r) for r in rewards]
    if len(rewards) != len(robots):
        raise ValueError(f"rewards must give one reward per robot ({len(robots)}), got {len(rewards)}")
    if not _side_by_side(robots) or any(robot.pending is None for robot in robots):
        for robot, r in zip(robots, rewards):
            robot.reward(r)
        return
    learn_together([robot.learners[robot.pending.state] for robot in robots], np.array(rewards, dtype=np.int64))
    for robot, r in zip(robots, rewards):
        robot._rewarded(r)


class Classroom:
    """``runs`` robots, each raised by its own teacher and scripted person (module docstring).

    Parameters
    ----------
    runs : int
        Robots (≥ 1).
    seed : int
        Seed (≥ 0): robot ``r`` has seed ``seed · 10⁴ + r``; the teachers draw from streams spawned
        from the stream ``(seed, 11, 1)``, the person from ``(seed, 11, 2)`` (:mod:`amd.core.streams`).
    lapse : float
        The person's lapse rate in [0, 1).
    tolerance : float
        Limens within which an attempt sounds right (> 0; the listener's default, 3).
    noise : float
        The person's hearing noise in units of the listener's (≥ 0; 1).
    protocol : {"fixed", "shaping"}
        How the person decides Good (:data:`amd.teaching.listener.PROTOCOLS`): within ``tolerance``,
        or within a bar that tightens as the robot improves (Chapter 10's Fig. 9 by ear).
    voice : {"male", "female"}
        The teachers' voice (the tokens they speak; the person's template is the robot's voice).
    robot_options : dict, optional
        Keywords of every :class:`~amd.teaching.robot.Robot`.
    """

    def __init__(self, runs: int = 10, seed: int = 0, *, lapse: float = 0.25,
                 tolerance: float = DEFAULT_TOLERANCE, noise: float = 1.0, protocol: str = "fixed",
                 voice: str = "male", robot_options: dict[str, Any] | None = None) -> None:
        self.runs = check_int("runs", runs, low=1)
        self.seed = check_int("seed", seed, low=0)
        self.lapse = check_real("lapse", lapse, low=0.0, high=1.0, high_open=True)
        self.tolerance = check_real("tolerance", tolerance, low=0.0, low_open=True)
        self.noise = check_real("noise", noise, low=0.0)
        self.protocol = check_choice("protocol", protocol, PROTOCOLS)
        self.robots = [Robot(seed=self.seed * 10_000 + r, **dict(robot_options or {})) for r in range(self.runs)]
        self.teachers = [VowelTeacher(voice=voice, rng=rng) for rng in streams(self.runs, self.seed, 11, 1)]
        self.person_rng = stream(self.seed, 11, 2)
        self._listeners: dict[str, Listener] = {}

    def _per_run(self, vowels: str | Sequence[str], name: str) -> tuple[str, ...]:
        out = (vowels,) * self.runs if isinstance(vowels, str) else tuple(vowels)
        if len(out) != self.runs:
            raise ValueError(f"{name} must be one vowel or one per robot ({self.runs}), got {len(out)}")
        return out

    def person(self, wanted: str | Sequence[str]) -> Listener:
        """The scripted person wanting ``wanted`` (one vowel, or one per robot): one listener judging
        every robot."""
        key = self._per_run(wanted, "wanted")
        if key not in self._listeners:
            self._listeners[key] = Listener(template_points(list(key)), labels=list(key), lapse=self.lapse,
                                            noise=self.noise, tolerance=self.tolerance, protocol=self.protocol,
                                            rng=self.person_rng)
        return self._listeners[key]

    def lesson(self, heard: str | Sequence[str], wanted: str | Sequence[str] | None = None, rewards: int = 300,
               every: int | None = None, lockstep: bool = True) -> Lesson:
        """The teachers say ``heard`` (one vowel, or one per robot) and reward the answer ``wanted``
        (default: imitate) ``rewards`` times; with ``every``, the robots' answers are kept along the
        way (:class:`Lesson`). ``lockstep=False``: each robot responds and is rewarded on its own
        (:meth:`Robot.respond`, :meth:`Robot.reward`) instead of :func:`respond_together` and
        :func:`reward_together` — the same numbers, slower (the tests and the benchmark compare them)."""
        heard = self._per_run(heard, "heard")
        wanted = heard if wanted is None else self._per_run(wanted, "wanted")
        rewards = check_int("rewards", rewards, low=1)
        person = self.person(wanted)
        right = np.zeros((self.runs, rewards), dtype=bool)
        given = np.zeros((self.runs, rewards), dtype=np.int64)
        marks = () if every is None else tuple(sorted(set(range(0, rewards, check_int("every", every, low=1)))
                                                     | {rewards}))
        answers = []
        for n in range(rewards):
            if n in marks:
                answers.append(self.answers(heard))
            for robot, teacher, v in zip(self.robots, self.teachers, heard):
                robot.hear(teacher.speak(v)[0], label=v)
            b = np.array([robot.rest if robot.last_attempt is None else robot.last_attempt for robot in self.robots])
            a = (respond_together(self.robots) if lockstep
                 else np.array([robot.respond(speak=False).point for robot in self.robots]))
            judged = person.judge(b, a, None)
            if lockstep:
                reward_together(self.robots, judged.reward)
            else:
                for robot, r in zip(self.robots, judged.reward):
                    robot.reward(int(r))
            right[:, n] = person.taught(a)
            given[:, n] = judged.reward
        if marks:
            answers.append(self.answers(heard))
            return Lesson(right, given, np.stack(answers, axis=1), marks)
        return Lesson(right, given)

    def answers(self, heard: str | Sequence[str], token: int = 0) -> np.ndarray:
        """Every robot's answer to its teacher's token ``token`` of ``heard`` (``(runs, 10)``),
        without exploring (the same token each time, so that two answers can be compared)."""
        return np.array([robot.answer(teacher.speak(v, token)[0], speak=False)[0]
                         for robot, teacher, v in zip(self.robots, self.teachers, self._per_run(heard, "heard"))])

    def heard_as(self, points: np.ndarray, wanted: str | Sequence[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """How the person hears answers ``points`` (noise-free): ``(limens from wanted, sounds
        right, recognised vowel index or −1)``."""
        person = self.person(wanted)
        heard = person.heard(points)
        posterior = person.recogniser.posterior(heard.formants)
        best = np.argmax(posterior, axis=1)
        recognised = np.where(posterior[np.arange(len(best)), best] >= 0.8, best, -1)
        return person.distance_of(heard), person.taught(points), recognised

    def moved(self, before: np.ndarray, after: np.ndarray) -> np.ndarray:
        """Limens between two answers of each robot, as heard (F1–F3, Bark, the person's limens)."""
        person = self.person(VOWELS[0])
        f_before, f_after = person.heard(before).formants, person.heard(after).formants
        return jnd_distance(f_after, f_before, limens_bark(f_before, relative_limens(person.listener)))

