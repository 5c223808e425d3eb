"""EMMP: Exploration with Maturation using Multidimensional Perturbation [JW03, Sec. 3.2, Eq. 2–5].

The learner's direction cosines ``C`` (a unit vector) are perturbed before every action:

.. math::

    \\kappa(t) = \\ln(1 + t/\\tau), \\qquad V_i = e_i + \\kappa\\, C_i, \\quad e_i \\sim U(-1, 1),
    \\qquad C'_i = V_i / \\lVert V \\rVert_2 .

At ``t = 0`` the direction is purely random; as the maturity κ grows the noise ``e`` (whose norm is
about ``√(D/3)``) is outweighed by ``κC`` and ``C'`` settles on ``C``. ``τ = 40`` in the paper.
Everything here is batched: ``C`` has shape ``(runs, D)`` and ``t`` shape ``(runs,)``.
Chapter 1, *EMMP maturation*.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from amd.core.validation import check_real
from amd.core.vectors import row_norms

__all__ = ["TAU", "maturity", "perturb", "perturb_checked", "unit_rows", "random_unit_vectors", "angle_between",
           "perturbation_angles"]

#: The paper's maturation constant τ [JW03, Eq. 2].
TAU = 40.0


def maturity(t: ArrayLike, tau: float = TAU) -> np.ndarray:
    """Maturity ``κ(t) = ln(1 + t/τ)`` [JW03, Sec. 3.2, Eq. 2].

    Parameters
    ----------
    t : array_like
        Iterations since the last EMMP (re)start, ``t ≥ 0``.
    tau : float
        Maturation constant τ > 0 (paper: 40).
    """
    tau = check_real("tau", tau, low=0.0, low_open=True)
    t = np.asarray(t, dtype=float)
    if not np.isfinite(t).all() or (t < 0).any():
        raise ValueError("t must be finite and >= 0")
    return np.log1p(t / tau)


def perturb(c: np.ndarray, t: ArrayLike, rng: np.random.Generator, tau: float = TAU) -> np.ndarray:
    """Perturbed direction cosines ``C'`` [JW03, Sec. 3.2, Eq. 3–5].

    Parameters
    ----------
    c : numpy.ndarray, shape (runs, D)
        Current direction cosines (unit rows).
    t : array_like, shape (runs,) or scalar
        Iterations since the last restart of each run.
    rng : numpy.random.Generator
        Draws ``e ~ U(-1, 1)`` of shape ``(runs, D)``.
    tau : float
        Maturation constant τ.

    Returns
    -------
    numpy.ndarray, shape (runs, D)
        Unit vectors ``C' = V/‖V‖`` with ``V = e + κ(t) C``.
    """
    c = np.atleast_2d(np.asarray(c, dtype=float))
    kappa = np.broadcast_to(maturity(t, tau), c.shape[:1])
    return perturb_checked(c, kappa, rng)


def perturb_checked(c: np.ndarray, kappa: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """:func:`perturb` on checked arguments: ``c`` float ``(runs, D)``, maturity ``kappa`` ``(runs,)``.

    Every operation writes into the one array of draws (the run loop calls this once per step, on
    arrays small enough that each NumPy call costs more than its arithmetic).
    """
    # e ~ U(-1, 1) as Generator.uniform draws it, -1 + 2u: the same doubles, without its overhead
    v = rng.random(c.shape)
    v *= 2.0
    v -= 1.0
    v += kappa[:, None] * c  # V = e + κ C (Eq. 4)
    norm = row_norms(v, keepdims=True)
    if np.count_nonzero(norm) == len(norm):  # norms are ≥ 0 (c and κ finite)
        v /= norm  # C' = V / ‖V‖ (Eq. 5)
        return v
    # ‖V‖ = 0 has probability zero; guard it so a unit vector is always returned.
    positive = norm > 0
    return np.where(positive, v / np.where(positive, norm, 1.0), c)


def unit_rows(v: np.ndarray) -> np.ndarray:
    """Divide each row of the float array ``v`` by its norm, in place, and return it; a row of zeros
    (probability zero for normal draws) becomes ``(1, …, 1)/√D``, so every row is a unit vector."""
    norm = row_norms(v, keepdims=True)
    if np.count_nonzero(norm) < len(norm):
        v[norm[:, 0] == 0] = 1.0
        norm = row_norms(v, keepdims=True)
    v /= norm
    return v


def random_unit_vectors(rng: np.random.Generator, runs: int, dim: int) -> np.ndarray:
    """``runs`` independent uniformly distributed unit vectors in ``R^dim`` (normalised normal draws)."""
    return unit_rows(rng.standard_normal((runs, dim)))


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle in degrees between corresponding rows of ``a`` and ``b``."""
    a = np.atleast_2d(a)
    b = np.atleast_2d(b)
    cos = np.sum(a * b, axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def perturbation_angles(dim: int, t: float, samples: int, rng: np.random.Generator,
                        tau: float = TAU) -> np.ndarray:
    """Angles (degrees) between random unit directions ``C`` and their perturbations ``C'`` at age ``t``.

    How far EMMP strays from the learned direction as the learner matures [JW03, Sec. 3.2]; used by
    Chapter 1.
    """
    c = random_unit_vectors(rng, samples, dim)
    return angle_between(c, perturb(c, np.full(samples, float(t)), rng, tau))
