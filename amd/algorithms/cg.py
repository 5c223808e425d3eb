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

__all__ = ["CGResult", "conjugate_gradient", "search", "SHRINK"]

#: The default factor on a row's step after a rejected trial step.
SHRINK = 0.5

_sum = np.add.reduce  # what ndarray.sum and np.sum call, without their Python wrappers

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
                       maximize: bool = False, shrink: float = SHRINK,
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
        value, grad = fun(x)
    else:
        value, grad = initial
    latest: list[np.ndarray] = []

    def trial_value(points: np.ndarray) -> np.ndarray:
        value, grad = fun(points)
        latest[:] = [grad]
        return value

    return search(trial_value, lambda: latest[0], x, sign * np.asarray(value, dtype=float),
                  sign * np.asarray(grad, dtype=float), h, iterations, lo, hi, sign, shrink)


def search(value: Callable[[np.ndarray], np.ndarray], gradient: Callable[[], np.ndarray], x: np.ndarray,
           f: np.ndarray, g: np.ndarray, h: np.ndarray, iterations: int, lo: np.ndarray, hi: np.ndarray,
           sign: float, shrink: float) -> CGResult:
    """The iterations of :func:`conjugate_gradient` on checked arrays (HCGS calls it directly).

    ``value(points)`` is the objective at a batch of points and ``gradient()`` its gradient at the
    points of the last ``value`` call: the search asks for a gradient only where it is used (not after
    a step every row rejects, whose trial gradient only enters what a rejected step discards, and not
    after the last step). ``x`` (B, D) lies in the box ``[lo, hi]`` (both (B, D)), ``f, g`` are
    ``sign ·`` the objective and its gradient at ``x``, ``h`` (B,) is a float array of the initial
    steps (not modified), ``sign`` is −1 for a climb and ``shrink`` in (0, 1).
    """
    b, dim = x.shape
    h0 = h.copy()
    p = -g
    since_restart = np.zeros(b, dtype=np.int64)
    path = [x.copy()]
    for step in range(iterations):
        norm_p = np.sqrt(_sum(p * p, axis=1))  # np.linalg.norm(p, axis=1), the same operations
        moving = (norm_p > 0) & (h > 0)
        if moving.all():  # the masks below would select every entry (h · True is h)
            trial = (x + h[:, None] * (p / norm_p[:, None])).clip(lo, hi)
        else:
            direction = p / np.where(moving, norm_p, 1.0)[:, None]
            trial = (x + (h * moving)[:, None] * direction).clip(lo, hi)
        f_trial = sign * np.asarray(value(trial), dtype=float)
        accept = moving & (f_trial < f)
        if not accept.any():  # every row stays: restart from −g with a shorter step
            p = -g
            h = np.where(~moving, h, h * shrink)
            since_restart = np.zeros(b, dtype=np.int64)
            path.append(x)
            continue
        every = accept.all()
        accepted = accept[:, None]
        # np.where(accept, new, old) for x, f and h; whole arrays when every row accepts
        x = trial if every else np.where(accepted, trial, x)
        f = f_trial if every else np.where(accept, f_trial, f)
        if not every:
            h = np.where(accept | ~moving, h, h * shrink)
        path.append(x)  # never written to in place
        if step == iterations - 1:
            break  # the direction and gradient after the last step are not used
        g_trial = sign * np.asarray(gradient(), dtype=float)
        gg_old = _sum(g * g, axis=1)
        positive = gg_old > 0
        beta = np.where(positive, _sum(g_trial * g_trial, axis=1) / np.where(positive, gg_old, 1.0), 0.0)
        descent = -g_trial
        p_new = descent + beta[:, None] * p
        since_restart = np.where(accept, since_restart + 1, 0)
        restart = (_sum(p_new * g_trial, axis=1) >= 0) | (since_restart >= dim)
        p_new = np.where(restart[:, None], descent, p_new)
        since_restart = np.where(restart, 0, since_restart)
        if every:
            g, p = g_trial, p_new
        else:
            g = np.where(accepted, g_trial, g)
            p = np.where(accepted, p_new, -g)
    return CGResult(x, sign * f, np.stack(path), h, h0)
