"""Benchmark: the fit engine's throughput with 1 and 2 Dask workers and its overhead per task.

One evaluation is what the fit runs: one specification × the 18 cells of Table 1 × 100 runs of one
seed (:func:`amd.results.family.evaluate_spec`). The same ``N`` evaluations (the adopted
specification on ``N`` seeds, so they cost about the same) run

* directly, one after the other, in a fresh Python process of their own (so that, like a worker,
  they share no interpreter with the Dask scheduler's threads);
* through :class:`amd.results.engine.Engine` on a LocalCluster of 1 worker, then of 2 workers
  (cache off; cluster start-up and worker imports are excluded, as in a fit that runs for minutes).

The three are measured side by side, interleaved ``--repeats`` times, and the medians reported:
the machine is shared, so only ratios measured together mean anything. Targets (issue 14): scaling
from 1 to 2 workers ≥ 1.7× on 2 cores; task overhead (1 worker against the direct call) ≤ 10 %.
Speed is never asserted in the tests.

Usage: ``python benchmarks/bench_fit.py [--evals 8] [--repeats 3] [--runs 100]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

from amd.results.engine import Engine
from amd.results.family import ADOPTED, evaluate_spec, task_payload


def payloads(n: int, runs: int, offset: int) -> list[dict]:
    return [task_payload(ADOPTED, seed=10_000 + offset + i, runs=runs, caps=10_000) for i in range(n)]


def _direct_here(batch: list[dict]) -> float:
    start = time.perf_counter()
    for p in batch:
        evaluate_spec(p)
    return time.perf_counter() - start


def direct(batch: list[dict]) -> float:
    """Wall time of the batch run directly in a separate process (imports excluded)."""
    out = subprocess.run([sys.executable, __file__, "--direct"], input=json.dumps(batch), capture_output=True,
                         text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def on_engine(engine: Engine, batch: list[dict]) -> float:
    start = time.perf_counter()
    engine.evaluate(batch)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evals", type=int, default=8, help="evaluations per measurement (even)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--direct", action="store_true", help=argparse.SUPPRESS)  # internal: time stdin's batch
    args = parser.parse_args()
    if args.direct:
        _direct_here(payloads(1, 2, offset=-200))  # warm up, as the workers are
        print(_direct_here(json.loads(sys.stdin.read())))
        return
    n = args.evals
    times: dict[str, list[float]] = {"direct": [], "1 worker": [], "2 workers": []}
    with Engine(None, workers=1, cache=False) as one, Engine(None, workers=2, cache=False) as two:
        for eng in (one, two):  # start the clusters and import amd on every worker
            eng.evaluate(payloads(2, 2, offset=-100))
        for r in range(args.repeats):
            batch = payloads(n, args.runs, offset=r * n)  # new seeds each repeat, the same for all three
            times["direct"].append(direct(batch))
            times["1 worker"].append(on_engine(one, batch))
            times["2 workers"].append(on_engine(two, batch))
    med = {k: float(np.median(v)) for k, v in times.items()}
    print(f"{'run on':<12}{'evaluations':>12}{'wall (s), median':>18}{'evals / s':>12}   all walls (s)")
    for k, v in times.items():
        print(f"{k:<12}{n:>12}{med[k]:>18.2f}{n / med[k]:>12.3f}   " + ", ".join(f"{t:.2f}" for t in v))
    scaling = med["1 worker"] / med["2 workers"]
    overhead = med["1 worker"] / med["direct"] - 1.0
    print(f"\nscaling 1 -> 2 workers: {scaling:.2f}x   (target >= 1.7x on 2 cores)")
    print(f"task overhead, 1 worker vs direct call: {100 * overhead:+.1f} %   (target <= 10 %)")
    print(f"cores: {os.cpu_count()}; load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}"
          " (other processes share the machine)")


if __name__ == "__main__":
    main()
