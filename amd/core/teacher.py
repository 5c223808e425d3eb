"""Synthetic teachers: rewards computed from the distance to a target [JW03, Sec. 3.4, 5.5].

The paper's synthetic teacher (ST) "has access to the internal parameters" and rewards by the
Euclidean distance to the target, never altering the parameters itself. Rewards follow Sec. 3.4:

* **Good** (absolute): the attempt lies within ``β · step_length`` of the target — "close enough for
  this step size" (``β = 1`` adopted, NOTES §3). A learner without a step length gets Good within the
  convergence radius (``fallback_radius``).
* **Bad** (relative): the attempt is not closer to the target than the learner's current point
  (``≥``; with ``not_better_is_bad=False`` only strictly farther is Bad).
* **No reward**: otherwise (closer, but not within the bound).

With ``error_rate = p`` the reward is replaced, with probability ``p``, by one of the other two
(:func:`amd.core.rewards.corrupt_rewards`). Everything is batched over runs. Notebook:
``notebooks/02_reversible_step_size_table1.ipynb``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from amd.core.rewards import ERROR_MODELS, corrupt_rewards
from amd.core.validation import check_array, check_choice, check_real

__all__ = ["SyntheticTeacher", "rewards_from_distances"]


def rewards_from_distances(d_attempt: np.ndarray, d_point: np.ndarray, radius: np.ndarray,
                           not_better_is_bad: bool = True) -> np.ndarray:
    """The reward rule of Sec. 3.4 on distances, whatever space they are measured in.

    Good (+1) when the attempt is within ``radius`` (absolute); otherwise Bad (−1) when it is not
    closer than the current point (``≥``, or ``>`` with ``not_better_is_bad=False``); otherwise No
    reward (0). Shared by the synthetic (HL-space) and the acoustic teacher.
    """
    good = d_attempt <= radius
    worse = d_attempt >= d_point if not_better_is_bad else d_attempt > d_point
    return np.where(good, 1, np.where(worse, -1, 0)).astype(np.int64)


class SyntheticTeacher:
    """Distance-based teacher with the reward-error model, batched over runs.

    Parameters
    ----------
    target : array_like
        Target point(s) in ``[0, 1]^D``, shape ``(D,)`` or ``(runs, D)``.
    error_rate : float or array_like
        Probability ``p ∈ [0, 1]`` of a wrong reward (scalar or one per run).
    beta : float
        Good bound factor β > 0: Good when the attempt is within ``β·step_length`` of the target.
    not_better_is_bad : bool
        If True (adopted) an attempt exactly as far as the current point is Bad, else No reward.
    error_model : {"uniform", "swap_bad_none"}
        How a wrong reward is chosen, see :func:`amd.core.rewards.corrupt_rewards`.
    fallback_radius : float or array_like, optional
        Good radius for learners without a step length (the convergence radius).
    rng : numpy.random.Generator or int, optional
        Source of the reward errors.
    good_radius : float or array_like, optional
        A predetermined Good bound (scalar or one per run) used *instead of* ``β·step_length``
        for every learner: Sec. 3.4's "within certain predetermined bounds" read as a fixed bound.
        ``None`` (default) keeps the step-relative bound.
    """

    def __init__(self, target: Any, error_rate: Any = 0.0, beta: float = 1.0,
                 not_better_is_bad: bool = True, error_model: str = "uniform",
                 fallback_radius: Any = None, rng: np.random.Generator | int | None = None,
                 good_radius: Any = None) -> None:
        self.target = np.atleast_2d(check_array("target", target, low=0.0, high=1.0))
        if self.target.ndim != 2:
            raise ValueError(f"target must have shape (D,) or (runs, D), got {np.shape(target)}")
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
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self.good_radius = (None if good_radius is None
                            else check_array("good_radius", good_radius, low=0.0))

    @property
    def dim(self) -> int:
        """Dimension of the target."""
        return int(self.target.shape[1])

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Euclidean distance of each row of ``points`` to its run's target."""
        points = np.asarray(points, dtype=float)
        if points.ndim != 2 or points.shape[1] != self.dim:
            raise ValueError(f"points must have shape (runs, {self.dim}), got {points.shape}")
        return np.linalg.norm(points - self.target, axis=1)

    def true_reward(self, point: np.ndarray, attempt: np.ndarray,
                    step_length: np.ndarray | None) -> np.ndarray:
        """The error-free reward of each attempt [JW03, Sec. 3.4] (ints in {-1, 0, 1})."""
        d_attempt = self.distance(attempt)
        d_point = self.distance(point)
        if self.good_radius is not None:
            radius = self.good_radius
        elif step_length is not None:
            radius = self.beta * np.asarray(step_length, dtype=float)
        elif self.fallback_radius is not None:
            radius = self.fallback_radius
        else:
            raise ValueError("the learner has no step length: give the teacher a fallback_radius")
        return rewards_from_distances(d_attempt, d_point, radius, self.not_better_is_bad)

    def __call__(self, point: np.ndarray, attempt: np.ndarray,
                 step_length: np.ndarray | None) -> np.ndarray:
        """The reward the learner receives: the true reward after the error model."""
        return self.corrupt(self.true_reward(point, attempt, step_length))

    def corrupt(self, rewards: np.ndarray) -> np.ndarray:
        """Apply this teacher's error model to true rewards."""
        return corrupt_rewards(rewards, self.error_rate, self.rng, self.error_model)

    def keep(self, mask: np.ndarray) -> None:
        """Keep only the runs where ``mask`` is true (mirrors :meth:`BatchedLearner.keep`)."""
        mask = np.asarray(mask, dtype=bool)
        if self.target.shape[0] > 1:
            self.target = self.target[mask]
        if self.error_rate.ndim == 1:
            self.error_rate = self.error_rate[mask]
        if self.fallback_radius is not None and self.fallback_radius.ndim == 1:
            self.fallback_radius = self.fallback_radius[mask]
        if self.good_radius is not None and self.good_radius.ndim == 1:
            self.good_radius = self.good_radius[mask]
