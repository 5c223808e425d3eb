"""Benchmark: a classroom's lesson in lockstep against the robots one by one, side by side (Chapter 11).

Chapter 11's experiments (:func:`amd.results.robot.raise_robots`, :func:`~amd.results.robot.robot`,
:func:`~amd.results.robot.fig9_robot`) are lessons of a :class:`amd.teaching.classroom.Classroom`.
Two classrooms of the same seed take the same lessons, alternating, in this one process (load on the
machine hits both alike):

* **one by one** — ``lesson(lockstep=False)``: each robot responds and is rewarded alone
  (:meth:`~amd.teaching.robot.Robot.respond`, :meth:`~amd.teaching.robot.Robot.reward`), and the book
  voice's references are measured as each sound is heard (as before the speed-up);
* **lockstep** — ``lesson()``: the robots' beliefs stepped side by side
  (:func:`amd.algorithms.particles.propose_together`, :func:`~amd.algorithms.particles.learn_together`),
  the references measured only when read.

Each path takes ``--lessons`` lessons (/a e i o u/ in turn) of ``--rewards`` rewards with ``--runs``
robots; the CPU seconds of each lesson are summed per path. Both must end with the same robots,
bit for bit (their files' contents), and the same rewards. Prints milliseconds per robot-turn and the
speed-up; exits 1 if they differ or the speed-up is below ``--target`` (1.25).

Not measured here (the same in both paths): the sound keyed once per hearing (it was hashed twice).
Side by side with the code before the speed-up (a worktree of f3a3cc4, fresh processes alternating,
CPU seconds, 2 cores under load): ``raise_robots(10, 0, 0.25, rewards=300)`` 34.1 and 35.2 before,
26.4 and 24.9 after; one cell of ``fig9_robot`` (20 robots, 600 rewards) 18.1 and 19.7 before, 12.6
and 13.0 after — every row, lesson and confusion count the same.

Usage: ``python benchmarks/bench_classroom.py [--runs 10] [--rewards 100] [--lessons 3] [--target 1.25]``
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from typing import Iterator

import numpy as np

from amd.speech.vowels import VOWELS
from amd.teaching.classroom import Classroom
from amd.teaching.robot import Robot
from amd.teaching.voice_ear import VoiceEar


@contextlib.contextmanager
def measured_as_heard() -> Iterator[None]:
    """The book voice's references measured as each sound is heard (the one-by-one path)."""
    lazy = Robot._reference

    def eager(robot: Robot, state: int, sound: object) -> None:
        VoiceEar._reference(robot, state, sound)
        robot._measure()

    Robot._reference = eager  # type: ignore[method-assign]
    try:
        yield
    finally:
        Robot._reference = lazy  # type: ignore[method-assign]


def _same(a: Robot, b: Robot) -> bool:
    (meta_a, arrays_a), (meta_b, arrays_b) = a.state(), b.state()
    return meta_a == meta_b and arrays_a.keys() == arrays_b.keys() and all(
        np.array_equal(arrays_a[k], arrays_b[k]) for k in arrays_a)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--rewards", type=int, default=100)
    parser.add_argument("--lessons", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--target", type=float, default=1.25)
    args = parser.parse_args(argv)
    rooms = {"one by one": Classroom(args.runs, args.seed, lapse=0.25),
             "lockstep": Classroom(args.runs, args.seed, lapse=0.25)}
    seconds = dict.fromkeys(rooms, 0.0)
    rewards: dict[str, list[np.ndarray]] = {k: [] for k in rooms}
    for v in VOWELS[:args.lessons]:
        for name, room in rooms.items():
            with measured_as_heard() if name == "one by one" else contextlib.nullcontext():
                start = time.process_time()
                lesson = room.lesson(v, rewards=args.rewards, lockstep=name == "lockstep")
                seconds[name] += time.process_time() - start
            rewards[name].append(lesson.rewards)
    same = (all(np.array_equal(a, b) for a, b in zip(*rewards.values()))
            and all(_same(a, b) for a, b in zip(*(room.robots for room in rooms.values()))))
    turns = args.runs * args.rewards * args.lessons
    before, after = (seconds[k] / turns * 1e3 for k in rooms)
    print(f"Classroom lessons, {args.runs} robots x {args.lessons} lessons x {args.rewards} rewards "
          f"(CPU ms per robot-turn, side by side in one process)")
    print(f"{'one by one':>12}{'lockstep':>12}{'speed-up':>10}{'same':>6}")
    print(f"{before:>12.3f}{after:>12.3f}{before / after:>9.2f}x{'yes' if same else 'NO':>6}")
    if not same:
        print("the two paths differ")
    elif before / after < args.target:
        print(f"target missed: speed-up {before / after:.2f}x (target {args.target:g}x)")
    return 0 if same and before / after >= args.target else 1


if __name__ == "__main__":
    sys.exit(main())
