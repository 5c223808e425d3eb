"""Benchmark: the same work on two builds of CPython 3.11, side by side — why the Makefile makes the
virtualenv from Debian's ``/usr/bin/python3.11`` when it can.

Debian builds its interpreter with profile-guided and link-time optimisation; pyenv's default build
(the ``python3.11`` first on the PATH of the project's machines) has neither. Each round starts one
fresh child of each interpreter on this virtualenv's packages (the same files: ``PYTHONPATH`` is this
environment's ``site-packages`` and the repository), alternating, and each child runs one workload:

* ``pure Python`` — a loop of integer arithmetic, a dict and a list comprehension (no NumPy);
* ``session rewards`` — 1 000 rewards to an HCGS session (:mod:`amd.teaching.session`, Chapter 7): the
  learner's update and proposal, the Klatt mouth and the ear, many small NumPy calls;
* ``robot lesson`` — three robots taught /a/ in lockstep by the scripted person, 60 rewards
  (:class:`amd.teaching.classroom.Classroom`, Chapter 11).

The figure is each child's CPU seconds (``resource.getrusage`` of the children), median over
``--repeats`` rounds; each child also prints a digest of what it computed, and the two interpreters
must agree on every one (the same numbers on either). Target: on the book's two workloads, the
interpreter the Makefile prefers needs at most 95 % of the other's CPU time.

Usage: ``python benchmarks/bench_interpreter.py [--repeats 3] [--other PATH]`` (``--other``: the
interpreter to compare with; default the first ``python3.11`` on the PATH that is not this one's
base and not a pyenv shim, else pyenv's newest 3.11). Exits 1 if the target is missed, 0 with a note if there is only one
interpreter to run.
"""

from __future__ import annotations

import argparse
import glob
import os
import resource
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TARGET_RATIO = 0.95
DEBIAN = "/usr/bin/python3.11"

WORKLOADS = {
    "pure Python": """
s, d = 0, {}
for i in range(2_000_000):
    s += i * i % 7
    d[i % 100] = s
    x = [j for j in range(10)]
digest = str(s)
""",
    "session rewards": """
import hashlib
import numpy as np
from amd.teaching.session import Session
s = Session(target="a", learner="hcgs", seed=0)
rewards = np.random.default_rng(0).integers(-1, 2, 1000)
for r in rewards:
    s.reward(int(r))
digest = hashlib.sha256(np.ascontiguousarray(s.attempt).tobytes()).hexdigest()[:16]
""",
    "robot lesson": """
import hashlib
import numpy as np
from amd.teaching.classroom import Classroom
room = Classroom(3, 0, lapse=0.25)
done = room.lesson("a", rewards=60)
digest = hashlib.sha256(np.ascontiguousarray(done.right).tobytes()).hexdigest()[:16]
""",
}
#: The workloads the target is about (the pure-Python loop only shows the interpreters' gap at its widest).
BOOK_WORKLOADS = ("session rewards", "robot lesson")


def _base(executable: str) -> str:
    return os.path.realpath(executable)


def _other(this: str) -> str | None:
    """An interpreter 3.11 other than ``this`` (a real path), or None."""
    candidates = [shutil.which("python3.11", path=p) for p in os.environ.get("PATH", "").split(os.pathsep)]
    candidates += sorted(glob.glob(os.path.expanduser("~/.pyenv/versions/3.11.*/bin/python3.11")), reverse=True)
    candidates.append(DEBIAN)
    for c in candidates:
        if (c and os.path.exists(c) and "/shims/" not in c and _base(c) != this
                and not _base(c).startswith(sys.prefix)):  # a pyenv shim is a shell script: its own cost
            return _base(c)
    return None


def _run(interpreter: str, code: str) -> tuple[float, str]:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), sysconfig.get_paths()["purelib"]]),
               OPENBLAS_NUM_THREADS="1", PYTHONNOUSERSITE="1")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([interpreter, "-c", code + "\nprint(digest)"], env=env, check=True, capture_output=True,
                         text=True, cwd=str(ROOT))
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), out.stdout.strip()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--other", default=None, help="the interpreter to compare with")
    args = parser.parse_args(argv)
    this = _base(sys.executable)
    other = _base(args.other) if args.other else _other(this)
    if other is None:
        print(f"only one CPython 3.11 here ({this}): nothing to compare")
        return 0
    preferred = DEBIAN if DEBIAN in (this, other) else this
    names = {this: "this venv's", other: "the other"}
    warm = "import amd.teaching.classroom, amd.teaching.session"  # the Numba caches, once per interpreter
    for interpreter in (this, other):
        _run(interpreter, warm + "\ndigest = ''")
    print(f"CPU seconds of a fresh child per workload, median of {args.repeats} alternating rounds")
    print(f"  A = {this} ({names[this]})\n  B = {other} ({names[other]}); preferred: {preferred}")
    print(f"{'workload':18s} {'A':>7s} {'B':>7s} {'pref/other':>10s}  same numbers")
    ok, agree = True, True
    for name, code in WORKLOADS.items():
        times: dict[str, list[float]] = {this: [], other: []}
        digests: dict[str, set[str]] = {this: set(), other: set()}
        for _ in range(args.repeats):
            for interpreter in (this, other):
                seconds, digest = _run(interpreter, code)
                times[interpreter].append(seconds)
                digests[interpreter].add(digest)
        a, b = float(np.median(times[this])), float(np.median(times[other]))
        ratio = (a / b) if preferred == this else (b / a)
        same = digests[this] == digests[other] and len(digests[this]) == 1
        agree &= same
        if name in BOOK_WORKLOADS:
            ok &= ratio <= TARGET_RATIO
        print(f"{name:18s} {a:7.2f} {b:7.2f} {ratio:10.2f}  {'yes' if same else 'NO'}")
    print(f"target: the preferred interpreter <= {TARGET_RATIO:.2f} x the other's CPU on {', '.join(BOOK_WORKLOADS)}"
          f" and the same numbers on both: {'met' if ok and agree else 'NOT met'}")
    return 0 if ok and agree else 1


if __name__ == "__main__":
    raise SystemExit(main())
