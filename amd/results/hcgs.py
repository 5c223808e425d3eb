"""Fig. 10 and the HCGS studies of Chapter 4 [JW03, Sec. 4, 5.6, Fig. 10].

The paper varies ``nm`` from 10 to 100 with "the testing framework similar to the one used in DUDC
with the use of ST" and shows ``nm = 30`` and ``nm = 100``; the axes and the task are not printed.
Our task (:data:`FIG10_TASK`): ``D = 10`` (like the 10 HL parameters), the unit cube, start at the
corner 0, a random target per run, error-free rewards, Good within the convergence radius
(start distance / 20) since HCGS has no step length. Chapter 4, *DSKI, CG and HCGS*.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any, NamedTuple

import numpy as np

from amd.algorithms.hcgs import HCGS, HCGSConfig
from amd.algorithms.registry import make_learner
from amd.core.loop import step
from amd.core.streams import stream
from amd.core.task import CONVERGENCE_FACTOR, Task, start_points, target_points
from amd.core.teacher import SyntheticTeacher
from amd.core.validation import check_int
from amd.results.base import ITERATIONS, Option, Result, RUNS, SEED
from amd.results.table1 import table1

__all__ = ["FIG10_TASK", "FIG10_RUNS", "FIG10_ITERATIONS", "FIG10_COLUMNS", "STAGNATION_COLUMNS",
           "COMPARE_COLUMNS", "COST_COLUMNS", "ABLATION_COLUMNS", "ABLATIONS", "Fig10Curve", "fig10",
           "fig10_curve", "stagnation", "compare_with_dudc", "cost_per_step", "cost_table", "ablation",
           "RESULTS"]

#: The Fig. 10 task (see the module docstring).
FIG10_TASK = Task(dim=10, target="random", error_rate=0.0, start="corner")
#: Documented defaults of :func:`fig10`.
FIG10_RUNS = 100
FIG10_ITERATIONS = 2000
FIG10_COLUMNS = ("nm", "reorganize", "iteration", "mean_distance", "runs")
STAGNATION_COLUMNS = ("nm", "reorganize", "start_distance", "half_distance", "final_distance",
                      "late_ratio", "converged_fraction", "runs")


def fig10(runs: int = FIG10_RUNS, iterations: int = FIG10_ITERATIONS, seed: int = 0,
          n_clusters: tuple[int, ...] = (30, 100), reorganize: tuple[bool, ...] = (False, True),
          config: HCGSConfig | None = None) -> list[dict[str, Any]]:
    """Fig. 10 [JW03, Sec. 5.6]: HCGS convergence for ``nm = 30`` and ``nm = 100``, without and with
    reorganisation, on :data:`FIG10_TASK` (see the module docstring).

    Parameters
    ----------
    runs : int
        Runs per curve (:data:`FIG10_RUNS` = 100).
    iterations : int
        Iterations per run (:data:`FIG10_ITERATIONS` = 2000; the paper's axis is not legible).
    seed : int
        Seed; every curve meets the same targets, and the same seed gives the same rows.
    n_clusters, reorganize : tuples
        The curves (default the paper's two ``nm`` and reorganisation off/on).
    config : HCGSConfig, optional
        Base config; ``n_clusters`` and ``reorganize`` are replaced per curve.

    Returns
    -------
    list of dict
        One row per curve and iteration ``0..iterations`` (0 = the start point) with
        :data:`FIG10_COLUMNS` (``mean_distance``: mean over runs of the distance of the learner's
        point to its target after that iteration) and, for the bands, ``sd_distance``,
        ``q10_distance``, ``q90_distance`` (over runs), plus ``mean_attempt_distance`` (NaN at
        iteration 0) and ``converged_fraction`` (runs that have had an attempt within the
        convergence radius).
    """
    return [row for nm in n_clusters for reorg in reorganize
            for row in fig10_curve(nm, reorg, runs, iterations, seed, config).rows]


class Fig10Curve(NamedTuple):
    """One curve of :func:`fig10`: its rows and the learner and teacher after the last iteration."""

    rows: list[dict[str, Any]]
    learner: HCGS
    teacher: SyntheticTeacher


def fig10_curve(n_clusters: int = 30, reorganize: bool = False, runs: int = FIG10_RUNS,
                iterations: int = FIG10_ITERATIONS, seed: int = 0,
                config: HCGSConfig | None = None) -> Fig10Curve:
    """One curve of :func:`fig10` (same rows), also returning the learner for inspection."""
    runs = check_int("runs", runs, low=1)
    iterations = check_int("iterations", iterations, low=1)
    seed = check_int("seed", seed, low=0)
    nm = check_int("n_clusters", n_clusters, low=1)
    if not isinstance(reorganize, (bool, np.bool_)):
        raise TypeError("reorganize must be a bool")
    reorg = bool(reorganize)
    base = HCGSConfig() if config is None else config
    task = FIG10_TASK
    place = stream(seed, task.dim, 1000)  # the same targets for every curve
    target = target_points(task.target, task.dim, runs, place, task.boundary_placement)
    start = start_points(task.start, task.dim, runs, place)
    goal = np.linalg.norm(target - start, axis=1) / task.convergence_factor
    # The same stream for both settings of ``reorganize`` (and any config) with this nm: paired runs
    # that only part at the first reorganisation.
    rng = stream(seed, task.dim, nm)
    learner = HCGS(task.dim, runs, replace(base, n_clusters=nm, reorganize=reorg), rng, start)
    teacher = SyntheticTeacher(target, task.error_rate, fallback_radius=goal, rng=rng)
    rows: list[dict[str, Any]] = []
    converged = np.zeros(runs, dtype=bool)
    attempt_distance = np.full(runs, np.nan)
    dist = None
    for it in range(iterations + 1):
        if it:
            attempt_distance = step(learner, teacher, dist).attempt_distance
            converged |= attempt_distance <= goal
        dist = teacher.distance(learner.point)
        q10, q90 = np.quantile(dist, (0.1, 0.9))
        rows.append({"nm": nm, "reorganize": reorg, "iteration": it,
                     "mean_distance": float(dist.mean()), "runs": runs,
                     "sd_distance": float(dist.std()), "q10_distance": float(q10),
                     "q90_distance": float(q90),
                     "mean_attempt_distance": float(attempt_distance.mean()),
                     "converged_fraction": float(converged.mean())})
    return Fig10Curve(rows, learner, teacher)


def stagnation(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Summarise :func:`fig10` rows per curve: the distance at the start, half-way and at the end.

    ``late_ratio = final_distance / half_distance`` measures the stagnation: 1 means no progress in
    the second half of the run, smaller means the curve is still going down.
    """
    out = []
    for nm, reorg in sorted({(r["nm"], r["reorganize"]) for r in rows}):
        curve = {r["iteration"]: r for r in rows if r["nm"] == nm and r["reorganize"] == reorg}
        last = max(curve)
        half, final = curve[last // 2], curve[last]
        out.append({"nm": nm, "reorganize": reorg, "start_distance": curve[min(curve)]["mean_distance"],
                    "half_distance": half["mean_distance"], "final_distance": final["mean_distance"],
                    "late_ratio": final["mean_distance"] / half["mean_distance"],
                    "converged_fraction": final["converged_fraction"], "runs": final["runs"]})
    return out


COMPARE_COLUMNS = ("learner", "dim", "target", "runs", "cap", "mean_steps", "median_steps", "capped")


def compare_with_dudc(dims: tuple[int, ...] = (2, 5, 10), runs: int = 100, cap: int = 5_000,
                      seed: int = 0, targets: tuple[str, ...] = ("center", "boundary", "random"),
                      config: HCGSConfig | None = None) -> list[dict[str, Any]]:
    """Steps to converge of DUDC and HCGS on the same Table 1 tasks (error-free rewards).

    Both learners meet the same targets (:func:`amd.results.table1.table1` with the same seed); a run
    still going at ``cap`` is counted at the cap and reported in ``capped``.
    """
    rows = []
    for name, cfg in (("dudc", None), ("hcgs", config)):
        for row in table1(runs=runs, seed=seed, learner=name, dims=dims, error_rates=(0.0,),
                          targets=targets, config=cfg, cap=cap):
            rows.append({**row, "cap": cap})
    return rows


def cost_per_step(learner: str, dim: int, runs: int = 1, steps: int = 200, seed: int = 0,
                  config: Any = None, warmup: int = 10) -> float:
    """Wall-clock cost of one learner iteration (``propose`` + ``learn``) in µs per run.

    The learner runs ``warmup`` untimed and then ``steps`` timed iterations of the Table 1 *center*
    task from the corner; only its own calls are timed (not the teacher's). With ``runs > 1`` the
    batch cost is divided by ``runs``.
    """
    dim = check_int("dim", dim, low=1)
    runs = check_int("runs", runs, low=1)
    steps = check_int("steps", steps, low=1)
    warmup = check_int("warmup", warmup, low=0)
    rng = stream(seed, dim)
    target = np.full((runs, dim), 0.5)
    start = np.zeros((runs, dim))
    goal = np.linalg.norm(target - start, axis=1) / CONVERGENCE_FACTOR
    lrn = make_learner(learner, dim, runs, rng, start, config)
    teacher = SyntheticTeacher(target, fallback_radius=goal, rng=rng)
    clock = _LearnerClock(lrn)
    for i in range(warmup + steps):
        if i == warmup:
            clock.spent = 0.0
        step(clock, teacher)
    return 1e6 * clock.spent / (steps * runs)


class _LearnerClock:
    """A learner seen through a stopwatch: times its own calls only (not the teacher's)."""

    def __init__(self, learner: Any) -> None:
        self.learner = learner
        self.spent = 0.0

    @property
    def point(self) -> np.ndarray:
        return self.learner.point

    @property
    def step_length(self) -> np.ndarray | None:
        return self.learner.step_length

    def propose(self, copy: bool = True) -> np.ndarray:
        t0 = time.perf_counter()
        out = self.learner.propose(copy)
        self.spent += time.perf_counter() - t0
        return out

    def apply(self, rewards: np.ndarray) -> None:
        t0 = time.perf_counter()
        self.learner.apply(rewards)
        self.spent += time.perf_counter() - t0


COST_COLUMNS = ("dim", "batch", "dudc_us", "hcgs_us", "ratio")


def cost_table(dims: tuple[int, ...] = (2, 5, 10), batches: tuple[int, ...] = (1, 100), steps: int = 300,
               seed: int = 0) -> list[dict[str, Any]]:
    """Cost per step of DUDC and HCGS (µs per run) by dimension and batch size (Chapter 4).

    Batches of more than one run take ``steps // 3 + 10`` steps. Wall-clock times: they vary with the
    machine, so the chapter reports the ratio.
    """
    rows = []
    for d in dims:
        for b in batches:
            n = steps if b == 1 else steps // 3 + 10
            dudc = cost_per_step("dudc", d, runs=b, steps=n, seed=seed)
            hcgs = cost_per_step("hcgs", d, runs=b, steps=n, seed=seed)
            rows.append({"dim": d, "batch": b, "dudc_us": dudc, "hcgs_us": hcgs, "ratio": hcgs / dudc})
    return rows


#: The variants of the HCGS ablation of Chapter 4 (name → config).
ABLATIONS: dict[str, HCGSConfig] = {
    "HCGS (defaults)": HCGSConfig(),
    "no CG: exploit = current point": HCGSConfig(cg_iterations=0),
    "DSKI over all top-11 (n = 11)": HCGSConfig(n_neighbors=11),
    "nearest neighbour only (n = 1)": HCGSConfig(n_neighbors=1),
    "more exploration (T = 3)": HCGSConfig(temperature=3.0),
    "less exploration (T = 0.3)": HCGSConfig(temperature=0.3),
    "reorganise: pull (Eq. 12-13)": HCGSConfig(reorganize=True),
    "reorganise: keep top-10": HCGSConfig(reorganize=True, reorganize_mode="top_k"),
}
ABLATION_COLUMNS = ("variant", "final_distance", "runs", "iterations")


def ablation(runs: int = 50, iterations: int = 1000, seed: int = 0) -> list[dict[str, Any]]:
    """Final mean distance of each HCGS variant of :data:`ABLATIONS` on the Fig. 10 task (nm = 30)."""
    return [{"variant": name, "runs": runs, "iterations": iterations,
             "final_distance": stagnation(fig10_curve(30, cfg.reorganize, runs=runs, iterations=iterations,
                                                      seed=seed, config=cfg).rows)[0]["final_distance"]}
            for name, cfg in ABLATIONS.items()]


def _stagnation(runs: int = FIG10_RUNS, iterations: int = FIG10_ITERATIONS, seed: int = 0) -> list[dict[str, Any]]:
    return stagnation(fig10(runs=runs, iterations=iterations, seed=seed))


_CHAPTER = "04_dski_cg_hcgs"
RESULTS: tuple[Result, ...] = (
    Result("fig10", _CHAPTER, fig10, FIG10_COLUMNS,
           "Fig. 10: HCGS convergence, nm = 30 and 100 (Sec. 5.6)", (RUNS, ITERATIONS, SEED)),
    Result("fig10-stagnation", _CHAPTER, _stagnation, STAGNATION_COLUMNS,
           "Fig. 10 summarised: distance at the start, half-way and at the end of each curve",
           (RUNS, ITERATIONS, SEED)),
    Result("hcgs-ablation", _CHAPTER, ablation, ABLATION_COLUMNS,
           "HCGS without CG, with other n, exploration and reorganisation (Sec. 4)", (RUNS, ITERATIONS, SEED)),
    Result("hcgs-vs-dudc", _CHAPTER, compare_with_dudc, COMPARE_COLUMNS,
           "Steps to converge of DUDC and HCGS on Table 1's error-free cells",
           (RUNS, Option("cap", help="step cap"), SEED)),
    Result("hcgs-cost", _CHAPTER, cost_table, COST_COLUMNS,
           "Cost per step of DUDC and HCGS (µs per run; machine-dependent)",
           (Option("steps", help="timed steps per measurement"), SEED)),
)
