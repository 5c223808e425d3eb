"""Benchmark: Chapter 13's noisy cube with glibc's heap kept, against the default, side by side.

The learners' steps allocate and free arrays of a few hundred kB to a few MB many thousand times. With
glibc's default settings the top of the heap is given back to the system after such frees and taken
again at the next allocation, each page of it faulted in and zeroed by the kernel. For PBO in the
noisy cube that is about a fifth of its CPU time on this machine (``perf``: a fifth of the samples in
the kernel's page-fault path; 2.1 s of system time in 9.5 s for ``pbo`` below, quiet machine, against
0.1 s padded: 1.27x); the bisection and the listener's hearing allocate less and gain nothing
measurable. ``MALLOC_TOP_PAD_`` (bytes glibc keeps at the top of the heap; 4 MiB already removes most
of it) removes that cost, without a larger peak memory (the same maximum resident size); it changes
no number, only where memory comes from.

An environment variable acts when a process starts, so each measurement runs in a child process:
the workload once with the default and once with ``MALLOC_TOP_PAD_`` (``--pad`` MiB, 64 by default),
alternating, ``--repeats`` times; the table gives the median and the least of the children's CPU
times (user + system, which the page faults fall in; on a shared machine single runs scatter by a
third) and checks that both settings give the same rows.

Workloads (``--size small``, a minute or two per setting; ``--size book`` Chapter 10's size of each):

- ``pbo``: :func:`amd.results.listening.noisy_cube` for PBO at D = 10 (10 runs per cell, cap 1 000);
- ``bisect``: the same for Gaussian bisection (20 runs per cell, cap 3 000);
- ``sweep``: :func:`amd.results.listening.taught_rewards` for the (1+1)-ES by ear (5 cells × 10 runs,
  cap 600), where the listener's hearing dominates.

Usage: ``python benchmarks/bench_allocator.py [--repeats 3] [--pad 64] [--only pbo,bisect,sweep]
[--size small|book]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

#: Each workload: the code a child runs (it leaves its rows, JSON-serialisable, in ``rows``), per size.
WORKLOADS = {
    "pbo": {"small": "noisy_cube(['pbo'], runs=10, dims=(10,), cap=1000)",
            "book": "noisy_cube(['pbo'], runs=50, dims=(10,), cap=10_000)"},
    "bisect": {"small": "noisy_cube(['bisect'], runs=20, dims=(10,), cap=3000)",
               "book": "noisy_cube(['bisect'], runs=50, dims=(10,), cap=10_000)"},
    "sweep": {"small": "[a.tolist() for a in taught_rewards('es', [dict(vowel=v, protocol='fixed', lapse=0.1, "
                       "noise=1.0) for v in 'aeiou'], 10, cap=600)]",
              "book": "[a.tolist() for a in taught_rewards('es', [dict(vowel=v, protocol=p, lapse=l, noise=n) "
                      "for v in 'aeiou' for p in ('fixed', 'shaping') for l in (0.0, 0.1, 0.25) for n in (1.0, 2.0)], "
                      "20)]"},
}

_CHILD = """
import json, resource, sys
from amd.results.listening import noisy_cube, taught_rewards
rows = {code}
use = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({{"user": use.ru_utime, "sys": use.ru_stime, "rows": rows}}))
"""


def _child(code: str, pad: int | None) -> dict:
    """Run ``code`` in a fresh interpreter (``MALLOC_TOP_PAD_`` set to ``pad`` bytes, or unset)."""
    env = {k: v for k, v in os.environ.items() if k != "MALLOC_TOP_PAD_"}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH", "")]))
    if pad is not None:
        env["MALLOC_TOP_PAD_"] = str(pad)
    out = subprocess.run([sys.executable, "-c", _CHILD.format(code=code)], env=env, check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--pad", type=int, default=64, help="MALLOC_TOP_PAD_ in MiB")
    parser.add_argument("--only", default=",".join(WORKLOADS))
    parser.add_argument("--size", choices=("small", "book"), default="small")
    args = parser.parse_args(argv)
    pad = args.pad << 20
    print(f"glibc's default heap against MALLOC_TOP_PAD_={pad} ({args.pad} MiB), child processes alternating, "
          f"median CPU s (user + sys) of {args.repeats}; load {'/'.join(f'{x:.1f}' for x in os.getloadavg())}")
    print(f"{'workload':<10}{'default':>10}{'(least)':>9}{'(sys)':>7}{'padded':>10}{'(least)':>9}{'(sys)':>7}"
          f"{'speed-up':>10}{'same':>6}")
    ok = True
    for name in args.only.split(","):
        code = WORKLOADS[name][args.size]
        runs: dict[str, list[dict]] = {"default": [], "padded": []}
        for _ in range(args.repeats):
            runs["default"].append(_child(code, None))
            runs["padded"].append(_child(code, pad))
        cpu = {k: float(np.median([r["user"] + r["sys"] for r in v])) for k, v in runs.items()}
        least = {k: min(r["user"] + r["sys"] for r in v) for k, v in runs.items()}
        sys_time = {k: float(np.median([r["sys"] for r in v])) for k, v in runs.items()}
        same = all(r["rows"] == runs["default"][0]["rows"] for v in runs.values() for r in v)
        ok &= same
        print(f"{name:<10}" + "".join(f"{cpu[k]:>10.2f}{least[k]:>9.2f}{sys_time[k]:>7.2f}" for k in runs)
              + f"{cpu['default'] / cpu['padded']:>9.2f}x{'yes' if same else 'NO':>6}", flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
