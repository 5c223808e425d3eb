"""Benchmark: the fit engine's throughput with 1 and 2 Dask workers and its overhead per task.

One evaluation is what the fit runs: one specification × the 18 cells of Table 1 × 100 runs of one
seed (:func:`amd.results.family.evaluate_spec`). The same ``N`` evaluations (the adopted
specification on ``N`` seeds, so they cost about the same) run

* directly, one after the other, in a fresh Python process of their own (so that, like a worker,
  they share no interpreter with the Dask scheduler's threads);
* through :class:`amd.results.engine.Engine` on a LocalCluster of 1 worker, then of 2 workers
  (cache off; cluster start-up and worker imports are excluded, as in a fit that runs for minutes).

The three are measured side by side, interleaved ``--repeats`` times, and the medians reported.
Because this machine's speed drifts between runs (the same batch varies by ±30 % from one minute to
the next), the engine's own overhead is also measured within each 1-worker run: its wall time over
the seconds the evaluations report from inside the worker (submission, scheduling, transfer and
result handling, without the drift).
the machine is shared, so only ratios measured together mean anything. Besides the wall time the
table shows the CPU time per evaluation (of the direct process, or summed over the workers'
processes) and the cores the runs actually got (CPU / wall): when other processes load the machine,
the wall-time scaling is bounded by the cores left over, while the CPU time per evaluation still
shows the engine's own overhead. Targets (issue 14): scaling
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


def _direct_here(batch: list[dict]) -> tuple[float, float]:
    start, cpu = time.perf_counter(), time.process_time()
    for p in batch:
        evaluate_spec(p)
    return time.perf_counter() - start, time.process_time() - cpu


def direct(batch: list[dict]) -> tuple[float, float]:
    """Wall and CPU time of the batch run directly in a separate process (imports excluded)."""
    out = subprocess.run([sys.executable, __file__, "--direct"], input=json.dumps(batch), capture_output=True,
                         text=True, check=True)
    wall, cpu = json.loads(out.stdout.strip().splitlines()[-1])
    return float(wall), float(cpu)


def _worker_cpu(engine: Engine) -> float:
    return float(sum(engine.client.run(time.process_time).values()))


#: Per engine: the seconds each evaluation reported from inside its worker (``evaluate_spec``'s own
#: clock), summed per batch: the compute the engine carried, measured on the same run as its wall time.
INSIDE: dict[int, list[float]] = {}


def on_engine(engine: Engine, batch: list[dict]) -> tuple[float, float]:
    """Wall time of the batch on the engine and the CPU time its workers spent (all their threads)."""
    cpu = _worker_cpu(engine)
    start = time.perf_counter()
    results = engine.evaluate(batch)
    wall = time.perf_counter() - start
    INSIDE.setdefault(id(engine), []).append(sum(float(r["seconds"]) for r in results))
    return wall, _worker_cpu(engine) - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evals", type=int, default=8, help="evaluations per measurement (even)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--direct", action="store_true", help=argparse.SUPPRESS)  # internal: time stdin's batch
    args = parser.parse_args()
    if args.direct:
        _direct_here(payloads(1, 2, offset=-200))  # warm up, as the workers are
        print(json.dumps(_direct_here(json.loads(sys.stdin.read()))))
        return
    n = args.evals
    walls: dict[str, list[float]] = {"direct": [], "1 worker": [], "2 workers": []}
    cpus: dict[str, list[float]] = {k: [] for k in walls}
    with Engine(None, workers=1, cache=False) as one, Engine(None, workers=2, cache=False) as two:
        for eng in (one, two):  # start the clusters and import amd on every worker
            eng.evaluate(payloads(2, 2, offset=-100))
        for r in range(args.repeats):
            batch = payloads(n, args.runs, offset=r * n)  # new seeds each repeat, the same for all three
            for name, run in (("direct", lambda: direct(batch)), ("1 worker", lambda: on_engine(one, batch)),
                              ("2 workers", lambda: on_engine(two, batch))):
                wall, cpu = run()
                walls[name].append(wall)
                cpus[name].append(cpu)
    med = {k: float(np.median(v)) for k, v in walls.items()}
    cpu_per = {k: float(np.median(v)) / n for k, v in cpus.items()}
    print(f"{'run on':<12}{'evals':>7}{'wall (s), median':>18}{'evals / s':>11}{'CPU s / eval':>14}"
          f"{'cores used':>12}   all walls (s)")
    for k, v in walls.items():
        cores = float(np.median(np.array(cpus[k]) / np.array(v)))
        print(f"{k:<12}{n:>7}{med[k]:>18.2f}{n / med[k]:>11.3f}{cpu_per[k]:>14.3f}{cores:>12.2f}   "
              + ", ".join(f"{t:.2f}" for t in v))
    inside = np.array(INSIDE[id(one)])
    own = float(np.median(np.array(walls["1 worker"]) / inside - 1.0))
    scaling = med["1 worker"] / med["2 workers"]
    overhead = med["1 worker"] / med["direct"] - 1.0
    cpu_overhead = cpu_per["1 worker"] / cpu_per["direct"] - 1.0
    print(f"\nscaling 1 -> 2 workers (wall): {scaling:.2f}x   (target >= 1.7x on 2 cores)")
    print(f"task overhead, 1 worker vs direct call: wall {100 * overhead:+.1f} %, CPU {100 * cpu_overhead:+.1f} %"
          "   (target <= 10 %)")
    print(f"engine's own overhead, 1 worker (its wall time over the time the evaluations report from inside "
          f"the worker, same runs): {100 * own:+.1f} %   (insensitive to the machine's speed changing between runs)")
    print(f"cores: {os.cpu_count()}; load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}"
          " (other processes share the machine: 'cores used' is the CPU the runs got)")


if __name__ == "__main__":
    main()
