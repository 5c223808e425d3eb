"""The run loop: propose → judge → learn, batched over runs [JW03, Sec. 2, Fig. 1; Sec. 5.5].

One step of every experiment of the book, of the brain and of a teaching session is

.. math:: x_n = \\text{propose}(), \\qquad r_n = \\text{teacher}(p_{n-1}, x_n, d_{n-1}), \\qquad
          \\text{learn}(r_n),

where :math:`p` is the learner's reference point and :math:`d` its step length. :func:`step` is
that step; :func:`converge` repeats it until every run has converged (Table 1: the first attempt
within the goal radius, even if a wrong Bad then reverts it) and drops finished runs from the batch;
:func:`trace` repeats it a fixed number of steps (or until convergence) and records a
:class:`Trace`. Arguments are checked once per run, and each distance is measured once per step.
Chapter 2 (Table 1) introduces it; every experiment of Chapters 2–12, the brain (Chapter 6) and a
teaching session (Chapter 7) step it.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple, Protocol

import numpy as np

from amd.core.learner import BatchedLearner
from amd.core.validation import check_array, check_int

__all__ = ["Teacher", "Proposal", "StepResult", "Convergence", "Trace", "step", "propose", "answer", "converge",
           "trace"]


class Teacher(Protocol):
    """What the loop needs of a teacher (:class:`amd.core.teacher.DistanceTeacher` has it)."""

    def judge(self, point: np.ndarray, attempt: np.ndarray, step_length: np.ndarray | None,
              point_distance: np.ndarray | None = None) -> Any: ...

    def keep(self, mask: np.ndarray) -> None: ...

    def _distance(self, points: np.ndarray) -> np.ndarray: ...


class StepResult(NamedTuple):
    """One step: the reference point and step length it was judged against, the attempt, the answer."""

    point: np.ndarray
    step_length: np.ndarray | None
    attempt: np.ndarray
    true_reward: np.ndarray
    reward: np.ndarray
    attempt_distance: np.ndarray
    point_distance: np.ndarray


class Convergence(NamedTuple):
    """Steps to converge per run (capped runs hold the cap) and which runs were capped."""

    steps: np.ndarray
    capped: np.ndarray


class Proposal(NamedTuple):
    """The first half of a step: the reference point, the attempt and the step length to judge by."""

    point: np.ndarray
    step_length: np.ndarray | None
    attempt: np.ndarray


def step(learner: BatchedLearner, teacher: Teacher, point_distance: np.ndarray | None = None) -> StepResult:
    """One propose → judge → learn step of every run of ``learner``.

    ``point_distance`` is the teacher's distance of the learner's current point if the caller
    measured it already (after the previous step). The step is :func:`propose` then :func:`answer`,
    which a caller stepping many learners in lockstep calls apart (Chapter 10's Fig. 9 by ear).
    """
    return answer(learner, teacher, propose(learner), point_distance)


def propose(learner: BatchedLearner) -> Proposal:
    """The propose half of :func:`step`: the learner's point, its attempt (pending) and step length."""
    point = learner.point
    attempt = learner.propose(copy=False)
    return Proposal(point, learner.step_length, attempt)


def answer(learner: BatchedLearner, teacher: Teacher, proposal: Proposal,
           point_distance: np.ndarray | None = None) -> StepResult:
    """The judge → learn half of :func:`step` for a :func:`propose` of ``learner``."""
    point, step_length, attempt = proposal
    j = teacher.judge(point, attempt, step_length, point_distance)
    learner.apply(j.reward)
    return StepResult(point, step_length, attempt, j.true_reward, j.reward, j.attempt_distance,
                      j.point_distance)


def converge(learner: BatchedLearner, teacher: Teacher, goal: Any, cap: int,
             reached: Callable[[BatchedLearner, Teacher, StepResult], np.ndarray] | None = None,
             ) -> Convergence:
    """Step ``learner`` and ``teacher`` until every run has converged or reached ``cap`` steps.

    Parameters
    ----------
    learner : BatchedLearner
        A fresh learner holding ``runs`` runs (consumed: finished runs are dropped from it).
    teacher : Teacher
        The teacher of those runs (also consumed).
    goal : array_like, shape (runs,)
        Convergence radius of each run, in the teacher's distance.
    cap : int
        Step cap (≥ 1).
    reached : callable, optional
        ``reached(learner, teacher, step) -> (runs,) bool``, read after each step, replaces "the
        attempt is within the goal" (e.g. Chapter 10's "the learner's point is taught"; ``goal`` is
        then only checked).

    Returns
    -------
    Convergence
        Step ``n`` is the ``n``-th attempt; a run converges at the first attempt within its goal.
    """
    runs = learner.runs
    cap = check_int("cap", cap, low=1)
    goal = check_array("goal", goal, shape=(runs,), low=0.0).copy()
    steps = np.full(runs, cap, dtype=np.int64)
    capped = np.ones(runs, dtype=bool)
    active = np.arange(runs)
    point_distance = None
    for n in range(1, cap + 1):
        s = step(learner, teacher, point_distance)
        done = s.attempt_distance <= goal if reached is None else reached(learner, teacher, s)
        point_distance = _next_point_distance(learner, s, point_distance)
        if np.count_nonzero(done):
            steps[active[done]] = n
            capped[active[done]] = False
            keep = ~done
            if not np.count_nonzero(keep):
                break
            active, goal = active[keep], goal[keep]
            learner.keep(keep)
            teacher.keep(keep)
            if point_distance is not None:
                point_distance = point_distance[keep]
    return Convergence(steps, capped)


def _next_point_distance(learner: BatchedLearner, s: StepResult,
                         own: np.ndarray | None) -> np.ndarray | None:
    """The teacher's distance of the learner's new point, if it follows from this step's distances:
    runs that moved to their attempt are as far as the attempt, the others as far as before.

    ``own`` is the array the loop passed to this step: when the teacher judged against it, it is
    updated in place (so the step is read before this is called)."""
    moved = learner.moved_to_attempt
    if moved is None:
        return None
    if own is None or s.point_distance is not own:
        return np.where(moved, s.attempt_distance, s.point_distance)
    np.copyto(own, s.attempt_distance, where=moved)
    return own


class Trace:
    """A log of steps: one list per field, each entry an array over runs (or a scalar).

    ``Trace(fields)`` starts empty; :meth:`append` adds one step; :meth:`arrays` returns each field
    stacked over steps (first axis = step).
    """

    def __init__(self, fields: tuple[str, ...]) -> None:
        self.fields = tuple(fields)
        self._columns: dict[str, list[Any]] = {f: [] for f in self.fields}

    def __len__(self) -> int:
        return len(self._columns[self.fields[0]]) if self.fields else 0

    def append(self, **values: Any) -> None:
        """Add one step; new field names are added as they appear (earlier steps lack them)."""
        for key, value in values.items():
            if key not in self._columns:
                self._columns[key] = []
                self.fields = (*self.fields, key)
            self._columns[key].append(value)

    def column(self, name: str) -> list[Any]:
        """The entries of one field (the list itself: appending to it changes the trace)."""
        return self._columns[name]

    def arrays(self) -> dict[str, np.ndarray]:
        """Each field as an array over steps."""
        return {k: np.asarray(v) for k, v in self._columns.items()}


def trace(learner: BatchedLearner, teacher: Teacher, steps: int, goal: np.ndarray | None = None,
          record: Callable[[BatchedLearner, Teacher], dict[str, Any]] | None = None,
          ) -> Trace:
    """Run ``steps`` steps (or, with ``goal``, until every run has had an attempt within it) and log them.

    Fields per step (arrays over runs): ``attempt_distance``, ``distance`` (of the learner's point
    after the step), ``step_length`` (NaN for learners without one), ``true_reward``, ``reward``,
    and whatever ``record(learner, teacher)`` returns (read after the step).
    """
    steps = check_int("steps", steps, low=1)
    log = Trace(("distance", "attempt_distance", "step_length", "true_reward", "reward"))
    nan = np.full(learner.runs, np.nan)
    point_distance = None
    reached = np.zeros(learner.runs, dtype=bool)
    for _ in range(steps):
        s = step(learner, teacher, point_distance)
        point_distance = teacher._distance(learner.point)
        log.append(distance=point_distance, attempt_distance=s.attempt_distance,
                   step_length=nan if s.step_length is None else s.step_length,
                   true_reward=s.true_reward, reward=s.reward)
        if record is not None:
            log.append(**record(learner, teacher))
        if goal is not None:
            reached |= s.attempt_distance <= goal
            if reached.all():
                break
    return log
