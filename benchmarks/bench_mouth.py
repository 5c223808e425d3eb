"""Benchmark of the Klatt mouth [JW03, Sec. 5.1]: milliseconds of computation per second of audio.

Target (issue 5): 1 s of 16 kHz audio with parameters updated every 5 ms in <= 10 ms (>= 100x real
time). The whole synthesis is timed (HL checks, HL -> Klatt mapping, KLGLOTT88 source, aspiration,
tilt, cascade, radiation). Three filter implementations of the same direct-form-I recursion
(every section carries its own past inputs and outputs across coefficient changes) run side by side
on the same utterances, swapped in for ``amd.speech.mouth.tv_cascade``:

* ``tv_cascade`` (the package): frames vectorised (FFT zero-state response + a 2-number state
  passed from frame to frame); a section whose coefficients never change is one ``lfilter`` call;
* per-frame ``scipy.signal.lfilter`` with the state rebuilt for the new coefficients by
  ``scipy.signal.lfiltic`` from the carried samples (one call per section and frame);
* the naive per-sample Python loop (``tv_cascade_per_sample``, the tests' oracle).

Three utterances of 1 s: a steady vowel /ɑ/ (``Mouth.speak``); a diphthong /ɑ/ -> /i/ whose f0 and
f1-f4 change every 5 ms; and a worst case in which all ten HL parameters change every frame (so every
section, nasal pair and tilt included, is time-varying). Each figure is the best of ``--repeat``
rounds (the minimum is the least disturbed by other load). The largest difference from the
per-sample oracle is printed too.

Usage::

    python benchmarks/bench_mouth.py [--number 10] [--repeat 7]
"""

from __future__ import annotations

import argparse
import sys
import timeit
from pathlib import Path
from typing import Any, Callable
from unittest import mock

import numpy as np
from scipy.signal import lfilter, lfiltic

import amd.speech.mouth as mouth_module
from amd.data import vowel_targets
from amd.speech.mouth import HL_NAMES, Mouth, tv_cascade

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from oracles import tv_cascade_per_sample  # noqa: E402  (the tests' slow reference)

TARGET_MS = 10.0


def tv_cascade_lfilter_per_frame(x: Any, sections: Any, frame_length: int) -> np.ndarray:
    """The same recursion with one ``lfilter`` call per section and frame, its initial state built
    by ``lfiltic`` from the section's last two inputs and outputs."""
    x = np.asarray(x, dtype=float)
    sections = np.asarray(sections, dtype=float)
    signal = x
    for s in range(sections.shape[1]):
        out = np.empty_like(signal)
        for f in range(len(sections)):
            b0, b1, b2, a1, a2 = sections[f, s]
            lo, hi = f * frame_length, min((f + 1) * frame_length, len(signal))
            past_x = signal[max(0, lo - 2):lo][::-1]
            past_y = out[max(0, lo - 2):lo][::-1]
            zi = lfiltic([b0, b1, b2], [1.0, a1, a2], past_y, past_x)
            out[lo:hi], _ = lfilter([b0, b1, b2], [1.0, a1, a2], signal[lo:hi], zi=zi)
        signal = out
    return signal


IMPLEMENTATIONS: dict[str, Callable[..., np.ndarray]] = {
    "tv_cascade (package, vectorised frames)": tv_cascade,
    "per-frame lfilter + lfiltic": tv_cascade_lfilter_per_frame,
    "per-sample Python loop (oracle)": tv_cascade_per_sample,
}


def utterances(mouth: Mouth) -> dict[str, Callable[[], np.ndarray]]:
    targets = vowel_targets()
    a = np.array([targets["ɑ"][k] for k in HL_NAMES])
    i = np.array([targets["i"][k] for k in HL_NAMES])
    frames = int(round(1.0 * mouth.fs / mouth.frame_length))
    w = np.linspace(0.0, 1.0, frames)[:, None]
    glide = a + (i - a) * w
    wild = glide.copy()
    wild[:, 5:] = np.array([4.0, 100.0, 100.0, 0.0, 0.0]) + np.array([8.0, -60.0, -40.0, 25.0, 80.0]) * w
    return {"steady /ɑ/": lambda: mouth.speak(targets["ɑ"], duration=1.0),
            "glide /ɑ/->/i/ (f0, f1-f4 vary)": lambda: mouth.speak_trajectory(glide),
            "all 10 HL vary every frame": lambda: mouth.speak_trajectory(wild)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--number", type=int, default=10)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args(argv)
    mouth = Mouth()
    cases = utterances(mouth)
    reference = {}
    with mock.patch.object(mouth_module, "tv_cascade", tv_cascade_per_sample):
        for case, speak in cases.items():
            reference[case] = speak()
    seconds = len(next(iter(reference.values()))) / mouth.fs
    rows = []
    for impl, cascade in IMPLEMENTATIONS.items():
        slow = cascade is not tv_cascade
        number, repeat = (1, 3) if slow else (args.number, args.repeat)
        with mock.patch.object(mouth_module, "tv_cascade", cascade):
            for case, speak in cases.items():
                out = speak()  # warm up
                best = min(timeit.repeat(speak, number=number, repeat=repeat)) / number
                diff = float(np.max(np.abs(out - reference[case])))
                rows.append((impl, case, 1e3 * best / seconds, diff))
    oracle = {case: ms for impl, case, ms, _ in rows if impl.startswith("per-sample")}
    print(f"Mouth benchmark: {seconds:.1f} s of audio at {mouth.fs} Hz, parameters every "
          f"{1e3 * mouth.frame_length / mouth.fs:g} ms; target <= {TARGET_MS:g} ms per second of audio")
    print(f"{'filter implementation':<40} {'utterance':<33} {'ms / s':>8} {'x real time':>11} "
          f"{'vs loop':>8} {'max |diff|':>10} {'target':>6}")
    misses = 0
    for impl, case, ms, diff in rows:
        chosen = impl.startswith("tv_cascade")
        ok = ("ok" if ms <= TARGET_MS else "MISS") if chosen else "-"
        misses += ok == "MISS"
        print(f"{impl:<40} {case:<33} {ms:>8.2f} {1e3 / ms:>11.0f} {oracle[case] / ms:>7.1f}x "
              f"{diff:>10.1e} {ok:>6}")
    return 1 if misses else 0


if __name__ == "__main__":
    sys.exit(main())
