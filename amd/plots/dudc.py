"""Figures of the DUDC chapters (Chapter 1,
Chapter 2). Each helper takes ``ax=None`` (or ``axes``) and
returns what it drew."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from amd.core.emmp import maturity
from amd.plots.style import page_figsize

__all__ = ["plot_maturity", "plot_angle_bands", "plot_trace", "plot_table1_vs_paper",
           "plot_steps_by_dim"]

TARGET_MARKERS = {"center": "o", "boundary": "s", "random": "^"}
DIM_COLORS = {2: "tab:blue", 5: "tab:orange", 10: "tab:green"}


def _ax(ax: Axes | None) -> Axes:
    return plt.gca() if ax is None else ax


def plot_maturity(t_max: float = 400.0, taus: Sequence[float] = (10.0, 40.0, 160.0),
                  ax: Axes | None = None) -> list[Any]:
    """κ(t) = ln(1 + t/τ) for several τ [JW03, Eq. 2]; the paper's τ = 40 drawn thick."""
    ax = _ax(ax)
    t = np.linspace(0.0, t_max, 400)
    lines = []
    for tau in taus:
        (line,) = ax.plot(t, maturity(t, tau), lw=2.5 if tau == 40 else 1.2, label=f"τ = {tau:g}")
        lines.append(line)
    ax.set_xlabel("iterations since the last restart, t")
    ax.set_ylabel("maturity κ(t)")
    ax.legend()
    return lines


def plot_angle_bands(ts: np.ndarray, angles: Mapping[int, np.ndarray], ax: Axes | None = None) -> dict[int, Any]:
    """Median and 10–90 % band of the angle between C and C' against t, one curve per dimension.

    ``angles[D]`` has shape ``(len(ts), samples)``.
    """
    ax = _ax(ax)
    drawn = {}
    for dim, a in angles.items():
        color = DIM_COLORS.get(dim)
        lo, med, hi = np.percentile(a, [10, 50, 90], axis=1)
        (line,) = ax.plot(ts, med, color=color, label=f"D = {dim}")
        band = ax.fill_between(ts, lo, hi, color=line.get_color(), alpha=0.2)
        drawn[dim] = (line, band)
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_xlabel("t (iterations since restart)")
    ax.set_ylabel("angle between C and C' (degrees)")
    ax.axhline(90.0, color="0.6", ls=":", lw=1)
    ax.legend()
    return drawn


def plot_trace(trace: Mapping[str, np.ndarray], axes: Sequence[Axes] | None = None,
               label: str | None = None) -> dict[str, Any]:
    """A single run over time: distance to the target, step size d, and the rewards received.

    ``trace`` is the dict of :func:`amd.results.table1.trace_run`. Wrong rewards (received ≠ true) are
    marked with red crosses. Drawn again on the same ``axes`` with another ``label``, a second run's
    rewards take the colour of its distance line, and the legend names each label once.
    """
    if axes is None:
        _, axes = plt.subplots(3, 1, sharex=True, figsize=page_figsize(5.4))
    ax_d, ax_s, ax_r = axes
    n = np.arange(1, len(trace["distance"]) + 1)
    drawn: dict[str, Any] = {}
    (drawn["distance"],) = ax_d.plot(n, trace["distance"], label=label or "distance of the point")
    drawn["goal"] = ax_d.axhline(float(trace["goal"]), color="k", ls="--", lw=1)
    ax_d.set_yscale("log")
    ax_d.set_ylabel("distance")
    (drawn["step"],) = ax_s.plot(n, trace["step_length"], label=label)
    ax_s.set_yscale("log")
    ax_s.set_ylabel("step size d")
    wrong = trace["reward"] != trace["true_reward"]
    drawn["rewards"] = ax_r.scatter(n, trace["reward"], s=6, color=drawn["distance"].get_color(),
                                    label="received" if label is None else f"received, {label}")
    drawn["wrong"] = ax_r.scatter(n[wrong], trace["reward"][wrong], s=18, marker="x", c="tab:red",
                                  label="wrong reward")
    ax_r.set_yticks([-1, 0, 1], ["Bad", "No reward", "Good"])
    ax_r.set_xlabel("step (attempts shown to the teacher)")
    drawn["legend"] = _reward_legend(ax_r)
    return drawn


def _reward_legend(ax: Axes) -> Any:
    """The rewards panel's legend, one entry per label (a second run drawn on the same axes must
    not list "wrong reward" twice); only when some reward was wrong."""
    entries: dict[str, Any] = {}
    for handle, text in zip(*ax.get_legend_handles_labels()):
        if text == "wrong reward" and not len(handle.get_offsets()):
            continue  # a run without wrong rewards
        entries.setdefault(text, handle)
    if "wrong reward" not in entries:
        if ax.get_legend() is not None:
            ax.get_legend().remove()
        return None
    return ax.legend(list(entries.values()), list(entries.keys()), loc="center right", fontsize=8)


def plot_table1_vs_paper(rows: Sequence[Mapping[str, Any]], paper: Mapping[tuple[int, float, str], float],
                         ax: Axes | None = None) -> dict[str, Any]:
    """Our mean steps against the paper's, log–log, with the ×2 band; colour = D, marker = target,
    filled = 0 % error, open = 25 % error."""
    ax = _ax(ax)
    pts = []
    for r in rows:
        key = (int(r["dim"]), float(r["error_rate"]), str(r["target"]))
        color = DIM_COLORS.get(key[0], "k")
        face = color if key[1] == 0 else "none"
        pts.append(ax.scatter(paper[key], r["mean_steps"], marker=TARGET_MARKERS[key[2]], s=50,
                              facecolors=face, edgecolors=color))
    lim = np.array([1.0, 2e4])
    diag = ax.plot(lim, lim, color="k", lw=1)
    band = ax.fill_between(lim, lim / 2, lim * 2, color="0.85", zorder=0, label="within ×2")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(*lim)
    ax.set_ylim(*lim)
    ax.set_xlabel("paper: mean steps")
    ax.set_ylabel("ours: mean steps")
    handles = [plt.Line2D([], [], ls="", marker=m, color="k", label=t) for t, m in TARGET_MARKERS.items()]
    handles += [plt.Line2D([], [], ls="", marker="o", color=c, label=f"D = {d}") for d, c in DIM_COLORS.items()]
    handles += [band]
    ax.legend(handles=handles, fontsize=8, loc="upper left")
    return {"points": pts, "diagonal": diag, "band": band}


def plot_steps_by_dim(rows: Sequence[Mapping[str, Any]], value: str = "mean_steps", ax: Axes | None = None,
                      **line_kw: Any) -> list[Any]:
    """Steps against D for each (target, error rate), log scale."""
    ax = _ax(ax)
    lines = []
    keys = sorted({(str(r["target"]), float(r["error_rate"])) for r in rows})
    for target, p in keys:
        sel = sorted((r for r in rows if r["target"] == target and float(r["error_rate"]) == p),
                     key=lambda r: r["dim"])
        (line,) = ax.plot([r["dim"] for r in sel], [r[value] for r in sel],
                          marker=TARGET_MARKERS[target], ls="-" if p == 0 else "--",
                          label=f"{target}, {p:.0%} error", **line_kw)
        lines.append(line)
    ax.set_yscale("log")
    ax.set_xlabel("dimension D")
    ax.set_ylabel(value.replace("_", " "))
    ax.legend(fontsize=8)
    return lines
