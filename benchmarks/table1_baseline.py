"""The Table 1 code path of commit ``335d27f``, frozen: the baseline of ``benchmarks/bench_table1_cell.py``.

Issue 27 asks to keep "today's code path" (the code when it was filed) as the baseline and to report
both side by side in one run. ``335d27f`` is the last commit before the speed-ups of the run loop
(``4b77bd5``: EMMP, the reward rule and the error draws; ``3139771``: DUDC's Eq. 1 in place and the
loop's point distances). Everything the cell runs per step is copied here verbatim from
``git show 335d27f:amd/...`` (only renamed, and with the methods that the loop never calls left out),
so that later changes to the package cannot speed the baseline up:

* ``amd/core/dudc.py``: ``DUDCConfig.step_bounds`` and ``DUDCConfig.grow_factor`` (read every
  step; the fields and their validation are the package's ``DUDCConfig``, run once),
  ``DUDC.__init__``, ``point``, ``step_length``, ``_propose``, ``_learn``;
* ``amd/core/learner.py``: ``BatchedLearner.__init__``, ``start_points``, ``propose``, ``apply``,
  ``keep`` and ``moved_to_attempt``;
* ``amd/core/emmp.py``: ``perturb_checked``, ``random_unit_vectors``;
* ``amd/core/vectors.py``: ``row_norms``;
* ``amd/core/teacher.py``: ``rewards_from_distances`` (with ``_GOOD``, ``_NONE``, ``_BAD``),
  ``Judgement``, ``DistanceTeacher.__init__``, ``radius``, ``judge``, ``corrupt``, ``keep``,
  ``SyntheticTeacher.__init__``, ``_distance``, ``keep``;
* ``amd/core/rewards.py``: ``flip_rewards``;
* ``amd/core/loop.py``: ``StepResult``, ``step``, ``converge``, ``_next_point_distance``;
* ``amd/results/table1.py``: ``run_cells`` for DUDC without noise (the benchmark's only use; the
  noisy teacher is not frozen, so ``noise > 0`` is refused).

From the package it imports only what runs once per call, never per step: the task and its
placement (``Task``, ``target_points``, ``start_points``, ``goal_radii``, ``fixed_good_radii``), the
streams (``stream``, ``generator``), validation (``check_array``, ``check_int``, ``check_real``,
``check_choice``), constants (``ERROR_MODELS``), the ``DUDCConfig`` dataclass and the result type
``Convergence``. The benchmark runs both paths side by side and checks that they count the same steps.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, ClassVar, Iterable, NamedTuple

import numpy as np

from amd.core.dudc import DUDCConfig
from amd.core.loop import Convergence
from amd.core.rewards import ERROR_MODELS
from amd.core.streams import generator, stream
from amd.core.task import Task, fixed_good_radii, goal_radii, start_points, target_points
from amd.core.validation import check_array, check_choice, check_int, check_real

__all__ = ["FROZEN_AT", "BaselineDUDCConfig", "BaselineDUDC", "BaselineSyntheticTeacher",
           "baseline_step", "baseline_converge", "baseline_run_cells"]

#: The commit whose code this module freezes.
FROZEN_AT = "335d27f"


# -- amd/core/vectors.py at 335d27f ---------------------------------------------------------------
def row_norms(x: np.ndarray, keepdims: bool = False) -> np.ndarray:
    """Euclidean norm of each row of a real float array: :math:`\\sqrt{\\sum_i x_i^2}` over the last axis."""
    return np.sqrt(np.add.reduce(x * x, axis=-1, keepdims=keepdims))


# -- amd/core/emmp.py at 335d27f ------------------------------------------------------------------
def perturb_checked(c: np.ndarray, kappa: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """:func:`perturb` on checked arguments: ``c`` float ``(runs, D)``, maturity ``kappa`` ``(runs,)``."""
    # e ~ U(-1, 1) as Generator.uniform draws it (-1 + 2u, the same doubles), without its overhead
    v = (-1.0 + 2.0 * rng.random(c.shape)) + kappa[:, None] * c
    norm = row_norms(v, keepdims=True)
    positive = norm > 0
    if positive.all():
        return v / norm
    # ‖V‖ = 0 has probability zero; guard it so a unit vector is always returned.
    return np.where(positive, v / np.where(positive, norm, 1.0), c)


def random_unit_vectors(rng: np.random.Generator, runs: int, dim: int) -> np.ndarray:
    """``runs`` independent uniformly distributed unit vectors in ``R^dim`` (normalised normal draws)."""
    v = rng.standard_normal((runs, dim))
    norm = row_norms(v, keepdims=True)
    if (norm > 0).all():
        return v / norm
    v[norm[:, 0] == 0] = 1.0  # probability zero; keeps the result a unit vector
    return v / row_norms(v, keepdims=True)


# -- amd/core/rewards.py at 335d27f ---------------------------------------------------------------
def flip_rewards(rewards: np.ndarray, p: np.ndarray, rng: np.random.Generator, model: str) -> np.ndarray:
    """:func:`corrupt_rewards` on arguments already checked (int64 rewards, ``p`` in [0, 1])."""
    wrong = rng.random(rewards.shape) < p
    shift = rng.integers(1, 3, size=rewards.shape)
    if not wrong.any():  # both draws are made all the same: the stream does not depend on the answers
        return rewards
    if model == "uniform":
        flipped = (rewards + 1 + shift) % 3 - 1
    else:
        flipped = np.where(rewards == 1, 1, -1 - rewards)
    return np.where(wrong, flipped, rewards)


# -- amd/core/learner.py at 335d27f (the protocol the loop calls) ---------------------------------
class BaselineBatchedLearner:
    """``BatchedLearner`` of 335d27f: the bookkeeping of propose/learn and batching (no state I/O)."""

    name: ClassVar[str] = "learner"
    _run_arrays: ClassVar[tuple[str, ...]] = ()
    config_class: ClassVar[type] = object
    #: After :meth:`learn`, the runs whose reference point is now exactly their attempt (a learner
    #: that knows sets it; ``None``: unknown). The run loop then reuses the attempt's distance.
    moved_to_attempt: np.ndarray | None = None

    def __init__(self, dim: int, runs: int = 1, config: Any = None,
                 rng: np.random.Generator | int | None = None) -> None:
        self.dim = check_int("dim", dim, low=1)
        self.runs = check_int("runs", runs, low=1)
        if config is None:
            config = self.config_class()
        if not isinstance(config, self.config_class):
            raise TypeError(f"config must be a {self.config_class.__name__}, got {type(config).__name__}")
        self.config = config
        self.rng = generator(rng)
        self._pending: np.ndarray | None = None

    def start_points(self, start: Any) -> np.ndarray:
        """Start point of every run, shape ``(runs, dim)``: ``start`` of shape ``(dim,)`` or
        ``(runs, dim)`` inside the unit cube, or ``None`` for the corner ``0`` (Table 1's start)."""
        if start is None:
            return np.zeros((self.runs, self.dim))
        s = check_array("start", start, low=0.0, high=1.0)
        if s.shape not in ((self.dim,), (self.runs, self.dim)):
            raise ValueError(f"start must have shape ({self.dim},) or ({self.runs}, {self.dim}), got {s.shape}")
        return np.broadcast_to(s, (self.runs, self.dim)).copy()

    def propose(self, copy: bool = True) -> np.ndarray:
        """Return the next attempt of every run, shape ``(runs, dim)``, inside ``[0, 1]^dim``.

        ``copy=False`` returns the pending array itself (the run loop, which never writes to it).
        """
        if self._pending is not None:
            raise RuntimeError("propose() called twice: reward the pending attempt with learn() first")
        attempts = self._propose()
        self._pending = attempts
        return attempts.copy() if copy else attempts

    def apply(self, rewards: np.ndarray) -> None:
        """:meth:`learn` for rewards already known to be valid: int64 of shape ``(runs,)`` in
        ``{-1, 0, 1}`` (the run loop's teachers produce nothing else)."""
        if self._pending is None:
            raise RuntimeError("learn() called without a pending attempt: call propose() first "
                               "(one reward per attempt)")
        attempts, self._pending = self._pending, None
        self._learn(attempts, rewards)

    def keep(self, mask: np.ndarray) -> None:
        """Keep only the runs where ``mask`` is true (batched experiments drop finished runs)."""
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (self.runs,):
            raise ValueError(f"mask must have shape ({self.runs},), got {mask.shape}")
        for name in self._run_arrays:
            setattr(self, name, getattr(self, name)[mask])
        if self._pending is not None:
            self._pending = self._pending[mask]
        if self.moved_to_attempt is not None:
            self.moved_to_attempt = self.moved_to_attempt[mask]
        self.runs = int(mask.sum())

    def _propose(self) -> np.ndarray:
        raise NotImplementedError

    def _learn(self, attempts: np.ndarray, rewards: np.ndarray) -> None:
        raise NotImplementedError


# -- amd/core/dudc.py at 335d27f ------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class BaselineDUDCConfig(DUDCConfig):
    """The package's ``DUDCConfig`` (fields, defaults, validation: run once) with the two properties
    that ``_learn`` reads every step as they were at 335d27f."""

    @property
    def step_bounds(self) -> tuple[float, float]:
        """``(min_step_factor · d0, max_step_factor · d0)``: the range ``d`` always stays in."""
        return self.min_step_factor * self.d0, self.max_step_factor * self.d0

    @property
    def grow_factor(self) -> float:
        """The factor actually applied when ``d`` grows."""
        return 1.0 / self.shrink if self.grow is None else float(self.grow)


class BaselineDUDC(BaselineBatchedLearner):
    """DUDC of 335d27f: constructor, point, step length, propose and learn (verbatim)."""

    name: ClassVar[str] = "dudc"
    config_class: ClassVar[type] = BaselineDUDCConfig
    _run_arrays: ClassVar[tuple[str, ...]] = ("position", "c", "d", "t", "bad_count", "_c_prime")

    def __init__(self, dim: int, runs: int = 1, config: BaselineDUDCConfig | None = None,
                 rng: np.random.Generator | int | None = None, start: Any = None) -> None:
        super().__init__(dim, runs, config, rng)
        self.position = self.start_points(start)
        if self.config.c_init == "diagonal":
            self.c = np.full((self.runs, self.dim), 1.0 / np.sqrt(self.dim))
        else:
            self.c = random_unit_vectors(self.rng, self.runs, self.dim)
        self.d = np.full(self.runs, self.config.d0)
        self.t = np.zeros(self.runs)
        self.bad_count = np.zeros(self.runs, dtype=np.int64)
        self._c_prime = np.zeros((self.runs, self.dim))

    @property
    def point(self) -> np.ndarray:
        return self.position.copy()

    @property
    def step_length(self) -> np.ndarray:
        return self.d.copy()

    def _propose(self) -> np.ndarray:
        # t ≥ 0 by construction: the maturity κ(t) = ln(1 + t/τ) needs no check here (Eq. 2)
        self._c_prime = perturb_checked(self.c, np.log1p(self.t / self.config.tau), self.rng)
        return np.minimum(np.maximum(self.position + self.d[:, None] * self._c_prime, 0.0), 1.0)  # clip

    def _learn(self, attempts: np.ndarray, rewards: np.ndarray) -> None:
        cfg = self.config
        r = rewards.astype(float)[:, None]
        c = self.c + cfg.learning_rate * r * (self._c_prime - self.c)  # Eq. 1
        if cfg.renormalize:
            norm = row_norms(c, keepdims=True)
            degenerate = norm[:, 0] == 0
            if degenerate.any():  # C' = 2C can cancel C exactly only with probability zero
                c[degenerate] = random_unit_vectors(self.rng, int(degenerate.sum()), self.dim)
                norm[degenerate] = 1.0
            c = c / norm
        good = rewards == 1
        bad = rewards == -1
        moves = ~bad if cfg.return_after_bad else np.ones_like(bad)
        np.copyto(self.position, attempts, where=moves[:, None])
        self.moved_to_attempt = moves
        self.t += moves if cfg.t_count == "moves" else 1.0
        self.bad_count += bad
        any_good = good.any()
        if any_good and cfg.bad_counter_reset == "good":
            self.bad_count[good] = 0
        low, high = cfg.step_bounds
        if any_good:
            self.d = np.where(good, np.maximum(self.d * cfg.shrink, low), self.d)
        # A reward is Good or Bad, never both: growth only ever follows Bad.
        grow = bad & (self.bad_count > cfg.bad_threshold) if cfg.reversible else None
        if grow is not None and grow.any():
            self.d = np.where(grow, np.minimum(self.d * cfg.grow_factor, high), self.d)
            if cfg.bad_counter_reset != "never":
                self.bad_count[grow] = 0
            restart = grow | good if cfg.restart_on_good else grow
        else:
            restart = good if cfg.restart_on_good else None
        if restart is not None and restart.any():
            if cfg.t_count != "run":
                self.t[restart] = 0.0
            if cfg.c_init != "keep":
                c[restart] = random_unit_vectors(self.rng, int(restart.sum()), self.dim)
        self.c = c


# -- amd/core/teacher.py at 335d27f ---------------------------------------------------------------
_GOOD, _NONE, _BAD = np.int64(1), np.int64(0), np.int64(-1)


def rewards_from_distances(d_attempt: np.ndarray, d_point: np.ndarray, radius: np.ndarray,
                           not_better_is_bad: bool = True) -> np.ndarray:
    """The reward rule of Sec. 3.4 on distances, whatever space they are measured in.

    Good (+1) when the attempt is within ``radius`` (absolute); otherwise Bad (−1) when it is not
    closer than the current point (``≥``, or ``>`` with ``not_better_is_bad=False``); otherwise No
    reward (0).
    """
    good = d_attempt <= radius
    worse = d_attempt >= d_point if not_better_is_bad else d_attempt > d_point
    return np.where(good, _GOOD, np.where(worse, _BAD, _NONE))


class Judgement(NamedTuple):
    """A teacher's answer to one batch of attempts, with the distances it was computed from."""

    true_reward: np.ndarray
    reward: np.ndarray
    attempt_distance: np.ndarray
    point_distance: np.ndarray


class BaselineDistanceTeacher:
    """``DistanceTeacher`` of 335d27f: the reward rules and the error model (what the loop calls)."""

    #: Message when neither a step length nor a fallback radius gives the Good bound.
    no_radius_message = "the learner has no step length: give the teacher a fallback_radius"

    def __init__(self, error_rate: Any = 0.0, beta: float = 1.0, not_better_is_bad: bool = True,
                 error_model: str = "uniform", fallback_radius: Any = None,
                 rng: np.random.Generator | int | None = None, good_radius: Any = None) -> None:
        p = check_array("error_rate", error_rate, low=0.0, high=1.0)
        if p.ndim > 1:
            raise ValueError("error_rate must be a scalar or one value per run")
        self.error_rate = p
        self.beta = check_real("beta", beta, low=0.0, low_open=True)
        if not isinstance(not_better_is_bad, bool):
            raise TypeError("not_better_is_bad must be a bool")
        self.not_better_is_bad = not_better_is_bad
        self.error_model = check_choice("error_model", error_model, ERROR_MODELS)
        self.fallback_radius = (None if fallback_radius is None
                                else check_array("fallback_radius", fallback_radius, low=0.0))
        self.rng = generator(rng)
        self.fixed_good_radius = (None if good_radius is None
                                  else check_array("good_radius", good_radius, low=0.0))

    def _distance(self, points: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def radius(self, step_length: np.ndarray | None) -> np.ndarray:
        """The Good radius: the predetermined ``good_radius`` if given, else ``β · step_length``, or the
        fallback radius for learners without a step length."""
        if self.fixed_good_radius is not None:
            return self.fixed_good_radius
        if step_length is not None:
            return self.beta * np.asarray(step_length, dtype=float)
        if self.fallback_radius is not None:
            return self.fallback_radius
        raise ValueError(self.no_radius_message)

    def judge(self, point: np.ndarray, attempt: np.ndarray, step_length: np.ndarray | None,
              point_distance: np.ndarray | None = None) -> Judgement:
        """True and received rewards of each attempt, and the distances behind them.

        ``point_distance``, when the caller already knows it (the reference point did not change
        since it was measured), saves measuring the point again.
        """
        d_attempt = self._distance(attempt)
        d_point = self._distance(point) if point_distance is None else point_distance
        true = rewards_from_distances(d_attempt, d_point, self.radius(step_length), self.not_better_is_bad)
        return Judgement(true, self.corrupt(true), d_attempt, d_point)

    def corrupt(self, rewards: np.ndarray) -> np.ndarray:
        """Apply this teacher's error model to true rewards."""
        return flip_rewards(np.asarray(rewards, dtype=np.int64), self.error_rate, self.rng, self.error_model)

    def keep(self, mask: np.ndarray) -> None:
        """Keep only the runs where ``mask`` is true (mirrors ``BatchedLearner.keep``)."""
        mask = np.asarray(mask, dtype=bool)
        if self.error_rate.ndim == 1:
            self.error_rate = self.error_rate[mask]
        if self.fallback_radius is not None and self.fallback_radius.ndim == 1:
            self.fallback_radius = self.fallback_radius[mask]
        if self.fixed_good_radius is not None and self.fixed_good_radius.ndim == 1:
            self.fixed_good_radius = self.fixed_good_radius[mask]


class BaselineSyntheticTeacher(BaselineDistanceTeacher):
    """``SyntheticTeacher`` of 335d27f: Euclidean distance to a target in the cube [JW03, Sec. 5.5]."""

    def __init__(self, target: Any, error_rate: Any = 0.0, beta: float = 1.0,
                 not_better_is_bad: bool = True, error_model: str = "uniform",
                 fallback_radius: Any = None, rng: np.random.Generator | int | None = None,
                 good_radius: Any = None) -> None:
        self.target = np.atleast_2d(check_array("target", target, low=0.0, high=1.0))
        if self.target.ndim != 2:
            raise ValueError(f"target must have shape (D,) or (runs, D), got {np.shape(target)}")
        super().__init__(error_rate, beta, not_better_is_bad, error_model, fallback_radius, rng, good_radius)

    def _distance(self, points: np.ndarray) -> np.ndarray:
        return row_norms(points - self.target)

    def keep(self, mask: np.ndarray) -> None:
        mask = np.asarray(mask, dtype=bool)
        if self.target.shape[0] > 1:
            self.target = self.target[mask]
        super().keep(mask)


# -- amd/core/loop.py at 335d27f ------------------------------------------------------------------
class StepResult(NamedTuple):
    """One step: the reference point and step length it was judged against, the attempt, the answer."""

    point: np.ndarray
    step_length: np.ndarray | None
    attempt: np.ndarray
    true_reward: np.ndarray
    reward: np.ndarray
    attempt_distance: np.ndarray
    point_distance: np.ndarray


def baseline_step(learner: BaselineBatchedLearner, teacher: BaselineDistanceTeacher,
                  point_distance: np.ndarray | None = None) -> StepResult:
    """One propose → judge → learn step of every run of ``learner``.

    ``point_distance`` is the teacher's distance of the learner's current point if the caller
    measured it already (after the previous step).
    """
    point = learner.point
    attempt = learner.propose(copy=False)
    step_length = learner.step_length
    j = teacher.judge(point, attempt, step_length, point_distance)
    learner.apply(j.reward)
    return StepResult(point, step_length, attempt, j.true_reward, j.reward, j.attempt_distance,
                      j.point_distance)


def baseline_converge(learner: BaselineBatchedLearner, teacher: BaselineDistanceTeacher, goal: Any, cap: int,
                      reached: Callable[[Any, Any, StepResult], np.ndarray] | None = None,
                      ) -> Convergence:
    """Step ``learner`` and ``teacher`` until every run has converged or reached ``cap`` steps.

    Parameters
    ----------
    learner : BaselineBatchedLearner
        A fresh learner holding ``runs`` runs (consumed: finished runs are dropped from it).
    teacher : BaselineDistanceTeacher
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
        s = baseline_step(learner, teacher, point_distance)
        point_distance = _next_point_distance(learner, s)
        done = s.attempt_distance <= goal if reached is None else reached(learner, teacher, s)
        if done.any():
            steps[active[done]] = n
            capped[active[done]] = False
            keep = ~done
            if not keep.any():
                break
            active, goal = active[keep], goal[keep]
            learner.keep(keep)
            teacher.keep(keep)
            if point_distance is not None:
                point_distance = point_distance[keep]
    return Convergence(steps, capped)


def _next_point_distance(learner: BaselineBatchedLearner, s: StepResult) -> np.ndarray | None:
    """The teacher's distance of the learner's new point, if it follows from this step's distances:
    runs that moved to their attempt are as far as the attempt, the others as far as before."""
    moved = learner.moved_to_attempt
    return None if moved is None else np.where(moved, s.attempt_distance, s.point_distance)


# -- amd/results/table1.py at 335d27f -------------------------------------------------------------
def baseline_run_cells(tasks: Iterable[Task], runs: int, seed: int = 0,
                       config: Any = None, noise: float = 0.0) -> list[Convergence]:
    """``run_cells("dudc", ...)`` of 335d27f on the frozen learner, teacher and loop above.

    Targets and starts are drawn from a stream that depends only on ``(seed, dim, cell index)``, so
    every learner meets the same targets. ``config`` is a ``DUDCConfig`` (the package's or
    :class:`BaselineDUDCConfig`); ``noise`` must be 0 (the noisy teacher is not frozen).
    """
    if noise > 0:
        raise ValueError("the baseline freezes only the noise-free teacher: noise must be 0")
    if config is not None and not isinstance(config, BaselineDUDCConfig):
        config = BaselineDUDCConfig(**dataclasses.asdict(config))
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
    lrn = BaselineDUDC(dim, runs * len(tasks), config, rng, np.concatenate(starts))
    teacher = BaselineSyntheticTeacher(np.concatenate(targets), np.concatenate(rates), beta=beta,
                                       not_better_is_bad=nbb, error_model=model, fallback_radius=goal,
                                       rng=rng, good_radius=np.concatenate(bounds) if good_bound == "fixed" else None)
    res = baseline_converge(lrn, teacher, goal, cap)
    return [Convergence(res.steps[i * runs:(i + 1) * runs], res.capped[i * runs:(i + 1) * runs])
            for i in range(len(tasks))]
