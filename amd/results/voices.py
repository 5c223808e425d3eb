"""Speak to it (Chapter 12): the robot raised with the book's voice, asked and taught by other voices.

:func:`speak_to_it` is the chapter's experiment. For each vowel ``x`` of /a e i o u/ in turn, a
:class:`amd.teaching.classroom.Classroom` of ``runs`` robots is raised by the scripted person of
Chapter 11 (the book's listener at ``lapse`` lapses) with the book's voice through the four other
vowels, ``rewards`` rewards each. Then:

* **Taught by the book's voice.** The book's voice teaches ``x`` too: rewards until kept (at least 16
  of the next 20 attempts sound right, :func:`amd.teaching.classroom.kept_at`). These robots know all
  five vowels from the book's voice only.
* **Answers across voices.** Each stored voice (:mod:`amd.speech.voices`: Praat KlattGrid men, women
  and children, eSpeak NG m3/f1/f4, VocalTractLab JD3) says all its tokens in a seeded random order,
  and the robots answer each (:meth:`amd.teaching.robot.Robot.answer`, without exploring): with the
  normaliser adapting online from what the voice has said so far (``normalised``), with the plain
  ear of Chapter 11 (``raw``: the recording's own cepstra), and with formants but no offset
  (``unnormalised``). An answer counts when the book's listener recognises it as the vowel spoken
  (posterior ≥ 0.8). Separately (:func:`voices_adaptation`), the normaliser hears only ``n`` of the
  voice's vowels (every token of them) and the robots then answer all its tokens without adapting.
* **Taught by another voice, with and without imitation by ear.** Copies of the four-vowel robots
  hear the voice say those four vowels (adapting its normaliser), then the voice teaches ``x``, the
  same scripted person rewarding (the person wants the robot's own voice's vowel). *Taught*: every
  turn hear → respond → reward. *Imitating*: on first hearing ``x`` the robot practises
  ``imitation_turns`` attempts alone (:meth:`~amd.teaching.robot.Robot.imitate`), then the same
  lessons. Also measured: where imitation alone ends — the answer after it, in limens from the
  person's vowel, and whether recognised — toward the normalised vowel and toward the voice's
  formants as they are (``normalise=False``: the correspondence problem).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from amd.core.streams import stream
from amd.core.validation import check_int, check_real
from amd.results.base import SEED, Option, Result
from amd.speech import voices as stored
from amd.speech.normalise import voice_features
from amd.speech.vowels import VOWELS
from amd.teaching.classroom import KEPT_WINDOW, Classroom, kept_at
from amd.teaching.imitation import imitate_together
from amd.teaching.listener import RECOGNISED, Listener, template_points
from amd.teaching.robot import Robot

__all__ = ["VOICES_COLUMNS", "ADAPTATION_COLUMNS", "CONFUSION_COLUMNS", "EARS", "VOICE_REWARDS",
           "IMITATION_TURNS", "HEARD_VOWELS", "Spoken", "speak_to_it", "recognised_as", "voices", "voices_adaptation",
           "voices_confusion", "RESULTS"]

VOICES_COLUMNS = ("voice", "group", "vowel", "runs", "answer_recognised", "answer_recognised_raw",
                  "answer_recognised_unnormalised", "rewards_kept_book", "rewards_kept_taught",
                  "rewards_kept_imitating", "not_kept_taught", "not_kept_imitating", "imitation_limens",
                  "imitation_recognised", "imitation_raw_limens", "imitation_raw_recognised")
ADAPTATION_COLUMNS = ("voice", "group", "vowels_heard", "runs", "answer_recognised")
CONFUSION_COLUMNS = ("ear", "voice", "spoken", "answered", "count")
#: How the robot hears another voice in the answers.
EARS = ("normalised", "raw", "unnormalised")
#: Rewards per lesson (Chapter 12's, so that `python -m amd reproduce voices` gives its table).
VOICE_REWARDS = 100
#: Attempts the robot practises alone on first hearing a vowel.
IMITATION_TURNS = 40
#: How many of a voice's vowels the normaliser hears before the answers of :func:`voices_adaptation`.
HEARD_VOWELS = (1, 2, 3, 5)


@dataclass
class Spoken:
    """Everything :func:`speak_to_it` measured."""

    runs: int
    voices: tuple[str, ...]
    groups: dict[str, str]
    rows: list[dict[str, Any]] = field(default_factory=list)
    adaptation: list[dict[str, Any]] = field(default_factory=list)
    #: ``confusion[ear][voice]``: counts (spoken × answered, the last column none).
    confusion: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    #: Per voice, the features of its tokens (``(n, 4)``, logs of f0, F1–F3), their vowels, and the
    #: offsets the robots ended with.
    features: dict[str, np.ndarray] = field(default_factory=dict)
    vowels: dict[str, list[str]] = field(default_factory=dict)
    offsets: dict[str, np.ndarray] = field(default_factory=dict)
    #: Per voice, the size of its vowel space against the book voice's (the log-scales ``β`` of F1–F3,
    #: :func:`amd.speech.normalise.estimate_map`), and its tokens' features heard in the book's voice
    #: (``(n, 4)``), both averaged over the robots.
    sizes: dict[str, np.ndarray] = field(default_factory=dict)
    normalised: dict[str, np.ndarray] = field(default_factory=dict)
    #: The book voice's references (features per vowel, averaged over the robots).
    references: dict[str, np.ndarray] = field(default_factory=dict)
    #: Per (voice, vowel): whether each attempt of each run sounded right, taught and imitating.
    lessons: dict[tuple[str, str, str], np.ndarray] = field(default_factory=dict)
    #: The robots that know all five vowels from the book's voice (the last classroom's).
    robots: list[Robot] = field(default_factory=list)


def _tokens(voice: str) -> list[tuple[str, np.ndarray]]:
    return [(r["vowel"], stored.load(r)[0]) for r in stored.recordings(voice)]


class _Judge:
    """The book's listener, noise-free: which vowel an answer is recognised as (−1: none)."""

    def __init__(self) -> None:
        self.ear = Listener(template_points(list(VOWELS)), labels=list(VOWELS), noise=0.0)
        self._one: dict[str, Listener] = {}

    def recognised(self, points: Any) -> np.ndarray:
        post = self.ear.recogniser.posterior(self.ear.heard(np.atleast_2d(points)).formants)
        best = np.argmax(post, axis=1)
        return np.where(post[np.arange(len(best)), best] >= RECOGNISED, best, -1)

    def limens(self, points: Any, vowel: str) -> np.ndarray:
        if vowel not in self._one:
            self._one[vowel] = Listener(template_points([vowel]), labels=[vowel], noise=0.0)
        one = self._one[vowel]
        return one.distance_of(one.heard(np.atleast_2d(points)))


def recognised_as(point: Any) -> str | None:
    """The vowel the book's listener recognises an answer (a point of ``[0, 1]^10``) as, or ``None``."""
    best = int(_judge().recognised(point)[0])
    return VOWELS[best] if best >= 0 else None


_JUDGES: list[_Judge] = []


def _judge() -> _Judge:
    if not _JUDGES:
        _JUDGES.append(_Judge())
    return _JUDGES[0]


def _person(vowel: str, runs: int, lapse: float, seed: int) -> Listener:
    return Listener(template_points([vowel] * runs), labels=[vowel] * runs, lapse=lapse,
                    rng=stream(seed))


def _imitated(robots: list[Robot], tokens: list[np.ndarray], vowel: str, voice: str, turns: int,
              rng: np.random.Generator, normalise: bool = True) -> tuple[np.ndarray, list[int]]:
    """Every robot hears a token and practises alone; their answers after it, and the states."""
    sounds = [tokens[int(rng.integers(len(tokens)))] for _ in robots]
    done = imitate_together(robots, sounds, turns, voice=voice, label=vowel, normalise=normalise)
    return np.array([robot.answer_point(d.state) for robot, d in zip(robots, done)]), [d.state for d in done]


def _lesson(robots: list[Robot], person: Listener, tokens: list[np.ndarray], vowel: str, voice: str | None,
            rewards: int, rng: np.random.Generator, imitation_turns: int = 0,
            imitated: Sequence[int] | None = None) -> np.ndarray:
    """The voice teaches ``vowel`` (lockstep) until each robot has kept it or ``rewards`` rewards;
    whether each attempt sounded right (after a robot has kept the vowel: marked right, not taught).
    With ``imitation_turns``, a robot hearing a token in a state it has not practised alone and no
    teacher has rewarded first practises alone toward it (the voice's tokens of one vowel may be
    heard in more than one state; ``imitated``: the state each robot practised before the lesson)."""
    right = np.ones((len(robots), rewards), dtype=bool)
    active = list(range(len(robots)))
    practised: list[set[int]] = [set() if imitated is None else {imitated[i]} for i in range(len(robots))]
    for n in range(rewards):
        attempts, before, heard, fresh = [], [], {}, []
        for i in active:
            heard[i] = tokens[int(rng.integers(len(tokens)))]
            state = robots[i].hear(heard[i], label=vowel, voice=voice).state
            if imitation_turns and state not in practised[i] and state not in robots[i].log_state:
                practised[i].add(state)
                fresh.append(i)
        if fresh:
            imitate_together([robots[i] for i in fresh], [heard[i] for i in fresh], imitation_turns, voice=voice,
                             hear=False)
        for i in active:
            before.append(robots[i].rest if robots[i].last_attempt is None else robots[i].last_attempt)
            attempts.append(robots[i].respond(speak=False).point)
        a = np.array(attempts)
        for i, r in zip(active, person.judge(np.array(before), a, None).reward):
            robots[i].reward(int(r))
        right[active, n] = person.taught(a)
        done = np.array([n + 1 >= KEPT_WINDOW and kept_at(right[i:i + 1, :n + 1])[0] >= 0 for i in active])
        if done.any():
            person.keep(~done)
            active = [i for i, d in zip(active, done) if not d]
        if not active:
            break
    return right


def _reference(robot: Robot, vowel: str) -> np.ndarray:
    """The robot's reference features of the states labelled ``vowel`` (NaN if none)."""
    rows = [robot.reference_sum[s] / robot.reference_count[s] for s, label in robot.labels.items()
            if label == vowel and robot.reference_count[s]]
    return np.mean(rows, axis=0) if rows else np.full(4, np.nan)


def _kept(right: np.ndarray) -> np.ndarray:
    k = kept_at(right)
    return np.where(k >= 0, k, right.shape[1])


def _answers(robots: list[Robot], tokens: list[tuple[str, np.ndarray]], voice: str, ear: str, order: np.ndarray,
             judge: _Judge) -> tuple[np.ndarray, np.ndarray]:
    """Every robot's answers to the tokens in ``order``: (spoken index, recognised index) arrays."""
    spoken, points = [], []
    for robot in robots:
        for i in order:
            vowel, sound = tokens[i]
            if ear == "raw":
                point, _ = robot.answer(sound, speak=False)
            elif ear == "unnormalised":
                point, _ = robot.answer(sound, speak=False, voice=f"{voice}, not adapted", adapt=False)
            else:
                point, _ = robot.answer(sound, speak=False, voice=voice)
            spoken.append(VOWELS.index(vowel))
            points.append(point)
    return np.array(spoken), judge.recognised(np.array(points))


def speak_to_it(runs: int = 3, seed: int = 0, rewards: int = VOICE_REWARDS, lapse: float = 0.25,
                imitation_turns: int = IMITATION_TURNS, voices: Sequence[str] | None = None,
                adaptation_runs: int = 1, last: Sequence[str] = VOWELS) -> Spoken:
    """The chapter's experiment (module docstring): for each vowel of ``last`` (default every vowel),
    robots taught the other four; ``adaptation_runs`` robots per vowel answer in
    :func:`voices_adaptation`; ``voices`` the stored voices asked (default all)."""
    runs, seed = check_int("runs", runs, low=1), check_int("seed", seed, low=0)
    rewards = check_int("rewards", rewards, low=KEPT_WINDOW + 1)
    lapse = check_real("lapse", lapse, low=0.0, high=1.0, high_open=True)
    imitation_turns = check_int("imitation_turns", imitation_turns, low=1)
    known = {v.id: v.group for v in stored.list_voices()}
    names = tuple(known) if voices is None else tuple(voices)
    for name in names:
        if name not in known:
            raise ValueError(f"voices must be among {tuple(known)}, got {name!r}")
    out = Spoken(runs, names, {v: known[v] for v in names})
    tokens = {v: _tokens(v) for v in names}
    judge = _judge()
    confusion = {ear: {v: np.zeros((len(VOWELS), len(VOWELS) + 1), dtype=np.int64) for v in names} for ear in EARS}
    per_pair: dict[tuple[str, str], dict[str, Any]] = {}
    adapt_hits: dict[tuple[str, int], list[bool]] = {}
    refs: list[np.ndarray] = []
    for x in last:
        k = VOWELS.index(x)
        rng = stream(seed, k)
        room = Classroom(runs, seed * 100 + k, lapse=lapse)
        for v in VOWELS:
            if v != x:
                room.lesson(v, rewards=rewards)
        base = [robot.state() for robot in room.robots]
        book = room.lesson(x, rewards=rewards)
        full = out.robots = room.robots
        refs.append(np.array([[_reference(r, v) for v in VOWELS] for r in full]))
        for voice in names:
            toks = tokens[voice]
            order = rng.permutation(len(toks))
            for ear in EARS:
                spoken, answered = _answers(full, toks, voice, ear, order, judge)
                np.add.at(confusion[ear][voice], (spoken, answered), 1)
                for j, v in enumerate(VOWELS):
                    cell = per_pair.setdefault((voice, v), {})
                    cell.setdefault(ear, []).extend((answered[spoken == j] == j).tolist())
            out.offsets.setdefault(voice, []).extend(r.offset(voice) for r in full)
            maps = [r.voice_map(voice) for r in full]
            out.sizes.setdefault(voice, []).extend(m.size for m in maps)
            feats = np.array([full[0].features_of(sound) for _, sound in toks])
            out.normalised.setdefault(voice, []).extend(m.apply(feats) for m in maps)
            # the normaliser after n of the voice's vowels
            for n in HEARD_VOWELS:
                heard = [VOWELS[(k + i) % len(VOWELS)] for i in range(n)]
                for robot in full[:adaptation_runs]:
                    name = f"{voice}, {n} vowels"
                    for i in order:
                        if toks[i][0] in heard:
                            robot.normalised(toks[i][1], name, adapt=True)
                    spoken, answered = [], []
                    for vowel, sound in toks:
                        spoken.append(VOWELS.index(vowel))
                        answered.append(robot.answer(sound, speak=False, voice=name, adapt=False)[0])
                    robot.voices.pop(name)
                    adapt_hits.setdefault((voice, n), []).extend(
                        (judge.recognised(np.array(answered)) == np.array(spoken)).tolist())
            # taught by this voice, with and without imitation, by the same scripted person; first
            # the robots without x hear the voice's other vowels (the same in every condition: heard
            # once, each condition continues from the robots' states after it)
            x_tokens = [s for v, s in toks if v == x]
            kept: dict[str, np.ndarray] = {}
            alone: dict[str, tuple[np.ndarray, np.ndarray]] = {}
            primed = [Robot.from_state(*st) for st in base]
            for robot in primed:
                for i in order:
                    if toks[i][0] != x:
                        robot.answer(toks[i][1], speak=False, voice=voice)
            heard_others = [robot.state() for robot in primed]
            for condition in ("taught", "imitating", "raw"):
                robots = [Robot.from_state(*st) for st in heard_others]
                lesson_rng = stream(seed, k, 1)
                states = None
                if condition != "taught":
                    points, states = _imitated(robots, x_tokens, x, voice, imitation_turns, lesson_rng, condition != "raw")
                    alone["normalised" if condition == "imitating" else "raw"] = (
                        judge.limens(points, x), judge.recognised(points))
                if condition == "raw":
                    continue
                right = _lesson(robots, _person(x, runs, lapse, seed * 1000 + k), x_tokens, x, voice, rewards,
                                lesson_rng, imitation_turns if condition == "imitating" else 0, states)
                kept[condition] = _kept(right)
                out.lessons[(voice, x, condition)] = right
            cell = per_pair.setdefault((voice, x), {})
            cell.update(kept_book=_kept(book.right), kept=kept, alone=alone)
    out.confusion = confusion
    ref = np.nanmean(np.concatenate(refs), axis=0)
    out.references = {v: ref[j] for j, v in enumerate(VOWELS)}
    for voice in names:
        out.features[voice] = np.array([voice_features(s, stored.SAMPLE_RATE) for _, s in tokens[voice]])
        out.vowels[voice] = [v for v, _ in tokens[voice]]
        out.offsets[voice] = np.mean(out.offsets[voice], axis=0)
        out.sizes[voice] = np.mean(out.sizes[voice], axis=0)
        out.normalised[voice] = np.mean(out.normalised[voice], axis=0)
        for v in last:
            c = per_pair[(voice, v)]
            out.rows.append({
                "voice": voice, "group": known[voice], "vowel": v, "runs": runs,
                **{f"answer_recognised{'' if ear == 'normalised' else '_' + ear}": float(np.mean(c[ear]))
                   for ear in EARS},
                "rewards_kept_book": float(np.median(c["kept_book"])),
                "rewards_kept_taught": float(np.median(c["kept"]["taught"])),
                "rewards_kept_imitating": float(np.median(c["kept"]["imitating"])),
                "not_kept_taught": int(np.sum(c["kept"]["taught"] >= rewards)),
                "not_kept_imitating": int(np.sum(c["kept"]["imitating"] >= rewards)),
                "imitation_limens": float(np.median(c["alone"]["normalised"][0])),
                "imitation_recognised": float(np.mean(c["alone"]["normalised"][1] == VOWELS.index(v))),
                "imitation_raw_limens": float(np.median(c["alone"]["raw"][0])),
                "imitation_raw_recognised": float(np.mean(c["alone"]["raw"][1] == VOWELS.index(v))),
                "kept_taught": c["kept"]["taught"], "kept_imitating": c["kept"]["imitating"]})
        for n in HEARD_VOWELS:
            hits = adapt_hits[(voice, n)]
            out.adaptation.append({"voice": voice, "group": known[voice], "vowels_heard": n,
                                   "runs": adaptation_runs * len(VOWELS), "answer_recognised": float(np.mean(hits))})
    return out


def voices(runs: int = 3, seed: int = 0, rewards: int = VOICE_REWARDS, **options: Any) -> list[dict[str, Any]]:
    """Rows :data:`VOICES_COLUMNS` of :func:`speak_to_it` (``options``: its other keywords), one per
    (voice, vowel)."""
    return [{k: row[k] for k in VOICES_COLUMNS} for row in speak_to_it(runs, seed, rewards, **options).rows]


def voices_adaptation(runs: int = 3, seed: int = 0, rewards: int = VOICE_REWARDS, **options: Any) -> list[dict[str, Any]]:
    """Rows :data:`ADAPTATION_COLUMNS`: the answers after the normaliser heard 1, 2, 3 or 5 vowels."""
    return speak_to_it(runs, seed, rewards, **options).adaptation


def voices_confusion(runs: int = 3, seed: int = 0, rewards: int = VOICE_REWARDS, **options: Any) -> list[dict[str, Any]]:
    """Rows :data:`CONFUSION_COLUMNS`: every voice's tokens, spoken × answered, per ear."""
    spoken = speak_to_it(runs, seed, rewards, **options)
    names = (*VOWELS, "none")
    return [{"ear": ear, "voice": voice, "spoken": v, "answered": names[j], "count": int(counts[i, j])}
            for ear, per in spoken.confusion.items() for voice, counts in per.items()
            for i, v in enumerate(VOWELS) for j in range(len(names))]


_CHAPTER = "12_speak_to_it"
_OPTIONS = (Option("runs", default=3, help="robots per vowel"), SEED,
            Option("rewards", default=VOICE_REWARDS, low=KEPT_WINDOW + 1, help="rewards per lesson"))
RESULTS: tuple[Result, ...] = (
    Result("voices", _CHAPTER, voices, VOICES_COLUMNS,
           "The robot raised with the book's voice, asked and taught by 7 other voices, with and without "
           "imitation by ear (25 % lapses)", _OPTIONS),
    Result("voices-adaptation", _CHAPTER, voices_adaptation, ADAPTATION_COLUMNS,
           "Answers to a new voice after its normaliser heard 1, 2, 3 or 5 of its vowels", _OPTIONS),
    Result("voices-confusion", _CHAPTER, voices_confusion, CONFUSION_COLUMNS,
           "Every voice's vowels, spoken x answered, heard raw, unnormalised and normalised", _OPTIONS),
)
