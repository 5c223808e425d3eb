"""Benchmark: the run loop of Table 1 against the code before the restructuring, side by side.

Two measurements, each printed as a table (speed is never asserted in the tests):

1. **New loop against the old one** (issue 10): the full Table 1 (18 cells × 100 runs) and a single
   D = 10 cell (centre, error-free, 100 runs), timed in fresh interpreters that alternate between this
   tree and a git worktree of the commit before the change (``--base``, default the last commit of the
   flat layout). Targets: full table ≥ 1.5× faster, the D = 10 cell ≥ 2× faster. The two trees must
   print the same table (checked: the restructuring changed no number).
2. **Batched against a per-run loop** (issue 2): every run as its own batch of one. Target ≥ 20× per run;
   full Table 1 ≤ 5 s.

Usage: ``python benchmarks/bench_table1.py [--base REV] [--repeats 5] [--loop-runs 20]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: The last commit of the flat layout (before "One house"), where Table 1 lived in amd.experiments.
BASE = "73cc446"

# Runs inside a fresh interpreter of either tree; prints {"full": s, "cell": s, "table": rows}.
_PROBE = r"""
import json, os, sys, time
if os.path.exists("amd/experiments.py"):  # the flat layout before the restructuring
    from amd.experiments import Task, run_cells, table1
else:  # (an editable install would find amd.results of the other tree: decide by the files)
    from amd.results.table1 import run_cells, table1
    from amd.core.task import Task
assert os.path.dirname(__import__("amd").__file__) == os.path.abspath("amd")
t0 = time.perf_counter(); rows = table1(runs=100, seed=0); full = time.perf_counter() - t0
t0 = time.perf_counter(); run_cells("dudc", [Task(dim=10, target="center")], 100, 0); cell = time.perf_counter() - t0
print(json.dumps({"full": full, "cell": cell, "table": [[r["dim"], r["error_rate"], r["target"], r["mean_steps"]] for r in rows]}))
"""


def _probe(tree: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run([sys.executable, "-c", _PROBE], cwd=tree, env=env, capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout)


def _worktree(rev: str, where: Path) -> Path:
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-f", str(where), rev],
                   check=True, capture_output=True)
    return where


def compare_with_base(rev: str, repeats: int) -> bool:
    with tempfile.TemporaryDirectory(prefix="amd-base-") as tmp:
        base = _worktree(rev, Path(tmp) / "base")
        try:
            times: dict[str, dict[str, list[float]]] = {"before": {"full": [], "cell": []},
                                                        "after": {"full": [], "cell": []}}
            tables = {}
            for _ in range(repeats):  # alternate, so that load on the machine hits both alike
                for name, tree in (("before", base), ("after", ROOT)):
                    res = _probe(tree)
                    times[name]["full"].append(res["full"])
                    times[name]["cell"].append(res["cell"])
                    tables[name] = res["table"]
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)],
                           capture_output=True)
    same = tables["before"] == tables["after"]
    print(f"new run loop against {rev} (median of {repeats}, alternating fresh interpreters)")
    print(f"{'measurement':<34}{'before (s)':>12}{'after (s)':>12}{'speed-up':>10}{'target':>9}")
    ok = same
    for key, label, target in (("full", "full Table 1, 18 cells x 100 runs", 1.5),
                               ("cell", "one D = 10 cell, 100 runs", 2.0)):
        b, a = float(np.median(times["before"][key])), float(np.median(times["after"][key]))
        ok &= b / a >= target
        print(f"{label:<34}{b:>12.3f}{a:>12.3f}{b / a:>9.2f}x{'>= ' + str(target) + 'x':>9}")
    print(f"same Table 1 from both trees: {'yes' if same else 'NO'}\n")
    return ok


def batched_against_loop(loop_runs: int) -> bool:
    from amd.core.task import TARGETS, Task
    from amd.results.table1 import run_cells, table1

    start = time.perf_counter()
    table1(runs=100, seed=0)
    batched = time.perf_counter() - start
    start = time.perf_counter()
    for dim in (2, 5, 10):
        for p in (0.0, 0.25):
            for target in TARGETS:
                for i in range(loop_runs):
                    run_cells("dudc", [Task(dim=dim, target=target, error_rate=p)], runs=1, seed=7919 * i)
    loop = time.perf_counter() - start
    per_batch, per_loop = batched / (18 * 100), loop / (18 * loop_runs)
    print(f"{'method':<26}{'cells x runs':>14}{'wall (s)':>12}{'ms per run':>12}")
    print(f"{'batched':<26}{'18 x 100':>14}{batched:>12.2f}{1e3 * per_batch:>12.3f}")
    print(f"{'per-run loop':<26}{'18 x ' + str(loop_runs):>14}{loop:>12.2f}{1e3 * per_loop:>12.3f}")
    print(f"speed-up per run (loop / batched): {per_loop / per_batch:.1f}x   (target >= 20x); "
          f"full Table 1 batched: {batched:.2f} s   (target <= 5 s)")
    return per_loop / per_batch >= 20 and batched <= 5


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", default=BASE, help="git revision to compare against")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--loop-runs", type=int, default=20, help="runs per cell for the per-run loop")
    args = parser.parse_args()
    ok = compare_with_base(args.base, args.repeats)
    ok &= batched_against_loop(args.loop_runs)
    if not ok:
        print("targets missed (machines are noisy: rerun on a quiet machine before concluding)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
