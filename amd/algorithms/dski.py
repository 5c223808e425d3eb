"""Density Sensitive Kernel Interpolation (DSKI) of Q over the action space [JW03, Sec. 4.2, Eq. 8–10].

For a query ``x`` with its ``n`` nearest samples ``x_1..x_n`` (values ``y_i``),

.. math::

    G(x) = \\sum_{i=1}^{n} w_i(x)\\, y_i, \\qquad
    s^2 = \\frac{k}{n}\\sum_{i=1}^{n}\\lVert x_i - x\\rVert^2, \\qquad
    w_i = C \\exp\\Big(-\\frac{\\lVert x - x_i\\rVert^2}{2 s^2}\\Big),\\quad \\sum_i w_i = 1

(Eq. 8, 9, 10): the kernel width follows the local sparseness ``s``; ``k`` is the kernel variance
factor. The paper uses ``n = 3`` among the top 11 of about 30 micro-clusters (:func:`top_ranked`).
With the neighbour set fixed, ``d_i = x − x_i``, ``D_i = ‖d_i‖²``, ``S = Σ D_i`` and
``e_i = −n D_i/(2kS)``, the analytic gradient is

.. math::

    \\nabla G = \\sum_i w_i (y_i - G)\\,\\nabla e_i, \\qquad
    \\nabla e_i = -\\frac{n}{kS}\\Big(d_i - \\frac{D_i}{S}\\sum_j d_j\\Big).

All functions broadcast over leading axes (runs, query points). Chapter 4, *DSKI plus CG, and HCGS*.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from amd.core.validation import check_array, check_int, check_real

__all__ = ["DSKIResult", "Surface", "dski", "dski_flat", "sparseness_squared", "nearest_neighbour", "top_ranked",
           "top_ranked_flat", "count_local_maxima"]


_sum, _max = np.add.reduce, np.maximum.reduce  # what ndarray.sum / .max call, without their wrappers


class DSKIResult(NamedTuple):
    """Value ``G``, gradient ``∇G``, the weights and indices of the neighbours used, and ``s²``."""

    value: np.ndarray
    gradient: np.ndarray
    weights: np.ndarray
    index: np.ndarray
    sparseness_sq: np.ndarray


def _prepare(x: ArrayLike, centres: ArrayLike, values: ArrayLike,
             valid: ArrayLike | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple]:
    """Broadcast the inputs over their leading axes and flatten them to a batch axis."""
    x = check_array("x", x)
    centres = check_array("centres", centres)
    values = check_array("values", values)
    if x.ndim < 1 or centres.ndim < 2:
        raise ValueError("x must have shape (..., D) and centres shape (..., M, D)")
    dim, m = x.shape[-1], centres.shape[-2]
    if centres.shape[-1] != dim:
        raise ValueError(f"x must have the dimension of centres ({centres.shape[-1]}), got {dim}")
    if values.ndim < 1 or values.shape[-1] != m:
        raise ValueError(f"values must have shape (..., {m}) (one per centre), got {values.shape}")
    valid_arr = np.ones(values.shape, dtype=bool) if valid is None else np.asarray(valid)
    if valid_arr.dtype != bool or valid_arr.shape[-1:] != (m,):
        raise ValueError(f"valid must be a bool array of shape (..., {m})")
    lead = np.broadcast_shapes(x.shape[:-1], centres.shape[:-2], values.shape[:-1],
                               valid_arr.shape[:-1])
    b = int(np.prod(lead, dtype=np.int64))
    return (np.broadcast_to(x, lead + (dim,)).reshape(b, dim),
            np.broadcast_to(centres, lead + (m, dim)).reshape(b, m, dim),
            np.broadcast_to(values, lead + (m,)).reshape(b, m),
            np.broadcast_to(valid_arr, lead + (m,)).reshape(b, m), lead)


def _per_row(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``a[b, idx[b]]`` for every row ``b``: ``np.take_along_axis(a, idx, axis=1)`` (for ``a`` of shape
    (B, M) or (B, M, D) and ``idx`` (B, n)) by one fancy index, the same values without its index
    bookkeeping (the CG search of HCGS gathers several times per step)."""
    return a[np.arange(idx.shape[0])[:, None], idx]


def _nearest(x: np.ndarray, centres: np.ndarray, valid: np.ndarray,
             n: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices (B, n) of the n nearest valid centres and whether each one exists."""
    sq = ((centres - x[:, None, :]) ** 2).sum(axis=2)
    sq = np.where(valid, sq, np.inf)
    n = min(n, sq.shape[1])
    if n < sq.shape[1]:
        idx = sq.argpartition(n - 1, axis=1)[:, :n]
    else:
        idx = np.broadcast_to(np.arange(n), sq.shape).copy()
    return idx, np.isfinite(_per_row(sq, idx))


def sparseness_squared(x: ArrayLike, neighbours: ArrayLike, kernel_variance: float = 1.0) -> np.ndarray:
    """Squared local sparseness ``s² = (k/n) Σ ‖x_i − x‖²`` [JW03, Eq. 9].

    Parameters
    ----------
    x : array_like, shape (..., D)
    neighbours : array_like, shape (..., n, D)
        The ``n`` samples around ``x``.
    kernel_variance : float
        ``k > 0``.
    """
    k = check_real("kernel_variance", kernel_variance, low=0.0, low_open=True)
    x = check_array("x", x)
    neighbours = check_array("neighbours", neighbours)
    if neighbours.ndim < 2 or neighbours.shape[-1] != x.shape[-1]:
        raise ValueError(f"neighbours must have shape (..., n, {x.shape[-1]}), got {neighbours.shape}")
    sq = np.sum((neighbours - x[..., None, :]) ** 2, axis=-1)
    return k * sq.mean(axis=-1)


def dski(x: ArrayLike, centres: ArrayLike, values: ArrayLike, kernel_variance: float = 1.0,
         n_neighbors: int = 3, valid: ArrayLike | None = None) -> DSKIResult:
    """Interpolated value ``G(x)`` and its analytic gradient [JW03, Sec. 4.2, Eq. 8–10].

    Parameters
    ----------
    x : array_like, shape (..., D)
        Query points.
    centres : array_like, shape (..., M, D)
        Sample positions (micro-cluster centres), broadcast against ``x``.
    values : array_like, shape (..., M)
        Sample values ``y_i`` (Q-values).
    kernel_variance : float
        Kernel variance factor ``k > 0`` (Eq. 9); larger is flatter.
    n_neighbors : int
        ``n ≥ 1``, the number of nearest samples used (paper: 3).
    valid : array_like of bool, shape (..., M), optional
        Which samples exist (the others are ignored).

    Returns
    -------
    DSKIResult
        ``value`` (...), ``gradient`` (..., D), ``weights`` (..., n), ``index`` (..., n) into the
        ``M`` samples and ``sparseness_sq`` (...), the ``s²`` of Eq. 9. With fewer than ``n`` valid
        samples only those are used (the others get weight 0); with none, ``G = 0`` and the
        gradient is 0.
    """
    k = check_real("kernel_variance", kernel_variance, low=0.0, low_open=True)
    n = check_int("n_neighbors", n_neighbors, low=1)
    xb, cb, yb, vb, lead = _prepare(x, centres, values, valid)
    res = dski_flat(xb, cb, yb, vb, k, n)
    dim, used = xb.shape[1], res.index.shape[1]
    return DSKIResult(res.value.reshape(lead), res.gradient.reshape(lead + (dim,)),
                      res.weights.reshape(lead + (used,)), res.index.reshape(lead + (used,)),
                      res.sparseness_sq.reshape(lead))


def dski_flat(x: np.ndarray, centres: np.ndarray, values: np.ndarray, valid: np.ndarray,
              kernel_variance: float, n_neighbors: int) -> DSKIResult:
    """:func:`dski` on already checked flat arrays: ``x`` (B, D), ``centres`` (B, M, D), ``values``
    and ``valid`` (B, M). No validation (the inner loop of the CG search calls it)."""
    return Surface(centres, values, valid, kernel_variance, n_neighbors).evaluate(x)


class _Query(NamedTuple):
    """What :meth:`Surface.value` computed at its last queries, for :meth:`Surface.gradient`."""

    idx: np.ndarray
    d: np.ndarray
    sq: np.ndarray
    total: np.ndarray
    spread: np.ndarray | None
    safe_total: np.ndarray
    y: np.ndarray
    n_eff: np.ndarray
    weights: np.ndarray
    value: np.ndarray


class Surface:
    """The DSKI surface of fixed samples, queried many times (the CG search of HCGS, Chapter 4).

    :func:`dski_flat` is ``Surface(...).evaluate(x)``; a search that queries one set of samples at
    several points builds the surface once, so what does not depend on the query (the row index, the
    number of neighbours used, whether every row has ``n`` valid samples) is not recomputed, and
    :meth:`value` leaves the gradient to :meth:`gradient` (a rejected CG step needs no gradient). The
    arithmetic of every query is the same as :func:`dski_flat`'s, operation for operation.

    Parameters
    ----------
    centres : numpy.ndarray, shape (B, M, D)
        Checked sample positions.
    values : numpy.ndarray, shape (B, M)
        Their values ``y_i``.
    valid : numpy.ndarray of bool, shape (B, M)
        Which samples exist.
    kernel_variance : float
        ``k > 0`` of Eq. 9 (checked by the caller).
    n_neighbors : int
        ``n ≥ 1`` of Eq. 8–10 (checked by the caller).
    bounded : bool
        The caller guarantees that the centres and every query lie in a bounded box (HCGS: the unit
        cube), so no squared distance overflows: with ``n`` valid samples in every row, the ``n``
        nearest then all exist and the masks that drop missing neighbours are skipped (they would
        select every entry). ``False`` (:func:`dski_flat`) checks each neighbour.
    """

    __slots__ = ("centres", "values", "valid", "k", "n", "rows", "all_valid", "full", "n_eff", "neg_n_eff",
                 "n_floor", "fixed_index", "_last")

    def __init__(self, centres: np.ndarray, values: np.ndarray, valid: np.ndarray, kernel_variance: float,
                 n_neighbors: int, bounded: bool = False) -> None:
        self.centres, self.values, self.valid = centres, values, valid
        self.k = kernel_variance
        b, m = values.shape
        self.n = min(n_neighbors, m)
        self.rows = np.arange(b)[:, None]
        self.all_valid = bool(valid.all())
        # Bounded, with at least n valid samples in every row, the n nearest are all valid and finite:
        # every ``ok`` is true and the masks of dski_flat select what they would select anyway.
        self.full = bounded and bool((valid.sum(axis=1) >= self.n).all())
        self.n_eff = np.full(b, float(self.n))
        self.neg_n_eff = -self.n_eff[:, None]
        self.n_floor = np.maximum(self.n_eff, 1.0)
        self.fixed_index = None if self.n < m else np.broadcast_to(np.arange(self.n), (b, m))
        self._last: _Query | None = None

    def evaluate(self, x: np.ndarray) -> DSKIResult:
        """Value, gradient, weights, neighbour indices and ``s²`` at the queries ``x`` (B, D)."""
        value = self.value(x)
        grad = self.gradient()
        last = self._last
        assert last is not None
        s2 = self.k * last.total / (self.n_floor if self.full else np.maximum(last.n_eff, 1.0))
        return DSKIResult(value, grad, last.weights, last.idx, s2)

    def value(self, x: np.ndarray) -> np.ndarray:
        """``G`` at the queries ``x`` (B, D) (Eq. 8–10); :meth:`gradient` then gives ``∇G`` there."""
        k, rows, centres = self.k, self.rows, self.centres
        sq = _sum((centres - x[:, None, :]) ** 2, axis=2)
        if not self.all_valid:
            sq = np.where(self.valid, sq, np.inf)
        idx = sq.argpartition(self.n - 1, axis=1)[:, :self.n] if self.fixed_index is None else self.fixed_index.copy()
        d = x[:, None, :] - centres[rows, idx]  # (B, n, D)
        y = self.values[rows, idx]
        if self.full:
            n_eff, neg_n_eff, ok = self.n_eff, self.neg_n_eff, None
        else:
            ok = np.isfinite(sq[rows, idx])
            d = np.where(ok[:, :, None], d, 0.0)
            y = np.where(ok, y, 0.0)
            n_eff = _sum(ok, axis=1).astype(float)
            neg_n_eff = -n_eff[:, None]
        sq = np.einsum("bnd,bnd->bn", d, d)
        total = _sum(sq, axis=1)
        spread = total > 0
        # every row spread (the usual case): the masks on S would select every entry
        spread = None if spread.all() else spread
        safe_total = total if spread is None else np.where(spread, total, 1.0)
        # e_i = −‖x − x_i‖²/(2s²) with s² = k S/n
        exponent = neg_n_eff * sq / (2.0 * k * safe_total[:, None])
        if ok is not None:
            exponent = np.where(ok, exponent, -np.inf)
        top = _max(exponent, axis=1, keepdims=True)
        unnorm = np.exp(exponent - np.where(np.isfinite(top), top, 0.0))
        norm = _sum(unnorm, axis=1, keepdims=True)
        weights = unnorm / np.where(norm > 0, norm, 1.0)
        value = _sum(weights * y, axis=1)
        self._last = _Query(idx, d, sq, total, spread, safe_total, y, n_eff, weights, value)
        return value

    def gradient(self) -> np.ndarray:
        """``∇G`` (B, D) at the queries of the last :meth:`value`."""
        if self._last is None:
            raise RuntimeError("Surface.gradient needs a Surface.value call first")
        _, d, sq, _, spread, safe_total, y, n_eff, weights, value = self._last
        # ∇e_i = −(n/(kS)) (d_i − (D_i/S) Σ_j d_j)
        sum_d = _sum(d, axis=1, keepdims=True)
        grad_e = -(n_eff / (self.k * safe_total))[:, None, None] * (d - (sq / safe_total[:, None])[:, :, None] * sum_d)
        grad = np.einsum("bn,bnd->bd", weights * (y - value[:, None]), grad_e)
        return grad if spread is None else np.where(spread[:, None], grad, 0.0)


def nearest_neighbour(x: ArrayLike, centres: ArrayLike, values: ArrayLike,
                      valid: ArrayLike | None = None) -> np.ndarray:
    """Plain nearest-neighbour interpolation: the value of the nearest valid sample (for comparison).

    Shapes as in :func:`dski`; returns ``(...)``, 0 where no sample is valid.
    """
    xb, cb, yb, vb, lead = _prepare(x, centres, values, valid)
    idx, ok = _nearest(xb, cb, vb, 1)
    out = np.where(ok[:, 0], np.take_along_axis(yb, idx, axis=1)[:, 0], 0.0)
    return out.reshape(lead)


def top_ranked(values: ArrayLike, valid: ArrayLike, m: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``m`` valid samples with the highest values, per row [JW03, Sec. 4.2: "the top-11 actions"].

    Parameters
    ----------
    values : array_like, shape (runs, M)
    valid : array_like of bool, shape (runs, M)
    m : int
        How many to keep (≥ 1; capped at ``M``).

    Returns
    -------
    index, ok : numpy.ndarray, shape (runs, min(m, M))
        Indices in descending order of value, and whether each selected sample is valid (a row with
        fewer than ``m`` valid samples pads with invalid ones).
    """
    m = check_int("m", m, low=1)
    values = check_array("values", values)
    valid = np.asarray(valid)
    if values.ndim != 2 or valid.shape != values.shape or valid.dtype != bool:
        raise ValueError("values must have shape (runs, M) and valid be a bool array of that shape")
    return top_ranked_flat(values, valid, m)


def top_ranked_flat(values: np.ndarray, valid: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`top_ranked` on checked arrays (float ``values`` and bool ``valid`` of shape (runs, M),
    ``m ≥ 1``); the gathers are one fancy index each, the values of ``np.take_along_axis``."""
    m = min(m, values.shape[1])
    score = np.where(valid, values, -np.inf)
    if m < values.shape[1]:
        part = (-score).argpartition(m - 1, axis=1)[:, :m]
    else:
        part = np.broadcast_to(np.arange(m), values.shape).copy()
    rows = np.arange(values.shape[0])[:, None]
    order = (-score[rows, part]).argsort(axis=1, kind="stable")
    index = part[rows, order]
    return index, valid[rows, index]


def count_local_maxima(surface: ArrayLike) -> int:
    """Number of strict local maxima of a surface sampled on a regular 1-D or 2-D grid.

    A grid point counts if it is larger than all its neighbours (2 in 1-D, 8 in 2-D); the border is
    excluded. Used to check the paper's requirement that ``G`` have one well-defined optimum.
    """
    z = check_array("surface", surface)
    if z.ndim == 1:
        inner = z[1:-1]
        return int(np.sum((inner > z[:-2]) & (inner > z[2:])))
    if z.ndim != 2:
        raise ValueError(f"surface must be 1-D or 2-D, got {z.ndim} dimensions")
    inner = z[1:-1, 1:-1]
    strict = np.ones(inner.shape, dtype=bool)
    rows, cols = z.shape
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            if dy or dx:
                strict &= inner > z[1 + dy:rows - 1 + dy, 1 + dx:cols - 1 + dx]
    return int(strict.sum())
