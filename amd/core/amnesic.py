"""Amnesic averaging: a running mean that keeps weighting new samples [JW03, Sec. 4.1, Eq. 6–7].

The newest of ``n`` samples weighs ``(1 + μ(n))/n`` instead of ``1/n``:

.. math::

    \\bar x_n = \\frac{n-1-\\mu(n)}{n}\\bar x_{n-1} + \\frac{1+\\mu(n)}{n} x_n, \\qquad
    \\mu(n) = \\begin{cases} 0 & n \\le n_1 \\\\
              c\\,(n - n_1)/(n_2 - n_1) & n_1 < n \\le n_2 \\\\
              c + (n - n_2)/m & n > n_2 \\end{cases}

with the paper's ``c = 2`` and the ``n1 = 20, n2 = 500, m = 1000`` of Weng's CCIPCA (Weng, Zhang &
Hwang 2003), ``μ`` clamped to ``n − 1``. Sample ``i`` of ``n`` keeps the weight
:math:`a_i = w_i \\prod_{j>i}(1 - w_j)`, :math:`w_j = (1 + \\mu(j))/j` (:func:`sample_weights`); the
effective memory window is :math:`1/\\sum_i a_i^2` (:func:`effective_window`), ``n`` for the plain
mean and about ``2m − 1`` for large ``n``. Shared by the AVQ micro-clusters (HCGS) and the IHDR
memory. Chapter 3, *Amnesic averaging*.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from amd.core.validation import check_array, check_int, check_real

__all__ = ["AmnesicSchedule", "amnesic_mu", "amnesic_update", "sample_weights", "effective_window",
           "running_means", "AmnesicMean", "AmnesicCovariance"]


@dataclass(frozen=True)
class AmnesicSchedule:
    """Parameters of the amnesic function μ(n) [JW03, Eq. 7].

    Parameters
    ----------
    n1 : float
        Up to ``n1`` samples the mean is the plain average (μ = 0). Must satisfy ``0 ≤ n1 < n2``.
    n2 : float
        End of the linear ramp of μ from 0 to ``c``.
    m : float
        Beyond ``n2``, μ grows by ``1/m`` per sample. Must be > 0.
    c : float
        Height of the ramp; the paper prints 2. Must be ≥ 0.
    """

    n1: float = 20.0
    n2: float = 500.0
    m: float = 1000.0
    c: float = 2.0

    def __post_init__(self) -> None:
        check_real("n1", self.n1, low=0.0)
        check_real("n2", self.n2, low=0.0)
        if self.n1 >= self.n2:
            raise ValueError(f"n1 must be smaller than n2, got n1={self.n1}, n2={self.n2}")
        check_real("m", self.m, low=0.0, low_open=True)
        check_real("c", self.c, low=0.0)

    def mu(self, n: ArrayLike) -> np.ndarray:
        """Return μ(n) for sample counts ``n ≥ 1`` (vectorised) [JW03, Eq. 7]."""
        return amnesic_mu(n, self.n1, self.n2, self.m, self.c)

    def new_weight(self, n: ArrayLike) -> np.ndarray:
        """Weight ``(1 + μ(n))/n`` that the n-th sample receives in the mean [JW03, Eq. 6]."""
        n = np.asarray(n, dtype=float)
        return (1.0 + self.mu(n)) / n


def amnesic_mu(n: ArrayLike, n1: float = 20.0, n2: float = 500.0, m: float = 1000.0,
               c: float = 2.0) -> np.ndarray:
    """The amnesic parameter μ(n) [JW03, Sec. 4.1, Eq. 7], clamped to ``n − 1``.

    Parameters
    ----------
    n : array_like
        Sample count(s), each ≥ 1.
    n1, n2, m, c : float
        Schedule parameters, see :class:`AmnesicSchedule`.

    Returns
    -------
    numpy.ndarray
        μ(n), same shape as ``n``.
    """
    n = np.asarray(n, dtype=float)
    if not np.isfinite(n).all() or (n < 1).any():
        raise ValueError("n must be a finite sample count >= 1")
    ramp = c * (n - n1) / (n2 - n1)
    tail = c + (n - n2) / m
    mu = np.where(n <= n1, 0.0, np.where(n <= n2, ramp, tail))
    return np.minimum(mu, n - 1.0)


def amnesic_update(mean: ArrayLike, sample: ArrayLike, count: ArrayLike,
                   schedule: AmnesicSchedule) -> np.ndarray:
    """One batched step of Eq. 6: ``x̄_n = (1 − w) x̄_{n−1} + w x_n`` with ``w = (1 + μ(n))/n``.

    Parameters
    ----------
    mean : array_like, shape (..., D) or (...)
        Current means ``x̄_{n−1}``.
    sample : array_like, same shape as ``mean``
        New samples ``x_n``.
    count : array_like, shape (...)
        The count ``n ≥ 1`` *including* the new sample (one per mean).
    schedule : AmnesicSchedule
        The μ(n) schedule.

    Returns
    -------
    numpy.ndarray
        The new means [JW03, Sec. 4.1, Eq. 6].
    """
    mean = np.asarray(mean, dtype=float)
    sample = np.asarray(sample, dtype=float)
    if mean.shape != sample.shape:
        raise ValueError(f"sample must have the shape of mean {mean.shape}, got {sample.shape}")
    w = schedule.new_weight(count)
    if w.ndim < mean.ndim:  # one weight per vector: broadcast over its last axis
        w = w.reshape(w.shape + (1,) * (mean.ndim - w.ndim))
    return (1.0 - w) * mean + w * sample


def sample_weights(n: int, schedule: AmnesicSchedule) -> np.ndarray:
    """Weight of each of the samples ``1..n`` in the amnesic mean ``x̄_n`` (oldest first).

    ``x̄_n = Σ_i a_i x_i`` with ``a_i = w_i ∏_{j=i+1}^{n} (1 − w_j)`` and ``w_j = (1 + μ(j))/j``
    (Eq. 6 unrolled). The weights sum to 1; with μ ≡ 0 each is ``1/n``.
    """
    n = check_int("n", n, low=1)
    w = schedule.new_weight(np.arange(1, n + 1))
    # survival of sample i: product of (1 - w_j) over the later samples j > i
    later = np.concatenate([np.cumprod((1.0 - w[1:])[::-1])[::-1], [1.0]])
    return w * later


def effective_window(n: ArrayLike, schedule: AmnesicSchedule) -> np.ndarray:
    """Effective memory window ``1/Σ a_i²`` of the mean after ``n`` samples (Kish sample size).

    It equals ``n`` for the plain mean; the amnesic mean forgets, so its window grows more slowly
    and approaches ``(2 − w)/w ≈ 2m − 1`` as the newest weight ``w`` settles at ``1/m`` (from above
    when ``n2 < (1 + c) m``, as with the defaults, so the window stays below ``2m − 1``).
    """
    n_arr = np.atleast_1d(np.asarray(n))
    out = np.array([1.0 / np.sum(sample_weights(int(k), schedule) ** 2) for k in n_arr.ravel()])
    return out.reshape(np.shape(n)) if np.ndim(n) else out[0]


def running_means(samples: ArrayLike, schedule: AmnesicSchedule | None) -> np.ndarray:
    """The mean after each of ``samples`` (first axis = time), amnesic or plain (``schedule=None``).

    Returns an array of the shape of ``samples`` whose row ``n − 1`` is ``x̄_n`` (Eq. 6).
    """
    samples = check_array("samples", samples)
    if samples.ndim < 1 or samples.shape[0] < 1:
        raise ValueError("samples must have at least one sample along the first axis")
    n = np.arange(1, samples.shape[0] + 1)
    weights = 1.0 / n if schedule is None else schedule.new_weight(n)
    out = np.empty_like(samples)
    mean = np.zeros(samples.shape[1:])
    for i, (w, x) in enumerate(zip(weights, samples)):
        mean = mean + w * (x - mean)
        out[i] = mean
    return out


class AmnesicMean:
    """Incremental amnesic mean of scalars or vectors [JW03, Sec. 4.1, Eq. 6].

    Parameters
    ----------
    shape : tuple of int
        Shape of one sample (``()`` for scalars).
    schedule : AmnesicSchedule, optional
        The μ(n) schedule; ``AmnesicSchedule()`` by default.

    Examples
    --------
    >>> m = AmnesicMean()
    >>> for x in [1.0, 2.0, 3.0]:
    ...     _ = m.update(x)
    >>> float(m.mean), m.count
    (2.0, 3)
    """

    def __init__(self, shape: tuple[int, ...] = (), schedule: AmnesicSchedule | None = None) -> None:
        self.schedule = schedule if schedule is not None else AmnesicSchedule()
        self.shape = tuple(shape)
        self.mean = np.zeros(self.shape)
        self.count = 0

    def update(self, x: ArrayLike) -> np.ndarray:
        """Add one sample and return the new mean."""
        x = check_array("x", x, shape=self.shape)
        self.count += 1
        self.mean = amnesic_update(self.mean, x, self.count, self.schedule)
        return self.mean


class AmnesicCovariance:
    """Incremental amnesic mean and covariance of vectors (used by IHDR clusters).

    With ``δ = x_n − x̄_{n−1}`` and the same weight ``w = (1 + μ(n))/n`` as the mean [JW03, Eq. 6;
    Weng & Hwang 2007]: ``x̄_n = x̄_{n−1} + wδ`` and ``Γ_n = (1 − w)(Γ_{n−1} + w δδᵀ)``. With μ ≡ 0
    (``n ≤ n1``, so ``w = 1/n``) this is Welford's update and equals the batch mean and the batch
    (``1/n``) covariance exactly; with μ > 0 old samples are forgotten at the amnesic rate.

    Parameters
    ----------
    dim : int
        Vector dimension.
    schedule : AmnesicSchedule, optional
        The μ(n) schedule.
    """

    def __init__(self, dim: int, schedule: AmnesicSchedule | None = None) -> None:
        self.schedule = schedule if schedule is not None else AmnesicSchedule()
        self.dim = int(dim)
        self.mean = np.zeros(self.dim)
        self.cov = np.zeros((self.dim, self.dim))
        self.count = 0

    def update(self, x: ArrayLike) -> None:
        """Add one sample to the mean and the covariance."""
        x = check_array("x", x, shape=(self.dim,))
        self.count += 1
        w = float(self.schedule.new_weight(self.count))
        # Welford-style: with w = 1/n this reproduces the batch (biased, 1/n) covariance exactly.
        delta = x - self.mean
        self.mean = self.mean + w * delta
        self.cov = (1.0 - w) * (self.cov + w * np.outer(delta, delta))
