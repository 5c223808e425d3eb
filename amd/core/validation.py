"""Argument checks shared by every module.

Each check raises a :class:`ValueError` or :class:`TypeError` whose message names the parameter
and the allowed range, so bad input is reported where it enters and never silently corrupts a
learner's state.
"""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Any

import numpy as np


def check_real(name: str, value: Any, *, low: float | None = None, high: float | None = None,
               low_open: bool = False, high_open: bool = False) -> float:
    """Return ``value`` as a float after checking it is a finite real inside the given range.

    Parameters
    ----------
    name : str
        Parameter name used in the error message.
    value : Any
        The value to check.
    low, high : float, optional
        Bounds of the allowed range; ``None`` means unbounded.
    low_open, high_open : bool
        Whether the corresponding bound is excluded.

    Raises
    ------
    TypeError
        If ``value`` is not a real number (bools are rejected).
    ValueError
        If ``value`` is NaN, infinite or outside the range.
    """
    if isinstance(value, bool) or not isinstance(value, (Real, np.floating, np.integer)):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    lo_ok = low is None or (value > low if low_open else value >= low)
    hi_ok = high is None or (value < high if high_open else value <= high)
    if not (lo_ok and hi_ok):
        raise ValueError(f"{name} must be in {_interval(low, high, low_open, high_open)}, got {value}")
    return value


def check_int(name: str, value: Any, *, low: int | None = None, high: int | None = None) -> int:
    """Return ``value`` as an int after checking it is an integer in ``[low, high]``.

    Raises
    ------
    TypeError
        If ``value`` is not an integer (bools and floats are rejected).
    ValueError
        If ``value`` is outside ``[low, high]``.
    """
    if isinstance(value, bool) or not isinstance(value, (Integral, np.integer)):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        raise ValueError(f"{name} must be in {_interval(low, high, False, False)}, got {value}")
    return value


def check_choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    """Return ``value`` after checking it is one of ``choices``."""
    if not isinstance(value, str):
        raise TypeError(f"{name} must be a string, one of {choices}, got {type(value).__name__}")
    if value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")
    return value


def check_array(name: str, value: Any, *, shape: tuple[int | None, ...] | None = None,
                low: float | None = None, high: float | None = None) -> np.ndarray:
    """Return ``value`` as a float64 array after checking shape, finiteness and bounds.

    Parameters
    ----------
    name : str
        Parameter name used in the error message.
    value : array_like
        The array to check.
    shape : tuple of int or None, optional
        Expected shape; ``None`` entries match any length.
    low, high : float, optional
        Closed bounds every element must respect.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of real numbers") from exc
    if shape is not None:
        ok = arr.ndim == len(shape) and all(s is None or s == a for s, a in zip(shape, arr.shape))
        if not ok:
            want = "(" + ", ".join("any" if s is None else str(s) for s in shape) + ")"
            raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if arr.size:
        # the least and the greatest element say it all, and cost a fifth of the elementwise checks (this
        # runs on every small array of the hearing's inner loops): a NaN makes both NaN, an inf is one
        lo, hi = float(arr.min()), float(arr.max())
        if lo != lo or hi != hi or lo == -math.inf or hi == math.inf:
            raise ValueError(f"{name} must be finite (no NaN or inf)")
        if (low is not None and lo < low) or (high is not None and hi > high):
            raise ValueError(f"{name} must lie in {_interval(low, high, False, False)}")
    return arr


def _interval(low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    left = "(" if low is None or low_open else "["
    right = ")" if high is None or high_open else "]"
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    return f"{left}{lo}, {hi}{right}"
