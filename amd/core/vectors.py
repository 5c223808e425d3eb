"""Row norms, computed as ``numpy.linalg.norm(x, axis=-1)`` computes them (the same sums, so the same
bits) without its argument handling, which dominates for the small arrays of the run loop."""

from __future__ import annotations

import numpy as np

__all__ = ["row_norms"]


def row_norms(x: np.ndarray, keepdims: bool = False) -> np.ndarray:
    """Euclidean norm of each row of a real float array: :math:`\\sqrt{\\sum_i x_i^2}` over the last axis."""
    return np.sqrt(np.add.reduce(x * x, axis=-1, keepdims=keepdims))
