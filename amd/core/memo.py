"""A memo of values computed for rows of points, remembered by the rows' exact bits (Chapters 10–12).

The listener of Chapters 10–12 hears every attempt and every learner's point at each step, a batch of
up to a thousand runs at a time, most of them heard before. Remembered in an ordered dictionary of
tuples keyed by each row's bytes, the bookkeeping (two passes over the rows, a tuple per row turned
back into an array, each row moved to the end of the least-recently-used order) cost as much as
hearing the new ones. :class:`RowMemo` keeps the dictionary only as an index, from a row's bytes to
its slot, and everything else in arrays:

- a batch's keys are sliced from one ``tobytes`` of the whole batch, and looked up in one pass;
- the values are rows of one array, read for the whole batch by one fancy index;
- each slot carries the tick of the last call that used it (one assignment per batch); beyond
  ``size`` rows, the least recently used are forgotten, all at once (``argpartition``), down to
  seven eighths of ``size``.

A row is found only if its bits are those remembered (``-0.0`` is not ``0.0``). What is remembered is
only ever a value the caller can compute again bit for bit (the memo never decides a number):
forgetting costs time, never a result.
"""

from __future__ import annotations

import numpy as np

from amd.core.validation import check_int

__all__ = ["RowMemo", "row_keys"]


def row_keys(points: np.ndarray) -> list[bytes]:
    """Each row's bytes (``row.tobytes()`` of its float64s), sliced from one copy of the whole array."""
    pts = np.ascontiguousarray(points, dtype=np.float64)
    whole = pts.tobytes()
    width = pts.shape[1] * pts.itemsize
    return [whole[i:i + width] for i in range(0, len(whole), width)]


class RowMemo:
    """Values of ``values`` floats for rows of float64s, at most ``size`` rows (module docstring).

    Parameters
    ----------
    values : int
        Floats remembered per row.
    size : int
        Rows remembered at most (≥ 1) once :meth:`forget` is called.
    """

    def __init__(self, values: int, size: int) -> None:
        self.size = check_int("size", size, low=1)
        self._index: dict[bytes, int] = {}
        self._keys: list[bytes | None] = []  # the key of each slot (None: free)
        self._values = np.empty((0, check_int("values", values, low=1)))
        self._used = np.empty(0, dtype=np.int64)
        self._free: list[int] = []
        self._tick = 0

    def __len__(self) -> int:
        return len(self._index)

    def find(self, points: np.ndarray) -> np.ndarray:
        """The slot of each row of ``points`` (``(n, w)``), −1 where the row is not remembered."""
        get = self._index.get
        keys = row_keys(points)
        return np.fromiter((get(k, -1) for k in keys), dtype=np.int64, count=len(keys))

    def add(self, points: np.ndarray, values: np.ndarray) -> np.ndarray:
        """Remember ``values`` (``(n, values)``) of the distinct rows ``points`` (a row already remembered
        keeps its slot and its values); the slot of each row."""
        keys = row_keys(points)
        slots = self.find(points)
        new = np.flatnonzero(slots < 0)
        n = len(new)
        if not n:
            return slots
        if len(self._free) < n:
            self._grow(len(self._keys) + n - len(self._free))
        reuse, self._free = self._free[:n], self._free[n:]
        slots[new] = reuse
        self._tick += 1
        self._values[slots[new]] = values[new]
        self._used[slots[new]] = self._tick
        for j, i in zip(new.tolist(), reuse):
            self._keys[i] = keys[j]
            self._index[keys[j]] = i
        return slots

    def _grow(self, slots: int) -> None:
        """Room for at least ``slots`` slots (doubling), the new ones free."""
        old = len(self._keys)
        room = max(slots, 2 * old, 64)
        values = np.full((room, self._values.shape[1]), np.nan)
        values[:old] = self._values
        used = np.zeros(room, dtype=np.int64)
        used[:old] = self._used
        self._values, self._used = values, used
        self._keys += [None] * (room - old)
        self._free += range(old, room)

    def values(self, slots: np.ndarray) -> np.ndarray:
        """The values of remembered ``slots`` (from :meth:`find`), ``(n, values)``; they count as used now."""
        self._tick += 1
        self._used[slots] = self._tick
        return self._values[slots]

    def forget(self) -> None:
        """Forget the least recently used rows beyond ``size``, and an eighth of ``size`` more (so that a
        full memo looks for its oldest rows once in many calls, not at every call)."""
        extra = len(self._index) - self.size
        if extra <= 0:
            return
        extra = min(extra + self.size // 8, len(self._index))
        live = np.fromiter(self._index.values(), dtype=np.int64, count=len(self._index))
        victims = live[np.argpartition(self._used[live], extra - 1)[:extra]].tolist()
        for i in victims:
            del self._index[self._keys[i]]
            self._keys[i] = None
        self._free = victims + self._free
