"""Loops compiled by Numba at their first call: the one way the package compiles (Chapters 6, 10–13).

A few inner loops of the book cost their NumPy calls' overhead, not their arithmetic: the hearing's
filters, recursions and polynomial roots (:mod:`amd.speech._kernels`) and the preferential learner's
back substitution (:mod:`amd.algorithms._kernels`). Each is written as a plain loop and decorated with
:func:`compiled`: ``nopython``, no ``fastmath`` (every product and sum is rounded as written, in the
order written, so a loop that copies a NumPy call's arithmetic gives its bits), ``error_model="numpy"``
(a division by zero gives ``inf`` as NumPy's does), cached on disk next to its module (the first
process of a fresh clone compiles it in a few seconds, later ones load it). Numba itself, which loads
SciPy and LLVM (about 0.5 s), is imported at the first call, not with the module, so that a process
that never calls a compiled loop never pays for it.
"""

from __future__ import annotations

import functools
from typing import Callable, Iterable

__all__ = ["compiled"]


def compiled(loop: Callable[..., None] | None = None, *, inlined: Iterable[str] = ()) -> Callable[..., None]:
    """``loop`` compiled by Numba at its first call (module docstring), and the compiled function
    called from then on.

    Parameters
    ----------
    loop : callable
        A function of plain loops over NumPy arrays (it writes its results into arrays it is given).
    inlined : iterable of str
        Names of small functions of ``loop``'s module that it calls: compiled first and inlined into it
        (the module's name is rebound to the compiled function, which Python callers may call too).

    Use as ``@compiled`` or ``@compiled(inlined=("_helper",))``.
    """
    if loop is None:
        return functools.partial(compiled, inlined=tuple(inlined))  # type: ignore[return-value]
    names = tuple(inlined)
    done: list[Callable[..., None]] = []

    @functools.wraps(loop)
    def call(*args: object) -> None:
        if not done:
            from numba import njit

            namespace = loop.__globals__
            for name in names:
                if not hasattr(namespace[name], "py_func"):
                    namespace[name] = njit(inline="always", error_model="numpy")(namespace[name])
            done.append(njit(cache=True, nogil=True, error_model="numpy")(loop))
        done[0](*args)

    return call
