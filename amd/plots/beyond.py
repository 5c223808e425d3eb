"""Figures of the chapter "Beyond Table 1" (Chapter 8).

Each helper takes ``ax=None`` (or ``axes=None``) and returns what it drew.
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from amd.plots.style import PAGE_WIDTH

__all__ = ["LEARNER_STYLES", "plot_steps_vs_dim", "plot_steps_vs_dim_grid", "plot_sensitivity",
           "plot_belief_trace"]

#: Colour and marker of each learner (the paper's numbers are drawn in black).
LEARNER_STYLES: dict[str, dict[str, Any]] = {
    "paper": {"color": "k", "marker": "*", "ls": "--"},
    "dudc": {"color": "tab:blue", "marker": "o", "ls": "-"},
    "es": {"color": "tab:orange", "marker": "v", "ls": "-"},
    "es-confirm": {"color": "tab:red", "marker": "^", "ls": "-"},
    "cma": {"color": "tab:purple", "marker": "s", "ls": "-"},
    "bisect": {"color": "tab:green", "marker": "D", "ls": "-"},
}


def _ax(ax: Axes | None) -> Axes:
    return plt.gca() if ax is None else ax


def plot_steps_vs_dim(rows: Iterable[Mapping[str, Any]], error_rate: float, target: str,
                      ax: Axes | None = None, paper: bool = True) -> dict[str, Any]:
    """Mean steps to converge against D (log scale) with 95 % CIs, one line per learner.

    Parameters
    ----------
    rows : iterable of dict
        Rows of :func:`amd.algorithms.peers.compare_learners`.
    error_rate, target : float, str
        The cell type drawn.
    ax : matplotlib Axes, optional
        Where to draw (default: the current axes).
    paper : bool
        Also draw the paper's Table 1.

    Returns
    -------
    dict
        The error-bar container of each learner (and ``"paper"``'s line).
    """
    ax = _ax(ax)
    chosen = [r for r in rows if float(r["error_rate"]) == error_rate and r["target"] == target]
    drawn: dict[str, Any] = {}
    for name in dict.fromkeys(r["learner"] for r in chosen):
        mine = sorted((r for r in chosen if r["learner"] == name), key=lambda r: r["dim"])
        dims = np.array([r["dim"] for r in mine], dtype=float)
        mean = np.array([r["mean_steps"] for r in mine])
        err = np.array([[m - r["ci_low"], r["ci_high"] - m] for m, r in zip(mean, mine)]).T
        style = LEARNER_STYLES.get(name, {})
        drawn[name] = ax.errorbar(dims, mean, yerr=err, capsize=3, label=name, ms=5, **style)
    if paper and chosen:
        ref = sorted({(r["dim"], r["paper_mean_steps"]) for r in chosen})
        (drawn["paper"],) = ax.plot([d for d, _ in ref], [m for _, m in ref], label="paper",
                                    ms=9, **LEARNER_STYLES["paper"])
    ax.set_yscale("log")
    ax.set_xticks(sorted({r["dim"] for r in chosen}))
    ax.set_xlabel("dimension D")
    ax.set_ylabel("mean steps to converge")
    ax.set_title(f"{target}, {100 * error_rate:.0f} % wrong rewards", fontsize=10)
    return drawn


def plot_steps_vs_dim_grid(rows: Sequence[Mapping[str, Any]], axes: Any = None,
                           paper: bool = True) -> dict[tuple[float, str], dict[str, Any]]:
    """:func:`plot_steps_vs_dim` for every (error rate, target) pair: rows = error rates."""
    rates = sorted({float(r["error_rate"]) for r in rows})
    targets = list(dict.fromkeys(r["target"] for r in rows))
    if axes is None:
        width = PAGE_WIDTH / len(targets)  # the page's width shared by the columns
        _, axes = plt.subplots(len(rates), len(targets), sharex=True, sharey=True,
                               figsize=(PAGE_WIDTH, 0.95 * width * len(rates)), squeeze=False)
    axes = np.asarray(axes).reshape(len(rates), len(targets))
    drawn = {}
    for i, p in enumerate(rates):
        for j, tg in enumerate(targets):
            drawn[(p, tg)] = plot_steps_vs_dim(rows, p, tg, ax=axes[i, j], paper=paper)
            if i < len(rates) - 1:
                axes[i, j].set_xlabel("")
            if j > 0:
                axes[i, j].set_ylabel("")
    # One legend for the grid, under it (inside a panel it hid the curves at this size).
    entries: dict[str, Any] = {}
    for ax in axes.flat:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, handle)
    fig = axes[0, 0].figure
    fig.legend(list(entries.values()), list(entries.keys()), loc="upper center", ncol=len(entries),
               bbox_to_anchor=(0.5, 0.0), fontsize=8, frameon=False, handlelength=1.8, columnspacing=1.2)
    return drawn


def plot_sensitivity(rows: Sequence[Mapping[str, Any]], ax: Axes | None = None) -> dict[str, Any]:
    """Mean |log(ours/paper)| of every variation of :func:`amd.results.sensitivity.sensitivity`.

    One horizontal bar per (choice, value); the adopted specification is drawn dark, and the number
    of cells within ×2 and the capped fraction are written beside each bar.
    """
    ax = _ax(ax)
    labels = [f"{r['choice']} = {r['value']}" for r in rows]
    values = np.array([float(r["mean_abs_log_ratio"]) for r in rows])
    colors = ["tab:blue" if r["adopted"] else "tab:gray" for r in rows]
    y = np.arange(len(rows))[::-1]
    bars = ax.barh(y, values, color=colors)
    texts = []
    for yi, v, r in zip(y, values, rows):
        note = f"{r['cells_within_x2']}/{r['cells']} within ×2"
        if r["capped"]:
            note += f", {100 * float(r['capped_fraction']):.0f} % capped"
        texts.append(ax.text(v, yi, "  " + note, va="center", fontsize=7))
    ax.set_yticks(y)
    ax.set_yticklabels(labels, fontsize=7)
    ax.set_xlabel("mean |log(ours / paper)| over the 18 cells")
    ax.set_xlim(0, 1.35 * max(values.max(), 1e-9))
    return {"bars": bars, "texts": texts}


def plot_belief_trace(trace: Mapping[str, np.ndarray], ax: Axes | None = None) -> dict[str, Any]:
    """One run of the bisection learner: the attempts' distances and the belief's spread ``√tr Σ``.

    ``trace`` holds arrays ``attempt_distance``, ``mean_distance``, ``spread``, ``reward``,
    ``true_reward`` and the scalar ``goal`` (see the chapter); wrong answers are marked red.
    """
    ax = _ax(ax)
    n = np.arange(1, len(trace["attempt_distance"]) + 1)
    drawn: dict[str, Any] = {}
    (drawn["attempt"],) = ax.plot(n, trace["attempt_distance"], ".", ms=3, color="0.5",
                                  label="attempt's distance to the target")
    (drawn["mean"],) = ax.plot(n, trace["mean_distance"], color="tab:green",
                               label="belief mean's distance")
    (drawn["spread"],) = ax.plot(n, trace["spread"], color="tab:green", ls=":",
                                 label="belief spread √tr Σ")
    drawn["goal"] = ax.axhline(float(trace["goal"]), color="k", ls="--", lw=1, label="goal")
    wrong = np.asarray(trace["reward"]) != np.asarray(trace["true_reward"])
    drawn["wrong"] = ax.plot(n[wrong], np.asarray(trace["attempt_distance"])[wrong], "x",
                             color="tab:red", ms=4, label="wrong answer")[0]
    ax.set_yscale("log")
    ax.set_xlabel("step (attempt shown to the teacher)")
    ax.set_ylabel("distance")
    ax.legend(fontsize=8)
    return drawn
