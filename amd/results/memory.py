r"""The experiments of the IHDR memory: quality, growth, speed and what decides them [JW03, Sec. 5.4].

Chapter 5, *IHDR memory*. Each experiment streams the chapter's test problem
(:func:`relevant_regression`), in which only two of the ``d`` input dimensions matter,

.. math::

    x \sim \mathcal N(0, I_d),\qquad y = \sin(1.5\,x_0) + 0.5\,x_1 + \varepsilon,\qquad
    \varepsilon \sim \mathcal N(0, \sigma^2),

once into :class:`~amd.memory.IHDR` (Hwang & Weng 2000; Weng & Hwang 2007) and returns one dict
per row; :data:`RESULTS` declares them for ``python -m amd reproduce NAME``. The errors are test
mean squared errors, :math:`\frac1m\sum_j \lVert \hat y_j - y_j \rVert^2` over fresh points.

References
----------
[JW03] Joshi & Weng (2003), Neural Networks 16:701-710, Sec. 5.4.
Hwang & Weng (2000), Hierarchical discriminant regression, IEEE PAMI 22(11):1277-1293.
Weng & Hwang (2007), Incremental hierarchical discriminant regression, IEEE TNN 18(2):397-415.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from amd.core.streams import stream as random_stream
from amd.core.validation import check_choice, check_int, check_real
from amd.memory import IHDR, LEAF_METRICS, BruteForceMemory, subspace_capture
from amd.results.base import SEED, Option, Result

__all__ = ["QUALITY_COLUMNS", "GROWTH_COLUMNS", "TIMING_COLUMNS", "ORACLE_COLUMNS",
           "LEAF_METRIC_COLUMNS", "FREEZE_COLUMNS", "relevant_regression", "stream", "predict",
           "quality_by_dimension", "growth_trace", "retrieval_timing", "capture_by_node",
           "oracle_comparison", "leaf_metric_comparison", "freeze_comparison", "RESULTS"]

#: The notebook of the chapter.
CHAPTER = "05_memory_ihdr"

#: Columns of :func:`quality_by_dimension`.
QUALITY_COLUMNS = ("input_dim", "ihdr_mse", "nn1_mse", "mean_mse", "ratio_to_nn1", "root_capture",
                   "random_capture", "depth", "leaves", "prototypes")
#: Columns of :func:`growth_trace`.
GROWTH_COLUMNS = ("samples", "prototypes", "leaves", "internal_nodes", "depth", "memory_bytes")
#: Columns of :func:`retrieval_timing`.
TIMING_COLUMNS = ("stored", "ihdr_retrieve_us", "brute_retrieve_us", "ihdr_update_us", "depth",
                  "leaves")
#: Columns of :func:`oracle_comparison`.
ORACLE_COLUMNS = ("answer", "test_mse")
#: Columns of :func:`leaf_metric_comparison`.
LEAF_METRIC_COLUMNS = ("leaf_metric", "test_mse")
#: Columns of :func:`freeze_comparison`.
FREEZE_COLUMNS = ("freeze_depth", "self_hits", "test_mse")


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
    streamed once into :class:`~amd.memory.IHDR` (``params``) and into an exact nearest-neighbour
    memory. The row also reports how much of the relevant plane span{e₀, e₁} the root's MDF
    subspace captures (:func:`~amd.memory.subspace_capture`) against ``D/d`` for a random subspace
    of the same dimension.
    """
    rows = []
    for d in input_dims:
        rng = random_stream(seed, d)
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


def growth_trace(input_dim: int = 50, n_train: int = 6000, every: int = 100, seed: int = 0,
                 noise: float = 0.1, **params: Any) -> list[dict[str, Any]]:
    """How the tree grows on a stream: its size every ``every`` samples (IHDR with ``params``)."""
    every = check_int("every", every, low=1)
    rng = random_stream(seed)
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


def retrieval_timing(sizes: tuple[int, ...] = (1000, 3000, 10000, 30000), input_dim: int = 500,
                     n_queries: int = 100, seed: int = 0,
                     **params: Any) -> list[dict[str, Any]]:
    """Median wall-clock time per retrieval of IHDR and of a brute-force scan, by number stored.

    One stream (:func:`relevant_regression`) grows the memory; at each size the same ``n_queries``
    fresh queries are timed one by one on both, and the next ``n_queries`` updates too. Medians,
    because a busy machine adds long outliers. Timings depend on the machine;
    ``benchmarks/bench_memory.py`` is the reference measurement.
    """
    sizes = tuple(sorted(check_int("sizes", s, low=1) for s in sizes))
    n_queries = check_int("n_queries", n_queries, low=1)
    rng = random_stream(seed)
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
    (:func:`~amd.memory.subspace_capture`), with the expectation ``D/d`` for a random subspace."""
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


def oracle_comparison(input_dim: int = 50, n_train: int = 6000, n_test: int = 400, seed: int = 0,
                      noise: float = 0.1, **params: Any) -> list[dict[str, Any]]:
    """Where IHDR's error comes from: its answer against two oracles that know ``x₀, x₁`` matter.

    One :class:`~amd.memory.IHDR` (``params``) learns a stream of :func:`relevant_regression`
    (seed ``seed``; the test points from seed ``[seed, 1]``). Rows, by test MSE: raw 1-NN on
    ``(x₀, x₁)`` among all stored samples (``"oracle 1-NN on (x0, x1)"``), the best micro-cluster
    by ``(x₀, x₁)`` in the leaf IHDR reaches (``"oracle within IHDR's leaf"``), and IHDR's own
    answer (``"IHDR"``).
    """
    x, y, x_test, y_test = _chapter_problem(input_dim, n_train, n_test, seed, noise)
    memory = IHDR(input_dim, 1, **params)
    stream(memory, x, y)
    oracle_all = y[np.argmin(((x_test[:, None, :2] - x[None, :, :2]) ** 2).sum(axis=2), axis=1)]
    in_leaf = []
    for xq in x_test:
        _, xs, ys = memory.candidates(xq)
        in_leaf.append(ys[np.argmin(((xs[:, :2] - xq[:2]) ** 2).sum(axis=1))])
    errors = {"oracle 1-NN on (x0, x1)": np.mean((oracle_all - y_test) ** 2),
              "oracle within IHDR's leaf": np.mean((np.array(in_leaf) - y_test) ** 2),
              "IHDR": np.mean((predict(memory, x_test) - y_test) ** 2)}
    return [{"answer": answer, "test_mse": float(mse)} for answer, mse in errors.items()]


def leaf_metric_comparison(input_dim: int = 50, n_train: int = 6000, n_test: int = 400,
                           seed: int = 0, noise: float = 0.1,
                           leaf_metrics: tuple[str, ...] = LEAF_METRICS,
                           **params: Any) -> list[dict[str, Any]]:
    """Test MSE of one tree answered with each leaf metric (``"path"``: the metric the tree learnt;
    ``"euclidean"``: raw input-space distance inside the leaf).

    The tree is grown once with ``params`` (its own ``leaf_metric``), then its ``leaf_metric`` is
    switched for each row.
    """
    leaf_metrics = tuple(check_choice("leaf_metrics", m, LEAF_METRICS) for m in leaf_metrics)
    x, y, x_test, y_test = _chapter_problem(input_dim, n_train, n_test, seed, noise)
    memory = IHDR(input_dim, 1, **params)
    stream(memory, x, y)
    rows = []
    for metric in leaf_metrics:
        memory.leaf_metric = metric
        rows.append({"leaf_metric": metric,
                     "test_mse": float(np.mean((predict(memory, x_test) - y_test) ** 2))})
    return rows


def freeze_comparison(input_dim: int = 50, n_train: int = 6000, n_test: int = 400, seed: int = 0,
                      noise: float = 0.1, freeze_depths: tuple[int | None, ...] = (2, 1, 0),
                      **params: Any) -> list[dict[str, Any]]:
    """Stable ids against accuracy: one tree per ``freeze_depth`` on the same stream.

    ``self_hits`` is the fraction of the stored contexts whose retrieval returns their own
    prototype (1 with ``freeze_depth=0``, stable routing); ``test_mse`` the error on fresh points.
    """
    x, y, x_test, y_test = _chapter_problem(input_dim, n_train, n_test, seed, noise)
    rows = []
    for depth in freeze_depths:
        memory = IHDR(input_dim, 1, **{**params, "freeze_depth": depth})
        ids = stream(memory, x, y)
        rows.append({"freeze_depth": depth, "self_hits": _self_hits(memory, x, ids),
                     "test_mse": float(np.mean((predict(memory, x_test) - y_test) ** 2))})
    return rows


def _median_seconds(fn: Any, items: Any) -> float:
    """Median wall-clock seconds of ``fn(item)`` over ``items``."""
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


def _chapter_problem(input_dim: int, n_train: int, n_test: int, seed: int, noise: float
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(x, y, x_test, y_test)`` of :func:`relevant_regression`: the samples from the random stream
    ``(seed)``, the test points from ``(seed, 1)`` (:func:`amd.core.streams.stream`)."""
    x, y = relevant_regression(n_train, input_dim, random_stream(seed), noise)
    x_test, y_test = relevant_regression(n_test, input_dim, random_stream(seed, 1), noise)
    return x, y, x_test, y_test


def _self_hits(memory: IHDR, contexts: np.ndarray, ids: np.ndarray) -> float:
    """Fraction of ``contexts`` whose retrieval returns the prototype id stored for them."""
    return float(np.mean([memory.retrieve(c, return_id=True)[1] == i for c, i in zip(contexts, ids)]))


# ----------------------------------------------------------------------------------------------
# The results of the chapter (python -m amd reproduce NAME)
# ----------------------------------------------------------------------------------------------

_N_TRAIN = Option("n_train", help="samples streamed once (default 6000)")
_N_TEST = Option("n_test", help="fresh test points (default 400)")
_DIM50 = Option("input_dim", low=2, help="input dimension, 2 of them relevant (default 50)")

RESULTS: tuple[Result, ...] = (
    Result("ihdr-quality", CHAPTER, quality_by_dimension, QUALITY_COLUMNS,
           "Test MSE of IHDR, raw-space 1-NN and the mean as the input dimension grows "
           "[JW03, Sec. 5.4]", (SEED, _N_TRAIN, _N_TEST)),
    Result("ihdr-growth", CHAPTER, growth_trace, GROWTH_COLUMNS,
           "Size of the IHDR tree along a stream of contexts [JW03, Sec. 5.4]",
           (SEED, _N_TRAIN, _DIM50, Option("every", help="samples between rows (default 250)"))),
    Result("ihdr-timing", CHAPTER, retrieval_timing, TIMING_COLUMNS,
           "Median retrieval time of IHDR and of a brute-force scan by number stored "
           "(machine-dependent) [JW03, Sec. 5.4]",
           (SEED, Option("input_dim", help="input dimension (default 500)"),
            Option("n_queries", help="timed queries and updates per size (default 100)"))),
    Result("ihdr-oracle", CHAPTER, oracle_comparison, ORACLE_COLUMNS,
           "IHDR's test MSE against oracles that know the relevant dimensions [JW03, Sec. 5.4]",
           (SEED, _N_TRAIN, _N_TEST, _DIM50)),
    Result("ihdr-leaf-metric", CHAPTER, leaf_metric_comparison, LEAF_METRIC_COLUMNS,
           "Test MSE of one IHDR tree with the path and the Euclidean leaf metric "
           "[JW03, Sec. 5.4]", (SEED, _N_TRAIN, _N_TEST, _DIM50)),
    Result("ihdr-freeze", CHAPTER, freeze_comparison, FREEZE_COLUMNS,
           "Own-prototype retrieval and test MSE of IHDR by freeze_depth [JW03, Sec. 5.4]",
           (SEED, _N_TRAIN, _N_TEST, _DIM50)),
)
