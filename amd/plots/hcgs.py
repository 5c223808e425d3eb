"""Figures of the chapter *DSKI plus CG, and HCGS* (Chapter 4)
[JW03, Sec. 4, 5.6, Fig. 10].

Each helper takes ``ax=None`` (a new figure is made) and returns what it drew.
"""

from __future__ import annotations

from typing import Any, Iterable, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.contour import QuadContourSet
from matplotlib.lines import Line2D

from amd.algorithms.dski import dski, nearest_neighbour

__all__ = ["plot_dski_1d", "plot_dski_2d", "plot_cg_path", "plot_fig10", "plot_steps_to_converge"]


def _axes(ax: Axes | None, size: tuple[float, float] = (6, 3.5)) -> Axes:
    return plt.subplots(figsize=size)[1] if ax is None else ax


def plot_dski_1d(centres: np.ndarray, values: np.ndarray, kernel_variances: Iterable[float] = (0.2, 1.0, 4.0),
                 n_neighbors: int = 3, ax: Axes | None = None) -> list[Line2D]:
    """DSKI ``G(x)`` on ``[0, 1]`` for several ``k`` against nearest-neighbour interpolation."""
    ax = _axes(ax)
    centres = np.asarray(centres, dtype=float).reshape(-1, 1)
    grid = np.linspace(0.0, 1.0, 801)[:, None]
    lines = [ax.plot(grid[:, 0], nearest_neighbour(grid, centres, values), color="0.6", lw=1,
                     drawstyle="steps-mid", label="nearest neighbour")[0]]
    for k in kernel_variances:
        g = dski(grid, centres, values, kernel_variance=k, n_neighbors=n_neighbors).value
        lines.append(ax.plot(grid[:, 0], g, label=f"DSKI, k = {k:g}")[0])
    lines.append(ax.plot(centres[:, 0], values, "ko", ms=4, label="micro-clusters (Q)")[0])
    ax.set(xlabel="action x", ylabel="interpolated Q", title=f"DSKI in 1-D (n = {n_neighbors})")
    ax.legend(fontsize=8)
    return lines


def plot_dski_2d(centres: np.ndarray, values: np.ndarray, kernel_variance: float = 1.0,
                 n_neighbors: int = 3, nearest: bool = False, resolution: int = 161,
                 ax: Axes | None = None) -> QuadContourSet:
    """Filled contours of ``G`` (or of nearest-neighbour interpolation) on ``[0, 1]²``."""
    ax = _axes(ax, (4.2, 3.6))
    u = np.linspace(0.0, 1.0, resolution)
    xx, yy = np.meshgrid(u, u)
    grid = np.stack([xx.ravel(), yy.ravel()], axis=1)
    if nearest:
        z = nearest_neighbour(grid, centres, values)
        title = "nearest neighbour"
    else:
        z = dski(grid, centres, values, kernel_variance=kernel_variance, n_neighbors=n_neighbors).value
        title = f"DSKI, k = {kernel_variance:g}, n = {n_neighbors}"
    cs = ax.contourf(xx, yy, z.reshape(xx.shape), levels=20, cmap="viridis")
    ax.scatter(centres[:, 0], centres[:, 1], c="w", edgecolors="k", s=18)
    ax.set(xlabel="x₁", ylabel="x₂", title=title, aspect="equal")
    return cs


def plot_cg_path(path: np.ndarray, ax: Axes | None = None, label: str = "CG path") -> Line2D:
    """The accepted CG iterates ``path`` (steps, 2) as a line with its start and end marked."""
    ax = _axes(ax, (4.2, 3.6))
    path = np.asarray(path)
    (line,) = ax.plot(path[:, 0], path[:, 1], "r.-", lw=1.5, ms=5, label=label)
    ax.plot(*path[0], "rs", ms=7)
    ax.plot(*path[-1], "r*", ms=12)
    return line


def plot_fig10(rows: Sequence[dict[str, Any]], reorganize: bool | None = False,
               ax: Axes | None = None,
               band: tuple[str, str] = ("q10_distance", "q90_distance")) -> list[Line2D]:
    """Fig. 10: mean distance to the target against iteration, one curve per ``nm``, with bands.

    ``reorganize`` selects the curves (``None``: all, reorganised ones dashed). The band spans
    the 10 % and 90 % quantiles over runs.
    """
    ax = _axes(ax)
    lines = []
    keys = sorted({(r["nm"], r["reorganize"]) for r in rows
                   if reorganize is None or r["reorganize"] == reorganize})
    colours = {nm: f"C{i}" for i, nm in enumerate(sorted({k[0] for k in keys}))}
    for nm, reorg in keys:
        curve = sorted((r for r in rows if r["nm"] == nm and r["reorganize"] == reorg),
                       key=lambda r: r["iteration"])
        it = np.array([r["iteration"] for r in curve])
        mean = np.array([r["mean_distance"] for r in curve])
        lo = np.array([r[band[0]] for r in curve])
        hi = np.array([r[band[1]] for r in curve])
        style = "--" if reorg and reorganize is None else "-"
        label = f"nm = {nm}" + (", reorganised" if reorg else "")
        lines.append(ax.plot(it, mean, style, color=colours[nm], label=label)[0])
        ax.fill_between(it, lo, hi, color=colours[nm], alpha=0.15 if not reorg else 0.1, lw=0)
    ax.set(xlabel="iteration", ylabel="distance to the target", yscale="log",
           title="HCGS convergence (Fig. 10)")
    ax.legend()
    return lines


def plot_steps_to_converge(rows: Sequence[dict[str, Any]], ax: Axes | None = None) -> list[Any]:
    """Grouped bars of mean steps to converge per (dim, target) for each learner (capped runs hatched)."""
    ax = _axes(ax, (7, 3.5))
    cells = sorted({(r["dim"], r["target"]) for r in rows})
    learners = sorted({r["learner"] for r in rows})
    width = 0.8 / len(learners)
    x = np.arange(len(cells))
    bars = []
    for j, name in enumerate(learners):
        by_cell = {(r["dim"], r["target"]): r for r in rows if r["learner"] == name}
        heights = [by_cell[c]["mean_steps"] for c in cells]
        hatch = ["//" if by_cell[c]["capped"] else "" for c in cells]
        bar = ax.bar(x + (j - (len(learners) - 1) / 2) * width, heights, width, label=name.upper())
        for patch, h in zip(bar, hatch):
            patch.set_hatch(h)
        bars.append(bar)
    ax.set_xticks(x, [f"D={d}\n{t}" for d, t in cells])
    ax.set(ylabel="mean steps to converge", yscale="log",
           title="DUDC against HCGS (hatched: some runs capped)")
    ax.legend()
    return bars
