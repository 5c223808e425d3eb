"""Which unstated choices decide Table 1? One-at-a-time variations around the adopted DUDC.

The paper [JW03, Sec. 3.3-3.4, 5.5, Table 1] leaves most of DUDC's mechanics unstated; Chapter 2
fixes each of them (:class:`amd.core.dudc.DUDCConfig`, :class:`amd.core.task.Task`). This module varies one
choice at a time, keeping every other at its adopted value, reruns all 18 cells of Table 1 and
scores each variant against the paper's numbers (:func:`amd.core.tables.paper_table1`) with

.. math::

    \\overline{|\\log r|} = \\frac{1}{18}\\sum_{\\text{cells}} \\left|\\log
    \\frac{\\text{ours}}{\\text{paper}}\\right|, \\qquad
    \\#\\{\\tfrac12 \\le r \\le 2\\}, \\qquad \\text{capped runs}

(:func:`amd.results.table1.table1_summary`). A choice *matters* when one of its alternative values
moves the number of cells within ×2 by at least :data:`MATTERS_CELLS`, or caps a fraction of the
runs at least :data:`MATTERS_CAPPED` larger than the adopted value does. Chapter 8.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable

from amd.core.dudc import DUDCConfig
from amd.core.task import Task
from amd.core.validation import check_int
from amd.results.base import Mapper, Option, Result, RUNS, SEED, serial_map
from amd.results.table1 import compare_table1, table1, table1_summary

__all__ = ["Variation", "VARIATIONS", "SENSITIVITY_COLUMNS", "EFFECT_COLUMNS", "MATTERS_CELLS",
           "MATTERS_CAPPED", "variation_config", "score_variation", "sensitivity", "choice_effects",
           "RESULTS"]

#: Columns of :func:`sensitivity`.
SENSITIVITY_COLUMNS = ("choice", "value", "adopted", "mean_abs_log_ratio", "cells_within_x2",
                       "cells", "capped", "capped_fraction", "runs")
#: Columns of :func:`choice_effects`.
EFFECT_COLUMNS = ("choice", "values", "within_x2_min", "within_x2_max", "mean_abs_log_min",
                  "mean_abs_log_max", "capped_max", "matters")
#: An alternative value that moves the cells within ×2 by this many (of 18) makes a choice matter.
MATTERS_CELLS = 3
#: ... as does one that caps this much more of the runs (a fraction) than the adopted value.
MATTERS_CAPPED = 0.01


@dataclass(frozen=True)
class Variation:
    """One value of one unstated choice.

    Parameters
    ----------
    choice : str
        The choice (a :class:`DUDCConfig` or :class:`Task` field, or ``"reading"``).
    value : str
        Its value as printed.
    config : dict
        :class:`DUDCConfig` fields that differ from the adopted specification.
    task : dict
        :class:`Task` fields that differ from the adopted specification.
    literal : bool
        Start from :meth:`DUDCConfig.literal` instead of the adopted configuration.
    """

    choice: str
    value: str
    config: dict[str, Any] = field(default_factory=dict)
    task: dict[str, Any] = field(default_factory=dict)
    literal: bool = False

    @property
    def adopted(self) -> bool:
        """Whether this is the adopted specification itself."""
        return not (self.config or self.task or self.literal)


def _values(choice: str, where: str, values: Iterable[Any]) -> list[Variation]:
    adopted = getattr(DUDCConfig() if where == "config" else Task(dim=2), choice)
    out = []
    for v in values:
        if v == adopted:
            out.append(Variation(choice, str(v)))
        else:
            out.append(Variation(choice, str(v), **{where: {choice: v}}))
    return out


#: The variations of the chapter (the adopted value of each choice is among them).
VARIATIONS: tuple[Variation, ...] = tuple(
    _values("d0", "config", (0.5, 1.0, 2.0, 4.0, 8.0))
    + _values("shrink", "config", (0.5, 0.8, 0.9, 0.95, 0.98))
    + _values("max_step_factor", "config", (1.0, 2.0, 4.0, 16.0))
    + _values("beta", "task", (0.5, 0.8, 0.9, 1.0, 1.5, 2.0))
    + _values("bad_threshold", "config", (5, 10, 20, 40, 80))
    + _values("bad_counter_reset", "config", ("growth", "good", "never"))
    + _values("return_after_bad", "config", (True, False))
    + _values("not_better_is_bad", "task", (True, False))
    + _values("renormalize", "config", (True, False))
    + _values("error_model", "task", ("uniform", "swap_bad_none"))
    + _values("start", "task", ("corner", "random"))
    + _values("boundary_placement", "task", ("corner", "face"))
    + [Variation("reading", "adopted"), Variation("reading", "literal", literal=True)]
)


def variation_config(variation: Variation) -> DUDCConfig:
    """The :class:`DUDCConfig` of a variation."""
    if variation.literal:
        return DUDCConfig.literal(**variation.config)
    return DUDCConfig(**variation.config)


def score_variation(variation: Variation, runs: int = 100, seed: int = 0,
                    cap: int | None = None) -> dict[str, Any]:
    """Run Table 1 (all 18 cells) for one variation and score it against the paper.

    Parameters
    ----------
    variation : Variation
        The choice and its value.
    runs : int
        Runs per cell (paper: 100).
    seed : int
        Seed (the same for every variation, so all meet the same targets).
    cap : int, optional
        Step cap (default: the adopted 10 000, unless the variation sets it).

    Returns
    -------
    dict
        A row with the keys of :data:`SENSITIVITY_COLUMNS`.
    """
    check_int("runs", runs, low=1)
    task = dict(variation.task)
    if cap is not None:
        task.setdefault("cap", check_int("cap", cap, low=1))
    rows = table1(runs=runs, seed=seed, config=variation_config(variation), **task)
    summary = table1_summary(compare_table1(rows))
    return {"choice": variation.choice, "value": variation.value, "adopted": variation.adopted,
            "mean_abs_log_ratio": summary["mean_abs_log_ratio"],
            "cells_within_x2": summary["within_x2"], "cells": summary["cells"],
            "capped": summary["capped"], "capped_fraction": summary["capped_fraction"],
            "runs": runs}


def sensitivity(runs: int = 100, seed: int = 0, choices: Iterable[str] | None = None,
                cap: int = Task.cap, mapper: Mapper | None = None) -> list[dict[str, Any]]:
    """Score every variation of :data:`VARIATIONS` (or of the listed ``choices``).

    The adopted specification is run once and reported as the adopted value of every choice.
    ``mapper(func, calls)`` (e.g. :meth:`amd.results.engine.Engine.map`, to run on a Dask cluster)
    returns ``[func(**kw) for kw in calls]``; by default the variations run here, one by one.

    Returns
    -------
    list of dict
        One row per variation, keys :data:`SENSITIVITY_COLUMNS`.
    """
    known = sorted({v.choice for v in VARIATIONS})
    wanted = known if choices is None else list(choices)
    for c in wanted:
        if c not in known:
            raise ValueError(f"choices must be among {known}, got {c!r}")
    todo = [Variation("adopted", "adopted")] + [v for v in VARIATIONS if v.choice in wanted and not v.adopted]
    calls = [{"variation": v, "runs": runs, "seed": seed, "cap": cap} for v in todo]
    results = (mapper or serial_map)(score_variation, calls)
    scored = {id(v): r for v, r in zip(todo, results)}
    baseline = results[0]
    out = []
    for v in VARIATIONS:
        if v.choice not in wanted:
            continue
        row = dict(scored[id(v)]) if not v.adopted else dict(baseline)
        row.update(choice=v.choice, value=v.value, adopted=v.adopted)
        out.append(row)
    return out


def choice_effects(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """Summarise :func:`sensitivity` rows per choice: the range of each score and the verdict.

    A choice matters when, against its adopted value, some alternative changes the cells within ×2
    by at least :data:`MATTERS_CELLS` or raises the capped fraction by at least
    :data:`MATTERS_CAPPED`.
    """
    by_choice: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        by_choice.setdefault(str(r["choice"]), []).append(r)
    out = []
    for choice, group in by_choice.items():
        adopted = [r for r in group if r["adopted"]]
        if len(adopted) != 1:
            raise ValueError(f"choice {choice!r} needs exactly one adopted row, got {len(adopted)}")
        base, base_capped = adopted[0]["cells_within_x2"], float(adopted[0]["capped_fraction"])
        within = [int(r["cells_within_x2"]) for r in group]
        logs = [float(r["mean_abs_log_ratio"]) for r in group]
        capped = max(float(r["capped_fraction"]) for r in group)
        matters = (any(abs(w - base) >= MATTERS_CELLS for w in within)
                   or capped - base_capped >= MATTERS_CAPPED)
        out.append({"choice": choice, "values": ", ".join(str(r["value"]) for r in group),
                    "within_x2_min": min(within), "within_x2_max": max(within),
                    "mean_abs_log_min": min(logs), "mean_abs_log_max": max(logs),
                    "capped_max": capped, "matters": bool(matters)})
    return out


def _effects(runs: int = 100, seed: int = 0, cap: int = Task.cap) -> list[dict[str, Any]]:
    return choice_effects(sensitivity(runs=runs, seed=seed, cap=cap))


_CHAPTER = "08_beyond_table1"
_CAP = Option("cap", help="step cap (default the adopted 10 000)")
RESULTS: tuple[Result, ...] = (
    Result("sensitivity", _CHAPTER, sensitivity, SENSITIVITY_COLUMNS,
           "Table 1's sensitivity to each unstated choice", (RUNS, SEED), distributed=True),
    Result("sensitivity-effects", _CHAPTER, _effects, EFFECT_COLUMNS,
           "Which unstated choices matter: the range of each score per choice", (RUNS, SEED, _CAP)),
)
