"""Benchmark: teaching-panel click -> next attempt ready, server side (target <= 100 ms).

Measures, on the same machine in one run, each stage of a click of the teaching panel
(:mod:`amd.app.widgets`) over a DUDC session (:mod:`amd.teaching.session`):

* ``Session.reward`` — the learner's update (Eq. 1, step-size rule) and the next proposal;
* ``Session.audio`` — Klatt synthesis of the new attempt (``amd.speech.mouth``, 0.5 s at 16 kHz);
* ``audio_html`` — the WAV + base64 ``<audio autoplay>`` element sent to the browser;
* ``progress view`` — the F1–F2 / distance figure rendered to PNG, a new figure each click and one
  figure kept alive with its data updated (``ProgressView``, what the panel uses);
* a whole click, ``button.click()``, until the new ``<audio>`` is set (the attempt is *ready*: the
  browser gets it now) and until every widget is updated, with and without the progress view;
* saving and loading the session file.

Usage: ``python benchmarks/bench_session.py [--clicks N] [--history H]``. ``--history`` first gives
``H`` rewards so the progress view draws a realistic log. Prints a table (milliseconds).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from typing import Callable

import numpy as np

from amd.plots.teaching import ProgressView
from amd.teaching.session import Session
from amd.app.widgets import TeachingPanel, audio_html

BUDGET_MS = 100.0


def _times(fn: Callable[[], object], n: int) -> np.ndarray:
    out = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        fn()
        out[i] = (time.perf_counter() - t0) * 1e3
    return out


def _panel_clicks(panel: TeachingPanel, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Time ``n`` clicks: until the new audio is set, and until the click returns."""
    rng = np.random.default_rng(seed)
    stamp: list[float] = []
    panel.audio.observe(lambda change: stamp.append(time.perf_counter()), names="value")
    ready, total = np.empty(n), np.empty(n)
    labels = ("Good", "No reward", "Bad")
    for i in range(n):
        button = panel.buttons[labels[int(rng.integers(3))]]
        stamp.clear()
        t0 = time.perf_counter()
        button.click()
        t1 = time.perf_counter()
        ready[i], total[i] = (stamp[0] - t0) * 1e3, (t1 - t0) * 1e3
    return ready, total


def _row(name: str, ms: np.ndarray, budget: bool = False) -> str:
    verdict = ("yes" if np.percentile(ms, 95) <= BUDGET_MS else "NO") if budget else ""
    return (f"| {name:<44} | {np.median(ms):7.2f} | {np.percentile(ms, 95):7.2f} | {ms.max():7.2f} "
            f"| {verdict:^10} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clicks", type=int, default=200)
    parser.add_argument("--history", type=int, default=300)
    args = parser.parse_args()
    n = args.clicks

    session = Session(target="a", seed=0)
    session.follow_hint(args.history)
    session.audio()  # warm up imports and caches
    rewards = np.random.default_rng(1).integers(-1, 2, size=n)
    it = iter(rewards)
    t_reward = _times(lambda: session.reward(int(next(it))), n)
    t_audio = _times(lambda: session._mouth().speak_normalized(session.attempt, duration=session.duration), n)
    sound = session.audio()
    t_html = _times(lambda: audio_html(sound, session.sample_rate, autoplay=True, label="x"), n)
    t_plot_new = _times(lambda: ProgressView().png_of(session), max(10, n // 10))
    view = ProgressView()
    t_plot = _times(lambda: view.png_of(session), max(20, n // 5))

    fast = TeachingPanel(session=Session(target="a", seed=0), progress=False)
    fast.session.follow_hint(args.history)
    fast.refresh(autoplay=False)
    fast_ready, fast_total = _panel_clicks(fast, n, 2)
    full = TeachingPanel(session=Session(target="a", seed=0), progress=True)
    full.session.follow_hint(args.history)
    full.refresh(autoplay=False)
    m = max(20, n // 5)
    full_ready, full_total = _panel_clicks(full, m, 3)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.npz"
        t_save = _times(lambda: session.save(path), 20)
        t_load = _times(lambda: Session.load(path), 20)
        size_kb = path.stat().st_size / 1024

    print(f"Teaching panel, server side: {n} clicks ({m} with the progress view) after {args.history} "
          f"rewards; DUDC, D = 10, 0.5 s of sound at 16 kHz. Milliseconds.\n")
    print(f"| {'stage':<44} | {'median':>7} | {'p95':>7} | {'max':>7} | p95 <= {BUDGET_MS:.0f} |")
    print(f"|{'-' * 46}|{'-' * 9}|{'-' * 9}|{'-' * 9}|{'-' * 12}|")
    print(_row("Session.reward (learn + propose)", t_reward))
    print(_row("Session.audio (Klatt synthesis, 0.5 s)", t_audio))
    print(_row("audio_html (WAV + base64 <audio>)", t_html))
    print(_row("progress view, new figure each click -> PNG", t_plot_new))
    print(_row("progress view, kept figure updated -> PNG", t_plot))
    print(_row("click -> next attempt ready (no progress)", fast_ready, budget=True))
    print(_row("click -> all widgets updated (no progress)", fast_total))
    print(_row("click -> next attempt ready (with progress)", full_ready, budget=True))
    print(_row("click -> all widgets updated (with progress)", full_total))
    print(_row(f"Session.save ({session.iteration} rewards, {size_kb:.0f} kB)", t_save))
    print(_row(f"Session.load ({session.iteration} rewards)", t_load))


if __name__ == "__main__":
    main()
