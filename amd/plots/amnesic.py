"""Figures of the chapter *Amnesic averaging* (Chapter 3) [JW03, Eq. 6–7].

Each helper takes ``ax=None`` (a new figure is made) and returns what it drew.
"""

from __future__ import annotations

from typing import Mapping

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D

from amd.core.amnesic import AmnesicSchedule, effective_window

__all__ = ["plot_mu", "plot_new_weight", "plot_tracking", "plot_window"]


def _axes(ax: Axes | None) -> Axes:
    return plt.subplots(figsize=(6, 3.5))[1] if ax is None else ax


def plot_mu(schedules: Mapping[str, AmnesicSchedule], n_max: int = 3000,
            ax: Axes | None = None) -> list[Line2D]:
    """μ(n) of each schedule for ``n = 1..n_max`` (Eq. 7)."""
    ax = _axes(ax)
    n = np.arange(1, n_max + 1)
    lines = [ax.plot(n, s.mu(n), label=label)[0] for label, s in schedules.items()]
    ax.set(xlabel="number of samples n", ylabel="μ(n)", title="Amnesic function (Eq. 7)")
    ax.legend()
    return lines


def plot_new_weight(schedules: Mapping[str, AmnesicSchedule], n_max: int = 100_000,
                    ax: Axes | None = None) -> list[Line2D]:
    """Weight ``(1 + μ(n))/n`` of the newest sample against the plain ``1/n`` (log–log)."""
    ax = _axes(ax)
    n = np.unique(np.logspace(0, np.log10(n_max), 400).astype(int))
    lines = [ax.loglog(n, 1.0 / n, "k--", label="plain mean: 1/n")[0]]
    lines += [ax.loglog(n, s.new_weight(n), label=label)[0] for label, s in schedules.items()]
    for label, s in schedules.items():
        ax.axhline(1.0 / s.m, color="0.7", lw=0.8)
    ax.set(xlabel="number of samples n", ylabel="weight of the newest sample",
           title="Newest sample's weight (Eq. 6)")
    ax.legend()
    return lines


def plot_tracking(signal: np.ndarray, samples: np.ndarray, means: Mapping[str, np.ndarray],
                  ax: Axes | None = None) -> list[Line2D]:
    """A drifting signal, its noisy samples and the running means that track it."""
    ax = _axes(ax)
    n = np.arange(1, len(signal) + 1)
    lines = [ax.plot(n, samples, ".", color="0.8", ms=1.5, label="samples")[0],
             ax.plot(n, signal, "k", lw=1.5, label="true signal")[0]]
    lines += [ax.plot(n, m, lw=1.2, label=label)[0] for label, m in means.items()]
    ax.set(xlabel="sample n", ylabel="value", title="Tracking a drifting signal")
    ax.legend(loc="best")
    return lines


def plot_window(schedules: Mapping[str, AmnesicSchedule], n: np.ndarray,
                ax: Axes | None = None) -> list[Line2D]:
    """Effective memory window ``1/Σ a_i²`` against ``n``, with the plain mean's ``n``."""
    ax = _axes(ax)
    lines = [ax.loglog(n, n, "k--", label="plain mean: n")[0]]
    lines += [ax.loglog(n, effective_window(n, s), label=label)[0] for label, s in schedules.items()]
    ax.set(xlabel="number of samples n", ylabel="effective window (samples)",
           title="Effective memory window")
    ax.legend(loc="lower right", fontsize="small")  # below the diagonal, where no curve runs
    return lines
