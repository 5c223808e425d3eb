"""Benchmark: HCGS against DUDC — cost per step and steps to converge [JW03, Sec. 5.6].

The paper says "the DUDC method appears to be superior to the HCGS in computational complexity and
rate of convergence". This script measures both on the same machine in one run and prints two tables:

1. µs per learner iteration (``propose`` + ``learn``) for a batch of one run (interactive use) and
   per run in a batch of 100, for D = 2, 5, 10 and HCGS with nm = 30 and 100, with the ratio
   HCGS / DUDC measured side by side;
2. mean and median steps to converge on the Table 1 tasks (error-free rewards), with the capped runs.

Usage: ``python benchmarks/bench_hcgs.py [--runs 100] [--cap 10000] [--steps 300] [--quick]``.
"""

from __future__ import annotations

import argparse
import time

from amd.cli import write_csv
from amd.results.hcgs import COMPARE_COLUMNS, compare_with_dudc, cost_per_step
from amd.algorithms.hcgs import HCGSConfig


def cost_table(steps: int, dims: tuple[int, ...]) -> list[dict[str, object]]:
    rows = []
    for dim in dims:
        for batch in (1, 100):
            n = steps if batch == 1 else max(steps // 3, 20)
            dudc = cost_per_step("dudc", dim, runs=batch, steps=n)
            for nm in (30, 100):
                hcgs = cost_per_step("hcgs", dim, runs=batch, steps=n, config=HCGSConfig(n_clusters=nm))
                rows.append({"dim": dim, "batch": batch, "nm": nm, "dudc_us": dudc, "hcgs_us": hcgs,
                             "ratio": hcgs / dudc})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--cap", type=int, default=10_000)
    parser.add_argument("--steps", type=int, default=300, help="timed iterations per cost cell")
    parser.add_argument("--quick", action="store_true", help="20 runs, cap 2000, 100 timed steps")
    args = parser.parse_args()
    runs, cap, steps = (20, 2000, 100) if args.quick else (args.runs, args.cap, args.steps)
    dims = (2, 5, 10)

    print("# Cost per iteration (µs per run; batch = runs advanced together)")
    print(f"{'D':>3} {'batch':>6} {'nm':>4} {'DUDC µs':>10} {'HCGS µs':>10} {'HCGS/DUDC':>10}")
    for r in cost_table(steps, dims):
        print(f"{r['dim']:>3} {r['batch']:>6} {r['nm']:>4} {r['dudc_us']:>10.1f} {r['hcgs_us']:>10.1f} "
              f"{r['ratio']:>10.1f}")

    print(f"\n# Steps to converge, Table 1 tasks, 0 % error, {runs} runs per cell, cap {cap}")
    t0 = time.perf_counter()
    rows = compare_with_dudc(dims=dims, runs=runs, cap=cap)
    print(f"{'learner':>8} {'D':>3} {'target':>9} {'mean':>9} {'median':>8} {'capped':>7}")
    for r in rows:
        print(f"{r['learner']:>8} {r['dim']:>3} {r['target']:>9} {r['mean_steps']:>9.1f} "
              f"{r['median_steps']:>8.1f} {r['capped']:>7}")
    print(f"# ({time.perf_counter() - t0:.0f} s)\n")
    write_csv(rows, COMPARE_COLUMNS)


if __name__ == "__main__":
    main()
