"""Benchmark: CMA-ES by rankings against its baseline, side by side (per step, and Chapter 8's comparison).

The baseline is :class:`RankedCMA` before its speed-up, kept verbatim in ``benchmarks/cma_baseline.py``
(one ``cma.CMAEvolutionStrategy`` per run, deep-copied from a template, ``tell`` and ``ask`` per run
per generation); today's learner runs pycma's arithmetic for all runs at once
(:mod:`amd.algorithms.cma_es`). Both run in this one process, alternating, so that load on the
machine hits both alike.

1. **Per step** at ``--runs`` runs (default 600, Chapter 8's batch: 100 runs × 6 cells) for D = 2 and
   10, after 100 steps: the median over ``--repeats`` of the mean time of 20 steps, each path on its
   own copy of the same learner and teacher. Both must propose the same attempts, bit for bit.
2. **The call** :func:`amd.results.beyond.compare_learners` for ``cma`` (``--cmp-runs`` runs per
   cell, step cap ``--cmp-cap``), once with the baseline registered as ``"cma"`` and once with
   today's learner; the rows must be equal. ``--book`` runs Chapter 8's size (100 runs, cap 10 000)
   and Chapter 13's noisy cube for ``cma`` (50 runs, cap 10 000).

Usage: ``python benchmarks/bench_cma.py [--runs 600] [--repeats 5] [--cmp-runs 20] [--cmp-cap 2000] [--book]``
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from cma_baseline import BaselineCMA  # noqa: E402
from side_by_side import call_twice, per_step  # noqa: E402

from amd.algorithms.peers import RankedCMA  # noqa: E402
from amd.results.beyond import compare_learners  # noqa: E402
from amd.results.listening import noisy_cube  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=600)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--cmp-runs", type=int, default=20)
    parser.add_argument("--cmp-cap", type=int, default=2000)
    parser.add_argument("--book", action="store_true", help="Chapter 8's comparison and Chapter 13's cube")
    args = parser.parse_args(argv)
    print("CMA-ES by rankings, baseline (benchmarks/cma_baseline.py) against today, side by side")
    print(f"{'measurement':<52}{'baseline':>12}{'today':>12}{'speed-up':>10}{'same':>6}")
    ok = True

    def row(label: str, b: float, a: float, same: bool) -> None:
        print(f"{label:<52}{b:>12.2f}{a:>12.2f}{b / a:>9.1f}x{'yes' if same else 'NO':>6}")

    for dim in (2, 10):
        b, a, same = per_step(BaselineCMA, RankedCMA, args.runs, dim, args.repeats, warm=100, steps=20)
        ok &= same
        row(f"one step, D = {dim}, {args.runs} runs (ms)", b, a, same)
    calls = [("compare_learners cma", compare_learners, dict(runs=args.cmp_runs, seed=0, cap=args.cmp_cap))]
    if args.book:
        calls = [("compare_learners cma (Chapter 8)", compare_learners, dict(runs=100, seed=0, cap=10_000)),
                 ("noisy_cube cma (Chapter 10)", noisy_cube, dict(runs=50, seed=0, cap=10_000))]
    for label, call, kwargs in calls:
        b, a, same = call_twice("cma", BaselineCMA, call, **kwargs)
        ok &= same
        row(f"{label}, {kwargs['runs']} runs, cap {kwargs['cap']} (s)", b, a, same)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
