"""The brute-force memory: the baseline and test oracle of IHDR [JW03, Sec. 5.4, Eq. 6-7].

Chapter 5, *IHDR memory*. :class:`BruteForceMemory` keeps amnesic prototypes in one flat leaf and
scans them all on retrieval (``O(N d)`` per query).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from amd.core.amnesic import AmnesicSchedule
from amd.core.validation import check_int, check_real
from amd.memory.distances import SQ_EXACT_BELOW, check_vector, exact_norm, nearest_row, rank_near_rows
from amd.memory.ihdr import _check_not_empty, _check_pair
from amd.memory.tree import _Leaf

__all__ = ["BruteForceMemory"]


class BruteForceMemory:
    """Amnesic nearest-prototype memory: the baseline and test oracle for :class:`~amd.memory.IHDR`.

    Every sample joins the nearest prototype (Euclidean in the input space) if it lies within
    ``delta_x`` of it or the memory is full (``max_prototypes``), by amnesic average [JW03, Eq. 6-7];
    otherwise it becomes a new prototype. With ``delta_x = 0`` and no cap it stores every distinct
    sample: retrieval is then exact raw-space nearest neighbour. Retrieval scans all prototypes
    (``O(N d)`` per query).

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
    follow :class:`~amd.memory.IHDR`. Here ``k`` is the number of nearest prototypes whose y-means
    are averaged (``k = 1``: nearest neighbour); the id and distance are those of the nearest.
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
            j, dist = nearest_row(self._sq_distances(x), leaf.x[: leaf.size], x)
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
        x = check_vector("x", x, self.input_dim)
        k = check_int("k", k, low=1)
        _check_not_empty(len(self))
        d2 = self._sq_distances(x)
        if not d2.min() > SQ_EXACT_BELOW:  # rounding cannot rank the nearest prototypes
            nearest = rank_near_rows(d2, self._leaf.x[: len(self)], x)[:k]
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
        return y, j, exact_norm(x - self._leaf.x[j])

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
