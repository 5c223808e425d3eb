"""Figures of the speech chapter (Chapter 6): Fig. 9 convergence curves,
the vowels' contexts in two PCA dimensions (Fig. 8), tokens in the F1–F2 plane, the ear's cepstra,
context-based learning and the two teachers. Each helper takes ``ax=None`` (or ``axes``) and
returns what it drew."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from amd.speech.mouth import HL_BOUNDS, HL_NAMES
from amd.plots.mouth import format_vowel_axes
from amd.plots.style import page_figsize
from amd.core.validation import check_array
from amd.core.vectors import principal_axes

__all__ = ["VOWEL_COLORS", "principal_components", "plot_convergence", "plot_context_pca",
           "plot_token_formants", "plot_cepstra", "plot_context_learning", "plot_teachers"]

#: One colour per vowel, shared by every figure of the chapter.
VOWEL_COLORS = {"a": "tab:red", "e": "tab:orange", "i": "tab:green", "o": "tab:blue", "u": "tab:purple"}


def _ax(ax: Axes | None) -> Axes:
    return plt.gca() if ax is None else ax


def _color(vowel: str) -> str:
    return VOWEL_COLORS.get(vowel, "0.3")


def principal_components(x: Any, n: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Scores on the first ``n`` principal components and the fraction of variance each explains.

    PCA by the SVD of the centred data: :math:`X - \\bar X = U S V^\\top`, scores :math:`U S`,
    explained fractions :math:`s_k^2 / \\sum_j s_j^2`.
    """
    x = check_array("x", x, shape=(None, None))
    pca = principal_axes(x, n)
    return pca.project(x), pca.explained


def plot_convergence(rows: Sequence[Mapping[str, Any]], ax: Axes | None = None, key: str = "vowel",
                     goal: float | None = 0.1, label_prefix: str = "") -> dict[str, Any]:
    """Distance against iteration, one line per ``key`` (Fig. 9 rows of :func:`amd.teaching.brain.fig9`).

    ``goal`` draws each curve's done-when level (that fraction of its start) as a dotted line.
    """
    ax = _ax(ax)
    drawn: dict[str, Any] = {"lines": {}, "goals": {}}
    for name in dict.fromkeys(str(r[key]) for r in rows):
        sel = [r for r in rows if str(r[key]) == name]
        it = np.array([r["iteration"] for r in sel])
        d = np.array([r["distance"] for r in sel])
        (drawn["lines"][name],) = ax.plot(it, d, color=_color(name), lw=1.5, label=f"{label_prefix}/{name}/")
        if goal is not None:
            drawn["goals"][name] = ax.axhline(goal * d[0], color=_color(name), ls=":", lw=0.8)
    ax.set_xlabel("iteration (tick)")
    ax.set_ylabel("distance to the target (normalised HL space)")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize="small")
    return drawn


def plot_context_pca(contexts: Any, labels: Sequence[str], ax: Axes | None = None) -> dict[str, Any]:
    """The contexts in their first two principal components, coloured by vowel (Fig. 8)."""
    ax = _ax(ax)
    scores, explained = principal_components(contexts, 2)
    labels = np.asarray(labels)
    drawn: dict[str, Any] = {"points": {}, "explained": explained}
    for v in dict.fromkeys(labels.tolist()):
        sel = labels == v
        drawn["points"][v] = ax.scatter(scores[sel, 0], scores[sel, 1], s=14, alpha=0.7,
                                        color=_color(v), label=f"/{v}/")
    ax.set_xlabel(f"PC 1 ({explained[0]:.0%} of the variance)")
    ax.set_ylabel(f"PC 2 ({explained[1]:.0%})")
    ax.legend(fontsize="small")
    return drawn


def plot_token_formants(points: Any, labels: Sequence[str], ax: Axes | None = None) -> dict[str, Any]:
    """The tokens' F1 and F2 (from their normalised HL parameters), phonetician's axes (F2 to the
    left, F1 down)."""
    ax = _ax(ax)
    pts = check_array("points", points, shape=(None, len(HL_NAMES)))
    labels = np.asarray(labels)
    hz = {}
    for name in ("f1", "f2"):
        lo, hi = HL_BOUNDS[name]
        hz[name] = lo + pts[:, HL_NAMES.index(name)] * (hi - lo)
    drawn: dict[str, Any] = {"points": {}}
    for v in dict.fromkeys(labels.tolist()):
        sel = labels == v
        drawn["points"][v] = ax.scatter(hz["f2"][sel], hz["f1"][sel], s=14, alpha=0.7, color=_color(v),
                                        label=f"/{v}/")
    format_vowel_axes(ax)
    ax.legend(fontsize="small")
    return drawn


def plot_cepstra(features: Any, hop: float = 0.010, ax: Axes | None = None,
                 title: str | None = None) -> Any:
    """The ear's cepstral frames as an image (time × coefficient)."""
    ax = _ax(ax)
    f = check_array("features", features, shape=(None, None))
    image = ax.imshow(f.T, aspect="auto", origin="lower", cmap="RdBu_r",
                      extent=(0, len(f) * hop * 1e3, 0.5, f.shape[1] + 0.5))
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("coefficient")
    if title:
        ax.set_title(title)
    return image


def plot_context_learning(rows: Sequence[Mapping[str, Any]], ax: Axes | None = None,
                          goal: float | None = 0.1) -> dict[str, Any]:
    """Per-context convergence of :func:`amd.teaching.brain.context_learning` (one line per heard vowel)."""
    ax = _ax(ax)
    drawn: dict[str, Any] = {"lines": {}, "goals": {}}
    for heard in dict.fromkeys(str(r["context"]) for r in rows):
        sel = [r for r in rows if str(r["context"]) == heard]
        d = np.array([r["distance"] for r in sel])
        task = sel[0]["task"]
        label = f"hears /{heard}/, says /{heard}/" if task == "imitate" else \
            f"hears /{heard}/, says /{task.split('->')[1]}/"
        (drawn["lines"][heard],) = ax.plot([r["iteration"] for r in sel], d, color=_color(heard),
                                           lw=2.2 if task != "imitate" else 1.2, label=label)
        if goal is not None:
            drawn["goals"][heard] = ax.axhline(goal * d[0], color=_color(heard), ls=":", lw=0.8)
    ax.set_xlabel("presentations of the context")
    ax.set_ylabel("distance of the answer to the wanted vowel")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize="small")
    return drawn


def plot_teachers(rows: Sequence[Mapping[str, Any]], axes: Sequence[Axes] | None = None) -> dict[str, Any]:
    """Synthetic (HL) vs acoustic teacher (rows of :func:`amd.teaching.acoustic.compare_teachers`): the
    distance over all 10 HL parameters and over f1–f4, averaged over the vowels."""
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=page_figsize(3.2), sharey=True)
    styles = {"hl": ("k", "synthetic teacher (HL distance)"), "acoustic": ("tab:red", "acoustic teacher")}
    drawn: dict[str, Any] = {}
    for ax, column, title in zip(axes, ("distance", "formant_distance"),
                                 ("all 10 HL parameters", "formants f1–f4 only")):
        for teacher in dict.fromkeys(str(r["teacher"]) for r in rows):
            sel = [r for r in rows if r["teacher"] == teacher]
            its = sorted({r["iteration"] for r in sel})
            mean = [np.mean([r[column] for r in sel if r["iteration"] == n]) for n in its]
            color, label = styles.get(teacher, ("0.4", teacher))
            (drawn[(teacher, column)],) = ax.plot(its, mean, color=color, lw=1.8, label=label)
        ax.set_title(title)
        ax.set_xlabel("iteration")
        ax.set_ylim(bottom=0)
    axes[0].set_ylabel("mean distance over the vowels")
    axes[0].legend(fontsize="small")
    return drawn
