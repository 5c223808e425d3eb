"""Soak: 10^5 random rewards for every learner, without NaN, freeze or memory growth (issue #12).

For each learner of a teaching session (``dudc``, ``hcgs``, ``es``, ``es-confirm``, ``cma``,
``bisect``; one run of the 10-D cube, as in the app) it gives ``--steps`` seeded uniform random
rewards and checks after every block of 1 000 steps that

* every attempt and reference point is finite and inside ``[0, 1]^10`` and the learner's own
  invariants hold (``check_state``: step bounds, ``‖C‖ = 1``, counters, ...);
* the learner is not frozen: the attempts of the block are not all the same point;
* memory does not grow: the process's resident size over the second half of the run grows by less
  than ``--max-growth-mb`` (tracemalloc would slow the run down too much; RSS is what a user sees).

The rewards are random, not a teacher's, so this is about robustness, not learning. Prints one row
per learner; exits 1 if any check failed.

Usage: ``python benchmarks/bench_soak.py [--steps 100000] [--learners dudc,cma] [--seed 0]``.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import psutil

from amd.algorithms.registry import make_learner

LEARNERS = ("dudc", "hcgs", "es", "es-confirm", "cma", "bisect")
BLOCK = 1000


def soak(name: str, steps: int, seed: int) -> dict[str, object]:
    """Run one learner for ``steps`` random rewards; return the table row."""
    rng = np.random.default_rng(seed)
    lrn = make_learner(name, 10, 1, np.random.default_rng(seed + 1), np.full(10, 0.5), None)
    proc = psutil.Process()
    problems: list[str] = []
    rss_half = None
    t0 = time.perf_counter()
    for block in range(steps // BLOCK):
        attempts = np.empty((BLOCK, 10))
        rewards = rng.integers(-1, 2, BLOCK)
        for i in range(BLOCK):
            attempts[i] = lrn.propose()[0]
            lrn.learn(rewards[i:i + 1])
        point = lrn.point
        if not (np.all(np.isfinite(attempts)) and np.all((attempts >= 0) & (attempts <= 1))
                and np.all(np.isfinite(point))):
            problems.append(f"non-finite or outside the cube in block {block}")
        try:
            lrn.check_state()
        except ValueError as exc:
            problems.append(f"block {block}: {exc}")
        if np.all(attempts == attempts[0]):
            problems.append(f"frozen in block {block}")
        if block == steps // BLOCK // 2:
            rss_half = proc.memory_info().rss
        if len(problems) > 3:
            break
    seconds = time.perf_counter() - t0
    growth = (proc.memory_info().rss - (rss_half or proc.memory_info().rss)) / 2**20
    step = lrn.step_length
    return {"learner": name, "steps": steps, "seconds": seconds, "us_per_step": 1e6 * seconds / steps,
            "final_step": "-" if step is None else f"{float(step[0]):.3g}", "rss_growth_mb": growth,
            "problems": "; ".join(problems[:3]) or "none"}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--learners", default=",".join(LEARNERS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-growth-mb", type=float, default=20.0)
    args = parser.parse_args(argv)
    rows = [soak(name, args.steps, args.seed) for name in args.learners.split(",")]
    print(f"{'learner':<11} {'steps':>7} {'seconds':>8} {'us/step':>8} {'final d':>8} {'RSS +MB':>8}  problems")
    failed = False
    for r in rows:
        bad = r["problems"] != "none" or r["rss_growth_mb"] > args.max_growth_mb
        failed |= bad
        print(f"{r['learner']:<11} {r['steps']:>7} {r['seconds']:>8.1f} {r['us_per_step']:>8.0f} "
              f"{r['final_step']:>8} {r['rss_growth_mb']:>8.1f}  {r['problems']}")
    if failed:
        print("soak: FAILED (see problems / RSS growth above)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
