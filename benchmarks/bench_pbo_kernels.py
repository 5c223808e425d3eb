"""Benchmark: the preferential learner's step with its compiled loops and blocks of 128 runs, against the
NumPy loops and blocks of 512 it had before, side by side (Chapters 10 and 13).

Both paths are :class:`amd.algorithms.pbo.PreferenceBO`; the baseline swaps in, for its own rounds, the
NumPy scaling and back substitution kept in ``tests/oracles.py`` (:func:`pbo_scaled_duels_reference`,
:func:`pbo_back_substitution_reference`) and ``_BLOCK = 512``. Both start from one warmed-up state (a
batch of ``--runs`` runs at D = ``--dim`` after 40 steps of a noisy synthetic teacher, 15 % comparisons,
25 % lapses: Chapter 13's 10-D cube, whose PBO batch is 50 runs × 6 cells) and then alternate,
``--repeats`` times, ``--steps`` steps each, each on its own copy of the teacher, so that load on the
machine hits both alike. Both must propose the same attempts, bit for bit. The table gives CPU
seconds (``time.process_time``) per step, median and least over the repeats, and the ratio of the
totals. A chapter runs beside another (``make book`` runs two at a time): ``--beside`` runs a busy
process of the same step on the other core during the measurement, whose cache it shares.

Run it as ``make book`` runs the chapters: ``OPENBLAS_NUM_THREADS=1``.

Usage: ``python benchmarks/bench_pbo_kernels.py [--runs 300] [--dim 10] [--steps 16] [--repeats 5] [--beside]``
"""

from __future__ import annotations

import copy
import multiprocessing
import sys
import time
from contextlib import contextmanager, nullcontext
from pathlib import Path
from typing import Any, Iterator

import numpy as np

import amd.algorithms.pbo as pbo
from amd.algorithms.pbo import PreferenceBO
from amd.core.loop import step

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from oracles import pbo_back_substitution_reference, pbo_scaled_duels_reference  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_pbo_step import _warm, step_parser  # noqa: E402  (that benchmark's warmed-up state, options)


@contextmanager
def baseline() -> Iterator[None]:
    """The NumPy loops and blocks of 512 runs, for the duration of the block."""
    kept = pbo._BLOCK, pbo.back_substitution, pbo.scaled_duels
    pbo._BLOCK, pbo.back_substitution, pbo.scaled_duels = (512, pbo_back_substitution_reference,
                                                          pbo_scaled_duels_reference)
    try:
        yield
    finally:
        pbo._BLOCK, pbo.back_substitution, pbo.scaled_duels = kept


def _busy(runs: int, dim: int, stop: Any) -> None:
    state, teacher = _warm(runs, dim)
    lrn = PreferenceBO.from_state(state)
    while not stop.is_set():
        step(lrn, teacher)


def measure(runs: int, dim: int, steps: int, repeats: int) -> dict[str, list[float]]:
    state, teacher = _warm(runs, dim)
    paths = {"numpy, blocks of 512": (baseline, PreferenceBO.from_state(state), copy.deepcopy(teacher)),
             "compiled, blocks of 128": (nullcontext, PreferenceBO.from_state(state), copy.deepcopy(teacher))}
    times: dict[str, list[float]] = {name: [] for name in paths}
    attempts: dict[str, list[np.ndarray]] = {name: [] for name in paths}
    for _ in range(repeats):
        for name, (mode, lrn, tch) in paths.items():
            with mode():
                start = time.process_time()
                for _ in range(steps):
                    attempts[name].append(step(lrn, tch).attempt.copy())
                times[name].append((time.process_time() - start) / steps)
    first, second = attempts.values()
    same = all(np.array_equal(a, b) for a, b in zip(first, second))
    if not same:
        raise SystemExit("the two paths proposed different attempts: the compiled loops are not the same bits")
    return times


def main(argv: list[str] | None = None) -> int:
    parser = step_parser(__doc__.splitlines()[0])
    parser.add_argument("--beside", action="store_true", help="a busy process of the same step on another core")
    args = parser.parse_args(argv)
    stop, other = None, None
    if args.beside:
        stop = multiprocessing.Event()
        other = multiprocessing.Process(target=_busy, args=(args.runs, args.dim, stop), daemon=True)
        other.start()
    try:
        times = measure(args.runs, args.dim, args.steps, args.repeats)
    finally:
        if other is not None:
            stop.set()
            other.join(10)
    print(f"PBO step, {args.runs} runs at D = {args.dim}, {args.steps} steps x {args.repeats} repeats"
          f"{', beside a busy process' if args.beside else ''} (CPU ms per step; the same attempts, bit for bit)")
    print(f"{'path':26s} {'median':>8s} {'least':>8s}")
    for name, t in times.items():
        print(f"{name:26s} {1e3 * np.median(t):8.2f} {1e3 * min(t):8.2f}")
    base, now = (sum(t) for t in times.values())
    print(f"today / baseline: {now / base:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
