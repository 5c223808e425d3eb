"""Conjugate-gradient search without line minimisation [JW03, Sec. 4.2; Fletcher & Reeves 1964].

HCGS climbs the DSKI surface ``G`` (:mod:`amd.algorithms.dski`) to choose an action. The paper keeps the
Fletcher–Reeves conjugate directions but removes the line minimisation ("due to inherent limitations
of linear line minimization methods ... to preserve the generality of the algorithm") and takes the
initial step size from the sample density at the start point. Our reading, in minimisation form
(a maximisation negates ``f``):

.. math::

    g_0 = \\nabla f(x_0),\\; p_0 = -g_0; \\qquad
    x_{j+1} = \\Pi_S\\big(x_j + h_j\\, p_j / \\lVert p_j \\rVert\\big), \\qquad
    \\beta_{j+1} = \\frac{\\lVert g_{j+1}\\rVert^2}{\\lVert g_j\\rVert^2}, \\qquad
    p_{j+1} = -g_{j+1} + \\beta_{j+1}\\, p_j .

A step of fixed length ``h`` replaces the line search. It is **accepted** only if ``f`` decreases;
otherwise the point stays, ``h`` is multiplied by ``shrink`` and the direction restarts from the
steepest descent ``−g`` (also when ``p`` stops being a descent direction, and every ``D`` accepted
steps, the usual Fletcher–Reeves restart). ``Π_S`` clips to the search box. Batched over rows.
Chapter 4, *DSKI, CG and HCGS*.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from amd.core.validation import check_array, check_int, check_real

__all__ = ["CGResult", "conjugate_gradient", "search", "signed"]

#: ``fun(x) -> (value, gradient)`` for a batch ``x`` of shape (B, D): shapes (B,) and (B, D).
Objective = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


class CGResult(NamedTuple):
    """End point, its value, the accepted path ``(iterations + 1, B, D)``, the final and the initial
    step lengths."""

    x: np.ndarray
    value: np.ndarray
    path: np.ndarray
    step: np.ndarray
    initial_step: np.ndarray


def conjugate_gradient(fun: Objective, x0: ArrayLike, step: ArrayLike, iterations: int = 10,
                       lower: ArrayLike | None = None, upper: ArrayLike | None = None,
                       maximize: bool = False, shrink: float = 0.5,
                       initial: tuple[np.ndarray, np.ndarray] | None = None) -> CGResult:
    """Fletcher–Reeves search with fixed-length steps instead of line minimisation.

    Parameters
    ----------
    fun : callable
        ``fun(x) -> (value, gradient)`` for ``x`` of shape (B, D).
    x0 : array_like, shape (B, D)
        Start points.
    step : float or array_like, shape (B,)
        Initial step length ``h_0 ≥ 0`` per row (HCGS: from the local sample density).
    iterations : int
        Number of trial steps (≥ 0); each costs one evaluation of ``fun``.
    lower, upper : array_like, shape (D,) or (B, D), optional
        Search box; the start is clipped into it.
    maximize : bool
        Climb instead of descend.
    shrink : float
        Factor in (0, 1) applied to ``h`` after a rejected step.
    initial : (value, gradient), optional
        ``fun(x0)`` if the caller has it already (``x0`` must then lie in the box).

    Returns
    -------
    CGResult
        ``value`` is ``fun`` at the end point (with its own sign); ``path[j]`` is the point after
        ``j`` trial steps (unchanged by a rejected one).
    """
    x = check_array("x0", x0)
    if x.ndim != 2:
        raise ValueError(f"x0 must have shape (B, D), got {x.shape}")
    b, dim = x.shape
    h = np.broadcast_to(check_array("step", step, low=0.0), (b,)).astype(float).copy()
    h0 = h.copy()
    iterations = check_int("iterations", iterations, low=0)
    shrink = check_real("shrink", shrink, low=0.0, high=1.0, low_open=True, high_open=True)
    lo = np.full((b, dim), -np.inf) if lower is None else np.broadcast_to(check_array("lower", lower),
                                                                          (b, dim))
    hi = np.full((b, dim), np.inf) if upper is None else np.broadcast_to(check_array("upper", upper),
                                                                         (b, dim))
    if np.any(lo > hi):
        raise ValueError("lower must not exceed upper")
    sign = -1.0 if maximize else 1.0
    x = np.clip(x, lo, hi)
    if initial is None:
        f, g = signed(fun, sign, x)
    else:
        f, g = sign * np.asarray(initial[0], dtype=float), sign * np.asarray(initial[1], dtype=float)
    return search(fun, x, f, g, h, iterations, lo, hi, sign, shrink)


def signed(fun: Objective, sign: float, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``sign · fun(points)``, value and gradient (``sign = −1`` turns a climb into a descent)."""
    value, grad = fun(points)
    return sign * np.asarray(value, dtype=float), sign * np.asarray(grad, dtype=float)


def search(fun: Objective, x: np.ndarray, f: np.ndarray, g: np.ndarray, h: np.ndarray, iterations: int,
           lo: np.ndarray, hi: np.ndarray, sign: float, shrink: float) -> CGResult:
    """The iterations of :func:`conjugate_gradient` on checked arrays (HCGS calls it directly).

    ``x`` (B, D) lies in the box ``[lo, hi]`` (both (B, D)), ``f, g = sign · fun(x)``, ``h`` (B,) is a
    float array of the initial steps (not modified), ``sign`` is −1 for a climb and ``shrink`` in (0, 1).
    """
    b, dim = x.shape
    h0 = h.copy()
    p = -g
    since_restart = np.zeros(b, dtype=np.int64)
    path = [x.copy()]
    for _ in range(iterations):
        norm_p = np.sqrt((p * p).sum(axis=1))  # np.linalg.norm(p, axis=1), the same operations
        moving = (norm_p > 0) & (h > 0)
        direction = p / np.where(moving, norm_p, 1.0)[:, None]
        trial = (x + (h * moving)[:, None] * direction).clip(lo, hi)
        f_trial, g_trial = signed(fun, sign, trial)
        accept = moving & (f_trial < f)
        gg_old = (g * g).sum(axis=1)
        positive = gg_old > 0
        beta = np.where(positive, (g_trial * g_trial).sum(axis=1) / np.where(positive, gg_old, 1.0), 0.0)
        descent = -g_trial
        p_new = descent + beta[:, None] * p
        since_restart = np.where(accept, since_restart + 1, 0)
        restart = ((p_new * g_trial).sum(axis=1) >= 0) | (since_restart >= dim)
        p_new = np.where(restart[:, None], descent, p_new)
        since_restart = np.where(restart, 0, since_restart)
        accepted = accept[:, None]
        x = np.where(accepted, trial, x)
        f = np.where(accept, f_trial, f)
        g = np.where(accepted, g_trial, g)
        p = np.where(accepted, p_new, -g)
        h = np.where(accept | ~moving, h, h * shrink)
        path.append(x)  # np.where made a new array
    return CGResult(x, sign * f, np.stack(path), h, h0)
