"""Figures of the teaching chapter (Chapter 7) and the panel's live
progress view (:mod:`amd.app.widgets`). Each helper takes ``ax=None`` and returns what it drew.

The progress view shows what a person can check (Chapter 10): the attempts and the learner's
reference point in the F1–F2 plane *as heard* (formants measured from the sound,
:func:`amd.teaching.progress.heard_progress`), the target's region, and their distance to the chosen
vowel in difference limens, with the listener's tolerance. ``formants_hz`` reads the HL parameters
``f1, f2`` of points instead (the robot's internals [JW03, Sec. 5.1]), for the vowels' labels.
"""

from __future__ import annotations

import io
from typing import Any, Mapping

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
from PIL import Image

from amd.speech.mouth import HL_NAMES, from_normalized
from amd.teaching.progress import heard_progress

__all__ = ["formants_hz", "session_progress", "plot_formant_path", "plot_distance", "plot_rewards",
           "ProgressView", "REWARD_COLORS"]

#: Colours of the rewards, as on the buttons (Good green, No reward grey, Bad red).
REWARD_COLORS = {1: "tab:green", 0: "0.55", -1: "tab:red"}


def _ax(ax: Axes | None) -> Axes:
    return plt.gca() if ax is None else ax


def formants_hz(points: Any) -> np.ndarray:
    """HL ``f1, f2`` in Hz of normalised points, shape ``(n, 2)`` (via ``amd.speech.mouth.from_normalized``)."""
    hl = from_normalized(np.atleast_2d(np.asarray(points, dtype=float)))
    return hl[:, [HL_NAMES.index("f1"), HL_NAMES.index("f2")]]


def session_progress(session: Any) -> dict[str, Any]:
    """What the progress view draws, from a :class:`amd.teaching.session.Session`: its progress as
    heard (:func:`amd.teaching.progress.heard_progress`; F1–F2 in Hz, distances in limens)."""
    return heard_progress(session)


def plot_formant_path(attempts_f12: np.ndarray, rewards: np.ndarray | None = None,
                      points_f12: np.ndarray | None = None, target: np.ndarray | None = None,
                      current: np.ndarray | None = None, vowels: Mapping[str, np.ndarray] | None = None,
                      ax: Axes | None = None, ellipse: np.ndarray | None = None) -> dict[str, Any]:
    """Attempts and the learner's path in the F1–F2 plane (F2 to the left, F1 down, as in a vowel chart).

    Parameters
    ----------
    attempts_f12 : numpy.ndarray, shape (n, 2)
        ``(F1, F2)`` in Hz of the rewarded attempts (dots coloured by their ``rewards``).
    rewards : numpy.ndarray, shape (n,), optional
        Their rewards (:data:`REWARD_COLORS`).
    points_f12 : numpy.ndarray, shape (m, 2), optional
        The learner's reference points in order (a line: where the learner has got to).
    target : numpy.ndarray, shape (2,), optional
        ``(F1, F2)`` of the chosen vowel (a star).
    current : numpy.ndarray, shape (2,), optional
        The attempt awaiting a reward (a ring).
    vowels : mapping of str to (F1, F2), optional
        Reference vowels written as labels.
    ellipse : numpy.ndarray, shape (m, 2), optional
        ``(F1, F2)`` of the outline of the target's region (a line).

    Returns
    -------
    dict
        ``attempts``, ``path``, ``target``, ``current``, ``ellipse`` (always present, possibly empty)
        and ``vowels`` (the labels).
    """
    ax = _ax(ax)
    attempts_f12 = np.asarray(attempts_f12, dtype=float).reshape(-1, 2)
    path = np.zeros((0, 2)) if points_f12 is None else np.asarray(points_f12, dtype=float).reshape(-1, 2)
    colors = _colors(rewards, len(attempts_f12))
    drawn: dict[str, Any] = {
        "attempts": ax.scatter(attempts_f12[:, 1], attempts_f12[:, 0], color=colors or "0.4", s=9,
                               alpha=0.6, linewidths=0, zorder=2),
        "path": ax.plot(path[:, 1], path[:, 0], color="k", lw=1.2, zorder=3, label="learner's point")[0],
        "vowels": [ax.annotate(f"/{name}/", (f2, f1), color="tab:purple", ha="center", va="center",
                               fontsize=9) for name, (f1, f2) in (vowels or {}).items()],
    }
    t = np.full(2, np.nan) if target is None else np.asarray(target, dtype=float)
    c = np.full(2, np.nan) if current is None else np.asarray(current, dtype=float)
    drawn["target"] = ax.scatter([t[1]], [t[0]], marker="*", s=160, color="tab:purple", zorder=4,
                                 label="target")
    drawn["current"] = ax.scatter([c[1]], [c[0]], s=70, facecolors="none", edgecolors="k",
                                  linewidths=1.5, zorder=5, label="attempt to judge")
    e = np.zeros((0, 2)) if ellipse is None else np.asarray(ellipse, dtype=float).reshape(-1, 2)
    drawn["ellipse"] = ax.plot(e[:, 1], e[:, 0], color="tab:purple", lw=1, ls="--", zorder=1,
                               label="the target's region")[0]
    ax.set_xlim(2700, 500)
    ax.set_ylim(950, 150)
    ax.set_xlabel("F2 as heard (Hz)")
    ax.set_ylabel("F1 as heard (Hz)")
    return drawn


def plot_distance(point_distances: np.ndarray, attempt_distances: np.ndarray | None = None,
                  rewards: np.ndarray | None = None, step_lengths: np.ndarray | None = None,
                  ax: Axes | None = None, legend: bool = True, tolerance: float | None = None,
                  ylabel: str = "distance to the target (limens)") -> dict[str, Any]:
    """Distance to the target (as heard, in limens, by default): the learner's point (line), each
    attempt (dots coloured by its reward), the step length ``d`` (dashed; in the cube, drawn only if
    given) and the listener's ``tolerance`` (dotted), against the attempt number."""
    ax = _ax(ax)
    point_distances = np.asarray(point_distances, dtype=float)
    attempts = np.zeros(0) if attempt_distances is None else np.asarray(attempt_distances, dtype=float)
    steps = np.zeros(0) if step_lengths is None else np.asarray(step_lengths, dtype=float)
    drawn = {
        "attempts": ax.scatter(np.arange(len(attempts)), attempts, color=_colors(rewards, len(attempts)) or "0.4",
                               s=7, alpha=0.6, linewidths=0, zorder=2, label="attempt"),
        "point": ax.plot(np.arange(len(point_distances)), point_distances, color="k", lw=1.2, zorder=3,
                         label="learner's point")[0],
        "step": ax.plot(np.arange(len(steps)), steps, color="tab:blue", lw=1, ls="--",
                        label="step length d")[0],
        "tolerance": ax.axhline(np.nan if tolerance is None else tolerance, color="tab:purple", ls=":", lw=1,
                                label="sounds like the target"),
    }
    ax.set_xlabel("attempt")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # attempts are counted: no "0.5"
    ax.set_ylabel(ylabel)
    ax.set_ylim(bottom=0)
    if legend:
        ax.legend(handles=[drawn["point"], drawn["step"]], loc="upper right", fontsize=8)
    return drawn


def plot_rewards(rewards: np.ndarray, ax: Axes | None = None, legend: bool = True) -> dict[int, Any]:
    """Cumulative count of each reward over the session."""
    ax = _ax(ax)
    rewards = np.asarray(rewards)
    n = np.arange(1, len(rewards) + 1)
    drawn = {value: ax.plot(n, np.cumsum(rewards == value), color=REWARD_COLORS[value], label=label)[0]
             for value, label in ((1, "Good"), (0, "No reward"), (-1, "Bad"))}
    ax.set_xlabel("rewards given")
    ax.set_ylabel("count")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(MaxNLocator(integer=True))
    if legend:
        ax.legend(handles=list(drawn.values()), loc="upper left", fontsize=8)
    return drawn


def _colors(rewards: np.ndarray | None, n: int) -> list[str]:
    if rewards is None:
        return ["0.4"] * n
    return [REWARD_COLORS[int(r)] for r in np.asarray(rewards)]


class ProgressView:
    """The panel's live progress view: one figure kept alive, only its data redrawn per click.

    Left: the attempts and the learner's path in the F1–F2 plane (:func:`plot_formant_path`); right:
    the distances to the target (:func:`plot_distance`), or the cumulative rewards
    (:func:`plot_rewards`) when the session has no target. The axes, ticks and labels are drawn once
    into a cached background (again only when an axis range must grow, in steps of
    :data:`_NICE_STEPS`); each update restores it and draws the data artists on top (blitting), which
    skips the text layout that dominates a full draw (``benchmarks/bench_session.py`` measures both).

    Parameters
    ----------
    vowels : mapping of str to (F1, F2), optional
        Reference vowels written into the F1–F2 plane.
    figsize : (float, float)
        Figure size in inches.
    dpi : float
        Resolution of the PNG.
    """

    def __init__(self, vowels: Mapping[str, np.ndarray] | None = None,
                 figsize: tuple[float, float] = (8.0, 3.0), dpi: float = 72.0) -> None:
        self.figure = Figure(figsize=figsize, dpi=dpi)
        self.canvas = FigureCanvasAgg(self.figure)
        self.figure.subplots_adjust(left=0.085, right=0.985, bottom=0.16, top=0.9, wspace=0.28)
        self.ax_formants, self.ax_progress = self.figure.subplots(1, 2)
        self._formants = plot_formant_path(np.zeros((0, 2)), vowels=vowels, ax=self.ax_formants)
        self._distance = plot_distance(np.zeros(0), ax=self.ax_progress, legend=False)
        self._counts = plot_rewards(np.zeros(0), ax=self.ax_progress, legend=False)
        self.ax_formants.set_title("attempts in the F1–F2 plane", fontsize=10)
        self.ax_progress.set_title("progress", fontsize=10)
        self._data = [self._formants[k] for k in ("attempts", "path", "target", "current", "ellipse")]
        self._data += [self._distance[k] for k in ("attempts", "point", "tolerance")] + list(self._counts.values())
        for artist in self._data:
            artist.set_animated(True)  # drawn only by update(), never into the background
        self._layout: tuple[bool, float, float] | None = None
        self._background: Any = None

    def update(self, session: Any) -> None:
        """Draw ``session``'s reward log, current attempt and target."""
        p = session_progress(session)
        colors = _colors(p["rewards"], len(p["rewards"]))
        fm = self._formants
        fm["attempts"].set_offsets(p["attempts_f12"][:, ::-1])
        fm["attempts"].set_facecolors(colors)
        fm["path"].set_data(p["points_f12"][:, 1], p["points_f12"][:, 0])
        fm["current"].set_offsets(p["current_f12"][None, ::-1])
        fm["target"].set_offsets(p["target_f12"][None, ::-1])
        fm["ellipse"].set_data(p["target_ellipse"][:, 1], p["target_ellipse"][:, 0])
        n = len(p["rewards"])
        has_target = session.target_point is not None
        dist, counts = self._distance, self._counts
        for line in (dist["point"], dist["step"], *counts.values()):
            line.set_data([], [])
        dist["tolerance"].set_ydata([np.nan, np.nan])
        dist["attempts"].set_offsets(np.zeros((0, 2)))
        if has_target:
            dist["point"].set_data(np.arange(n + 1), p["point_distances"])
            dist["tolerance"].set_ydata([p["tolerance"], p["tolerance"]])
            dist["attempts"].set_offsets(np.column_stack([np.arange(n), p["attempt_distances"]]))
            dist["attempts"].set_facecolors(colors)
            # the scale follows the point (an unheard attempt lies 100 limens away)
            top = max(1.5 * float(np.nanmax(p["point_distances"])), 2.0 * p["tolerance"])
        else:
            for value, line in counts.items():
                line.set_data(np.arange(1, n + 1), np.cumsum(p["rewards"] == value))
            top = float(max(n, 1))
        layout = (has_target, _nice_ceiling(max(n, 1)), _nice_ceiling(1.05 * top))
        if layout != self._layout or self._background is None:
            self._draw_background(*layout)
        self.canvas.restore_region(self._background)
        for artist in self._data:
            artist.axes.draw_artist(artist)

    def _draw_background(self, has_target: bool, x_max: float, y_max: float) -> None:
        ax, dist, counts = self.ax_progress, self._distance, self._counts
        ax.set_xlim(0, x_max)
        ax.set_ylim(0, y_max)
        if self._layout is None or self._layout[0] != has_target:
            shown = [dist["point"], dist["tolerance"]] if has_target else list(counts.values())
            ax.legend(handles=shown, loc="upper right", fontsize=8)
            ax.set_xlabel("attempt" if has_target else "rewards given")
            ax.set_ylabel("distance to the target (limens)" if has_target else "count")
        self.canvas.draw()
        self._background = self.canvas.copy_from_bbox(self.figure.bbox)
        self._layout = (has_target, x_max, y_max)

    def png(self) -> bytes:
        """The last drawn view as PNG bytes."""
        width, height = self.canvas.get_width_height()
        image = Image.frombuffer("RGBA", (width, height), self.canvas.buffer_rgba(), "raw", "RGBA", 0, 1)
        buf = io.BytesIO()
        image.save(buf, format="png", compress_level=1)
        return buf.getvalue()

    def png_of(self, session: Any) -> bytes:
        """:meth:`update` then :meth:`png`."""
        self.update(session)
        return self.png()


#: Axis ranges of the live view grow through these values times powers of ten.
_NICE_STEPS = (1.0, 1.5, 2.0, 3.0, 5.0, 7.5)


def _nice_ceiling(value: float) -> float:
    """The smallest ``s · 10^k`` (``s`` in :data:`_NICE_STEPS`) that is at least ``value`` (> 0)."""
    exponent = 10.0 ** np.floor(np.log10(value))
    return float(next(s * exponent for s in (*_NICE_STEPS, 10.0) if s * exponent >= value * (1 - 1e-12)))
