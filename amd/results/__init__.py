"""The results layer: the book's results, declared once; :data:`RESULTS` lists every one, in chapter order.

What it is, and how its modules are named: each result is a function returning rows, its CSV columns
and its options, declared as a :class:`~amd.results.base.Result` whose ``chapter`` names the chapter
that shows it. A module is named for what its results are about — the topic of a chapter, not its
number — and ends in a tuple ``RESULTS``; a chapter may have several modules:

================================  ==========================================================
module                            chapter
================================  ==========================================================
:mod:`~amd.results.emmp`          1 (EMMP maturation)
:mod:`~amd.results.table1`        2 (the reversible step size, Table 1)
:mod:`~amd.results.amnesic`       3
:mod:`~amd.results.hcgs`          4
:mod:`~amd.results.memory`        5
:mod:`~amd.results.vowels`        6 (vowel learning)
:mod:`~amd.results.teaching`      7 (teach it yourself)
:mod:`~amd.results.beyond`,       8
:mod:`~amd.results.sensitivity`
:mod:`~amd.results.fit`           9 (the fit; with the family of specifications
                                  :mod:`~amd.results.family`, one evaluation
                                  :mod:`~amd.results.evaluation`, the search
                                  :mod:`~amd.results.search` and the Dask engine
                                  :mod:`~amd.results.engine`, which declare no result)
:mod:`~amd.results.listening`     10 (teaching by ear) and 13 (Table 1 with noisy comparisons:
                                  ``noisy-cube``)
:mod:`~amd.results.robot`         11 (raising the robot)
:mod:`~amd.results.voices`        12 (speak to it)
================================  ==========================================================

The command line (``python -m amd reproduce NAME``, ``python -m amd fit table1``) is built from
:data:`RESULTS` and names none of them; the chapters call the same functions and the tests run each at
a tiny size. :mod:`~amd.results.base` is how a result is declared.

What it may import: :mod:`amd.core`, :mod:`amd.algorithms`, :mod:`amd.speech`, :mod:`amd.memory`,
:mod:`amd.teaching` (and Dask, pycma, only when a cluster or a search runs).
"""

from __future__ import annotations

from amd.results import (amnesic, beyond, emmp, fit, hcgs, listening, memory, robot, sensitivity, table1, teaching,
                         voices, vowels)
from amd.results.base import Option, Result

__all__ = ["RESULTS", "Result", "Option", "result", "names"]

# in chapter order (a stable sort: within a chapter, module by module): listening's noisy cube is Chapter 13's
RESULTS: tuple[Result, ...] = tuple(sorted(
    (*emmp.RESULTS, *table1.RESULTS, *amnesic.RESULTS, *hcgs.RESULTS, *memory.RESULTS, *vowels.RESULTS,
     *teaching.RESULTS, *beyond.RESULTS, *sensitivity.RESULTS, *fit.RESULTS, *listening.RESULTS,
     *robot.RESULTS, *voices.RESULTS), key=lambda r: r.chapter))


def names() -> tuple[str, ...]:
    """The names of all results."""
    return tuple(r.name for r in RESULTS)


def result(name: str) -> Result:
    """The result called ``name``."""
    for r in RESULTS:
        if r.name == name:
            return r
    raise ValueError(f"result must be one of {names()}, got {name!r}")
