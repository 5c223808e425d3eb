"""The algorithms layer's compiled loops give the bits of the NumPy code they replace (Chapters 10 and 13).

The oracles (``tests/oracles.py``) are that NumPy code, as :class:`amd.algorithms.pbo.PreferenceBO` ran it
before the loops were compiled: the scaling ``e * (s[:, :, None] * s[:, None, :])`` and the back
substitution one row of every run at a time with ``numpy.einsum``.
"""

from __future__ import annotations

import numpy as np
import pytest

from amd.algorithms._kernels import back_substitution, scaled_duels
from tests.oracles import pbo_back_substitution_reference, pbo_scaled_duels_reference


def _factor(rng: np.random.Generator, runs: int, k: int) -> np.ndarray:
    """Cholesky factors of (k + 1)-square SPD matrices, as the learner's bordered system has them."""
    a = rng.standard_normal((runs, k + 1, k + 1))
    return np.linalg.cholesky(a @ np.swapaxes(a, 1, 2) + (k + 1) * np.eye(k + 1))


@pytest.mark.parametrize("runs, k", [(1, 1), (3, 2), (7, 5), (40, 17), (128, 32), (5, 33)])
def test_back_substitution_is_the_einsum_rows_bit_for_bit(runs: int, k: int) -> None:
    rng = np.random.default_rng(runs * 100 + k)
    low = _factor(rng, runs, k)
    u = low[:, k, :k]  # the border row of the factor, a strided view, as the learner passes it
    got = back_substitution(low, u)
    np.testing.assert_array_equal(got, pbo_back_substitution_reference(low, u))
    # and it is L⁻ᵀ u
    expect = np.stack([np.linalg.solve(low[r, :k, :k].T, u[r]) for r in range(runs)])
    np.testing.assert_allclose(got, expect, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("runs, k", [(1, 1), (4, 3), (128, 32), (9, 33)])
def test_scaled_duels_is_numpys_product_bit_for_bit(runs: int, k: int) -> None:
    rng = np.random.default_rng(k)
    e = rng.standard_normal((runs, k, k)) * 10.0 ** rng.integers(-8, 8, (runs, k, k))
    s = np.abs(rng.standard_normal((runs, k))) * 10.0 ** rng.integers(-5, 5, (runs, k))
    bigger = np.full((runs, k + 1, k + 1), np.nan)
    out = scaled_duels(e, s, bigger[:, :k, :k])  # into a view, as the learner writes its bordered matrix
    assert out.base is bigger
    np.testing.assert_array_equal(bigger[:, :k, :k], pbo_scaled_duels_reference(e, s, np.empty_like(e)))
    assert np.isnan(bigger[:, k, :]).all() and np.isnan(bigger[:, :, k]).all()
