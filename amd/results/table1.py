"""Experiments: one function per result of the paper, returning rows [JW03, Sec. 5].

The command line (``python -m amd reproduce NAME``), the notebooks and the tests all call these
functions, so a number in the book is the number the CLI prints.

Table 1 protocol (NOTES §3): the unit cube ``[0, 1]^D``, start at the corner ``0``; targets
*center* ``(½,…,½)``, *boundary* the opposite corner ``(1,…,1)``, *random* ``U[0,1]^D``; a run has
converged at the first attempt whose distance to the target is at most the initial distance / 20
(the paper's "factor of 20"); 100 runs per cell; runs still going after 10 000 steps are *capped*,
counted at the cap and reported. Runs are **batched**: all runs of all cells of one dimension advance
together as numpy arrays, and finished runs are dropped from the batch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Iterable

import numpy as np

from amd.core.dudc import DUDC
from amd.core.learner import BatchedLearner
from amd.core.rewards import ERROR_MODELS
from amd.core.teacher import SyntheticTeacher
from amd.core.validation import check_choice, check_int, check_real

__all__ = ["TARGETS", "STARTS", "Task", "LEARNERS", "register_learner", "make_learner",
           "target_points", "start_points", "BOUNDARY_PLACEMENTS", "steps_to_converge", "table1", "trace_run",
           "TABLE1_COLUMNS", "TABLE1_LEARNERS", "compare_table1",
           "table1_summary", "run_cells", "GOOD_BOUNDS", "CONVERGENCE_READINGS", "goal_radii"]

TARGETS = ("center", "boundary", "random")
STARTS = ("corner", "center", "random")
#: Where a *boundary* target lies: the corner opposite the start (adopted) or a uniform point on
#: one of the D faces ``x_i = 1`` opposite the start corner.
BOUNDARY_PLACEMENTS = ("corner", "face")
#: The Good bound: ``β·d`` of the learner's step (adopted) or a predetermined fixed bound, ``β`` times
#: the run's initial distance to the target [JW03, Sec. 3.4: "within certain predetermined bounds"].
GOOD_BOUNDS = ("step", "fixed")
#: What "converged" is measured against [JW03, Sec. 5.5: "reduction in the distance to the target by
#: factor of 20 from the starting distance, or 5% proximity"]: the initial distance (adopted), the
#: cube's side, or the cube's diagonal; the radius is that length / ``convergence_factor``.
CONVERGENCE_READINGS = ("initial", "side", "diagonal")
TABLE1_COLUMNS = ("learner", "dim", "error_rate", "target", "runs", "mean_steps", "median_steps",
                  "capped")

LearnerFactory = Callable[..., BatchedLearner]
#: Learners by name; other modules add theirs with :func:`register_learner`.
LEARNERS: dict[str, LearnerFactory] = {"dudc": DUDC}
#: The learners that ``reproduce table1 --learner all`` compares.
TABLE1_LEARNERS: list[str] = ["dudc"]


def register_learner(name: str, factory: LearnerFactory, in_table1: bool = True) -> None:
    """Make ``factory(dim, runs, config=None, rng=None, start=None)`` available by ``name``.

    ``in_table1`` adds it to the learners compared by ``--learner all``.
    """
    LEARNERS[name] = factory
    if in_table1 and name not in TABLE1_LEARNERS:
        TABLE1_LEARNERS.append(name)


def make_learner(name: str, dim: int, runs: int, rng: np.random.Generator,
                 start: np.ndarray | None = None, config: Any = None) -> BatchedLearner:
    """Build a registered learner by name."""
    _load_optional_learners()
    if name not in LEARNERS:
        raise ValueError(f"learner must be one of {tuple(LEARNERS)}, got {name!r}")
    return LEARNERS[name](dim, runs, config=config, rng=rng, start=start)


def _load_optional_learners() -> None:
    """Import modules that register further learners (HCGS, peers) if they exist."""
    import importlib

    for module in ("amd.algorithms.hcgs", "amd.algorithms.peers"):
        try:
            importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name != module:
                raise


@dataclass(frozen=True)
class Task:
    """The synthetic-teacher task of Table 1 and its unstated choices (NOTES §3).

    Parameters
    ----------
    dim : int
        Dimension ``D ≥ 1``.
    target : {"center", "boundary", "random"}
        Where the target lies.
    error_rate : float
        Reward error probability in ``[0, 1]``.
    start : {"corner", "center", "random"}
        Start point: the corner ``0`` (adopted), the centre, or uniform.
    convergence_factor : float
        Converged when the distance is at most the initial distance / this (> 1; paper 20).
    cap : int
        Step cap (≥ 1; adopted 10 000).
    beta : float
        Good bound factor β of the teacher (> 0; adopted 1).
    not_better_is_bad : bool
        Equal distance counts as Bad (adopted True).
    error_model : {"uniform", "swap_bad_none"}
        How a wrong reward is chosen.
    boundary_placement : {"corner", "face"}
        The boundary target: the opposite corner (adopted) or a uniform point on a far face.
    good_bound : {"step", "fixed"}
        Good within ``β·d`` (adopted) or within the fixed bound ``β ·`` initial distance, see
        :data:`GOOD_BOUNDS`.
    convergence_reading : {"initial", "side", "diagonal"}
        The length the convergence radius is a ``1/convergence_factor`` of, see
        :data:`CONVERGENCE_READINGS` (adopted ``"initial"``).
    """

    dim: int
    target: str = "center"
    error_rate: float = 0.0
    start: str = "corner"
    convergence_factor: float = 20.0
    cap: int = 10_000
    beta: float = 1.0
    not_better_is_bad: bool = True
    error_model: str = "uniform"
    boundary_placement: str = "corner"
    good_bound: str = "step"
    convergence_reading: str = "initial"

    def __post_init__(self) -> None:
        check_int("dim", self.dim, low=1)
        check_choice("target", self.target, TARGETS)
        check_real("error_rate", self.error_rate, low=0.0, high=1.0)
        check_choice("start", self.start, STARTS)
        check_real("convergence_factor", self.convergence_factor, low=1.0, low_open=True)
        check_int("cap", self.cap, low=1)
        check_real("beta", self.beta, low=0.0, low_open=True)
        check_choice("error_model", self.error_model, ERROR_MODELS)
        check_choice("boundary_placement", self.boundary_placement, BOUNDARY_PLACEMENTS)
        check_choice("good_bound", self.good_bound, GOOD_BOUNDS)
        check_choice("convergence_reading", self.convergence_reading, CONVERGENCE_READINGS)


def target_points(kind: str, dim: int, runs: int, rng: np.random.Generator,
                  boundary_placement: str = "corner") -> np.ndarray:
    """Targets of one cell, shape ``(runs, dim)`` (NOTES §3)."""
    check_choice("target", kind, TARGETS)
    check_choice("boundary_placement", boundary_placement, BOUNDARY_PLACEMENTS)
    if kind == "center":
        return np.full((runs, dim), 0.5)
    if kind == "boundary":
        if boundary_placement == "corner":
            return np.ones((runs, dim))
        points = rng.random((runs, dim))
        points[np.arange(runs), rng.integers(0, dim, runs)] = 1.0
        return points
    return rng.random((runs, dim))


def start_points(kind: str, dim: int, runs: int, rng: np.random.Generator) -> np.ndarray:
    """Start points of one cell, shape ``(runs, dim)``."""
    check_choice("start", kind, STARTS)
    if kind == "corner":
        return np.zeros((runs, dim))
    if kind == "center":
        return np.full((runs, dim), 0.5)
    return rng.random((runs, dim))


def goal_radii(task: Task, targets: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Convergence radius of each run of one cell, shape ``(runs,)`` (see :attr:`Task.convergence_reading`)."""
    if task.convergence_reading == "initial":
        length = np.linalg.norm(targets - starts, axis=1)
    else:
        side = 1.0 if task.convergence_reading == "side" else np.sqrt(task.dim)
        length = np.full(len(targets), side)
    return length / task.convergence_factor


@dataclass
class BatchResult:
    """Steps to converge per run (capped runs hold the cap) and which runs were capped."""

    steps: np.ndarray
    capped: np.ndarray


def steps_to_converge(learner: BatchedLearner, teacher: SyntheticTeacher, goal: np.ndarray,
                      cap: int) -> BatchResult:
    """Run learner and teacher until every run has converged or reached ``cap`` steps.

    Parameters
    ----------
    learner : BatchedLearner
        A fresh learner holding ``runs`` runs (consumed: finished runs are dropped from it).
    teacher : SyntheticTeacher
        The teacher of those runs (also consumed).
    goal : numpy.ndarray, shape (runs,)
        Convergence radius of each run.
    cap : int
        Step cap.

    Returns
    -------
    BatchResult
        Step ``n`` is the ``n``-th attempt; a run converges at the first attempt within its goal,
        even if a wrong Bad then reverts it (NOTES §3).
    """
    runs = learner.runs
    steps = np.full(runs, cap, dtype=np.int64)
    capped = np.ones(runs, dtype=bool)
    active = np.arange(runs)
    goal = np.asarray(goal, dtype=float).copy()
    for n in range(1, cap + 1):
        point = learner.point
        attempt = learner.propose()
        reward = teacher(point, attempt, learner.step_length)
        learner.learn(reward)
        done = teacher.distance(attempt) <= goal
        if done.any():
            steps[active[done]] = n
            capped[active[done]] = False
            keep = ~done
            if not keep.any():
                break
            active, goal = active[keep], goal[keep]
            learner.keep(keep)
            teacher.keep(keep)
    return BatchResult(steps, capped)


def _cell_rng(seed: int, *key: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), *key])


def run_cells(learner: str, tasks: Iterable[Task], runs: int, seed: int = 0,
              config: Any = None) -> list[BatchResult]:
    """Run several cells of the same dimension in one batch; one :class:`BatchResult` per task.

    Targets and starts are drawn from a stream that depends only on ``(seed, dim, cell index)``, so
    every learner meets the same targets.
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
        place = _cell_rng(seed, dim, 1000 + i)
        tgt = target_points(task.target, dim, runs, place, task.boundary_placement)
        st = start_points(task.start, dim, runs, place)
        targets.append(tgt)
        starts.append(st)
        goals.append(goal_radii(task, tgt, st))
        rates.append(np.full(runs, task.error_rate))
        bounds.append(task.beta * np.linalg.norm(tgt - st, axis=1))
    teacher_keys = {(t.beta, t.not_better_is_bad, t.error_model, t.good_bound) for t in tasks}
    if len(teacher_keys) != 1:
        raise ValueError("run_cells needs tasks with one teacher configuration")
    beta, nbb, model, good_bound = teacher_keys.pop()
    rng = _cell_rng(seed, dim)
    goal = np.concatenate(goals)
    lrn = make_learner(learner, dim, runs * len(tasks), rng, np.concatenate(starts), config)
    teacher = SyntheticTeacher(np.concatenate(targets), np.concatenate(rates), beta=beta,
                               not_better_is_bad=nbb, error_model=model, fallback_radius=goal,
                               rng=rng,
                               good_radius=np.concatenate(bounds) if good_bound == "fixed" else None)
    res = steps_to_converge(lrn, teacher, goal, cap)
    return [BatchResult(res.steps[i * runs:(i + 1) * runs], res.capped[i * runs:(i + 1) * runs])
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
              record: Callable[[BatchedLearner, SyntheticTeacher], dict[str, float]] | None = None,
              ) -> dict[str, np.ndarray]:
    """Trace a single run step by step (for the notebooks' figures).

    Returns arrays over steps: ``distance`` (of the current point after the step), ``attempt_distance``,
    ``step_length`` (before the step; NaN for learners without one), ``true_reward``, ``reward``
    (received), and the scalars ``goal`` and ``start_distance``. Runs ``steps`` steps, or until
    convergence when ``None``. ``record(learner, teacher)``, if given, returns further per-step
    values (after the answer) to trace, e.g. a learner's internal belief.
    """
    rng = _cell_rng(seed, task.dim)
    place = _cell_rng(seed, task.dim, 1000)
    tgt = target_points(task.target, task.dim, 1, place, task.boundary_placement)
    st = start_points(task.start, task.dim, 1, place)
    goal = float(goal_radii(task, tgt, st)[0])
    lrn = make_learner(learner, task.dim, 1, rng, st, config)
    fixed = task.beta * np.linalg.norm(tgt - st, axis=1) if task.good_bound == "fixed" else None
    teacher = SyntheticTeacher(tgt, task.error_rate, beta=task.beta,
                               not_better_is_bad=task.not_better_is_bad,
                               error_model=task.error_model, fallback_radius=goal, rng=rng,
                               good_radius=fixed)
    out: dict[str, list[float]] = {k: [] for k in ("distance", "attempt_distance", "step_length",
                                                   "true_reward", "reward")}
    limit = task.cap if steps is None else steps
    for _ in range(limit):
        point, step = lrn.point, lrn.step_length
        attempt = lrn.propose()
        true = teacher.true_reward(point, attempt, step)
        received = teacher.corrupt(true)
        lrn.learn(received)
        a_dist = float(teacher.distance(attempt)[0])
        out["attempt_distance"].append(a_dist)
        out["distance"].append(float(teacher.distance(lrn.point)[0]))
        out["step_length"].append(np.nan if step is None else float(step[0]))
        out["true_reward"].append(int(true[0]))
        out["reward"].append(int(received[0]))
        for key, value in (record(lrn, teacher) if record else {}).items():
            out.setdefault(key, []).append(value)
        if steps is None and a_dist <= goal:
            break
    result = {k: np.asarray(v) for k, v in out.items()}
    result["goal"] = np.asarray(goal)
    result["start_distance"] = np.asarray(float(np.linalg.norm(tgt - st)))
    return result


def compare_table1(rows: Iterable[dict[str, Any]],
                   paper: dict[tuple[int, float, str], float] | None = None) -> list[dict[str, Any]]:
    """Add the paper's mean steps, the ratio ours/paper and whether it is within ×2 to Table 1 rows."""
    if paper is None:
        from amd.data import paper_table1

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
