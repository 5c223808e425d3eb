"""Distances that stay exact at every magnitude the memory accepts [Chapter 5, *IHDR memory*].

Every coordinate of a stored ``x`` or ``y`` lies in ``[−1e100, 1e100]`` (:data:`MAX_MAGNITUDE`):
squares, covariances and SDNLL terms of such values stay far from overflow. Where the fast squared
distance :math:`\\lVert \\bar x \\rVert^2 - 2 \\bar x \\cdot x + \\lVert x \\rVert^2` is too small to rank
rows (≤ :data:`SQ_EXACT_BELOW`: squares of tiny coordinates underflow, or cancellation), the rows are
ranked by their exact distance, scaled by the largest magnitude as ``hypot`` does.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from amd.core.validation import check_array

__all__ = ["MAX_MAGNITUDE", "SQ_EXACT_BELOW", "check_vector", "unit_scale", "scaled_norms", "exact_norm",
           "rank_near_rows", "nearest_row"]

#: Largest magnitude of an input or output coordinate.
MAX_MAGNITUDE = 1e100
#: A squared distance at or below this is not trusted for ranking (see the module docstring).
SQ_EXACT_BELOW = 1e-200


def check_vector(name: str, value: ArrayLike, dim: int) -> np.ndarray:
    """A finite vector of shape ``(dim,)`` whose coordinates are at most :data:`MAX_MAGNITUDE`."""
    return check_array(name, value, shape=(dim,), low=-MAX_MAGNITUDE, high=MAX_MAGNITUDE)


def unit_scale(values: np.ndarray) -> np.ndarray:
    """``values`` times the power of two that brings their largest magnitude into ``[0.5, 1)`` if it
    is below ``1e-100`` (squares would underflow; exact, so rankings do not change); else ``values``."""
    peak = float(np.max(np.abs(values))) if values.size else 0.0
    if peak == 0.0 or peak >= 1e-100:
        return values
    return np.ldexp(values, -int(np.frexp(peak)[1]))


def scaled_norms(diff: np.ndarray) -> np.ndarray:
    """Euclidean norms of the rows of ``diff`` without underflow or overflow."""
    scale = np.max(np.abs(diff), axis=-1, keepdims=True)
    safe = np.where(scale > 0.0, scale, 1.0)
    return scale[..., 0] * np.sqrt(np.sum((diff / safe) ** 2, axis=-1))


def exact_norm(v: np.ndarray) -> float:
    """``‖v‖``: numpy's norm, or :func:`scaled_norms` when the squares of ``v`` underflow."""
    d = float(np.linalg.norm(v))
    if d > 1e-100 or not np.any(v):
        return d
    return float(scaled_norms(v[None, :])[0])


def rank_near_rows(d2: np.ndarray, xs: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Rows of ``xs`` by increasing distance to ``x``, given approximate squared distances ``d2``.

    Rows whose ``d2`` is at most :data:`SQ_EXACT_BELOW` (or not a number) come first, ranked by their
    exact distance; with at most one such row this is ``argsort(d2)`` itself.
    """
    order = np.argsort(d2, kind="stable")
    near = np.flatnonzero(~(d2 > SQ_EXACT_BELOW))
    if near.size <= 1:
        return order
    exact = scaled_norms(xs[near] - x)
    far = order[d2[order] > SQ_EXACT_BELOW]
    return np.concatenate([near[np.argsort(exact, kind="stable")], far])


def nearest_row(d2: np.ndarray, xs: np.ndarray, x: np.ndarray) -> tuple[int, float]:
    """``(index, distance)`` of the row of ``xs`` nearest ``x``; the distance is exact whenever ``d2``
    is too small to be trusted."""
    j = int(np.argmin(d2))
    if d2[j] > SQ_EXACT_BELOW:
        return j, math.sqrt(float(d2[j]))
    j = int(rank_near_rows(d2, xs, x)[0])
    return j, exact_norm(xs[j] - x)
