"""Benchmark: the brain hears the teacher's repeated tokens once (Fig. 9, chapters 6 and 10).

Target (issue 11): what does not change is computed once. The teacher of Fig. 9 says its vowel's
tokens again on every tick, and the brain used to analyse each of them again. It now remembers the
ear's frames of the sounds it has heard (:meth:`amd.teaching.brain.Brain.cepstra`,
``HEARD_CACHE`` sounds). The issue expected this to halve the time of
:func:`amd.results.vowels.fig9_points`. Measured side by side in one run, at the paper's 600 ticks
for /a/ and /i/:

* the brain as it is;
* the same brain with the memory bypassed, so that every sound goes through ``Ear.features`` again.

The targets, which are exact:

* both give the same points, bit for bit;
* the remembering brain calls ``Ear.features`` once per distinct sound, no more.

The ratio of the times is reported beside the issue's estimate of ½. It is not a target: it is about
½ here, and which side of ½ it falls on depends on the machine. Each time is the best of
``--repeat`` rounds, the two interleaved (the minimum is the one least disturbed by other load).

Usage::

    python benchmarks/bench_brain.py [--iterations 600] [--runs 1] [--repeat 5]
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
from typing import Any, Callable

import numpy as np

from amd.results.vowels import fig9_points
from amd.speech.ear import Ear
from amd.teaching.brain import Brain

VOWELS = ("a", "i")
#: The issue's estimate of the remembering brain's share of the time (reported, not a target).
ISSUE_ESTIMATE = 0.5


def _hear_again(self: Brain, sound: Any) -> np.ndarray:
    """``Brain.cepstra`` without its memory: the ear analyses every sound again."""
    return self.ear.features(np.ascontiguousarray(sound, dtype=float))


def _run(iterations: int, runs: int, cepstra: Callable[..., np.ndarray]) -> tuple[float, dict[str, Any],
                                                                                  int, int]:
    """Time one ``fig9_points`` with ``Brain.cepstra`` replaced by ``cepstra``; also count the ear's
    analyses and the distinct sounds it analysed."""
    calls: list[bytes] = []
    features = Ear.features

    def counted(ear: Ear, signal: Any) -> np.ndarray:
        calls.append(hashlib.blake2b(np.ascontiguousarray(signal, dtype=float).tobytes(), digest_size=16).digest())
        return features(ear, signal)

    original = Brain.cepstra
    Brain.cepstra = cepstra  # type: ignore[method-assign]
    Ear.features = counted  # type: ignore[method-assign]
    try:
        t0 = time.perf_counter()
        out = fig9_points(iterations, runs, seed=0, vowels=VOWELS)
        elapsed = time.perf_counter() - t0
    finally:
        Brain.cepstra = original  # type: ignore[method-assign]
        Ear.features = features  # type: ignore[method-assign]
    return elapsed, out, len(calls), len(set(calls))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=600)
    parser.add_argument("--runs", type=int, default=1)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    fig9_points(5, 1, seed=0, vowels=("a",))  # warm up (imports, the ear's filterbank)
    remembered = again = np.inf
    for _ in range(args.repeat):  # the two interleaved, so that a slow spell of the machine hits both
        t, points, calls, distinct = _run(args.iterations, args.runs, Brain.cepstra)
        remembered = min(remembered, t)
        t, points_again, calls_again, _ = _run(args.iterations, args.runs, _hear_again)
        again = min(again, t)
    same = all(np.array_equal(points[v], points_again[v]) for v in VOWELS)
    once = calls == distinct
    fraction = remembered / again
    print(f"fig9_points({args.iterations} iterations, {args.runs} run(s), /a/ and /i/), best of {args.repeat}")
    print(f"{'brain':<38}{'s':>8}{'analyses':>10}{'sounds':>8}")
    print(f"{'hears every sound again':<38}{again:8.2f}{calls_again:10d}{distinct:8d}")
    print(f"{'remembers what it heard (as built)':<38}{remembered:8.2f}{calls:10d}{distinct:8d}")
    print(f"remembered / again = {fraction:.2f} (the issue's estimate: {ISSUE_ESTIMATE}; reported)")
    print(f"each distinct sound analysed once: {once}; same points: {same}")
    ok = same and once
    print("all targets met" if ok else "target missed")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
