"""One figure style for the whole book, sized for its content column.

The book's content column is about :data:`PAGE_WIDTH` inches wide (720 CSS pixels). A figure drawn
wider is scaled down by the browser, and its text with it; so every chapter calls
:func:`use_book_style` in its Imports cell, which sets matplotlib's defaults to figures of the
column's width at a resolution whose text stays legible there, and tick labels that do not run into
each other (large numbers switch to a ``×10ⁿ`` offset instead of five-digit labels side by side).

Helpers with an axis of large counts call :func:`tidy_count_axis`, which draws fewer ticks with
thousands separators (``10,000``).
"""

from __future__ import annotations

from typing import Any

import matplotlib as mpl
from matplotlib.axes import Axes
from matplotlib.axis import Axis
from matplotlib.ticker import FuncFormatter, MaxNLocator, NullFormatter

__all__ = ["PAGE_WIDTH", "BOOK_RC", "use_book_style", "page_figsize", "tidy_count_axis",
           "plain_log_ticks"]

#: Width of the book's content column in inches (at 96 CSS pixels per inch).
PAGE_WIDTH = 7.5

#: The rcParams :func:`use_book_style` sets.
BOOK_RC: dict[str, Any] = {
    "figure.figsize": (PAGE_WIDTH, 3.4),
    "figure.dpi": 110,             # drawn a little finer than the screen, shown at column width
    "savefig.dpi": 110,
    "figure.constrained_layout.use": False,
    "font.size": 10.0,
    "axes.titlesize": 10.5,
    "axes.labelsize": 10.0,
    "xtick.labelsize": 9.0,
    "ytick.labelsize": 9.0,
    "legend.fontsize": 8.5,
    "legend.framealpha": 0.85,
    "figure.titlesize": 11.0,
    "lines.linewidth": 1.5,
    # Room between panels for the right panel's tick labels and y label (the notebooks do not all
    # call tight_layout; the inline backend crops the outer margins itself).
    "figure.subplot.wspace": 0.4,
    "figure.subplot.hspace": 0.35,
    "axes.grid": False,
    # Ticks of 10 000 and more become 1.0, 1.5, ... with a ×10⁴ offset: no run-together labels.
    "axes.formatter.limits": (-3, 4),
    "axes.formatter.use_mathtext": True,
    "axes.formatter.useoffset": True,
    "axes.formatter.offset_threshold": 3,
}


def use_book_style(**overrides: Any) -> None:
    """Set matplotlib's defaults to the book's figure style (:data:`BOOK_RC`, then ``overrides``).

    Call it once after importing ``matplotlib.pyplot`` (the inline backend of a notebook sets its
    own defaults on that import). Returns nothing, so that it can end a notebook cell.
    """
    mpl.rcParams.update({**BOOK_RC, **overrides})


def page_figsize(height: float = 3.4, fraction: float = 1.0) -> tuple[float, float]:
    """``(width, height)`` in inches of a figure ``fraction`` of the content column wide."""
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must lie in (0, 1], got {fraction!r}")
    if not height > 0.0:
        raise ValueError(f"height must be positive, got {height!r}")
    return (PAGE_WIDTH * fraction, float(height))


def _thousands(value: float, _pos: int | None = None) -> str:
    if value == int(value):
        return f"{int(value):,}"
    return f"{value:,.1f}"


def tidy_count_axis(axis: Axis | Axes, which: str = "x", nbins: int = 5) -> Axis:
    """At most ``nbins`` integer ticks on a linear axis of counts, labelled ``10,000`` style.

    ``axis`` is an :class:`~matplotlib.axis.Axis`, or an :class:`~matplotlib.axes.Axes` with
    ``which`` (``"x"`` or ``"y"``) naming the axis. Returns the axis.
    """
    if isinstance(axis, Axes):
        if which not in ("x", "y"):
            raise ValueError(f"which must be 'x' or 'y', got {which!r}")
        axis = axis.xaxis if which == "x" else axis.yaxis
    axis.set_major_locator(MaxNLocator(nbins=nbins, integer=True, min_n_ticks=3))
    axis.set_major_formatter(FuncFormatter(_thousands))
    return axis


def plain_log_ticks(axis: Axis, ticks: Any) -> Axis:
    """A log axis labelled only at ``ticks``, written as plain numbers (no minor labels)."""
    ticks = [float(t) for t in ticks]
    axis.set_ticks(ticks)
    axis.set_ticklabels([_thousands(t) for t in ticks])
    axis.set_minor_formatter(NullFormatter())
    return axis
