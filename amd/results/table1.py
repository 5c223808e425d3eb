"""Table 1: steps to converge of a learner on the synthetic teacher [JW03, Sec. 5.5, Table 1].

All runs of all cells of one dimension advance together as one batch (:func:`amd.core.loop.converge`);
targets and starts are drawn from a stream that depends only on ``(seed, D, cell)``, so every
learner and every specification meets the same targets. 100 runs per cell; a run still going after
the step cap is counted at the cap and reported as *capped*. Chapter 2 (and Chapter 8 for the
other learners).
"""

from __future__ import annotations

from typing import Any, Callable, Iterable

import numpy as np

from amd.core.streams import stream
from amd.core.tables import paper_table1
from amd.algorithms.registry import LEARNERS, TABLE1_LEARNERS, make_learner
from amd.core.dudc import DUDCConfig
from amd.core.learner import BatchedLearner
from amd.core.loop import Convergence, Teacher, converge, trace
from amd.core.task import TARGETS, Task, fixed_good_radii, goal_radii, start_points, target_points
from amd.core.teacher import NoisySyntheticTeacher, SyntheticTeacher
from amd.core.validation import check_int
from amd.results.base import Mapper, Option, Result, RUNS, SEED, serial_map
from amd.results.family import NAMED_SPECS, named_spec, spec_run

__all__ = ["TABLE1_COLUMNS", "RULE_COLUMNS", "LITERAL_COLUMNS", "run_cells", "table1", "trace_run",
           "compare_table1", "table1_summary", "reversible_rule", "literal_reading", "RESULTS"]

TABLE1_COLUMNS = ("learner", "dim", "error_rate", "target", "runs", "mean_steps", "median_steps",
                  "capped")



def run_cells(learner: str, tasks: Iterable[Task], runs: int, seed: int = 0,
              config: Any = None, noise: float = 0.0) -> list[Convergence]:
    """Run several cells of the same dimension in one batch; one :class:`~amd.core.loop.Convergence` per task.

    Targets and starts are drawn from a stream that depends only on ``(seed, dim, cell index)``, so
    every learner meets the same targets. ``noise > 0`` blurs the teacher's comparisons with
    Thurstonian noise of that fraction of the distance (:class:`~amd.core.teacher.NoisySyntheticTeacher`,
    Chapter 13).
    """
    tasks = list(tasks)
    dims = {t.dim for t in tasks}
    if len(dims) != 1:
        raise ValueError("run_cells needs tasks of one dimension")
    dim = dims.pop()
    caps = {t.cap for t in tasks}
    if len(caps) != 1:
        raise ValueError("run_cells needs tasks with one step cap")
    cap = caps.pop()
    check_int("runs", runs, low=1)
    targets, starts, goals, rates, bounds = [], [], [], [], []
    for i, task in enumerate(tasks):
        place = stream(seed, dim, 1000 + i)
        tgt = target_points(task.target, dim, runs, place, task.boundary_placement)
        st = start_points(task.start, dim, runs, place)
        targets.append(tgt)
        starts.append(st)
        goals.append(goal_radii(task, tgt, st))
        rates.append(np.full(runs, task.error_rate))
        bounds.append(fixed_good_radii(task, tgt, st))
    teacher_keys = {(t.beta, t.not_better_is_bad, t.error_model, t.good_bound) for t in tasks}
    if len(teacher_keys) != 1:
        raise ValueError("run_cells needs tasks with one teacher configuration")
    beta, nbb, model, good_bound = teacher_keys.pop()
    rng = stream(seed, dim)
    goal = np.concatenate(goals)
    lrn = make_learner(learner, dim, runs * len(tasks), rng, np.concatenate(starts), config)
    if noise > 0:
        if good_bound == "fixed":
            raise ValueError("noise > 0 needs the step-relative Good bound (good_bound='step')")
        teacher: Teacher = NoisySyntheticTeacher(np.concatenate(targets), noise, error_rate=np.concatenate(rates),
                                                 beta=beta, not_better_is_bad=nbb, error_model=model,
                                                 fallback_radius=goal, rng=rng)
    else:
        teacher = SyntheticTeacher(np.concatenate(targets), np.concatenate(rates), beta=beta,
                                   not_better_is_bad=nbb, error_model=model, fallback_radius=goal,
                                   rng=rng, good_radius=np.concatenate(bounds) if good_bound == "fixed" else None)
    res = converge(lrn, teacher, goal, cap)
    return [Convergence(res.steps[i * runs:(i + 1) * runs], res.capped[i * runs:(i + 1) * runs])
            for i in range(len(tasks))]


def table1(runs: int = 100, seed: int = 0, learner: str = "dudc", dims: Iterable[int] = (2, 5, 10),
           error_rates: Iterable[float] = (0.0, 0.25), targets: Iterable[str] = TARGETS,
           config: Any = None, **task_options: Any) -> list[dict[str, Any]]:
    """Reproduce Table 1 [JW03, Sec. 5.5]: mean steps to converge per (D, error rate, target).

    Parameters
    ----------
    runs : int
        Runs per cell (paper: 100).
    seed : int
        Seed; the same seed gives the same table.
    learner : str
        Registered learner name (``"dudc"``).
    dims, error_rates, targets : iterables
        The cells (default: the paper's 18).
    config : optional
        Learner config (e.g. a :class:`~amd.core.dudc.DUDCConfig`); default the adopted one.
    **task_options
        Further :class:`Task` fields (``start``, ``cap``, ``beta``, ...).

    Returns
    -------
    list of dict
        One row per cell with the keys of :data:`TABLE1_COLUMNS`.
    """
    rows = []
    for dim in dims:
        tasks = [Task(dim=dim, target=tg, error_rate=float(p), **task_options)
                 for p in error_rates for tg in targets]
        for task, res in zip(tasks, run_cells(learner, tasks, runs, seed, config)):
            rows.append({
                "learner": learner, "dim": dim, "error_rate": task.error_rate,
                "target": task.target, "runs": runs,
                "mean_steps": float(res.steps.mean()), "median_steps": float(np.median(res.steps)),
                "capped": int(res.capped.sum()),
            })
    return rows


def trace_run(task: Task, seed: int = 0, learner: str = "dudc", config: Any = None,
              steps: int | None = None,
              record: Callable[[BatchedLearner, Teacher], dict[str, float]] | None = None,
              ) -> dict[str, np.ndarray]:
    """Trace a single run step by step (for the chapters' figures).

    Returns arrays over steps: ``distance`` (of the current point after the step), ``attempt_distance``,
    ``step_length`` (before the step; NaN for learners without one), ``true_reward``, ``reward``
    (received), and the scalars ``goal`` and ``start_distance``. Runs ``steps`` steps, or until
    convergence when ``None``. ``record(learner, teacher)``, if given, returns further per-step
    values (after the answer) to trace, e.g. a learner's internal belief.
    """
    rng = stream(seed, task.dim)
    place = stream(seed, task.dim, 1000)
    tgt = target_points(task.target, task.dim, 1, place, task.boundary_placement)
    st = start_points(task.start, task.dim, 1, place)
    goal = (float(np.linalg.norm(tgt - st) / task.convergence_factor) if task.convergence_reading == "initial"
            else float(goal_radii(task, tgt, st)[0]))
    lrn = make_learner(learner, task.dim, 1, rng, st, config)
    teacher = SyntheticTeacher(tgt, task.error_rate, beta=task.beta,
                               not_better_is_bad=task.not_better_is_bad,
                               error_model=task.error_model, fallback_radius=goal, rng=rng,
                               good_radius=fixed_good_radii(task, tgt, st))
    log = trace(lrn, teacher, task.cap if steps is None else steps,
                goal=np.array([goal]) if steps is None else None, record=record)
    result = {k: (v[:, 0] if v.ndim > 1 else v) for k, v in log.arrays().items()}
    result["goal"] = np.asarray(goal)
    result["start_distance"] = np.asarray(float(np.linalg.norm(tgt - st)))
    return result


def compare_table1(rows: Iterable[dict[str, Any]],
                   paper: dict[tuple[int, float, str], float] | None = None) -> list[dict[str, Any]]:
    """Add the paper's mean steps, the ratio ours/paper and whether it is within ×2 to Table 1 rows."""
    if paper is None:
        paper = paper_table1()
    out = []
    for r in rows:
        ref = paper[(int(r["dim"]), float(r["error_rate"]), str(r["target"]))]
        ratio = float(r["mean_steps"]) / ref
        out.append({**r, "paper_mean_steps": ref, "ratio": ratio, "within_x2": 0.5 <= ratio <= 2.0})
    return out


def table1_summary(compared: Iterable[dict[str, Any]]) -> dict[str, Any]:
    """The issue's acceptance figures for one learner's Table 1 (rows from :func:`compare_table1`).

    Returns cells within ×2, the median ratio, mean |log(ours/paper)|, capped runs (count and
    fraction), whether the boundary target is fastest in every (D, error) row, and whether steps rise
    with D for every (target, error) pair.
    """
    rows = list(compared)
    ratios = np.array([r["ratio"] for r in rows])
    runs = sum(int(r["runs"]) for r in rows)
    capped = sum(int(r["capped"]) for r in rows)
    by_row: dict[tuple[int, float], dict[str, float]] = {}
    by_col: dict[tuple[str, float], dict[int, float]] = {}
    for r in rows:
        by_row.setdefault((int(r["dim"]), float(r["error_rate"])), {})[str(r["target"])] = r["mean_steps"]
        by_col.setdefault((str(r["target"]), float(r["error_rate"])), {})[int(r["dim"])] = r["mean_steps"]
    boundary_fastest = all(v["boundary"] == min(v.values()) for v in by_row.values() if "boundary" in v)
    rising = all(all(a < b for a, b in zip([v[d] for d in sorted(v)], [v[d] for d in sorted(v)][1:]))
                 for v in by_col.values())
    return {
        "cells": len(rows),
        "within_x2": int(sum(bool(r["within_x2"]) for r in rows)),
        "median_ratio": float(np.median(ratios)),
        "mean_abs_log_ratio": float(np.mean(np.abs(np.log(ratios)))),
        "capped": capped,
        "capped_fraction": capped / runs if runs else 0.0,
        "boundary_fastest": bool(boundary_fastest),
        "rising_with_dim": bool(rising),
    }


RULE_COLUMNS = ("rule", "dim", "error_rate", "target", "runs", "mean_steps", "median_steps", "capped")
LITERAL_COLUMNS = TABLE1_COLUMNS


def reversible_rule(runs: int = 100, seed: int = 0, dims: Iterable[int] = (2, 5, 10),
                    error_rates: Iterable[float] = (0.0, 0.25),
                    targets: Iterable[str] = ("center", "random")) -> list[dict[str, Any]]:
    """Table 1 with the reversible step-size rule on and off [JW03, Sec. 3.3] (Chapter 2).

    Rows :data:`RULE_COLUMNS`; ``rule`` is ``"on"`` (adopted) or ``"off"`` (``d`` only shrinks).
    """
    dims, error_rates, targets = tuple(dims), tuple(error_rates), tuple(targets)
    return [{"rule": name, **row}
            for name, cfg in (("on", DUDCConfig()), ("off", DUDCConfig(reversible=False)))
            for row in table1(runs=runs, seed=seed, config=cfg, dims=dims, error_rates=error_rates,
                              targets=targets)]


def literal_reading(runs: int = 50, seed: int = 0, cap: int = 10_000) -> list[dict[str, Any]]:
    """Table 1 with the paper read literally (:meth:`~amd.core.dudc.DUDCConfig.literal`), Chapter 2.

    The point always moves to the attempt and ``C`` is not renormalised; runs drift into corners for
    ``D ≥ 5`` and reach the step ``cap``.
    """
    return table1(runs=runs, seed=seed, config=DUDCConfig.literal(), cap=check_int("cap", cap, low=1))


def _table1_all(runs: int = 100, seed: int = 0, learner: str = "dudc", spec: str | None = None,
                mapper: Mapper | None = None) -> list[dict[str, Any]]:
    """Table 1 of one learner or of all (``"all"``), of a named DUDC specification (``spec``,
    :func:`amd.results.family.named_spec`; Chapter 9), one call per learner and dimension through
    ``mapper`` (default here, one by one; a cell's numbers do not depend on the cells run with it)."""
    names = list(TABLE1_LEARNERS) if learner == "all" else [learner]
    options: dict[str, Any] = {}
    if spec is not None:
        if names != ["dudc"]:
            raise ValueError("spec names a DUDC specification: use it with learner 'dudc'")
        config, task = spec_run(named_spec(spec))
        options = {"config": config, **task}
    calls = [{"runs": runs, "seed": seed, "learner": name, "dims": (dim,), **options}
             for name in names for dim in (2, 5, 10)]
    return [row for rows in (mapper or serial_map)(table1, calls) for row in rows]


_CHAPTER = "02_reversible_step_size_table1"
RESULTS: tuple[Result, ...] = (
    Result("table1", _CHAPTER, _table1_all, TABLE1_COLUMNS,
           "Table 1: steps to converge (Sec. 5.5)",
           (Option("runs", default=100, help="runs per cell (paper: 100)"), SEED,
            Option("learner", kind="str", default="dudc", choices=("all", *LEARNERS),
                   help="a learner name or 'all'"),
            Option("spec", kind="str", choices=NAMED_SPECS,
                   help="a named DUDC specification (default: the adopted one, Chapter 9)")),
           distributed=True),
    Result("reversible-rule", _CHAPTER, reversible_rule, RULE_COLUMNS,
           "Table 1 with the reversible step-size rule on and off (Sec. 3.3)", (RUNS, SEED)),
    Result("literal", _CHAPTER, literal_reading, LITERAL_COLUMNS,
           "Table 1 with the paper read literally (no return after Bad, C not renormalised)",
           (RUNS, SEED, Option("cap", help="step cap"))),
)
