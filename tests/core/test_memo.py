"""RowMemo remembers values by the rows' exact bits, forgets the least recently used, and never gives
one row's values for another's (Chapters 10–12: the listener's memory of what it heard)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from amd.core.memo import RowMemo, row_keys


def _values(points: np.ndarray) -> np.ndarray:
    """A value per row that differs for rows with other bits (the rows' sums and first entries)."""
    return np.column_stack([points.sum(axis=1), points[:, 0]])


def test_found_rows_give_their_values_and_others_are_missing() -> None:
    rng = np.random.default_rng(0)
    points = rng.random((50, 10))
    m = RowMemo(2, 100)
    m.add(points[:30], _values(points[:30]))
    slots = m.find(points)
    assert (slots[:30] >= 0).all() and (slots[30:] == -1).all()
    np.testing.assert_array_equal(m.values(slots[:30]), _values(points[:30]))
    assert len(m) == 30


def test_the_bits_decide_not_the_value() -> None:
    m = RowMemo(2, 10)
    m.add(np.array([[0.0, 1.0]]), np.array([[1.0, 2.0]]))
    assert m.find(np.array([[-0.0, 1.0]]))[0] == -1  # equal as numbers, other bits
    assert m.find(np.array([[0.0, 1.0 + 2**-52]]))[0] == -1
    assert m.find(np.array([[0.0, 1.0]]))[0] >= 0


def test_the_least_recently_used_are_forgotten() -> None:
    rows = np.eye(4)
    m = RowMemo(2, 2)
    m.add(rows[:1], _values(rows[:1]))
    m.add(rows[1:2], _values(rows[1:2]))
    m.values(m.find(rows[:1]))  # row 0 used again: row 1 is now the oldest
    m.add(rows[2:3], _values(rows[2:3]))
    m.forget()
    assert len(m) == 2
    assert list(m.find(rows[:3]) >= 0) == [True, False, True]
    # a forgotten row's slot is used again, and the memo still answers right
    m.add(rows[3:4], _values(rows[3:4]))
    m.forget()
    found = m.find(rows)
    assert (found >= 0).sum() == 2
    np.testing.assert_array_equal(m.values(found[found >= 0]), _values(rows[found >= 0]))


def test_the_keys_are_the_rows_bytes() -> None:
    rows = np.arange(6.0).reshape(2, 3)[:, ::-1]  # not contiguous
    assert row_keys(rows) == [r.tobytes() for r in np.ascontiguousarray(rows)]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 15), min_size=1, max_size=60), st.integers(1, 8))
def test_any_sequence_of_calls_answers_as_computing_again(asked: list[int], size: int) -> None:
    """Whatever is asked, in whatever order, with whatever size: a found row's values are its own."""
    pool = np.random.default_rng(1).random((16, 5))
    m = RowMemo(2, size)
    for start in range(0, len(asked), 3):
        pts = pool[asked[start:start + 3]]
        slots = m.find(pts)
        new = np.unique(np.asarray(asked[start:start + 3])[slots < 0])
        m.add(pool[new], _values(pool[new]))
        slots = m.find(pts)
        assert (slots >= 0).all()
        np.testing.assert_array_equal(m.values(slots), _values(pts))
        m.forget()
        assert len(m) <= size


def test_add_gives_each_rows_slot_and_keeps_what_it_remembers() -> None:
    rows = np.eye(3)
    m = RowMemo(2, 10)
    first = m.add(rows[:2], _values(rows[:2]))
    again = m.add(rows, np.full((3, 2), -1.0))  # rows 0 and 1 are remembered: their values stay
    np.testing.assert_array_equal(again[:2], first)
    np.testing.assert_array_equal(again, m.find(rows))
    np.testing.assert_array_equal(m.values(again), np.vstack([_values(rows[:2]), [[-1.0, -1.0]]]))
    assert len(m) == 3
