"""Benchmark: one Table 1 cell and the whole table, today's code path against the baseline, side by side.

The baseline is the code path of commit ``335d27f`` (when issue 27 was filed, before the speed-ups
``4b77bd5`` and ``3139771``), frozen in ``benchmarks/table1_baseline.py``: every function the cell runs
per step (DUDC, the learner protocol, EMMP, the teacher, the reward and error rule, the loop,
``run_cells``) is a verbatim copy, so later changes to the package do not speed the baseline up; it
takes from the package only what runs once per call (tasks, streams, validation, constants). Both
paths run in this one process, alternating, so that load on the machine hits both alike; the table
gives the median of ``--repeats`` timings, in CPU time of the process (``time.process_time``, the
steadier on a shared machine, and the one the targets are judged on) and in wall time beside it,
with the load average before and after, and checks that both paths count the same steps.

Targets (the issue's): the cell D = 10, centre target, 0 % errors, 100 runs at least 2× faster than
the baseline, without slowing the whole table (18 cells × 100 runs).

Usage: ``python benchmarks/bench_table1_cell.py [--repeats 7] [--runs 100]``
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from table1_baseline import baseline_run_cells  # noqa: E402

from amd.core.task import TARGETS, Task  # noqa: E402
from amd.results.table1 import run_cells  # noqa: E402

CELL = [Task(dim=10, target="center", error_rate=0.0)]
TABLE = [[Task(dim=d, target=t, error_rate=p) for p in (0.0, 0.25) for t in TARGETS] for d in (2, 5, 10)]


def _timed(func) -> tuple[float, float, list]:
    """CPU time of this process and wall time of ``func()``, and its result."""
    cpu, wall = time.process_time(), time.perf_counter()
    out = func()
    return time.process_time() - cpu, time.perf_counter() - wall, out


def _load() -> str:
    try:
        return "/".join(f"{x:.1f}" for x in os.getloadavg()) + f" (1/5/15 min) on {os.cpu_count()} cores"
    except OSError:
        return "unknown"


def _steps(results: list) -> list[list[int]]:
    return [r.steps.tolist() for r in results]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--runs", type=int, default=100)
    args = parser.parse_args()
    paths = {"baseline": lambda tasks: baseline_run_cells(tasks, args.runs, 0),
             "today": lambda tasks: run_cells("dudc", tasks, args.runs, 0)}
    times: dict[tuple[str, str, str], list[float]] = {}
    steps: dict[tuple[str, str], list] = {}
    load_before = _load()
    for _ in range(args.repeats):
        for name, run in paths.items():  # alternate
            for key, job in (("cell", lambda: run(CELL)),
                             ("table", lambda: [r for tasks in TABLE for r in run(tasks)])):
                cpu, wall, out = _timed(job)
                times.setdefault((key, name, "cpu"), []).append(cpu)
                times.setdefault((key, name, "wall"), []).append(wall)
                steps[(key, name)] = _steps(out)
    same = all(steps[(k, "baseline")] == steps[(k, "today")] for k in ("cell", "table"))
    print(f"Table 1, baseline (benchmarks/table1_baseline.py, frozen at 335d27f) against today, median of "
          f"{args.repeats} alternating runs in one process")
    print(f"load average: {load_before} before, {_load()} after")
    print(f"{'measurement':<34}{'clock':>6}{'baseline (s)':>14}{'today (s)':>11}{'speed-up':>10}{'target':>8}")
    ok = same
    for key, label, target in (("cell", f"D = 10 centre 0 %, {args.runs} runs", 2.0),
                               ("table", f"18 cells x {args.runs} runs", 1.0)):
        for clock in ("cpu", "wall"):
            b = float(np.median(times[(key, "baseline", clock)]))
            a = float(np.median(times[(key, "today", clock)]))
            if clock == "cpu":  # the targets are judged on CPU time; wall time is shown beside it
                ok &= b / a >= target
            mark = ">= " + format(target, "g") + "x" if clock == "cpu" else ""
            print(f"{label if clock == 'cpu' else '':<34}{clock:>6}{b:>14.3f}{a:>11.3f}{b / a:>9.2f}x{mark:>8}")
    print(f"same steps in every run of both paths: {'yes' if same else 'NO'}")
    if not ok:
        print("targets missed (machines are noisy: rerun on a quiet machine before concluding)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
