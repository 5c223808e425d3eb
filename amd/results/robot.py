"""Raising the robot (Chapter 11): a person teaches one robot every vowel, then changes the task.

:func:`raise_robots` is the chapter's experiment [JW03, Sec. 5.2]. Each robot of a
:class:`amd.teaching.classroom.Classroom` is taught /a e i o u/ in turn, ``rewards`` rewards each, by
its scripted person (the book's listener, comparing every attempt with the attempt before); then
the person changes their mind and rewards /e/ when saying /o/. Per vowel it measures, beside the
first right-sounding attempt that Chapter 10 counts, what *taught* means here — **kept**: the rewards
until at least 16 of the next 20 practice attempts sound right, the fraction of practice attempts
that sound right over the 100 rewards after that, and the answer (asked, without exploring) after the
lesson: its distance in limens, whether it is recognised as the vowel, and how far teaching the
later vowels moved it. :func:`robot` returns those rows (``python -m amd reproduce robot``),
:func:`robot_confusion` the answers after all five lessons, asked × recognised.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from amd.core.validation import check_choice, check_int
from amd.results.base import RUNS, SEED, Mapper, Option, Result, serial_map
from amd.speech.vowels import VOWELS
from amd.teaching.classroom import AFTER_KEPT, KEPT_WINDOW, Classroom, kept_at
from amd.teaching.listener import PROTOCOLS

__all__ = ["ROBOT_COLUMNS", "CONFUSION_COLUMNS", "FIG9_ROBOT_COLUMNS", "fig9_robot", "LAPSES", "VARIANTS", "CHANGE", "ROBOT_REWARDS",
           "AFTER_KEPT", "Raised", "raise_robots", "robot", "robot_confusion", "RESULTS"]

ROBOT_COLUMNS = ("variant", "vowel", "lapse", "runs", "median_rewards_first", "median_rewards_kept",
                 "max_rewards_kept", "not_kept", "kept_fraction", "answer_recognised", "answer_right",
                 "answer_limens", "moved_limens")
CONFUSION_COLUMNS = ("variant", "lapse", "asked", "recognised", "count")
#: The lapse rates of the chapter.
LAPSES = (0.0, 0.1, 0.25)
#: Teachers who differ from the book's listener: a stricter or looser "sounds right" (2 or 4.5
#: limens instead of 3), noisier hearing (twice the limens).
VARIANTS: dict[str, dict[str, float]] = {"listener": {}, "strict": {"tolerance": 2.0},
                                         "loose": {"tolerance": 4.5}, "noisy": {"noise": 2.0}}
#: The teacher changes their mind: when saying /o/, they now reward /e/.
CHANGE = ("o", "e")
#: Rewards per lesson (the answer is measured after them).
ROBOT_REWARDS = 300


@dataclass
class Raised:
    """Everything :func:`raise_robots` measured for one teacher (variant and lapse rate)."""

    variant: str
    lapse: float
    runs: int
    rows: list[dict[str, Any]] = field(default_factory=list)
    confusion: np.ndarray | None = None
    lessons: dict[str, Any] = field(default_factory=dict)
    classroom: Classroom | None = None


def _lesson_row(room: Classroom, raised: Raised, label: str, right: np.ndarray, answer: np.ndarray,
                wanted: str) -> dict[str, Any]:
    rewards = right.shape[1]
    first = np.where(right.any(axis=1), np.argmax(right, axis=1) + 1, rewards)
    kept = kept_at(right)
    fraction = [right[r, k:k + AFTER_KEPT].mean() for r, k in enumerate(kept) if 0 <= k < rewards - KEPT_WINDOW]
    distance, ok, recognised = room.heard_as(answer, wanted)
    wanted_index = room.person(wanted).recogniser.index(wanted)
    kept_or_cap = np.where(kept >= 0, kept, rewards)
    return {"variant": raised.variant, "vowel": label, "lapse": raised.lapse, "runs": raised.runs,
            "median_rewards_first": float(np.median(first)), "median_rewards_kept": float(np.median(kept_or_cap)),
            "max_rewards_kept": int(kept_or_cap.max()), "not_kept": int(np.sum(kept < 0)),
            "kept_fraction": float(np.median(fraction)) if fraction else float("nan"),
            "answer_recognised": float(np.mean(recognised == wanted_index)), "answer_right": float(np.mean(ok)),
            "answer_limens": float(np.median(distance)), "moved_limens": float("nan"),
            "first": first, "kept": kept}


def raise_robots(runs: int = 10, seed: int = 0, lapse: float = 0.25, variant: str = "listener",
                 rewards: int = ROBOT_REWARDS, vowels: Sequence[str] = VOWELS,
                 change: tuple[str, str] | None = CHANGE) -> Raised:
    """Raise ``runs`` robots through ``vowels`` in turn, then the change of mind (module docstring).

    Returns
    -------
    Raised
        ``rows`` (keys :data:`ROBOT_COLUMNS`, plus each run's ``first`` and ``kept``), the
        ``confusion`` counts (asked × recognised, the last column "none") after all lessons, each
        lesson's :class:`~amd.teaching.classroom.Lesson` and the classroom itself.
    """
    check_choice("variant", variant, tuple(VARIANTS))
    runs, rewards = check_int("runs", runs, low=1), check_int("rewards", rewards, low=KEPT_WINDOW + 1)
    room = Classroom(runs, seed, lapse=lapse, **VARIANTS[variant])
    raised = Raised(variant, float(lapse), runs, classroom=room)
    own: dict[str, np.ndarray] = {}
    for v in vowels:
        lesson = room.lesson(v, rewards=rewards)
        raised.lessons[v] = lesson
        own[v] = room.answers(v)
        raised.rows.append(_lesson_row(room, raised, v, lesson.right, own[v], v))
    confusion = np.zeros((len(vowels), len(VOWELS) + 1), dtype=np.int64)
    for i, (v, row) in enumerate(zip(vowels, raised.rows)):
        final = room.answers(v)
        row["moved_limens"] = float(np.max(room.moved(own[v], final)))
        _, _, recognised = room.heard_as(final, v)
        for r in recognised:
            confusion[i, r] += 1  # -1: the last column, recognised as none
        row["answer_recognised"] = float(np.mean(recognised == room.person(v).recogniser.index(v)))
    raised.confusion = confusion
    if change is not None:
        heard, wanted = change
        lesson = room.lesson(heard, wanted, rewards=rewards)
        raised.lessons[f"{heard}->{wanted}"] = lesson
        raised.rows.append(_lesson_row(room, raised, f"{heard}→{wanted}", lesson.right, room.answers(heard),
                                       wanted))
    return raised


def _rows(**kwargs: Any) -> list[dict[str, Any]]:
    return [{k: v for k, v in row.items() if k in ROBOT_COLUMNS} for row in raise_robots(**kwargs).rows]


def robot(runs: int = 10, seed: int = 0, lapses: Sequence[float] = LAPSES,
          variants: Sequence[str] = ("listener",), rewards: int = ROBOT_REWARDS,
          mapper: Mapper | None = None) -> list[dict[str, Any]]:
    """Rows :data:`ROBOT_COLUMNS` of :func:`raise_robots` for every lapse rate and teacher variant;
    each (variant, lapse) is one call of ``mapper`` (default here, one after the other: a cell's
    numbers do not depend on the cells run with it)."""
    calls = [dict(runs=runs, seed=seed, lapse=float(lapse), variant=variant, rewards=rewards)
             for variant in variants for lapse in lapses]
    return [row for rows in (mapper or serial_map)(_rows, calls) for row in rows]


def robot_confusion(runs: int = 10, seed: int = 0, lapse: float = 0.25, variant: str = "listener",
                    rewards: int = ROBOT_REWARDS) -> list[dict[str, Any]]:
    """The answers after all five lessons, asked × recognised (rows :data:`CONFUSION_COLUMNS`)."""
    raised = raise_robots(runs, seed, lapse, variant, rewards, change=None)
    names = (*VOWELS, "none")
    return [{"variant": variant, "lapse": float(lapse), "asked": a, "recognised": names[j],
             "count": int(raised.confusion[i, j])}
            for i, a in enumerate(VOWELS) for j in range(len(names))]


FIG9_ROBOT_COLUMNS = ("teacher", "protocol", "lapse", "vowel", "iteration", "perceptual_distance", "recognised",
                      "runs")
#: The persons of Fig. 9 with the robot: Chapter 10's listener of Fig. 9 by ear, whose bar tightens
#: as the answers improve (``"shaping"``), and the raising lessons' person, Good within the fixed
#: tolerance (``"fixed"``), who cannot ask for more than the tolerance.
FIG9_PROTOCOLS = ("shaping", "fixed")


def _fig9_lapse(iterations: int, runs: int, seed: int, lapse: float, vowels: Sequence[str],
                every: int, protocol: str = "shaping") -> list[dict[str, Any]]:
    per_robot = [v for v in vowels for _ in range(runs)]
    room = Classroom(len(per_robot), seed, lapse=lapse, protocol=protocol)
    lesson = room.lesson(per_robot, rewards=iterations, every=every)
    index = np.array([room.person(v).recogniser.index(v) for v in per_robot])
    rows = []
    for j, n in enumerate(lesson.checkpoints):
        distance, _, recognised = room.heard_as(lesson.answers[:, j], per_robot)
        for k, v in enumerate(vowels):
            sel = slice(k * runs, (k + 1) * runs)
            rows.append({"teacher": f"robot, {protocol} person, {lapse:.0%} lapses", "protocol": protocol,
                         "lapse": float(lapse), "vowel": v,
                         "iteration": int(n), "perceptual_distance": float(distance[sel].mean()),
                         "recognised": float(np.mean(recognised[sel] == index[sel])), "runs": runs})
    rows.sort(key=lambda r: (list(vowels).index(r["vowel"]), r["iteration"]))
    return rows


def fig9_robot(iterations: int = 600, runs: int = 4, seed: int = 0, lapses: Sequence[float] = LAPSES,
               vowels: Sequence[str] = VOWELS, every: int = 10, protocols: Sequence[str] = FIG9_PROTOCOLS,
               mapper: Mapper | None = None) -> list[dict[str, Any]]:
    """Fig. 9 [JW03, Sec. 5.5] by ear with the robot: a fresh robot per run and vowel is taught that
    vowel for ``iterations`` rewards by the scripted person at each lapse rate and of each protocol
    (:data:`FIG9_PROTOCOLS`; all of a cell's robots side by side, in one classroom, one call of
    ``mapper``); every ``every`` rewards its answer is heard (noise-free): its distance in limens and
    whether it is recognised.

    Returns
    -------
    list of dict
        Rows :data:`FIG9_ROBOT_COLUMNS`, means over the runs (``recognised``: the fraction); the
        ``teacher`` column names the protocol and the lapse rate, so that
        :func:`amd.results.listening.fig9_by_ear_summary` summarises them.
    """
    protocols = tuple(check_choice("protocol", p, PROTOCOLS) for p in protocols)
    calls = [dict(iterations=check_int("iterations", iterations, low=1), runs=check_int("runs", runs, low=1),
                  seed=seed, lapse=float(lapse), vowels=tuple(vowels), every=every, protocol=protocol)
             for protocol in protocols for lapse in lapses]
    return [row for rows in (mapper or serial_map)(_fig9_lapse, calls) for row in rows]


_CHAPTER = "11_raising_the_robot"
_REWARDS = Option("rewards", default=ROBOT_REWARDS, low=KEPT_WINDOW + 1, help="rewards per lesson")
RESULTS: tuple[Result, ...] = (
    Result("robot", _CHAPTER, robot, ROBOT_COLUMNS,
           "A person raises the robot through /a e i o u/, then /o/ -> /e/: rewards to first hit and to kept",
           (Option("runs", default=10, help="robots per teacher"), SEED, _REWARDS), distributed=True),
    Result("fig9-robot", _CHAPTER, fig9_robot, FIG9_ROBOT_COLUMNS,
           "Fig. 9 by ear with the robot at 0, 10 and 25 % lapses, a person who grows stricter and one who "
           "does not: each vowel's answer, heard, along 600 rewards",
           (Option("iterations", default=600, help="rewards per robot (paper: 600)"), RUNS, SEED),
           distributed=True),
    Result("robot-confusion", _CHAPTER, robot_confusion, CONFUSION_COLUMNS,
           "The robot's answers after all five lessons, asked x recognised (25 % lapses)",
           (RUNS, SEED, _REWARDS)),
)
