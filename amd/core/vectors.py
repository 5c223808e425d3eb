"""Row norms, computed as ``numpy.linalg.norm(x, axis=-1)`` computes them (the same sums, so the same
bits) without its argument handling, which dominates for the small arrays of the run loop; and the
principal axes of a cloud of points (Fig. 8 [JW03, Sec. 5.3])."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["row_norms", "PrincipalAxes", "principal_axes"]


def row_norms(x: np.ndarray, keepdims: bool = False) -> np.ndarray:
    """Euclidean norm of each row of a real float array: :math:`\\sqrt{\\sum_i x_i^2}` over the last axis."""
    return np.sqrt(np.add.reduce(x * x, axis=-1, keepdims=keepdims))


class PrincipalAxes(NamedTuple):
    """The mean, the first principal axes (rows) and the fraction of the variance along each."""

    mean: np.ndarray
    axes: np.ndarray
    explained: np.ndarray

    def project(self, x: np.ndarray) -> np.ndarray:
        """Scores of points ``x`` (rows) on the axes."""
        return (np.asarray(x, dtype=float) - self.mean) @ self.axes.T


def principal_axes(x: np.ndarray, n: int = 2) -> PrincipalAxes:
    """PCA by the SVD of the centred rows: :math:`X - \\bar X = U S V^\\top`; the axes are the first
    ``n`` rows of :math:`V^\\top`, the explained fractions :math:`s_k^2 / \\sum_j s_j^2`."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or len(x) < 2:
        raise ValueError(f"x must have shape (points >= 2, dims), got {x.shape}")
    mean = x.mean(axis=0)
    _, s, vt = np.linalg.svd(x - mean, full_matrices=False)
    return PrincipalAxes(mean, vt[:n], s[:n] ** 2 / np.sum(s ** 2))
