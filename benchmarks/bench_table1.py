"""Benchmark: wall time of the full Table 1, batched over runs against a plain per-run loop.

Both use the same learner code; the loop runs each run as its own batch of one. Printed as a table;
speed is never asserted in the tests. Targets (issue 2): full Table 1 (18 cells × 100 runs) ≤ 5 s on the
2-core machine; batched ≥ 20× faster than the loop per run.

Usage: ``python benchmarks/bench_table1.py [--runs 100] [--loop-runs 100] [--repeats 3]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from amd.core.task import TARGETS, Task

from amd.results.table1 import run_cells, table1


def batched(runs: int, seed: int) -> float:
    start = time.perf_counter()
    table1(runs=runs, seed=seed)
    return time.perf_counter() - start


def loop(runs: int, seed: int) -> float:
    start = time.perf_counter()
    for dim in (2, 5, 10):
        for p in (0.0, 0.25):
            for target in TARGETS:
                for i in range(runs):
                    run_cells("dudc", [Task(dim=dim, target=target, error_rate=p)], runs=1, seed=seed + 7919 * i)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--loop-runs", type=int, default=100, help="runs per cell for the per-run loop")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    batch_times = [batched(args.runs, seed) for seed in range(args.repeats)]
    loop_time = loop(args.loop_runs, 0)
    b = float(np.median(batch_times))
    per_run_batch = b / (18 * args.runs)
    per_run_loop = loop_time / (18 * args.loop_runs)
    print(f"{'method':<26}{'cells x runs':>14}{'wall (s)':>12}{'ms per run':>12}")
    print(f"{'batched (median of ' + str(args.repeats) + ')':<26}{'18 x ' + str(args.runs):>14}{b:>12.2f}{1e3 * per_run_batch:>12.3f}")
    print(f"{'per-run loop':<26}{'18 x ' + str(args.loop_runs):>14}{loop_time:>12.2f}{1e3 * per_run_loop:>12.3f}")
    print(f"\nspeed-up per run (loop / batched): {per_run_loop / per_run_batch:.1f}x   (target >= 20x)")
    print(f"full Table 1 batched: {b:.2f} s   (target <= 5 s)")


if __name__ == "__main__":
    main()
