"""What the side-by-side benchmarks share (``benchmarks/bench_cma.py``): a learner's baseline and
today's class run side by side in one process.

- :func:`registered` puts a baseline class under a learner's name in the registry for a while (in this
  process only), so that a result function (``noisy_cube``, ``compare_learners``) runs it.
- :func:`per_step` times steps of both classes on copies of the same warmed-up learner and teacher,
  alternating, and checks that they propose the same attempts.
- :func:`call_twice` times a result function with the baseline registered, then with today's class,
  and checks that both give the same rows.
"""

from __future__ import annotations

import contextlib
import time
from typing import Any, Callable, Iterator

import numpy as np

from amd.algorithms import registry
from amd.core.loop import step
from amd.core.teacher import NoisySyntheticTeacher

__all__ = ["registered", "per_step", "call_twice"]


@contextlib.contextmanager
def registered(name: str, cls: type) -> Iterator[None]:
    """Register ``cls`` as learner ``name`` for the duration (the baseline, in this process only)."""
    spec = registry.LEARNERS[name]
    registry.LEARNERS[name] = registry.LearnerSpec(cls, spec.default, spec.in_table1, spec.summary)
    try:
        yield
    finally:
        registry.LEARNERS[name] = spec


def _warm(cls: type, runs: int, dim: int, warm: int, centred: bool) -> tuple[object, NoisySyntheticTeacher]:
    """A learner of ``cls`` and a noisy synthetic teacher (15 %, 25 % lapses) after ``warm`` steps."""
    rng = np.random.default_rng(1)
    start = np.full(dim, 0.5) if centred else rng.random((runs, dim))
    lrn = cls(dim, runs, rng=2, start=start)
    teacher = NoisySyntheticTeacher(rng.random((runs, dim)), 0.15, error_rate=np.full(runs, 0.25),
                                    fallback_radius=np.zeros(runs), rng=3)
    for _ in range(warm):
        step(lrn, teacher)
    return lrn, teacher


def per_step(baseline: type, today: type, runs: int, dim: int, repeats: int, warm: int, steps: int,
             centred: bool = False) -> tuple[float, float, bool]:
    """Median ms per step of ``baseline`` and ``today`` (each the mean of ``steps`` steps, ``repeats``
    times, alternating) and whether they proposed the same attempts, bit for bit."""
    paths = {"baseline": _warm(baseline, runs, dim, warm, centred), "today": _warm(today, runs, dim, warm, centred)}
    times: dict[str, list[float]] = {k: [] for k in paths}
    attempts: dict[str, list[np.ndarray]] = {k: [] for k in paths}
    for _ in range(repeats):
        for name, (lrn, teacher) in paths.items():
            start = time.perf_counter()
            for _ in range(steps):
                attempts[name].append(step(lrn, teacher).attempt)
            times[name].append((time.perf_counter() - start) / steps * 1e3)
    same = all(np.array_equal(a, b) for a, b in zip(attempts["baseline"], attempts["today"]))
    return float(np.median(times["baseline"])), float(np.median(times["today"])), same


def call_twice(name: str, baseline: type, call: Callable[..., Any], **kwargs: Any) -> tuple[float, float, bool]:
    """Seconds of ``call([name], **kwargs)`` with ``baseline`` registered as ``name``, then with the
    registry's own class, and whether both returned the same rows."""
    start = time.perf_counter()
    with registered(name, baseline):
        before = call([name], **kwargs)
    middle = time.perf_counter()
    after = call([name], **kwargs)
    return middle - start, time.perf_counter() - middle, before == after
