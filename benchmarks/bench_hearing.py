"""Benchmark: the listener's hearing pipeline against its plain version, side by side (Chapters 10-12).

A listener hears an attempt as the mouth's held sound (:func:`amd.speech.steady.held_sounds`) and
measures its formants (:func:`amd.speech.perception.heard_formants`, LPC and the roots of each frame's
polynomial). The plain version is the one before it was made cheaper, kept in ``tests/oracles.py``
(:func:`held_sounds_by_lfilter`: ``numpy.unique`` groups, one ``lfilter`` call per group and section;
:func:`heard_formants_reference`: Levinson checked at every order). Both run in this one process,
alternating round by round, so that load on the machine hits both alike; every figure is the median
over ``--repeats`` rounds of the CPU seconds (``time.process_time``) of hearing the same points, and
both paths must hear the same levels (bits) and the same formants within 1e-6 Hz (the plain path
finds the LPC roots by LAPACK, today's by the Aberth iteration). A last line times the roots alone.

The mix is what the listener hears in Chapter 10's sweep and the robots of Chapters 11-12 (points of
the audible subspace, f0-f3 drawn around the neutral vowel, 16 kHz, 70 ms each):

* one batch of ``--big`` points (default 1200: one learner's first step, 5 vowels × 2 protocols ×
  3 lapses × 2 noises × 20 runs),
* ``--mid-batches`` batches of 20 points (the batch as runs finish),
* ``--singles`` single points (a robot hears one attempt at a time),

and, reported beside but outside the mix, a batch of 200 points of the whole cube (all ten
coordinates drawn: no two share their sections). Target: the mix ≥ 1.5× cheaper.

Usage: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_hearing.py [--repeats 5] [--big 1200]
[--mid-batches 10] [--singles 100]``. Exits 1 if a path hears other bits or the target is missed.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from oracles import (heard_formants_reference, held_sounds_by_lfilter,  # noqa: E402  (the plain version)
                     polynomial_roots_reference)

from amd.speech.audible import NEUTRAL_VOWEL  # noqa: E402
from amd.speech.lpc import DEFAULT_PREEMPHASIS, _lpc, default_order, polynomial_roots  # noqa: E402
from amd.speech.perception import HEARING_SEGMENT  # noqa: E402
from amd.speech.perception import heard_formants  # noqa: E402
from amd.speech.steady import held_sounds  # noqa: E402

TARGET = 1.5
FORMANT_TOLERANCE_HZ = 1e-6  # a limen is tens of Hz
FS = 16000
SAMPLES = 1120  # 70 ms: the listener's HEARING_SEGMENT ends there


def _plain(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return heard_formants_reference(held_sounds_by_lfilter(points, SAMPLES, FS), FS)


def _today(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    heard = heard_formants(held_sounds(points, SAMPLES, FS), FS)
    return heard.formants, heard.level_db


def _audible(rng: np.random.Generator, n: int) -> np.ndarray:
    points = np.tile(np.array(NEUTRAL_VOWEL), (n, 1))
    points[:, :4] = rng.random((n, 4))
    return points


def _cpu(fn: Callable[[np.ndarray], object], batches: list[np.ndarray]) -> tuple[float, list[object]]:
    start = time.process_time()
    out = [fn(b) for b in batches]
    return time.process_time() - start, out


def _same(a: list[object], b: list[object]) -> bool:
    """The same levels (bits) and the same formants found, within :data:`FORMANT_TOLERANCE_HZ`: the
    plain path finds the LPC roots by LAPACK, today's by the Aberth iteration (both correct to
    rounding, not the same bits; ``tests/speech/test_hearing_bits.py``)."""
    for (fa, la), (fb, lb) in zip(a, b):
        fa, fb = np.asarray(fa), np.asarray(fb)
        if not np.array_equal(np.asarray(la).view(np.uint8), np.asarray(lb).view(np.uint8)):
            return False
        if not np.array_equal(np.isnan(fa), np.isnan(fb)):
            return False
        if np.any(np.abs(fa - fb)[~np.isnan(fa)] > FORMANT_TOLERANCE_HZ):
            return False
    return True


def _roots_side_by_side(a: np.ndarray, repeats: int) -> tuple[float, float]:
    """Median CPU seconds of the roots of the LPC polynomials ``a``: LAPACK's eigenvalues of the companion
    matrices (as before) and :func:`amd.speech.lpc.polynomial_roots`, alternating."""
    lapack, today = [], []
    for round_ in range(repeats):
        order = ((lapack, polynomial_roots_reference), (today, polynomial_roots))
        for times, fn in (order if round_ % 2 == 0 else order[::-1]):
            start = time.process_time()
            fn(a)
            times.append(time.process_time() - start)
    return float(np.median(lapack)), float(np.median(today))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--big", type=int, default=1200)
    parser.add_argument("--mid-batches", type=int, default=10)
    parser.add_argument("--singles", type=int, default=100)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    cases = {f"one batch of {args.big}": [_audible(rng, args.big)],
             f"{args.mid_batches} batches of 20": [_audible(rng, 20) for _ in range(args.mid_batches)],
             f"{args.singles} single points": [_audible(rng, 1) for _ in range(args.singles)],
             "whole cube, 200 (not in the mix)": [rng.random((200, 10))]}
    _today(cases[f"one batch of {args.big}"][0][:2])  # load scipy.signal before timing
    _plain(cases[f"one batch of {args.big}"][0][:2])
    times: dict[str, dict[str, list[float]]] = {name: {"plain": [], "today": []} for name in cases}
    same = True
    for round_ in range(args.repeats):
        for name, batches in cases.items():
            order = (("plain", _plain), ("today", _today))
            for path, fn in (order if round_ % 2 == 0 else order[::-1]):
                seconds, out = _cpu(fn, batches)
                times[name][path].append(seconds)
                if path == "plain":
                    plain_out = out
                else:
                    today_out = out
            same &= _same(plain_out, today_out)
    print(f"Hearing benchmark: median CPU seconds over {args.repeats} rounds, alternating "
          f"(OPENBLAS_NUM_THREADS should be 1); target >= {TARGET}x on the mix")
    print(f"{'case':<36} {'plain s':>9} {'today s':>9} {'ratio':>7}")
    mix = {"plain": 0.0, "today": 0.0}
    for name in cases:
        plain, today = (float(np.median(times[name][p])) for p in ("plain", "today"))
        if "not in the mix" not in name:
            mix["plain"] += plain
            mix["today"] += today
        print(f"{name:<36} {plain:>9.3f} {today:>9.3f} {plain / today:>6.2f}x")
    ratio = mix["plain"] / mix["today"]
    print(f"{'the mix':<36} {mix['plain']:>9.3f} {mix['today']:>9.3f} {ratio:>6.2f}x "
          f"{'ok' if ratio >= TARGET else 'MISS'}")
    big = held_sounds(cases[f"one batch of {args.big}"][0], SAMPLES, FS)
    start, end = (int(round(t * FS)) for t in HEARING_SEGMENT)
    a, _ = _lpc(big[:, start:end], default_order(FS), "hamming", DEFAULT_PREEMPHASIS)
    lapack, today = _roots_side_by_side(a, args.repeats)
    print(f"{'its roots alone (LAPACK, Aberth)':<36} {lapack:>9.3f} {today:>9.3f} {lapack / today:>6.2f}x")
    print(f"the same levels and formants (within {FORMANT_TOLERANCE_HZ:g} Hz) on every case: {same}")
    return 0 if same and ratio >= TARGET else 1


if __name__ == "__main__":
    sys.exit(main())
