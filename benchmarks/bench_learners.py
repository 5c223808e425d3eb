"""Benchmark: the all-learner Table 1 (``reproduce table1 --learner all``) at 100 runs per cell.

Target (issue 7): the full table for every learner of ``--learner all`` (DUDC, the peers of
:mod:`amd.algorithms.peers`, CMA-ES included, and :mod:`amd.algorithms.bisection`) at 100 runs per cell in ≤ 60 s on this
machine. The script runs :func:`amd.results.table1.table1` for each learner in one process, exactly as
the CLI does, and prints

1. the mean steps of every cell, a column per learner beside the paper's (capped runs in brackets);
2. wall-clock and CPU seconds per learner, the total, and whether it meets the target. CPU time is
   printed too because other work on a shared machine stretches wall time.

Usage: ``python benchmarks/bench_learners.py [--runs 100] [--seed 0] [--target 60]``.
"""

from __future__ import annotations

import argparse
import time

from amd.data import paper_table1
from amd.algorithms.registry import TABLE1_LEARNERS
from amd.results.table1 import table1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--target", type=float, default=60.0, help="seconds for the whole table")
    args = parser.parse_args(argv)
    names = list(TABLE1_LEARNERS)
    cells: dict[str, dict[tuple[int, float, str], dict[str, float]]] = {}
    timing: dict[str, tuple[float, float]] = {}
    for name in names:
        wall, cpu = time.perf_counter(), time.process_time()
        rows = table1(runs=args.runs, seed=args.seed, learner=name)
        timing[name] = (time.perf_counter() - wall, time.process_time() - cpu)
        cells[name] = {(r["dim"], r["error_rate"], r["target"]): r for r in rows}

    paper = paper_table1()
    print(f"Table 1, mean steps to converge ({args.runs} runs per cell, seed {args.seed}; "
          "[n] = capped runs)")
    header = f"{'D':>3} {'err':>5} {'target':<9}{'paper':>9}" + "".join(f"{n:>14}" for n in names)
    print(header)
    print("-" * len(header))
    for key, ref in paper.items():
        dim, err, target = key
        line = f"{dim:>3} {err:>5.2f} {target:<9}{ref:>9.1f}"
        for name in names:
            r = cells[name][key]
            cap = f"[{r['capped']}]" if r["capped"] else ""
            line += f"{r['mean_steps']:>9.1f}{cap:>5}"
        print(line)

    print("\nTime per learner (same process, one after the other)")
    print(f"{'learner':<12}{'wall s':>9}{'cpu s':>9}")
    for name in names:
        print(f"{name:<12}{timing[name][0]:>9.1f}{timing[name][1]:>9.1f}")
    total_wall = sum(w for w, _ in timing.values())
    total_cpu = sum(c for _, c in timing.values())
    print(f"{'total':<12}{total_wall:>9.1f}{total_cpu:>9.1f}")
    ok = total_wall <= args.target
    print(f"\ntarget: all learners in <= {args.target:.0f} s wall -> {'PASS' if ok else 'FAIL'} "
          f"({total_wall:.1f} s wall, {total_cpu:.1f} s CPU)")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
