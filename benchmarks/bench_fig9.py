"""Benchmark: Fig. 9's brains stepped in lockstep against each brain ticked alone (Chapters 6, 10).

:func:`amd.results.vowels.fig9_points` ticks every run × vowel of a call together
(:func:`amd.teaching.brain.tick_together`): each brain's own work (hearing the teacher, its memory,
its learner) is done brain by brain, but the listeners hear all the brains' attempts in one batch
(:func:`amd.teaching.listener.hear_together`: one synthesis of the held postures and one LPC for
all). The baseline is the loop before, each brain ticked alone to the end, its listener hearing one
point at a time (``tests/oracles.py``: ``fig9_points_per_brain``). Both run in this one process,
alternating, at ``--iterations`` ticks, ``--runs`` runs and all five vowels, for two teachers:

* the listener, as Chapter 10's Fig. 9 by ear calls it (the session's learner, the shaping listener,
  untrained limens);
* the paper's synthetic teacher (``judge="hl"``, DUDC), which has nothing to hear: lockstep must not
  cost it time.

Targets: both give the same points, targets, states and recorded sounds, bit for bit; the listener's
call is at least :data:`LISTENER_SPEEDUP` times faster in lockstep; the synthetic teacher's at least
:data:`HL_SPEEDUP` times (no slower, up to noise). Each time is the best of ``--repeat`` rounds; the
targets are read on CPU seconds, which other work on a shared machine stretches less than the wall
time (both are printed).

Usage::

    python benchmarks/bench_fig9.py [--iterations 100] [--runs 4] [--repeat 1]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from oracles import fig9_points_per_brain  # noqa: E402  (the tests' plain loop)

from amd.algorithms.registry import SESSION_LEARNER  # noqa: E402
from amd.results.vowels import fig9_points  # noqa: E402

LISTENER_SPEEDUP = 1.8
HL_SPEEDUP = 0.85
#: The two calls: as Chapter 10's Fig. 9 by ear makes them (amd.results.listening.FIG9_TEACHERS).
CALLS: dict[str, tuple[dict[str, Any], float]] = {
    "listener (Fig. 9 by ear)": (dict(learner=SESSION_LEARNER, judge="listener",
                                      listener=dict(protocol="shaping", listener="untrained")), LISTENER_SPEEDUP),
    "synthetic teacher (hl)": (dict(learner="dudc", judge="hl"), HL_SPEEDUP),
}


def _same(a: dict[str, Any], b: dict[str, Any]) -> bool:
    return list(a) == list(b) and all(a[k] == b[k] if k == "vowels" else np.array_equal(a[k], b[k]) for k in a)


def _timed(fn: Callable[..., dict[str, Any]], **kw: Any) -> tuple[np.ndarray, dict[str, Any]]:
    """Wall and CPU seconds of one call, and what it returned."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn(**kw)
    return np.array([time.perf_counter() - t0, time.process_time() - c0]), out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=100)
    parser.add_argument("--runs", type=int, default=4)
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args(argv)
    fig9_points(2, 1, vowels=("a",), judge="listener")  # warm up (imports, scipy.signal, the ear)
    print(f"fig9_points({args.iterations} iterations, {args.runs} runs, 5 vowels), best of {args.repeat}, "
          "side by side in one process")
    print(f"{'teacher':<26}{'per brain s':>16}{'lockstep s':>16}{'speed-up':>16}{'target':>8}{'same':>6}")
    print(f"{'':<26}{'wall   cpu':>16}{'wall   cpu':>16}{'wall   cpu':>16}{'(cpu)':>8}")
    ok = True
    for name, (kw, target) in CALLS.items():
        base = np.full(2, np.inf)
        fast = np.full(2, np.inf)
        same = True
        for _ in range(args.repeat):  # alternating, so that a slow spell of the machine hits both
            t, want = _timed(fig9_points_per_brain, iterations=args.iterations, runs=args.runs, record=(1,), **kw)
            base = np.minimum(base, t)
            t, got = _timed(fig9_points, iterations=args.iterations, runs=args.runs, record=(1,), **kw)
            fast = np.minimum(fast, t)
            same &= _same(got, want)
        ratio = base / fast
        met = same and ratio[1] >= target
        ok &= met
        print(f"{name:<26}{base[0]:9.2f}{base[1]:7.2f}{fast[0]:9.2f}{fast[1]:7.2f}{ratio[0]:8.2f}x{ratio[1]:6.2f}x"
              f"{target:7.2f}x{'yes' if same else 'NO':>6}")
    print("all targets met" if ok else "target missed")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
