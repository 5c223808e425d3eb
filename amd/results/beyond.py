"""Beyond Table 1: other learners on the same teacher, our Gaussian-bisection learner (Chapter 8).

The paper compares DUDC with no other learner [JW03, Sec. 5.5]. :func:`compare_learners` runs Table 1
for every learner of :data:`amd.algorithms.registry.TABLE1_LEARNERS` on the same targets, with 95 %
confidence intervals of the mean steps and the teacher's time at one reward per second [JW03,
Sec. 5: one tick per second]. :func:`bisect_checks` scores our learner against the paper
(``≤ paper / 2`` in the centre and random cells of D = 5 and 10, ``≤ paper`` at the boundary).
The sensitivity study of the unstated choices is :mod:`amd.results.sensitivity`.
"""

from __future__ import annotations

from typing import Any, Iterable

import numpy as np

from amd.algorithms.bisection import GaussianBisection, GaussianBisectionConfig
from amd.algorithms.peers import insertion_comparisons
from amd.algorithms.registry import TABLE1_LEARNERS
from amd.core.task import TARGETS, Task
from amd.core.tables import paper_table1
from amd.core.validation import check_int
from amd.results.base import Option, Result, RUNS, SEED
from amd.results.table1 import TABLE1_COLUMNS, run_cells, table1, trace_run

__all__ = ["SECONDS_PER_REWARD", "COMPARISON_COLUMNS", "CHECK_COLUMNS", "SORT_COST_COLUMNS",
           "compare_learners", "trace_belief", "bisect_checks", "swap_error_model", "sort_cost", "RESULTS"]

#: The paper's teacher answers once per tick of 1 s [JW03, Sec. 5].
SECONDS_PER_REWARD = 1.0
#: Columns of :func:`compare_learners`.
COMPARISON_COLUMNS = ("learner", "dim", "error_rate", "target", "runs", "mean_steps", "ci_low",
                      "ci_high", "median_steps", "capped", "teacher_minutes", "paper_mean_steps")


def compare_learners(learners: Iterable[str] | None = None, runs: int = 100, seed: int = 0,
                     dims: Iterable[int] = (2, 5, 10), error_rates: Iterable[float] = (0.0, 0.25),
                     targets: Iterable[str] = TARGETS, **task_options: Any) -> list[dict[str, Any]]:
    """Table 1 [JW03, Sec. 5.5] for several learners on the same teacher, targets and step cap.

    Parameters
    ----------
    learners : iterable of str, optional
        Registered learner names; default every learner of ``--learner all``.
    runs, seed, dims, error_rates, targets, **task_options
        As in :func:`amd.results.table1.table1` (every learner meets the same targets).

    Returns
    -------
    list of dict
        One row per learner and cell, keys :data:`COMPARISON_COLUMNS`: the mean steps with its 95 %
        confidence interval (Student t over the runs; capped runs count at the cap), the median, the
        capped runs, the teacher's time ``mean_steps · 1 s`` in minutes and the paper's mean.
    """
    from scipy import stats  # heavy (0.4 s): only this result needs Student's t

    paper = paper_table1()
    names = list(TABLE1_LEARNERS) if learners is None else list(learners)
    check_int("runs", runs, low=1)
    t_quantile = float(stats.t.ppf(0.975, runs - 1)) if runs > 1 else float("nan")
    rows = []
    for name in names:
        for dim in dims:
            tasks = [Task(dim=dim, target=tg, error_rate=float(p), **task_options)
                     for p in error_rates for tg in targets]
            for task, res in zip(tasks, run_cells(name, tasks, runs, seed)):
                steps = res.steps.astype(float)
                mean = float(steps.mean())
                half = (t_quantile * float(steps.std(ddof=1)) / float(np.sqrt(runs)) if runs > 1
                        else float("nan"))
                rows.append({
                    "learner": name, "dim": dim, "error_rate": task.error_rate,
                    "target": task.target, "runs": runs, "mean_steps": mean,
                    "ci_low": mean - half, "ci_high": mean + half,
                    "median_steps": float(np.median(steps)), "capped": int(res.capped.sum()),
                    "teacher_minutes": mean * SECONDS_PER_REWARD / 60.0,
                    "paper_mean_steps": paper.get((dim, task.error_rate, task.target), np.nan),
                })
    return rows


def trace_belief(task: Task, seed: int = 0, config: GaussianBisectionConfig | None = None,
                 steps: int | None = None) -> dict[str, np.ndarray]:
    """One run of :class:`GaussianBisection` on the synthetic teacher, step by step.

    Parameters
    ----------
    task : Task
        The cell (dimension, target, error rate, ...).
    seed : int
        Seed of the target, the learner and the teacher.
    config : GaussianBisectionConfig, optional
        The learner's parameters.
    steps : int, optional
        Steps to run; default until the first attempt within the goal (or the task's cap).

    Returns
    -------
    dict of numpy.ndarray
        Per step: ``attempt_distance``, ``mean_distance`` (of the belief's mean after the answer),
        ``spread`` (``√tr Σ`` after the answer), ``error_rate_estimate``, ``true_reward``,
        ``reward``; scalars ``goal`` and ``start_distance``.
    """
    def belief(learner: Any, teacher: Any) -> dict[str, float]:
        return {"mean_distance": float(teacher.distance(learner.mean)[0]),
                "spread": float(np.sqrt(np.trace(learner.cov[0]))),
                "error_rate_estimate": float(learner.error_rate_estimate[0])}

    return trace_run(task, seed, learner=GaussianBisection.name, config=config, steps=steps,
                     record=belief)


CHECK_COLUMNS = ("dim", "error_rate", "target", "paper", "bisect", "ci_high", "paper_over_bisect",
                 "capped", "goal", "met")


def bisect_checks(compared: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """Our learner's goals per cell, from :func:`compare_learners` rows (``learner == "bisect"``).

    Centre and random cells of D ≥ 5: ``≤ paper / 2``; boundary cells: ``≤ paper``; D = 2 centre and
    random cells: no goal (``met`` is None).
    """
    checks = []
    for r in compared:
        if r["learner"] != "bisect":
            continue
        paper = r["paper_mean_steps"]
        if r["target"] == "boundary":
            goal, met = "≤ paper", r["mean_steps"] <= paper
        elif r["dim"] >= 5:
            goal, met = "≤ paper / 2", r["mean_steps"] <= paper / 2
        else:
            goal, met = "(none)", None
        checks.append({"dim": r["dim"], "error_rate": r["error_rate"], "target": r["target"],
                       "paper": paper, "bisect": r["mean_steps"], "ci_high": r["ci_high"],
                       "paper_over_bisect": paper / r["mean_steps"], "capped": r["capped"],
                       "goal": goal, "met": met})
    return checks


def _bisect_checks(runs: int = 100, seed: int = 0, cap: int = 10_000) -> list[dict[str, Any]]:
    return bisect_checks(compare_learners(["bisect"], runs=runs, seed=seed, cap=cap))


def swap_error_model(runs: int = 100, seed: int = 0, cap: int = 10_000) -> list[dict[str, Any]]:
    """Our learner under the other error model (a wrong reward swaps Bad and No reward only),
    the noisy centre and random cells of D = 5 and 10 (rows :data:`~amd.results.table1.TABLE1_COLUMNS`)."""
    return table1(runs=runs, seed=seed, learner="bisect", dims=(5, 10), error_rates=(0.25,),
                  targets=("center", "random"), error_model="swap_bad_none", cap=cap)


SORT_COST_COLUMNS = ("dim", "popsize", "attempts_per_generation")


def sort_cost(dims: Iterable[int] = (2, 5, 10)) -> list[dict[str, Any]]:
    """CMA-ES's population size λ = 4 + ⌊3 ln D⌋ and the attempts that ranking it costs at most."""
    return [{"dim": d, "popsize": 4 + int(3 * np.log(d)),
             "attempts_per_generation": insertion_comparisons(4 + int(3 * np.log(d)))} for d in dims]


def _compare_all(runs: int = 100, seed: int = 0, cap: int = 10_000) -> list[dict[str, Any]]:
    return compare_learners(runs=runs, seed=seed, cap=cap)


_CHAPTER = "08_beyond_table1"
_CAP = Option("cap", help="step cap")
RESULTS: tuple[Result, ...] = (
    Result("peers", _CHAPTER, _compare_all, COMPARISON_COLUMNS,
           "Table 1 for every learner, with 95 % confidence intervals and the teacher's minutes",
           (RUNS, SEED, _CAP)),
    Result("bisect-checks", _CHAPTER, _bisect_checks, CHECK_COLUMNS,
           "Our Gaussian-bisection learner against its goals per Table 1 cell", (RUNS, SEED, _CAP)),
    Result("bisect-swap", _CHAPTER, swap_error_model, TABLE1_COLUMNS,
           "Our learner when a wrong reward only swaps Bad and No reward", (RUNS, SEED, _CAP)),
    Result("cma-sort-cost", _CHAPTER, sort_cost, SORT_COST_COLUMNS,
           "CMA-ES by rankings: attempts per generation", ()),
)
