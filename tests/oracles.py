"""Slow, obviously correct reference implementations the tests and benchmarks compare against."""

from __future__ import annotations

from typing import Any

import numpy as np

from amd.core.streams import stream
from amd.speech.klatt import _check_cascade

__all__ = ["tv_cascade_per_sample", "fig9_points_per_brain"]


def tv_cascade_per_sample(x: Any, sections: Any, frame_length: int) -> np.ndarray:
    """Reference implementation of :func:`tv_cascade`: the direct-form-I recursion sample by sample
    in plain Python (about 100 times slower; used by the tests and the benchmark)."""
    x, sections, length = _check_cascade(x, sections, frame_length)
    coeffs = sections.tolist()
    state = [[0.0, 0.0, 0.0, 0.0] for _ in range(sections.shape[1])]  # x1, x2, y1, y2
    out = np.empty(len(x))
    for i, value in enumerate(x.tolist()):
        frame = coeffs[i // length]
        for (b0, b1, b2, a1, a2), st in zip(frame, state):
            x1, x2, y1, y2 = st
            y = b0 * value + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2
            st[0], st[1], st[2], st[3] = value, x1, y, y1
            value = y
        out[i] = value
    return out


def fig9_points_per_brain(iterations: int = 600, runs: int = 10, seed: int = 0, context: str = "ear",
                          vowels: tuple[str, ...] = ("a", "e", "i", "o", "u"), learner: str = "dudc",
                          learner_config: Any = None, token_sd: float = 0.25, voice: str = "male",
                          judge: str = "hl", record: tuple[int, ...] = (), memory: str | None = None,
                          listener: Any = None) -> dict[str, Any]:
    """Reference implementation of :func:`amd.results.vowels.fig9_points`: each brain ticked alone to
    the end (``Brain.tick``, its listener hearing one point at a time), one after the other — the
    loop before the brains stepped in lockstep (used by the tests and ``benchmarks/bench_fig9.py``)."""
    from amd.teaching.brain import Brain
    from amd.teaching.vowel_teacher import VowelTeacher

    out: dict[str, Any] = {"vowels": tuple(vowels)}
    for vi, vowel in enumerate(vowels):
        points = np.empty((runs, iterations + 1, 10))
        n_states = np.empty(runs, dtype=np.int64)
        sounds = []
        for r in range(runs):
            rng = stream(seed, 9, vi, r)
            teacher = VowelTeacher({vowel: vowel}, voice=voice, token_sd=token_sd, judge=judge, rng=rng,
                                   listener=listener)
            brain = Brain(context=context, learner=learner, learner_config=learner_config, memory=memory, rng=rng)
            points[r, 0] = brain.rest_posture
            for n in range(1, iterations + 1):
                speak = r == 0 and n in record
                tick = brain.tick(teacher, vowel, speak=speak)
                points[r, n] = brain.learner(tick.state).point[0]
                if speak:
                    sounds.append(tick.sound)
            n_states[r] = brain.n_states
        out[vowel] = points
        out[f"{vowel}/target"] = teacher.target(vowel)
        out[f"{vowel}/states"] = n_states
        if record:
            out[f"{vowel}/sounds"] = np.array(sounds)
    return out
