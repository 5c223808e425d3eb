"""The synthetic-teacher task of Table 1: where targets and starts lie, when a run has converged.

The unit cube :math:`[0, 1]^D`; targets *center* :math:`(\\tfrac12,\\dots,\\tfrac12)`, *boundary*
(the corner opposite the start, or a point on a far face) or *random* :math:`U[0,1]^D`; a run has
converged at the first attempt :math:`x_n` with

.. math:: \\lVert x_n - x^* \\rVert \\le \\frac{\\lVert x_0 - x^* \\rVert}{20}

(the paper's "factor of 20", [JW03, Sec. 5.5]). Every unstated choice of the task is a field of
:class:`Task` whose default is the adopted specification of Chapter 2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amd.core.rewards import ERROR_MODELS
from amd.core.validation import check_choice, check_int, check_real

__all__ = ["TARGETS", "STARTS", "BOUNDARY_PLACEMENTS", "CONVERGENCE_FACTOR", "GOOD_BOUNDS",
           "CONVERGENCE_READINGS", "Task", "target_points", "start_points", "goal_radius", "goal_radii",
           "fixed_good_radii"]

TARGETS = ("center", "boundary", "random")
STARTS = ("corner", "center", "random")
#: Where a *boundary* target lies: the corner opposite the start (adopted) or a uniform point on
#: one of the D faces ``x_i = 1`` opposite the start corner.
BOUNDARY_PLACEMENTS = ("corner", "face")
#: Converged within the initial distance divided by this [JW03, Sec. 5.5: "a factor of 20"].
CONVERGENCE_FACTOR = 20.0
#: The Good bound: ``β·d`` of the learner's step (adopted) or a predetermined fixed bound, ``β`` times
#: the run's initial distance to the target [JW03, Sec. 3.4: "within certain predetermined bounds"].
GOOD_BOUNDS = ("step", "fixed")
#: What "converged" is measured against [JW03, Sec. 5.5: "reduction in the distance to the target by
#: factor of 20 from the starting distance, or 5% proximity"]: the initial distance (adopted), the
#: cube's side, or the cube's diagonal; the radius is that length / ``convergence_factor``.
CONVERGENCE_READINGS = ("initial", "side", "diagonal")


@dataclass(frozen=True)
class Task:
    """One cell of Table 1 and its unstated choices (adopted values as defaults, Chapter 2).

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
    convergence_factor: float = CONVERGENCE_FACTOR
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
    """Targets of one cell, shape ``(runs, dim)``."""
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


def goal_radius(target: np.ndarray, start: np.ndarray,
                factor: float = CONVERGENCE_FACTOR) -> np.ndarray:
    """The convergence radius of each run: its start distance divided by ``factor``."""
    return np.linalg.norm(np.asarray(target) - np.asarray(start), axis=-1) / factor


def goal_radii(task: Task, targets: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Convergence radius of each run of one cell, shape ``(runs,)`` (:attr:`Task.convergence_reading`)."""
    if task.convergence_reading == "initial":
        length = np.linalg.norm(targets - starts, axis=1)
    else:
        side = 1.0 if task.convergence_reading == "side" else np.sqrt(task.dim)
        length = np.full(len(targets), side)
    return length / task.convergence_factor


def fixed_good_radii(task: Task, targets: np.ndarray, starts: np.ndarray) -> np.ndarray | None:
    """The predetermined Good bound ``β ·`` initial distance of each run, or ``None`` for the
    step-relative bound (:attr:`Task.good_bound`)."""
    return task.beta * np.linalg.norm(targets - starts, axis=1) if task.good_bound == "fixed" else None
