"""Benchmark of the ear [JW03, Sec. 5.3]: milliseconds of computation per second of audio.

Target (issue 5): the ear ≤ 2 ms per second of 16 kHz audio (100 frames of 20 ms, 10 ms hop).
Measured side by side in one run: LPC cepstra and MFCC of this package, and the MFCC of
``python_speech_features`` (an independent reference implementation, when installed), on the same
signal (a Klatt-mouth vowel, 1 s). Each figure is the best of ``--repeat`` rounds of ``--number``
calls (the minimum is the least disturbed by other load on the machine).

Usage::

    python benchmarks/bench_ear.py [--number 20] [--repeat 15]
"""

from __future__ import annotations

import argparse
import sys
import timeit

import numpy as np

from amd.speech.ear import Ear
from amd.speech.mouth import Mouth

TARGET_MS = 2.0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--number", type=int, default=20)
    parser.add_argument("--repeat", type=int, default=15)
    args = parser.parse_args(argv)
    fs = 16000
    signal = Mouth(fs=fs).speak_normalized(np.full(10, 0.5), duration=1.0)
    seconds = len(signal) / fs
    cases = {"ear LPC cepstra (order 12, c1-c12)": Ear(kind="lpc").features,
             "ear MFCC (26 mel filters, c1-c12)": Ear(kind="mfcc").features}
    try:
        import python_speech_features as psf

        cases["python_speech_features.mfcc (reference)"] = lambda x: psf.mfcc(
            x, fs, winlen=0.02, winstep=0.01, numcep=13, nfilt=26, nfft=512, winfunc=np.hamming)
    except ImportError:
        pass
    results = {}
    for name, fn in cases.items():
        fn(signal)  # warm up (caches, imports)
        best = min(timeit.repeat(lambda: fn(signal), number=args.number, repeat=args.repeat)) / args.number
        results[name] = 1e3 * best / seconds
    ref = results.get("python_speech_features.mfcc (reference)")
    print(f"Ear benchmark: {seconds:.1f} s of audio at {fs} Hz, {Ear().n_frames(len(signal))} frames; "
          f"target <= {TARGET_MS} ms per second of audio")
    print(f"{'implementation':<42} {'ms / s audio':>12} {'x real time':>12} {'vs psf':>8} {'target':>7}")
    for name, ms in results.items():
        ratio = f"{ref / ms:.2f}x" if ref and "reference" not in name else "-"
        ok = "-" if "reference" in name else ("ok" if ms <= TARGET_MS else "MISS")
        print(f"{name:<42} {ms:>12.3f} {1e3 / ms:>12.0f} {ratio:>8} {ok:>7}")
    misses = [n for n, ms in results.items() if "reference" not in n and ms > TARGET_MS]
    return 1 if misses else 0


if __name__ == "__main__":
    sys.exit(main())
