r"""Associative memory for contexts: IHDR and a brute-force baseline [JW03, Sec. 5.4].

The brain stores every context (a vector of hundreds of dimensions: cepstra of the recent sound
plus the mouth's own parameters) and retrieves, for a new context, the *state* it resembles
[JW03, Sec. 2, 5.4]. The paper uses IHDR, *Incremental Hierarchical Discriminant Regression*
(Hwang & Weng 2000; Weng & Hwang 2007), a tree grown one sample at a time and searched coarse to
fine. Only the abstracts of the IHDR papers could be consulted, so the mechanics below are rebuilt;
every choice the sources leave open is a named parameter of :class:`IHDR`.

**Internal node** (double clustering). A node keeps up to ``q`` *y-clusters* (output space) and,
paired with them, ``q`` *x-clusters* (input space). The y-clusters give every sample a *virtual
label* (its nearest y-cluster; the nearest portion ``p`` of them is pulled towards it); the
x-cluster with that label absorbs the sample. Means and covariances are amnesic averages
[JW03, Eq. 6-7] (:mod:`amd.core.amnesic`) in the Welford form

.. math::

    w = \frac{1+\mu(t)}{t},\quad \bar x_t = \bar x_{t-1} + w\,\delta,\quad
    \Gamma_t = (1-w)\,(\Gamma_{t-1} + w\,\delta\delta^\top),\quad \delta = x_t - \bar x_{t-1},

which equals the batch mean and (``1/t``) covariance when μ ≡ 0. The *most discriminating feature*
(MDF) subspace is spanned by the centred x-cluster means ``x̄_i − c̄`` (``c̄`` their unweighted
mean), orthonormalised by Gram-Schmidt in decreasing order of cluster count with the smallest
cluster's (linearly dependent) vector left out: ``D ≤ q − 1`` dimensions that contain every
linear-discriminant direction of the virtual classes, without any ``d × d`` eigenproblem.
Covariances ``Γ_i`` are kept in that subspace (``D × D``); when the basis moves from ``M`` to ``M'``
they are carried along as ``Γ ← RΓRᵀ`` with ``R = M'Mᵀ``.

**SDNLL** (sample-size dependent negative log-likelihood). With ``z = M(x − c̄)``,

.. math::

    L_i(x) = \tfrac12 (z-\bar z_i)^\top W_i^{-1}(z-\bar z_i) + \tfrac12\ln|W_i|,\qquad
    W_i = w_e\,\rho^2 I + w_m S_w + w_g\,\Gamma_i,

where ``S_w = Σ n_i Γ_i / Σ n_i`` is the pooled within-cluster scatter, ``ρ² = tr S_w / D`` and the
weights ``w_* = b_* / (b_e + b_m + b_g)`` are the numbers of samples per parameter of each estimate:
``b_e = min((n−1)(q−1), n_s)``, ``b_m = min(max(2(n−q)/q, 0), n_s)`` and, per cluster,
``b_g = max(2(n_i − 1)/q, 0)`` (``= 2(n−q)/q²`` for balanced clusters). Few samples: Euclidean; more:
pooled Mahalanobis; many: each cluster's own Gaussian (:func:`sdnll_weights`). Samples are routed
to the child of the x-cluster with the smallest ``L_i``.

**Leaves** hold at most ``leaf_capacity`` *micro-clusters* (prototypes: x-mean, y-mean, count). A
sample becomes a new micro-cluster unless it lies within ``delta_x`` of the nearest one or the leaf
is full; then it is merged into it by amnesic average. A leaf that has received ``n`` samples
*splits* into an internal node with up to ``q`` leaf children as soon as
``2(n − q)/q² > split_threshold`` (:func:`split_due`; the NSPP rule of Weng & Hwang 2007 as quoted
in the IHDRLib thesis): the micro-clusters' outputs are clustered into ``q`` virtual labels by
weighted k-means (deterministic farthest-point start; if the outputs do not separate, the inputs
are clustered instead), the node's statistics are built from the labelled micro-clusters, and each
micro-cluster is handed down by the same SDNLL routing that later samples follow. Leaves at
``max_depth`` never split, so the memory holds at most ``leaf_capacity · q**max_depth`` prototypes.

**Stable routing** (``freeze_depth=0``). A node is built at its split from the
micro-clusters of the leaf it replaces and is *frozen* from then on: its routing never changes
again. A frozen node routes updates exactly as retrieval does (children with no micro-cluster are
skipped), and a micro-cluster whose mean moves when a sample is merged into it is moved to the
leaf its new mean routes to. Together with the split handing every micro-cluster down by the new
node's routing, this keeps an invariant: *every prototype lies in the leaf that greedy retrieval
of its own x-mean reaches*, after any number of later updates and splits (unless that leaf is
full). Retrieval of a stored prototype's mean therefore returns that prototype, the property the
brain needs of a state. With ``freeze_depth ≥ 1`` (default 2) a node keeps learning,
incrementally (double clustering, amnesic statistics, SDNLL weights that follow its count), until a
leaf ``freeze_depth`` levels below it splits: its routing keeps moving after samples were stored
under it, so an older context may reach a neighbouring leaf and retrieve a neighbouring prototype.
That buys accuracy (the root, learning from the whole stream, finds the relevant directions
better) at the price of unstable ids; the notebook measures both.

**Retrieval** is a coarse-to-fine beam search: every candidate node scores its children by the
within-node posterior ``softmax(−L_i)``; path scores (sums of log posteriors) keep the ``k`` best
candidates per level until all are leaves. The answer comes from the best-scoring leaf: its
micro-clusters are compared by the distance the tree has learnt, the sum over the internal nodes
``a`` on the path of the pooled-SDNLL Mahalanobis distances in their MDF subspaces,

.. math::

    \Delta^2(x, \bar x_j) = \sum_a \lVert \bar W_a^{-1/2} M_a (x - \bar x_j) \rVert^2,\qquad
    \bar W_a = w_e\rho^2 I + (w_m + w_g) S_w,

because raw Euclidean distance over hundreds of irrelevant dimensions would undo what the tree
learnt (the root leaf, before any split, uses Euclidean distance). The nearest micro-cluster is the
retrieved prototype; the output is its y-mean (or the mean over the ``leaf_neighbors`` nearest).
Cost per query: ``O(depth · k · q · D · d)`` for the descent plus one leaf of at most
``leaf_capacity`` prototypes: logarithmic in the number stored.

Prototype ids are integers handed out in creation order; a micro-cluster keeps its id when samples
are merged into it, when its leaf splits and when it moves to another leaf, so the id can serve as
the brain's discrete state.

Notebook: ``notebooks/05_memory_ihdr.ipynb``.

References
----------
[JW03] Joshi & Weng (2003), Neural Networks 16:701-710, Sec. 5.4.
Hwang & Weng (2000), Hierarchical discriminant regression, IEEE PAMI 22(11):1277-1293.
Weng & Hwang (2007), Incremental hierarchical discriminant regression, IEEE TNN 18(2):397-415.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from amd.core.amnesic import AmnesicSchedule
from amd.core.validation import check_array, check_choice, check_int, check_real

__all__ = ["IHDR", "BruteForceMemory", "EmptyMemoryError", "sdnll_weights", "gram_schmidt",
           "split_due", "subspace_capture", "relevant_regression", "stream", "predict",
           "quality_by_dimension", "growth_trace", "retrieval_timing", "capture_by_node",
           "QUALITY_COLUMNS",
           "GROWTH_COLUMNS", "TIMING_COLUMNS", "LEAF_METRICS"]

#: How a leaf compares its micro-clusters, see :class:`IHDR`.
LEAF_METRICS = ("path", "euclidean")

#: Relative tolerance under which a Gram-Schmidt residual counts as linearly dependent.
_RANK_TOL = 1e-10


class EmptyMemoryError(RuntimeError, ValueError):
    """Raised by ``retrieve`` (and ``prototype``) before anything has been stored.

    A :class:`RuntimeError` (a call out of order, the project's convention) that is also a
    :class:`ValueError`, so either ``except`` clause catches it.
    """


# ----------------------------------------------------------------------------------------------
# Equations as free functions (tested one by one)
# ----------------------------------------------------------------------------------------------

def sdnll_weights(n: float, q: int, n_s: float,
                  cluster_counts: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Weights of the Euclidean, pooled-Mahalanobis and Gaussian terms of the SDNLL.

    .. math::

        b_e = \\min\\{(n-1)(q-1), n_s\\},\\quad b_m = \\min\\{\\max\\{2(n-q)/q, 0\\}, n_s\\},\\quad
        b_g = \\max\\{2(n_i - 1)/q, 0\\},\\quad w_* = b_* / (b_e + b_m + b_g).

    Parameters
    ----------
    n : float
        Samples seen by the node, ≥ 1.
    q : int
        Maximum number of clusters of the node, ≥ 2.
    n_s : float
        Cap on the samples-per-parameter of the Euclidean and pooled terms, > 0.
    cluster_counts : array_like, optional
        Per-cluster sample counts ``n_i``. Without them the balanced value ``n_i = n/q`` is used,
        i.e. ``b_g = 2(n − q)/q²``.

    Returns
    -------
    (w_e, w_m, w_g) : tuple of numpy.ndarray
        One weight per cluster (shape of ``cluster_counts``, or scalars); they sum to 1.
    """
    n = check_real("n", n, low=1.0)
    q = check_int("q", q, low=2)
    n_s = check_real("n_s", n_s, low=0.0, low_open=True)
    counts = (np.asarray(n / q, dtype=float) if cluster_counts is None
              else np.asarray(cluster_counts, dtype=float))
    b_e = min((n - 1.0) * (q - 1.0), n_s)
    b_m = min(max(2.0 * (n - q) / q, 0.0), n_s)
    b_g = np.maximum(2.0 * (counts - 1.0) / q, 0.0)
    total = b_e + b_m + b_g
    if np.any(total <= 0.0):  # a single sample: only the Euclidean term is defined
        b_e_arr = np.where(total > 0.0, b_e, 1.0)
        total = np.where(total > 0.0, total, 1.0)
    else:
        b_e_arr = np.full_like(b_g, b_e)
    return b_e_arr / total, np.full_like(b_g, b_m) / total, b_g / total


def gram_schmidt(vectors: ArrayLike, tol: float = _RANK_TOL) -> np.ndarray:
    """Orthonormal basis (rows) of the span of ``vectors`` by modified Gram-Schmidt.

    Vectors are taken in the given order; one whose residual norm is below ``tol`` times its own
    norm (or zero) is dropped as dependent, so the result has at most ``len(vectors)`` rows.

    Parameters
    ----------
    vectors : array_like, shape (m, d)
        The vectors, one per row.
    tol : float
        Relative dependence tolerance.

    Returns
    -------
    numpy.ndarray, shape (r, d)
        Orthonormal rows, ``r ≤ min(m, d)``.
    """
    vectors = np.asarray(vectors, dtype=float)
    basis: list[np.ndarray] = []
    for v in vectors:
        norm0 = math.sqrt(float(v @ v))
        if norm0 == 0.0:
            continue
        r = v.copy()
        for _ in range(2):  # re-orthogonalise once: keeps the basis orthonormal to rounding error
            for b in basis:
                r -= (b @ r) * b
        norm = math.sqrt(float(r @ r))
        if norm > tol * norm0:
            basis.append(r / norm)
    if not basis:
        return np.zeros((0, vectors.shape[1]))
    return np.array(basis)


def split_due(n: int, q: int, split_threshold: float) -> bool:
    """The leaf-split rule: ``2(n − q)/q² > split_threshold`` (samples per parameter of a cluster's
    Gaussian in a ``q − 1``-dimensional subspace exceed the threshold)."""
    return 2.0 * (n - q) / (q * q) > split_threshold


def subspace_capture(basis: ArrayLike, directions: ArrayLike) -> float:
    """Fraction of the span of ``directions`` that lies inside the span of ``basis``.

    ``‖B Uᵀ‖_F² / r`` with ``B`` the orthonormal basis rows and ``U`` an orthonormal basis (``r``
    rows) of the directions: 1 when the subspace contains them all, ``D/d`` on average for a random
    ``D``-dimensional subspace of ``R^d``.
    """
    basis = np.atleast_2d(np.asarray(basis, dtype=float))
    u = gram_schmidt(np.atleast_2d(np.asarray(directions, dtype=float)))
    if u.shape[0] == 0:
        raise ValueError("directions must contain at least one non-zero vector")
    if basis.size == 0:
        return 0.0
    return float(np.sum((basis @ u.T) ** 2) / u.shape[0])


#: Largest magnitude of an input or output coordinate. Squares, covariances and SDNLL terms of
#: values up to 1e100 stay far from overflow (1e308); larger values are refused with a clear error.
MAX_MAGNITUDE = 1e100
#: A squared distance at or below this no longer ranks reliably when computed as
#: ``‖x̄‖² − 2 x̄·x + ‖x‖²`` (cancellation, or squares of tiny coordinates underflowing to 0); the rows
#: concerned are ranked by their exact distance instead (:func:`_rank_near_rows`).
_SQ_EXACT_BELOW = 1e-200


def _check_vector(name: str, value: ArrayLike, dim: int) -> np.ndarray:
    """A finite vector of shape ``(dim,)`` whose coordinates are at most :data:`MAX_MAGNITUDE`."""
    arr = check_array(name, value, shape=(dim,), low=-MAX_MAGNITUDE, high=MAX_MAGNITUDE)
    return arr


def _check_pair(x: ArrayLike, y: ArrayLike, input_dim: int, output_dim: int
                ) -> tuple[np.ndarray, np.ndarray]:
    """Validated ``(x, y)`` of one sample; a scalar ``y`` is accepted when ``output_dim == 1``."""
    x = _check_vector("x", x, input_dim)
    if output_dim == 1 and np.ndim(y) == 0:
        y = [y]
    return x, _check_vector("y", y, output_dim)


def _unit_scale(values: np.ndarray) -> np.ndarray:
    """``values`` times the power of two that brings their largest magnitude into ``[0.5, 1)`` if
    it is below ``1e-100`` (squares would underflow); otherwise ``values`` itself."""
    peak = float(np.max(np.abs(values))) if values.size else 0.0
    if peak == 0.0 or peak >= 1e-100:
        return values
    return np.ldexp(values, -int(np.frexp(peak)[1]))


def _norms(diff: np.ndarray) -> np.ndarray:
    """Euclidean norms of the rows of ``diff`` without underflow or overflow (scaled by the
    largest magnitude, as ``hypot`` does)."""
    scale = np.max(np.abs(diff), axis=-1, keepdims=True)
    safe = np.where(scale > 0.0, scale, 1.0)
    return scale[..., 0] * np.sqrt(np.sum((diff / safe) ** 2, axis=-1))


def _norm(v: np.ndarray) -> float:
    """``‖v‖``: numpy's norm, or :func:`_norms` when the squares of ``v`` underflow."""
    d = float(np.linalg.norm(v))
    if d > 1e-100 or not np.any(v):
        return d
    return float(_norms(v[None, :])[0])


def _rank_near_rows(d2: np.ndarray, xs: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Indices of the rows of ``xs`` by increasing distance to ``x``, given approximate squared
    distances ``d2``. Rows whose ``d2`` is at most :data:`_SQ_EXACT_BELOW` (or not a number) come
    first, ranked by their exact distance (:func:`_norms`); with at most one such row this is
    ``argsort(d2)`` itself."""
    order = np.argsort(d2, kind="stable")
    near = np.flatnonzero(~(d2 > _SQ_EXACT_BELOW))
    if near.size <= 1:
        return order
    exact = _norms(xs[near] - x)
    far = order[d2[order] > _SQ_EXACT_BELOW]
    return np.concatenate([near[np.argsort(exact, kind="stable")], far])


def _nearest_row(d2: np.ndarray, xs: np.ndarray, x: np.ndarray) -> tuple[int, float]:
    """``(index, distance)`` of the row of ``xs`` nearest ``x`` from approximate squared distances
    ``d2``; the distance is exact whenever ``d2`` is too small to be trusted."""
    j = int(np.argmin(d2))
    if d2[j] > _SQ_EXACT_BELOW:
        return j, math.sqrt(float(d2[j]))
    j = int(_rank_near_rows(d2, xs, x)[0])
    return j, _norm(xs[j] - x)


def _check_not_empty(size: int) -> None:
    if size == 0:
        raise EmptyMemoryError("the memory is empty: store samples with update(x, y) before "
                               "retrieving")


def _weighted_kmeans(points: np.ndarray, weights: np.ndarray, k: int, iters: int = 20) -> np.ndarray:
    """Labels of a weighted k-means with a deterministic farthest-point start (empty clusters dropped,
    labels renumbered 0..c-1). Points of tiny magnitude are first scaled by a power of two (exact,
    the labels do not change) so that their squared distances do not underflow to 0."""
    points = _unit_scale(points)
    centre = np.average(points, axis=0, weights=weights)
    first = int(np.argmax(np.sum((points - centre) ** 2, axis=1)))
    centres = [points[first]]
    d2 = np.sum((points - centres[0]) ** 2, axis=1)
    for _ in range(1, k):
        nxt = int(np.argmax(d2))
        if d2[nxt] <= 0.0:
            break
        centres.append(points[nxt])
        d2 = np.minimum(d2, np.sum((points - points[nxt]) ** 2, axis=1))
    c = np.array(centres)
    labels = np.zeros(len(points), dtype=np.intp)
    for it in range(iters):
        dist = (np.sum(points ** 2, axis=1)[:, None] - 2.0 * points @ c.T
                + np.sum(c ** 2, axis=1)[None, :])
        new = np.argmin(dist, axis=1)
        if it > 0 and np.array_equal(new, labels):
            break
        labels = new
        for j in range(len(c)):
            sel = labels == j
            if np.any(sel):
                c[j] = np.average(points[sel], axis=0, weights=weights[sel])
    _, labels = np.unique(labels, return_inverse=True)
    return labels


# ----------------------------------------------------------------------------------------------
# Tree parts
# ----------------------------------------------------------------------------------------------

class _Leaf:
    """Micro-clusters of one leaf in growable arrays (the first ``size`` rows are valid).

    ``frozen_maps`` stacks the metric maps of the leaf's frozen ancestors (they never change
    again) and ``frozen_proj`` holds every micro-cluster mapped by them, kept in step with each
    append and merge, so retrieval only maps the micro-clusters through the few plastic ancestors.
    """

    __slots__ = ("x", "y", "count", "ids", "sqnorm", "size", "n", "depth", "n_protos",
                 "frozen_maps", "frozen_proj", "n_frozen")

    is_leaf = True

    def __init__(self, input_dim: int, output_dim: int, depth: int, capacity: int = 8) -> None:
        self.x = np.zeros((capacity, input_dim))
        self.y = np.zeros((capacity, output_dim))
        self.count = np.zeros(capacity)
        self.ids = np.zeros(capacity, dtype=np.int64)
        self.sqnorm = np.zeros(capacity)
        self.size = 0
        self.n = 0
        self.depth = depth
        self.n_protos = 0
        self.frozen_maps: np.ndarray | None = None
        self.frozen_proj: np.ndarray | None = None
        self.n_frozen = 0

    def append(self, x: np.ndarray, y: np.ndarray, count: float, pid: int, limit: int) -> None:
        """Add a micro-cluster (growing the arrays up to ``limit`` rows)."""
        if self.size == len(self.count):
            self._grow(min(max(2 * self.size, 1), limit))
        i = self.size
        self.x[i], self.y[i], self.count[i], self.ids[i] = x, y, count, pid
        self.size += 1
        self.n_protos = self.size
        self._refresh(i)

    def merge(self, j: int, x: np.ndarray, y: np.ndarray, schedule: AmnesicSchedule) -> None:
        """Amnesic average of sample ``(x, y)`` into micro-cluster ``j`` [JW03, Eq. 6-7]."""
        self.count[j] += 1.0
        w = float(schedule.new_weight(self.count[j]))
        self.x[j] += w * (x - self.x[j])
        self.y[j] += w * (y - self.y[j])
        self._refresh(j)

    def remove(self, j: int) -> None:
        """Drop micro-cluster ``j`` (the last one takes its row)."""
        last = self.size - 1
        for a in (self.x, self.y, self.count, self.ids, self.sqnorm, self.frozen_proj):
            if a is not None:
                a[j] = a[last]
        self.size = last
        self.n_protos = last

    def extend_frozen(self, maps: np.ndarray, n_frozen: int) -> None:
        """Add the metric maps of newly frozen ancestors to the cached projections."""
        proj = self.x @ maps.T
        if self.frozen_maps is None:
            self.frozen_maps, self.frozen_proj = maps, proj
        else:
            self.frozen_maps = np.vstack([self.frozen_maps, maps])
            self.frozen_proj = np.hstack([self.frozen_proj, proj])
        self.n_frozen = n_frozen

    def _refresh(self, i: int) -> None:
        self.sqnorm[i] = self.x[i] @ self.x[i]
        if self.frozen_maps is not None:
            self.frozen_proj[i] = self.frozen_maps @ self.x[i]

    def _grow(self, capacity: int) -> None:
        for name in ("x", "y", "count", "ids", "sqnorm", "frozen_proj"):
            old = getattr(self, name)
            if old is None:
                continue
            new = np.zeros((capacity,) + old.shape[1:], dtype=old.dtype)
            new[: self.size] = old[: self.size]
            setattr(self, name, new)

    def nbytes(self) -> int:
        arrays = (self.x, self.y, self.count, self.ids, self.sqnorm, self.frozen_maps,
                  self.frozen_proj)
        return sum(a.nbytes for a in arrays if a is not None)


class _Node:
    """Internal node: paired y/x-clusters, MDF basis, subspace covariances, children.

    ``_route_cache`` holds the SDNLL in factored form, ``(A, b, ½ ln|W|)`` with
    ``A_i = C_i⁻¹M`` and ``b_i = C_i⁻¹(M c̄ + z̄_i)`` for the Cholesky factors ``W_i = C_iC_iᵀ``,
    so that ``(z − z̄_i)ᵀW_i⁻¹(z − z̄_i) = ‖A_i x − b_i‖²`` costs one matrix-vector product for
    all clusters. ``_metric`` is ``C̄⁻¹M`` for the pooled matrix of the leaf metric.
    """

    __slots__ = ("n", "x_mean", "y_mean", "x_count", "y_count", "centre", "basis", "z_mean",
                 "gamma", "children", "frozen", "depth", "n_protos", "_route_cache", "_metric")

    is_leaf = False

    def __init__(self, depth: int) -> None:
        self.depth = depth
        self.frozen = False
        self.children: list[_Node | _Leaf] = []
        self._route_cache: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._metric: np.ndarray | None = None
        self.n_protos = 0
        self.basis: np.ndarray | None = None

    def nbytes(self) -> int:
        arrays = (self.x_mean, self.y_mean, self.x_count, self.y_count, self.centre, self.basis,
                  self.z_mean, self.gamma, self._metric,
                  *(self._route_cache if self._route_cache is not None else ()))
        return sum(a.nbytes for a in arrays if a is not None)

    @property
    def pooled_scatter(self) -> np.ndarray:
        """``S_w = Σ n_i Γ_i / Σ n_i``."""
        c, dim = self.gamma.shape[:2]
        return (self.x_count @ self.gamma.reshape(c, dim * dim)).reshape(dim, dim) / self.x_count.sum()

    def forget_caches(self) -> None:
        self._route_cache = None
        self._metric = None


class IHDR:
    """Incremental hierarchical discriminant regression memory [JW03, Sec. 5.4; Weng & Hwang 2007].

    Stores ``(x, y)`` pairs one at a time in a tree whose internal nodes cluster the outputs (virtual
    labels) and measure input similarity in their most-discriminating-feature subspace with the SDNLL;
    retrieval descends coarse to fine. See the module docstring for the equations and
    ``notebooks/05_memory_ihdr.ipynb`` for what they do.

    Parameters
    ----------
    input_dim : int
        Dimension ``d`` of the contexts ``x``, ≥ 1.
    output_dim : int
        Dimension of the outputs ``y``, ≥ 1.
    q : int
        Maximum number of clusters (children) per internal node, ≥ 2 (default 4; the value is not
        in the sources consulted).
    leaf_capacity : int
        ``b_l``: maximum number of micro-clusters per leaf, ≥ 1 (default 256: just above the 245
        samples after which a leaf splits with the default ``q`` and ``split_threshold``, so merging
        happens only within ``delta_x``, at ``max_depth``, or when the outputs and inputs of a leaf
        cannot be split).
    split_threshold : float
        ``b_s``: a leaf splits when ``2(n − q)/q² > b_s``, ≥ 0 (default 30; the value is not in the
        sources consulted).
    n_s : float
        Cap on the samples-per-parameter of the Euclidean and pooled SDNLL terms, > 0 (default 20).
    delta_x : float
        Input resolution: a sample within ``delta_x`` (Euclidean) of the nearest micro-cluster of its
        leaf is merged into it, ≥ 0 (default 0: every new context is a new prototype until the leaf
        is full).
    delta_y : float
        Output resolution: a node with fewer than ``q`` clusters opens a new y/x-cluster pair for a
        sample farther than ``delta_y`` from every y-cluster, ≥ 0 (default 0).
    pull_portion : float
        Portion ``p`` of the nearest y-clusters pulled towards each sample, in (0, 1] (default 0.2,
        the value quoted from Weng & Hwang 2007; at least one cluster is pulled).
    freeze_depth : int or None
        ``≥ 1`` (default 2): an internal node keeps learning from the samples that pass through it
        and stops (its clusters and basis freeze, routing stays) once a leaf ``freeze_depth`` levels
        below it splits; ``None`` never freezes. ``0``: every internal node is frozen when it is
        created, which guarantees stable prototype ids (module docstring, *Stable routing*; the
        brain's setting).
    max_depth : int
        Leaves at this depth never split, ≥ 0 (default 16). With ``leaf_capacity`` it bounds the
        memory: at most ``leaf_capacity · q**max_depth`` prototypes.
    leaf_neighbors : int
        The retrieved output is the mean y of this many nearest micro-clusters of the reached leaf,
        ≥ 1 (default 1: the nearest prototype's own y, as in IHDR).
    leaf_metric : {"path", "euclidean"}
        How a leaf compares its micro-clusters (for retrieval and for merging into a full leaf):
        ``"path"`` (default), the sum of the pooled-SDNLL Mahalanobis distances in the MDF subspaces
        of the nodes above it (module docstring); ``"euclidean"``, the raw input-space distance.
    schedule : AmnesicSchedule, optional
        The amnesic function μ(t) [JW03, Eq. 7]; ``AmnesicSchedule()`` by default.

    Notes
    -----
    **Prototype ids.** :meth:`update` returns the id of the micro-cluster the sample created or was
    merged into; ``retrieve(x, return_id=True)`` returns ``(y, prototype_id, distance)`` with the
    Euclidean input-space distance from ``x`` to that prototype's x-mean. Ids are handed out
    ``0, 1, 2, …`` in creation order and never change: a micro-cluster keeps its id when it is merged
    into and when its leaf splits (it moves to a child with the same id). The brain uses the id as
    its discrete state; to let similar contexts share a state, set ``delta_x`` to the context
    resolution (or lower ``leaf_capacity``), otherwise every new context becomes a new prototype.
    Right after ``pid = update(x, y)`` created a prototype, ``retrieve(x, return_id=True)``
    returns ``pid`` at distance 0 (retrieval routes exactly as the update did). With
    ``freeze_depth=0`` this stays true for good: ``retrieve(prototype(pid)[0], return_id=True)``
    returns ``pid`` after any number of later updates, merges and splits (with ``k=1``; the
    exception is a leaf at ``leaf_capacity`` that cannot take a moving micro-cluster). With
    ``freeze_depth ≥ 1``, while the nodes above it still learn, a stored context may route to a
    neighbouring leaf and retrieve a neighbouring prototype (measured in the notebook).

    **Magnitudes.** Every coordinate of ``x`` and ``y`` must lie in ``[−1e100, 1e100]``
    (:data:`MAX_MAGNITUDE`; larger values would overflow the squared statistics). Distances in the
    leaves are exact at every magnitude: where ``‖x̄‖² − 2x̄·x + ‖x‖²`` is too small to rank rows
    (≤ 1e-200: squares of tiny coordinates underflow, or cancellation), those rows are ranked by
    their scaled exact distance, and the reported distance is scaled too, so distinct inputs near
    1e-300 are never merged by rounding. The internal nodes' statistics are squared quantities: for
    inputs whose spread is below about 1e-150 they underflow, routing falls back to ties, and a
    leaf that cannot split merges at ``leaf_capacity`` as documented above.

    Everything is deterministic: there is no random draw.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> memory = IHDR(input_dim=3, output_dim=1)
    >>> for _ in range(500):
    ...     x = rng.normal(size=3)
    ...     _ = memory.update(x, [x[0]])
    >>> y, pid, dist = memory.retrieve([1.0, 0.0, 0.0], return_id=True)
    >>> abs(float(y[0]) - 1.0) < 0.5
    True
    """

    def __init__(self, input_dim: int, output_dim: int, *, q: int = 4, leaf_capacity: int = 256,
                 split_threshold: float = 30.0, n_s: float = 20.0, delta_x: float = 0.0,
                 delta_y: float = 0.0, pull_portion: float = 0.2, freeze_depth: int | None = 2,
                 max_depth: int = 16, leaf_neighbors: int = 1, leaf_metric: str = "path",
                 schedule: AmnesicSchedule | None = None) -> None:
        self.input_dim = check_int("input_dim", input_dim, low=1)
        self.output_dim = check_int("output_dim", output_dim, low=1)
        self.q = check_int("q", q, low=2)
        self.leaf_capacity = check_int("leaf_capacity", leaf_capacity, low=1)
        self.split_threshold = check_real("split_threshold", split_threshold, low=0.0)
        self.n_s = check_real("n_s", n_s, low=0.0, low_open=True)
        self.delta_x = check_real("delta_x", delta_x, low=0.0)
        self.delta_y = check_real("delta_y", delta_y, low=0.0)
        self.pull_portion = check_real("pull_portion", pull_portion, low=0.0, high=1.0, low_open=True)
        self.freeze_depth = None if freeze_depth is None else check_int("freeze_depth", freeze_depth,
                                                                        low=0)
        self.max_depth = check_int("max_depth", max_depth, low=0)
        self.leaf_neighbors = check_int("leaf_neighbors", leaf_neighbors, low=1)
        self.leaf_metric = check_choice("leaf_metric", leaf_metric, LEAF_METRICS)
        if schedule is not None and not isinstance(schedule, AmnesicSchedule):
            raise TypeError(f"schedule must be an AmnesicSchedule, got {type(schedule).__name__}")
        self.schedule = schedule if schedule is not None else AmnesicSchedule()
        self.root: _Node | _Leaf = _Leaf(self.input_dim, self.output_dim, 0)
        self._next_id = 0
        self._leaf_of: dict[int, _Leaf] = {}
        self.n_samples = 0

    # ------------------------------------------------------------------ public interface
    def __len__(self) -> int:
        """Number of stored micro-clusters (prototypes)."""
        return self._next_id

    def update(self, x: ArrayLike, y: ArrayLike) -> int:
        """Store one sample incrementally and return the id of its micro-cluster.

        Parameters
        ----------
        x : array_like, shape (input_dim,)
            The context; finite.
        y : array_like, shape (output_dim,)
            Its output; finite (a scalar is accepted when ``output_dim == 1``).

        Returns
        -------
        int
            Id of the micro-cluster the sample created or was merged into (stable, see Notes).
        """
        x, y = _check_pair(x, y, self.input_dim, self.output_dim)
        self.n_samples += 1
        path: list[_Node] = []
        node = self.root
        while not node.is_leaf:
            path.append(node)
            if not node.frozen:
                node.n += 1
                self._learn(node, x, y)
            node = node.children[self._route(node, x)]
        leaf: _Leaf = node
        pid, created = self._store(leaf, path, x, y)
        if created:
            for p in path:
                p.n_protos += 1
        if leaf.depth < self.max_depth and split_due(leaf.n, self.q, self.split_threshold):
            self._split(leaf, path)
        return pid

    def retrieve(self, x: ArrayLike, k: int = 1, return_id: bool = False
                 ) -> np.ndarray | tuple[np.ndarray, int, float]:
        """Retrieve the output stored for the context nearest ``x``, coarse to fine.

        Parameters
        ----------
        x : array_like, shape (input_dim,)
            The query context; finite.
        k : int
            Beam width: number of candidate nodes kept per level, ≥ 1 (default 1, greedy descent).
        return_id : bool
            Also return the matched prototype's id and its Euclidean distance to ``x``.

        Returns
        -------
        y : numpy.ndarray, shape (output_dim,)
            The retrieved output: the matched micro-cluster's y-mean (the mean over the
            ``leaf_neighbors`` nearest micro-clusters of the leaf if that is > 1); a new array.
        prototype_id : int
            Only with ``return_id``: id of the matched micro-cluster.
        distance : float
            Only with ``return_id``: ``‖x − x̄_prototype‖``.

        Raises
        ------
        EmptyMemoryError
            If nothing has been stored yet.
        """
        x = _check_vector("x", x, self.input_dim)
        k = check_int("k", k, low=1)
        _check_not_empty(len(self))
        leaf, path = self._descend(x, k)
        nearest = self._nearest_in_leaf(leaf, path, x, self.leaf_neighbors)
        y = leaf.y[nearest].mean(axis=0)
        if not return_id:
            return y
        j = int(nearest[0])
        return y, int(leaf.ids[j]), _norm(x - leaf.x[j])

    def branch(self, x: ArrayLike, k: int = 1) -> tuple[int, ...]:
        """Child indices chosen from the root down by ``retrieve(x, k)`` (coarse to fine; empty
        while the root is a leaf)."""
        x = _check_vector("x", x, self.input_dim)
        k = check_int("k", k, low=1)
        _check_not_empty(len(self))
        leaf, path = self._descend(x, k)
        below = path[1:] + [leaf]
        return tuple(node.children.index(child) for node, child in zip(path, below))

    def candidates(self, x: ArrayLike, k: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The micro-clusters of the leaf that ``retrieve(x, k)`` answers from: ``(ids, x_means,
        y_means)`` (copies), for looking inside the last step of retrieval."""
        x = _check_vector("x", x, self.input_dim)
        k = check_int("k", k, low=1)
        _check_not_empty(len(self))
        leaf, _ = self._descend(x, k)
        size = leaf.size
        return leaf.ids[:size].copy(), leaf.x[:size].copy(), leaf.y[:size].copy()

    def memory_bytes(self) -> int:
        """Bytes held by the numpy arrays of the tree (all node and leaf statistics, allocated
        capacity included; Python object overhead excluded)."""
        total = 0
        for node in self._nodes():
            total += node.nbytes()
        return total

    def prototype(self, prototype_id: int) -> tuple[np.ndarray, np.ndarray, float]:
        """``(x_mean, y_mean, count)`` of the micro-cluster with this id (copies)."""
        _check_not_empty(len(self))
        prototype_id = check_int("prototype_id", prototype_id, low=0, high=len(self) - 1)
        leaf = self._leaf_of[prototype_id]
        j = int(np.flatnonzero(leaf.ids[: leaf.size] == prototype_id)[0])
        return leaf.x[j].copy(), leaf.y[j].copy(), float(leaf.count[j])

    # ------------------------------------------------------------------ introspection
    def depth(self) -> int:
        """Depth of the deepest leaf (0 while the root is a leaf)."""
        return max(n.depth for n in self._nodes() if n.is_leaf)

    def n_leaves(self) -> int:
        """Number of leaves."""
        return sum(1 for n in self._nodes() if n.is_leaf)

    def n_internal(self) -> int:
        """Number of internal nodes."""
        return sum(1 for n in self._nodes() if not n.is_leaf)

    def mdf_bases(self) -> list[tuple[int, np.ndarray]]:
        """``(depth, basis)`` of every internal node, root first (copies; rows orthonormal)."""
        bases = [(node.depth, node.basis.copy()) for node in self._nodes() if not node.is_leaf]
        return sorted(bases, key=lambda item: item[0])

    def leaf_of(self, prototype_id: int) -> int:
        """A label of the leaf that holds this prototype (the smallest id stored in that leaf)."""
        _check_not_empty(len(self))
        prototype_id = check_int("prototype_id", prototype_id, low=0, high=len(self) - 1)
        leaf = self._leaf_of[prototype_id]
        return int(leaf.ids[: leaf.size].min())

    def _nodes(self):
        stack = [self.root]
        while stack:
            node = stack.pop()
            yield node
            if not node.is_leaf:
                stack.extend(node.children)

    # ------------------------------------------------------------------ internal node
    def _sdnll(self, node: _Node, xs: np.ndarray) -> np.ndarray:
        """``L_i`` of input points ``xs`` (shape (m, d)) for every cluster: shape (m, c)."""
        c, dim = len(node.x_count), node.basis.shape[0]
        if dim == 0:  # all x-cluster means coincide: the inputs carry no information here
            return np.zeros((len(xs), c))
        if node._route_cache is None:
            w_e, w_m, w_g = sdnll_weights(node.n, self.q, self.n_s, node.x_count)
            s_w = node.pooled_scatter
            w = (w_e[:, None, None] * self._rho2(node, s_w) * np.eye(dim)
                 + w_m[:, None, None] * s_w + w_g[:, None, None] * node.gamma)
            chol = np.linalg.cholesky(w)
            inv_chol = np.linalg.inv(chol)
            a = np.einsum("cij,jd->cid", inv_chol, node.basis).reshape(c * dim, -1)
            b = np.einsum("cij,cj->ci", inv_chol, node.z_mean + node.basis @ node.centre)
            half_logdet = np.log(np.diagonal(chol, axis1=1, axis2=2)).sum(axis=1)
            node._route_cache = (a, b.reshape(c * dim), half_logdet)
        a, b, half_logdet = node._route_cache
        u = xs @ a.T - b
        return 0.5 * np.sum((u * u).reshape(len(xs), c, dim), axis=2) + half_logdet

    @staticmethod
    def _rho2(node: _Node, s_w: np.ndarray) -> float:
        """Euclidean-term variance ``ρ² = tr S_w / D``; if ``S_w = 0`` (too few samples), the mean
        squared spread of the cluster means per dimension, else 1."""
        dim = node.basis.shape[0]
        rho2 = float(np.trace(s_w)) / dim if dim else 1.0
        if not rho2 > 0.0:
            rho2 = float(np.mean(np.sum(node.z_mean ** 2, axis=1))) / max(dim, 1)
        return rho2 if rho2 > 0.0 else 1.0

    def _route(self, node: _Node, x: np.ndarray) -> int:
        """Child of ``node`` that ``x`` goes to: the smallest SDNLL among the children that hold a
        micro-cluster (all children while the node learns, so that a cluster it has just opened can
        receive its sample; only the non-empty ones once frozen, exactly as retrieval routes)."""
        cost = self._sdnll(node, x[None, :])[0]
        if node.frozen:
            cost[[child.n_protos == 0 for child in node.children]] = np.inf
        return int(np.argmin(cost))

    def _rebasis(self, node: _Node) -> None:
        """Recompute centre, MDF basis, projected means; rotate the covariances into the new basis."""
        order = np.argsort(-node.x_count, kind="stable")
        centre = node.x_mean.mean(axis=0)
        basis = gram_schmidt(node.x_mean[order[:-1]] - centre)  # the last vector is dependent
        if node.basis is not None:
            rot = basis @ node.basis.T
            node.gamma = np.einsum("ij,cjk,lk->cil", rot, node.gamma, rot)
        else:
            node.gamma = np.zeros((len(node.x_count), basis.shape[0], basis.shape[0]))
        node.centre = centre
        node.basis = basis
        node.z_mean = (node.x_mean - centre) @ basis.T
        node.forget_caches()

    def _learn(self, node: _Node, x: np.ndarray, y: np.ndarray) -> None:
        """Double-clustering update of a plastic node with one sample."""
        dy = np.sum((node.y_mean - y) ** 2, axis=1)
        j = int(np.argmin(dy))
        c = len(node.x_count)
        if c < self.q and math.sqrt(dy[j]) > self.delta_y:  # open a new y/x-cluster pair
            node.x_mean = np.vstack([node.x_mean, x])
            node.y_mean = np.vstack([node.y_mean, y])
            node.x_count = np.append(node.x_count, 1.0)
            node.y_count = np.append(node.y_count, 1.0)
            dim = node.basis.shape[0]
            node.gamma = np.concatenate([node.gamma, np.zeros((1, dim, dim))])
            node.children.append(_Leaf(self.input_dim, self.output_dim, node.depth + 1))
            self._rebasis(node)
            return
        pulled = np.argsort(dy, kind="stable")[: max(1, int(round(self.pull_portion * c)))]
        node.y_count[pulled] += 1.0
        node.x_count[j] += 1.0
        weights = self.schedule.new_weight(np.append(node.y_count[pulled], node.x_count[j]))
        node.y_mean[pulled] += weights[:-1, None] * (y - node.y_mean[pulled])
        w = float(weights[-1])
        delta = x - node.x_mean[j]
        dz = node.basis @ delta
        node.gamma[j] = (1.0 - w) * (node.gamma[j] + w * np.outer(dz, dz))
        node.x_mean[j] += w * delta
        self._rebasis(node)

    # ------------------------------------------------------------------ leaves
    def _metric_map(self, node: _Node) -> np.ndarray:
        """``C̄⁻¹M`` with ``C̄C̄ᵀ = w_eρ²I + (w_m + w_g)S_w``: maps an input difference into the
        node's pooled-SDNLL whitened subspace."""
        if node._metric is None:
            w_e, w_m, w_g = (float(w) for w in sdnll_weights(node.n, self.q, self.n_s))
            s_w = node.pooled_scatter
            pooled = w_e * self._rho2(node, s_w) * np.eye(len(s_w)) + (w_m + w_g) * s_w
            node._metric = np.linalg.solve(np.linalg.cholesky(pooled), node.basis)
        return node._metric

    def _nearest_in_leaf(self, leaf: _Leaf, path: list[_Node], x: np.ndarray,
                         count: int = 1) -> np.ndarray:
        """Indices of the ``count`` micro-clusters of ``leaf`` nearest ``x``, nearest first.

        The distance is the sum over the internal nodes on ``path`` of the pooled-SDNLL Mahalanobis
        distance in each node's MDF subspace, ``Σ_a ‖C̄_a⁻¹ M_a (x − x̄_j)‖²`` (Euclidean in the
        input space for the root leaf or with ``leaf_metric="euclidean"``).
        """
        size = leaf.size
        xs = leaf.x[:size]
        if not path or self.leaf_metric == "euclidean":
            d2 = leaf.sqnorm[:size] - 2.0 * (xs @ x)
        else:
            self._sync_frozen(leaf, path)
            d2 = np.zeros(size)
            if leaf.frozen_maps is not None:
                d2 += np.sum((leaf.frozen_proj[:size] - leaf.frozen_maps @ x) ** 2, axis=1)
            if leaf.n_frozen < len(path):
                maps = np.vstack([self._metric_map(node) for node in path[leaf.n_frozen:]])
                d2 += np.sum((xs @ maps.T - maps @ x) ** 2, axis=1)
        if not d2.min() > _SQ_EXACT_BELOW:  # rounding cannot rank the nearest rows
            return _rank_near_rows(d2, xs, x)[:count]
        if count == 1 or count >= size:
            return np.argsort(d2, kind="stable")[:count]
        part = np.argpartition(d2, count - 1)[:count]
        return part[np.argsort(d2[part], kind="stable")]

    def _sync_frozen(self, leaf: _Leaf, path: list[_Node]) -> None:
        """Bring the leaf's cached projections up to the frozen prefix of ``path``."""
        n_frozen = 0
        while n_frozen < len(path) and path[n_frozen].frozen:  # frozen nodes form a prefix
            n_frozen += 1
        if n_frozen > leaf.n_frozen:
            leaf.extend_frozen(np.vstack([self._metric_map(node)
                                          for node in path[leaf.n_frozen:n_frozen]]), n_frozen)

    def _leaves_under(self, node: _Node | _Leaf, path: list[_Node]):
        """``(leaf, path to it)`` for every leaf of the subtree of ``node`` (``path``: its ancestors)."""
        stack = [(node, path)]
        while stack:
            node, path = stack.pop()
            if node.is_leaf:
                yield node, path
            else:
                stack.extend((child, path + [node]) for child in node.children)

    def _store(self, leaf: _Leaf, path: list[_Node], x: np.ndarray, y: np.ndarray
               ) -> tuple[int, bool]:
        """Create a micro-cluster for ``(x, y)`` or merge it; return ``(id, created)``."""
        leaf.n += 1
        if leaf.size:
            d2 = leaf.sqnorm[: leaf.size] - 2.0 * (leaf.x[: leaf.size] @ x) + x @ x
            j, dist = _nearest_row(d2, leaf.x[: leaf.size], x)
            close = dist <= self.delta_x
            if close or leaf.size >= self.leaf_capacity:
                if not close:
                    j = int(self._nearest_in_leaf(leaf, path, x)[0])
                leaf.merge(j, x, y, self.schedule)
                pid = int(leaf.ids[j])
                self._keep_reachable(pid, leaf, path)
                return pid, False
        pid = self._next_id
        self._next_id += 1
        leaf.append(x, y, 1.0, pid, self.leaf_capacity)
        self._leaf_of[pid] = leaf
        return pid, True

    def _keep_reachable(self, pid: int, leaf: _Leaf, path: list[_Node]) -> None:
        """Move micro-cluster ``pid`` of ``leaf`` to the leaf its (just moved) x-mean routes to.

        Greedy retrieval of the mean must reach the leaf that holds it (module docstring, *Stable
        routing*). The move keeps the id; it is skipped if the target leaf is full. Emptying
        ``leaf`` changes no other route: retrieval skips empty children, and no other route went
        into ``leaf``'s subtree without ending at one of its micro-clusters.
        """
        j = int(np.flatnonzero(leaf.ids[: leaf.size] == pid)[0])
        target, target_path = self._descend(leaf.x[j], 1)
        if target is leaf or target.size >= self.leaf_capacity:
            return
        x, y, count = leaf.x[j].copy(), leaf.y[j].copy(), float(leaf.count[j])
        leaf.remove(j)
        for node in path:
            node.n_protos -= 1
        if self.leaf_metric == "path":
            self._sync_frozen(target, target_path)
        target.append(x, y, count, pid, self.leaf_capacity)
        for node in target_path:
            node.n_protos += 1
        self._leaf_of[pid] = target

    def _split(self, leaf: _Leaf, path: list[_Node]) -> None:
        """Turn ``leaf`` into an internal node with up to ``q`` leaf children."""
        m = leaf.size
        if m < 2:
            return
        xs, ys, cnt = leaf.x[:m], leaf.y[:m], leaf.count[:m]
        labels = _weighted_kmeans(ys, cnt, self.q)
        if labels.max() < 1:  # outputs do not separate: cluster the inputs instead
            labels = _weighted_kmeans(xs, cnt, self.q)
            if labels.max() < 1:
                return
        c = int(labels.max()) + 1
        node = _Node(leaf.depth)
        node.n = leaf.n
        weights = np.zeros((m, c))
        weights[np.arange(m), labels] = cnt
        node.x_count = weights.sum(axis=0)
        node.y_count = node.x_count.copy()
        weights /= node.x_count  # each cluster's sample weights now sum to 1
        node.x_mean = weights.T @ xs
        node.y_mean = weights.T @ ys
        self._rebasis(node)
        dz = (xs - node.centre) @ node.basis.T - node.z_mean[labels]
        node.gamma = np.einsum("mc,mi,mj->cij", weights, dz, dz)
        node.forget_caches()
        node.children = [_Leaf(self.input_dim, self.output_dim, leaf.depth + 1) for _ in range(c)]
        route = np.argmin(self._sdnll(node, xs), axis=1)
        for j in range(m):
            child = node.children[route[j]]
            child.append(xs[j], ys[j], cnt[j], int(leaf.ids[j]), self.leaf_capacity)
            child.n += int(round(cnt[j]))
            self._leaf_of[int(leaf.ids[j])] = child
        node.n_protos = m
        node.frozen = self.freeze_depth == 0
        if path:
            parent = path[-1]
            parent.children[parent.children.index(leaf)] = node
        else:
            self.root = node
        newly_frozen = [i for i, ancestor in enumerate(path) if not ancestor.frozen
                        and self.freeze_depth is not None
                        and leaf.depth - ancestor.depth >= self.freeze_depth]
        for i in newly_frozen:
            path[i].frozen = True
        # keep the frozen-prefix projections of the leaves warm (retrieval never pays for them)
        top, above = (path[newly_frozen[0]], path[:newly_frozen[0]]) if newly_frozen else (node, path)
        if self.leaf_metric == "path":
            for child, child_path in self._leaves_under(top, above):
                self._sync_frozen(child, child_path)

    # ------------------------------------------------------------------ retrieval
    def _descend(self, x: np.ndarray, k: int) -> tuple[_Leaf, list[_Node]]:
        """Beam search: the best-scoring non-empty leaf and the internal nodes above it."""
        xq = x[None, :]
        if k == 1:  # greedy descent: the same choices as the beam, without its bookkeeping
            node, path = self.root, []
            while not node.is_leaf:
                cost = self._sdnll(node, xq)[0]
                cost[[child.n_protos == 0 for child in node.children]] = np.inf
                path.append(node)
                node = node.children[int(np.argmin(cost))]
            return node, path
        beam: list[tuple[float, _Node | _Leaf, list[_Node]]] = [(0.0, self.root, [])]
        while any(not node.is_leaf for _, node, _ in beam):
            expanded: list[tuple[float, _Node | _Leaf, list[_Node]]] = []
            for score, node, path in beam:
                if node.is_leaf:
                    expanded.append((score, node, path))
                    continue
                neg = -self._sdnll(node, xq)[0]
                top = float(neg.max())
                logpost = neg - (top + math.log(float(np.sum(np.exp(neg - top)))))
                for i, child in enumerate(node.children):
                    if child.n_protos > 0:
                        expanded.append((score + float(logpost[i]), child, path + [node]))
            expanded.sort(key=lambda item: -item[0])
            beam = expanded[:k]
        return beam[0][1], beam[0][2]


class BruteForceMemory:
    """Amnesic nearest-prototype memory: the baseline and test oracle for :class:`IHDR`.

    Every sample joins the nearest prototype (Euclidean in the input space) if it lies within
    ``delta_x`` of it or the memory is full (``max_prototypes``), by amnesic average [JW03, Eq. 6-7];
    otherwise it becomes a new prototype. With ``delta_x = 0`` and no cap it stores every distinct
    sample: retrieval is then exact raw-space nearest neighbour. Retrieval scans all prototypes
    (``O(N d)`` per query). Notebook: ``notebooks/05_memory_ihdr.ipynb``.

    Parameters
    ----------
    input_dim, output_dim : int
        Dimensions of ``x`` and ``y``, ≥ 1.
    delta_x : float
        Merge radius, ≥ 0 (default 0).
    max_prototypes : int or None
        Cap on the number of prototypes, ≥ 1; ``None`` for no cap.
    schedule : AmnesicSchedule, optional
        The amnesic function; ``AmnesicSchedule()`` by default.

    Notes
    -----
    Ids, :meth:`update`'s return value and ``retrieve(x, k, return_id=True) -> (y, id, distance)``
    follow :class:`IHDR`. Here ``k`` is the number of nearest prototypes whose y-means are averaged
    (``k = 1``: nearest neighbour); the id and distance are those of the nearest.
    """

    def __init__(self, input_dim: int, output_dim: int, *, delta_x: float = 0.0,
                 max_prototypes: int | None = None, schedule: AmnesicSchedule | None = None) -> None:
        self.input_dim = check_int("input_dim", input_dim, low=1)
        self.output_dim = check_int("output_dim", output_dim, low=1)
        self.delta_x = check_real("delta_x", delta_x, low=0.0)
        self.max_prototypes = (None if max_prototypes is None
                               else check_int("max_prototypes", max_prototypes, low=1))
        if schedule is not None and not isinstance(schedule, AmnesicSchedule):
            raise TypeError(f"schedule must be an AmnesicSchedule, got {type(schedule).__name__}")
        self.schedule = schedule if schedule is not None else AmnesicSchedule()
        self._leaf = _Leaf(self.input_dim, self.output_dim, 0)
        self.n_samples = 0

    def __len__(self) -> int:
        """Number of stored prototypes."""
        return self._leaf.size

    def update(self, x: ArrayLike, y: ArrayLike) -> int:
        """Store one sample; return the id of the prototype it created or joined."""
        x, y = _check_pair(x, y, self.input_dim, self.output_dim)
        self.n_samples += 1
        leaf = self._leaf
        if leaf.size:
            j, dist = _nearest_row(self._sq_distances(x), leaf.x[: leaf.size], x)
            full = self.max_prototypes is not None and leaf.size >= self.max_prototypes
            if full or dist <= self.delta_x:
                leaf.merge(j, x, y, self.schedule)
                return j
        limit = self.max_prototypes if self.max_prototypes is not None else 2 ** 62
        leaf.append(x, y, 1.0, leaf.size, limit)
        return leaf.size - 1

    def retrieve(self, x: ArrayLike, k: int = 1, return_id: bool = False
                 ) -> np.ndarray | tuple[np.ndarray, int, float]:
        """Mean y of the ``k`` nearest prototypes (and the nearest's id and distance)."""
        x = _check_vector("x", x, self.input_dim)
        k = check_int("k", k, low=1)
        _check_not_empty(len(self))
        d2 = self._sq_distances(x)
        if not d2.min() > _SQ_EXACT_BELOW:  # rounding cannot rank the nearest prototypes
            nearest = _rank_near_rows(d2, self._leaf.x[: len(self)], x)[:k]
        elif k == 1:
            nearest = np.array([int(np.argmin(d2))])
        else:
            kk = min(k, len(d2))
            nearest = np.argpartition(d2, kk - 1)[:kk]
            nearest = nearest[np.argsort(d2[nearest], kind="stable")]
        y = self._leaf.y[nearest].mean(axis=0)
        if not return_id:
            return y
        j = int(nearest[0])
        return y, j, _norm(x - self._leaf.x[j])

    def memory_bytes(self) -> int:
        """Bytes held by the prototype arrays (allocated capacity included)."""
        return self._leaf.nbytes()

    def prototype(self, prototype_id: int) -> tuple[np.ndarray, np.ndarray, float]:
        """``(x_mean, y_mean, count)`` of a prototype (copies)."""
        _check_not_empty(len(self))
        j = check_int("prototype_id", prototype_id, low=0, high=len(self) - 1)
        return self._leaf.x[j].copy(), self._leaf.y[j].copy(), float(self._leaf.count[j])

    def _sq_distances(self, x: np.ndarray) -> np.ndarray:
        leaf = self._leaf
        m = leaf.size
        return np.maximum(leaf.sqnorm[:m] - 2.0 * (leaf.x[:m] @ x) + x @ x, 0.0)


# ----------------------------------------------------------------------------------------------
# Experiments of the book chapter (rows of dicts, as everywhere in amd)
# ----------------------------------------------------------------------------------------------

#: Columns of :func:`quality_by_dimension`.
QUALITY_COLUMNS = ("input_dim", "ihdr_mse", "nn1_mse", "mean_mse", "ratio_to_nn1", "root_capture",
                   "random_capture", "depth", "leaves", "prototypes")
#: Columns of :func:`growth_trace`.
GROWTH_COLUMNS = ("samples", "prototypes", "leaves", "internal_nodes", "depth", "memory_bytes")
#: Columns of :func:`retrieval_timing`.
TIMING_COLUMNS = ("stored", "ihdr_retrieve_us", "brute_retrieve_us", "ihdr_update_us", "depth",
                  "leaves")


def relevant_regression(n: int, input_dim: int, rng: np.random.Generator, noise: float = 0.1
                        ) -> tuple[np.ndarray, np.ndarray]:
    """The chapter's test problem: ``x ~ N(0, I_d)``, ``y = sin(1.5 x₀) + 0.5 x₁ + ε``.

    Only two of the ``input_dim ≥ 2`` dimensions matter, so raw-space nearest neighbour drowns in the
    others. ``ε ~ N(0, noise²)``.

    Returns
    -------
    (x, y) : tuple of numpy.ndarray
        Shapes ``(n, input_dim)`` and ``(n, 1)``.
    """
    n = check_int("n", n, low=1)
    input_dim = check_int("input_dim", input_dim, low=2)
    noise = check_real("noise", noise, low=0.0)
    x = rng.normal(size=(n, input_dim))
    y = np.sin(1.5 * x[:, 0]) + 0.5 * x[:, 1] + noise * rng.normal(size=n)
    return x, y[:, None]


def stream(memory: IHDR | BruteForceMemory, x: ArrayLike, y: ArrayLike) -> np.ndarray:
    """Feed the rows of ``x`` and ``y`` to ``memory.update`` in order; return the prototype ids."""
    return np.array([memory.update(xi, yi) for xi, yi in zip(np.asarray(x), np.asarray(y))])


def predict(memory: IHDR | BruteForceMemory, x: ArrayLike, k: int = 1) -> np.ndarray:
    """``memory.retrieve`` for every row of ``x``: shape ``(n, output_dim)``."""
    return np.array([memory.retrieve(xi, k=k) for xi in np.asarray(x)])


def quality_by_dimension(input_dims: tuple[int, ...] = (20, 50, 100, 500), n_train: int = 6000,
                         n_test: int = 400, seed: int = 0, noise: float = 0.1,
                         **params: Any) -> list[dict[str, Any]]:
    """Test MSE of IHDR, raw-space 1-NN and the training mean as the input dimension grows.

    For each ``d`` a fresh problem (:func:`relevant_regression`, seeded by ``seed`` and ``d``) is
    streamed once into :class:`IHDR` (``params``) and into an exact nearest-neighbour memory. The
    row also reports how much of the relevant plane span{e₀, e₁} the root's MDF subspace captures
    (:func:`subspace_capture`) against ``D/d`` for a random subspace of the same dimension.
    """
    rows = []
    for d in input_dims:
        rng = np.random.default_rng([seed, d])
        x, y = relevant_regression(n_train, d, rng, noise)
        x_test, y_test = relevant_regression(n_test, d, rng, noise)
        memory = IHDR(d, 1, **params)
        stream(memory, x, y)
        nn1 = _nearest_neighbour(x, y, x_test)
        ihdr_mse = float(np.mean((predict(memory, x_test) - y_test) ** 2))
        nn1_mse = float(np.mean((nn1 - y_test) ** 2))
        bases = memory.mdf_bases()
        root = bases[0][1] if bases else np.zeros((0, d))
        rows.append({"input_dim": d, "ihdr_mse": ihdr_mse, "nn1_mse": nn1_mse,
                     "mean_mse": float(np.mean((y.mean(axis=0) - y_test) ** 2)),
                     "ratio_to_nn1": ihdr_mse / nn1_mse,
                     "root_capture": subspace_capture(root, np.eye(d)[:2]) if len(root) else 0.0,
                     "random_capture": root.shape[0] / d, "depth": memory.depth(),
                     "leaves": memory.n_leaves(), "prototypes": len(memory)})
    return rows


def growth_trace(input_dim: int = 50, n_train: int = 6000, every: int = 250, seed: int = 0,
                 noise: float = 0.1, **params: Any) -> list[dict[str, Any]]:
    """How the tree grows on a stream: its size every ``every`` samples (IHDR with ``params``)."""
    every = check_int("every", every, low=1)
    rng = np.random.default_rng(seed)
    x, y = relevant_regression(n_train, input_dim, rng, noise)
    memory = IHDR(input_dim, 1, **params)
    rows = []
    for i in range(n_train):
        memory.update(x[i], y[i])
        if (i + 1) % every == 0 or i + 1 == n_train:
            rows.append({"samples": i + 1, "prototypes": len(memory), "leaves": memory.n_leaves(),
                         "internal_nodes": memory.n_internal(), "depth": memory.depth(),
                         "memory_bytes": memory.memory_bytes()})
    return rows


def retrieval_timing(sizes: tuple[int, ...] = (1000, 3000, 10000), input_dim: int = 500,
                     n_queries: int = 100, seed: int = 0, **params: Any) -> list[dict[str, Any]]:
    """Median wall-clock time per retrieval of IHDR and of a brute-force scan, by number stored.

    One stream (:func:`relevant_regression`) grows the memory; at each size the same ``n_queries``
    fresh queries are timed one by one on both, and the next ``n_queries`` updates too. Medians,
    because a busy machine adds long outliers. Timings depend on the machine;
    ``benchmarks/bench_memory.py`` is the reference measurement.
    """
    sizes = tuple(sorted(check_int("sizes", s, low=1) for s in sizes))
    n_queries = check_int("n_queries", n_queries, low=1)
    rng = np.random.default_rng(seed)
    total = sizes[-1] + n_queries * len(sizes)
    x, y = relevant_regression(total, input_dim, rng)
    queries, _ = relevant_regression(n_queries, input_dim, rng)
    memory = IHDR(input_dim, 1, **params)
    stored = np.empty((total, input_dim))
    sq = np.empty(total)
    filled = 0
    rows = []
    for size in sizes:
        while filled < size:
            memory.update(x[filled], y[filled])
            stored[filled], sq[filled] = x[filled], x[filled] @ x[filled]
            filled += 1
        ihdr = _median_seconds(memory.retrieve, queries)
        brute = _median_seconds(lambda q: int(np.argmin(sq[:filled] - 2.0 * (stored[:filled] @ q))),
                                queries)
        update = _median_seconds(lambda i: memory.update(x[i], y[i]),
                                 range(filled, filled + n_queries))
        stored[filled:filled + n_queries] = x[filled:filled + n_queries]
        sq[filled:filled + n_queries] = np.sum(x[filled:filled + n_queries] ** 2, axis=1)
        filled += n_queries
        rows.append({"stored": size, "ihdr_retrieve_us": 1e6 * ihdr, "brute_retrieve_us": 1e6 * brute,
                     "ihdr_update_us": 1e6 * update, "depth": memory.depth(),
                     "leaves": memory.n_leaves()})
    return rows


def capture_by_node(memory: IHDR, directions: ArrayLike) -> list[dict[str, Any]]:
    """For every internal node: how much of span(``directions``) its MDF subspace captures
    (:func:`subspace_capture`), with the expectation ``D/d`` for a random subspace."""
    directions = np.atleast_2d(np.asarray(directions, dtype=float))
    rows = []
    for node in memory._nodes():
        if node.is_leaf:
            continue
        rows.append({"depth": node.depth, "samples": node.n, "dim": node.basis.shape[0],
                     "capture": subspace_capture(node.basis, directions) if node.basis.size else 0.0,
                     "random_capture": node.basis.shape[0] / memory.input_dim,
                     "frozen": node.frozen})
    return sorted(rows, key=lambda row: (row["depth"], -row["samples"]))


def _median_seconds(fn: Any, items: Any) -> float:
    """Median wall-clock seconds of ``fn(item)`` over ``items``."""
    import time

    times = []
    for item in items:
        start = time.perf_counter()
        fn(item)
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def _nearest_neighbour(x: np.ndarray, y: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """Exact raw-space 1-NN outputs for many queries (vectorised, in blocks)."""
    sq = np.sum(x ** 2, axis=1)
    out = np.empty((len(queries), y.shape[1]))
    for start in range(0, len(queries), 256):
        block = queries[start:start + 256]
        out[start:start + 256] = y[np.argmin(sq[None, :] - 2.0 * block @ x.T, axis=1)]
    return out
