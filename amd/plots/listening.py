"""Figures of Chapter 10, *Teaching by ear*, and of Chapter 13, *Table 1 with noisy comparisons* (:func:`plot_noisy_cube`).

Each helper takes ``ax=None`` and returns what it drew; the rows are those of
:mod:`amd.results.listening`.
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.ticker import NullFormatter

from amd.plots.beyond import LEARNER_STYLES
from amd.plots.speech import VOWEL_COLORS

__all__ = ["LISTENING_STYLES", "plot_rewards_by_lapse", "plot_fig9_by_ear", "plot_robustness",
           "plot_noisy_cube", "plot_fig8"]

#: Colours of the learners (those of Chapter 8, and ours).
LISTENING_STYLES: dict[str, dict[str, Any]] = {
    **LEARNER_STYLES,
    "bisect-robust": {"color": "tab:brown", "marker": "P", "ls": "-"},
    "pbo": {"color": "tab:gray", "marker": "X", "ls": "-"},
}


def _ax(ax: Axes | None) -> Axes:
    return plt.gca() if ax is None else ax


def _style(learner: str) -> dict[str, Any]:
    return LISTENING_STYLES.get(learner, {"color": "0.3", "marker": ".", "ls": "-"})


def _label_rewards_axis(ax: Axes, low: float, top: float) -> None:
    """A log axis of rewards labelled in plain numbers (1, 2, 5, 10, ...) from ``low`` to ``top``."""
    ax.set_yscale("log")
    ticks = [t for t in (1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000)
             if 0.5 * low <= t <= 1.5 * top]
    ax.set_yticks(ticks, [str(t) for t in ticks])
    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.grid(axis="y", alpha=0.3)
    ax.set_ylabel("rewards until taught")


def plot_rewards_by_lapse(rows: Iterable[Mapping[str, Any]], learners: Sequence[str] | None = None,
                          protocol: str = "fixed", noise: float = 1.0, ax: Axes | None = None,
                          cap: float | None = None, legend: bool = True) -> dict[str, Any]:
    """Rewards until taught against the lapse rate, one line per learner (rows of ``listening``).

    Each point is the median over the five vowels of the cells' medians, the bar reaches the largest
    cell's 90th percentile; only ``protocol`` and ``noise``. The learners are set a little apart
    along the lapse axis, so that no bar hides another. ``cap`` draws the reward cap; ``legend``
    puts the learners' legend to the right of the axes (once per figure: on its last panel).
    """
    ax = _ax(ax)
    rows = [r for r in rows if r["protocol"] == protocol and float(r["noise"]) == noise]
    names = list(dict.fromkeys(r["learner"] for r in rows)) if learners is None else list(learners)
    drawn: dict[str, Any] = {}
    lapse_step = 100 * min(np.diff(sorted({float(r["lapse"]) for r in rows})), default=0.1)
    for k, name in enumerate(names):
        sel = [r for r in rows if r["learner"] == name]
        lapses = sorted({float(r["lapse"]) for r in sel})
        med = [np.median([r["median_rewards"] for r in sel if float(r["lapse"]) == p]) for p in lapses]
        top = [max(r["p90_rewards"] for r in sel if float(r["lapse"]) == p) for p in lapses]
        st = _style(name)
        x = 100 * np.array(lapses) + 0.25 * lapse_step * (k - (len(names) - 1) / 2) / max(len(names), 1)
        drawn[name] = ax.errorbar(x, med, yerr=[np.zeros(len(med)), np.array(top) - np.array(med)],
                                  color=st["color"], marker=st["marker"], ls=st["ls"], capsize=3, label=name)
    if cap is not None:
        drawn["cap"] = ax.axhline(cap, color="k", ls=":", lw=0.8, label=f"cap ({cap:g})")
    _label_rewards_axis(ax, min(float(r["median_rewards"]) for r in rows),
                        max([float(r["p90_rewards"]) for r in rows] + ([cap] if cap is not None else [])))
    ax.set_xticks(sorted({100 * float(r["lapse"]) for r in rows}))
    ax.set_xlabel("lapses (% of the answers)")
    ax.set_title(f"{protocol}, noise {noise:g} x the limens", fontsize=10)
    if legend:
        ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False)
    return drawn


def plot_fig9_by_ear(rows: Iterable[Mapping[str, Any]], ax: Axes | None = None, goal: float | None = 0.1,
                     key: str = "perceptual_distance", relative: bool = False) -> dict[str, Any]:
    """Distance against iteration per vowel (rows of ``fig9_by_ear``): the listener's brains solid,
    the other teachers' dashed; ``goal`` draws each listener curve's 10 % of its start (dotted).

    With ``relative`` each curve is its distance over its start, on a logarithmic axis, so that five
    vowels that start 7 to 18 limens away and end below one stay apart; ``goal`` is then one line
    (``drawn["goals"]["all"]``). A legend names the teacher only when the rows hold several.
    """
    ax = _ax(ax)
    rows = list(rows)
    drawn: dict[str, Any] = {"lines": {}, "goals": {}}
    styles = {"listener": "-", "synthetic": "--", "acoustic": ":"}
    pairs = list(dict.fromkeys((r["teacher"], r["vowel"]) for r in rows))
    several = len({t for t, _ in pairs}) > 1
    for teacher, vowel in pairs:
        sel = [r for r in rows if r["teacher"] == teacher and r["vowel"] == vowel]
        d = np.array([r[key] for r in sel])
        y = d / d[0] if relative else d
        (drawn["lines"][(teacher, vowel)],) = ax.plot([r["iteration"] for r in sel], y, ls=styles.get(teacher, "-"),
                                                      color=VOWEL_COLORS.get(vowel, "0.3"), lw=1.4,
                                                      label=f"/{vowel}/, {teacher}" if several else f"/{vowel}/")
        if goal is not None and teacher == "listener" and not relative:
            drawn["goals"][vowel] = ax.axhline(goal * d[0], color=VOWEL_COLORS.get(vowel, "0.3"), ls=":", lw=0.7)
    if goal is not None and relative and any(t == "listener" for t, _ in pairs):
        drawn["goals"]["all"] = ax.axhline(goal, color="0.2", ls=":", lw=1.0, label=f"{goal:.0%} of the start")
    ax.set_xlabel("iteration (tick)")
    if relative:
        ax.set_yscale("log")
        ax.set_ylabel("distance / its start" + (" (heard)" if key == "perceptual_distance" else " (HL)"))
    else:
        ax.set_ylabel("distance of the answer (limens)" if key == "perceptual_distance"
                      else "distance of the answer (normalised HL space)")
        ax.set_ylim(bottom=0)
    ax.legend(fontsize="x-small", ncol=2)
    return drawn


def plot_robustness(rows: Iterable[Mapping[str, Any]], ax: Axes | None = None) -> dict[str, Any]:
    """Median rewards until taught per learner (groups) and rule (bars), log scale, with the
    90th percentile as a tick (rows of ``listening-robustness``)."""
    ax = _ax(ax)
    rows = list(rows)
    learners = list(dict.fromkeys(r["learner"] for r in rows))
    rules = list(dict.fromkeys(r["rule"] for r in rows))
    width = 0.8 / len(rules)
    drawn: dict[str, Any] = {}
    for k, rule in enumerate(rules):
        med = [next(r["median_rewards"] for r in rows if r["learner"] == n and r["rule"] == rule) for n in learners]
        p90 = [next(r["p90_rewards"] for r in rows if r["learner"] == n and r["rule"] == rule) for n in learners]
        x = np.arange(len(learners)) + (k - (len(rules) - 1) / 2) * width
        drawn[rule] = ax.bar(x, med, width, label=f"{rule}: median")
        ax.plot(x, p90, "k_", ms=8, label="90th percentile" if k == 0 else None)
    ax.set_xticks(np.arange(len(learners)), learners, rotation=30, ha="right")
    _label_rewards_axis(ax, min(float(r["median_rewards"]) for r in rows),
                        max(float(r["p90_rewards"]) for r in rows))
    # Above the bars, so that no bar or tick hides behind it.
    ax.legend(fontsize="small", ncol=2, loc="lower center", bbox_to_anchor=(0.5, 1.0), frameon=False)
    return drawn


def plot_noisy_cube(rows: Iterable[Mapping[str, Any]], target: str, error_rate: float,
                    ax: Axes | None = None, cap: float | None = None, legend: bool = True) -> dict[str, Any]:
    """Mean steps against D per learner in one cell type of the noisy cube, the paper's (exact
    comparisons) in black (rows of ``noisy-cube``); ``cap``: the step cap as a dotted line (a learner
    on it has every run capped); ``legend=False`` leaves the legend to the figure."""
    ax = _ax(ax)
    rows = [r for r in rows if r["target"] == target and float(r["error_rate"]) == error_rate]
    drawn: dict[str, Any] = {}
    for name in dict.fromkeys(r["learner"] for r in rows):
        sel = sorted((r for r in rows if r["learner"] == name), key=lambda r: r["dim"])
        st = _style(name)
        (drawn[name],) = ax.plot([r["dim"] for r in sel], [r["mean_steps"] for r in sel], color=st["color"],
                                 marker=st["marker"], ls=st["ls"], label=name)
    first = sorted({r["dim"]: r for r in rows}.values(), key=lambda r: r["dim"])
    st = LEARNER_STYLES["paper"]
    (drawn["paper"],) = ax.plot([r["dim"] for r in first], [r["paper_mean_steps"] for r in first],
                                color=st["color"], marker=st["marker"], ls=st["ls"], label="paper (exact)")
    if cap is not None:
        drawn["cap"] = ax.axhline(cap, color="0.5", ls=":", lw=1.0, label=f"cap ({cap:.0f} steps)")
    ax.set_yscale("log")
    ax.set_xlabel("D")
    ax.set_ylabel("mean steps to converge")
    ax.set_title(f"{target}, {100 * error_rate:.0f} % lapses", fontsize=10)
    if legend:
        ax.legend(fontsize="x-small")
    return drawn


def plot_fig8(rows: Iterable[Mapping[str, Any]], ax: Axes | None = None) -> dict[str, Any]:
    """Fig. 8: the tokens' contexts on two principal components, coloured by vowel, and the two ends
    of the search space as black stars (rows of ``fig8``)."""
    ax = _ax(ax)
    rows = list(rows)
    drawn: dict[str, Any] = {"tokens": {}, "ends": {}}
    tokens = [r for r in rows if r["kind"] == "token"]
    for v in dict.fromkeys(r["label"] for r in tokens):
        sel = [r for r in tokens if r["label"] == v]
        drawn["tokens"][v] = ax.scatter([r["pc1"] for r in sel], [r["pc2"] for r in sel], s=12, alpha=0.6,
                                        color=VOWEL_COLORS.get(v, "0.3"), label=f"/{v}/")
    for r in (r for r in rows if r["kind"] == "end"):
        drawn["ends"][r["label"]] = ax.scatter([r["pc1"]], [r["pc2"]], marker="*", s=180, color="k", zorder=4)
        ax.annotate(r["label"], (r["pc1"], r["pc2"]), textcoords="offset points", xytext=(6, 6), fontsize=8)
    ax.set_xlabel("PC 1")
    ax.set_ylabel("PC 2")
    ax.legend(fontsize="small")
    return drawn
