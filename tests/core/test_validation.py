"""The parameter checks of ``amd.core.validation``: ``check_array`` accepts exactly the arrays its
definition does (every element finite and inside the bounds) and says what was wrong."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from amd.core.validation import check_array

ELEMENTS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -0.0, 1.0, 1e308]))
BOUND = st.one_of(st.none(), st.floats(-2.0, 2.0))


@given(hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4), elements=ELEMENTS),
       BOUND, BOUND)
def test_check_array_accepts_exactly_finite_arrays_inside_the_bounds(x, low, high):
    finite = bool(np.all(np.isfinite(x)))
    inside = (low is None or not np.any(x < low)) and (high is None or not np.any(x > high))
    if finite and inside:
        out = check_array("x", x, low=low, high=high)
        assert out.dtype == np.float64 and out.shape == x.shape
        np.testing.assert_array_equal(out, x)
        return
    with pytest.raises(ValueError) as err:
        check_array("x", x, low=low, high=high)
    left = "(-inf" if low is None else f"[{low:g}"
    right = "inf)" if high is None else f"{high:g}]"
    assert str(err.value) == ("x must be finite (no NaN or inf)" if not finite else f"x must lie in {left}, {right}")


@pytest.mark.parametrize("bad", [[1.0, math.nan], [math.inf], [-math.inf, 0.0], [[0.0], [math.nan]]])
def test_check_array_names_a_nan_or_an_inf(bad):
    with pytest.raises(ValueError, match="x must be finite"):
        check_array("x", bad, low=0.0)


def test_check_array_checks_the_shape_and_the_type():
    with pytest.raises(ValueError, match=r"x must have shape \(any, 3\), got \(2, 2\)"):
        check_array("x", np.zeros((2, 2)), shape=(None, 3))
    with pytest.raises(TypeError, match="x must be an array of real numbers"):
        check_array("x", ["a", "b"])
    assert check_array("x", []).shape == (0,)
