"""Benchmark: what a process that reads notebooks pays at import, with and without jsonschema's optional
``rfc3987_syntax`` import (``amd.app.lean_imports``), side by side.

Each round starts two fresh interpreters, one of each, that import what a chapter's interpreter and the
app's server import (``papermill``, ``voila.app``); the figure is the CPU seconds of each
(``resource.getrusage`` of the children), median and least over ``--repeats`` alternating rounds, so that
load on the machine hits both alike. Target: at least 1.5 s less per process.

Usage: ``python benchmarks/bench_imports.py [--repeats 5]``. Exits 1 if the target is missed.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys

import numpy as np

TARGET_SECONDS = 1.5
IMPORTS = "import papermill, voila.app"
PATHS = {"plain": IMPORTS,
         "lean": "from amd.app.lean_imports import skip_iri_parser; skip_iri_parser(); " + IMPORTS}


def _cpu_of(code: str) -> float:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-c", code], check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    times: dict[str, list[float]] = {name: [] for name in PATHS}
    for _ in range(args.repeats):
        for name, code in PATHS.items():
            times[name].append(_cpu_of(code))
    print(f"CPU seconds of a fresh interpreter that runs {IMPORTS!r}, {args.repeats} alternating rounds")
    print(f"{'path':8s} {'median':>8s} {'least':>8s}")
    for name, t in times.items():
        print(f"{name:8s} {np.median(t):8.2f} {min(t):8.2f}")
    saved = float(np.median(times["plain"]) - np.median(times["lean"]))
    print(f"saved per process: {saved:.2f} s (target >= {TARGET_SECONDS} s: {'met' if saved >= TARGET_SECONDS else 'NOT met'})")
    return 0 if saved >= TARGET_SECONDS else 1


if __name__ == "__main__":
    raise SystemExit(main())
