"""The algorithms layer's compiled loops: the preferential learner's Fisher-scoring step (Chapters 10 and 13).

Each posterior step of :class:`amd.algorithms.pbo.PreferenceBO` scales ``A K Aᵀ`` by the duels'
information on both sides and solves a triangular system for every run of a block: written in NumPy,
one elementwise pass per product and one ``einsum`` call per row of the factor, about a third of the
learner's time on Chapter 13's 10-D cube. Here they are plain loops compiled by Numba
(:func:`amd.core.compiled.compiled`: no ``fastmath``, every product and sum rounded as written), with
the arithmetic of the NumPy code they replace, so their results are the same bits
(``tests/algorithms/test_pbo.py``):

- :func:`scaled_duels`: :math:`x_{ij} = e_{ij} (s_i s_j)`, the product ``s_i s_j`` rounded first, as
  ``e * (s[:, None] * s[None, :])`` computes it;
- :func:`back_substitution`: :math:`L^{-\\top} u`, row :math:`i` from the last up,
  :math:`o_i = (u_i - \\sum_{j > i} L_{ji} o_j) / L_{ii}`, the sum accumulated from :math:`j = i + 1`
  up, from 0, as ``numpy.einsum("rj,rj->r", …)`` accumulates it for these strided operands.
"""

from __future__ import annotations

import numpy as np

from amd.core.compiled import compiled

__all__ = ["back_substitution", "scaled_duels"]


@compiled
def _scaled(e: np.ndarray, s: np.ndarray, out: np.ndarray) -> None:
    runs, k = s.shape
    for r in range(runs):
        for i in range(k):
            si = s[r, i]
            for j in range(k):
                out[r, i, j] = e[r, i, j] * (si * s[r, j])


def scaled_duels(e: np.ndarray, s: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``out[r, i, j] = e[r, i, j] · (s[r, i] · s[r, j])`` for ``e (runs, k, k)``, ``s (runs, k)``; ``out``
    may be a view (e.g. the upper-left block of a bigger array). Returns ``out``."""
    _scaled(e, s, out)
    return out


@compiled
def _back(low: np.ndarray, u: np.ndarray, out: np.ndarray) -> None:
    runs, k = u.shape
    for r in range(runs):
        for i in range(k - 1, -1, -1):
            acc = 0.0
            for j in range(i + 1, k):
                acc += low[r, j, i] * out[r, j]
            out[r, i] = (u[r, i] - acc) / low[r, i, i]


def back_substitution(low: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``L⁻ᵀ u`` for the lower triangles ``L`` of ``low[:, :k, :k]`` and ``u (runs, k)`` (module docstring)."""
    out = np.empty_like(u)
    _back(low, u, out)
    return out
