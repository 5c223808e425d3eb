"""Distance-based teachers: rewards from how far an attempt is from what is wanted [JW03, Sec. 3.4, 5.5].

Every teacher of the book judges by a distance :math:`\\delta` to its target, measured in its own
space (the HL cube for the paper's synthetic teacher, the ear for the acoustic one). With the
learner's reference point :math:`p`, the attempt :math:`x` and the Good radius :math:`\\rho`
(:math:`\\beta d` for a learner with step length :math:`d`, else a fixed ``fallback_radius``):

.. math::

    r(x) = \\begin{cases} +1\\ \\text{(Good)} & \\delta(x) \\le \\rho \\\\
                           -1\\ \\text{(Bad)} & \\delta(x) \\ge \\delta(p) \\\\
                           0\\ \\text{(No reward)} & \\text{otherwise,} \\end{cases}

then with probability ``error_rate`` the answer is replaced by a wrong one
(:func:`amd.core.rewards.corrupt_rewards`). :class:`DistanceTeacher` holds these rules once;
a teacher only defines its distance. Everything is batched over runs. Chapter 2.

:class:`NoisyTeacher` applies the same rules to *perceived* distances (Chapter 10): every judgement
hears the attempt and the reference afresh, each distance blurred by Thurstonian noise,
:math:`\\tilde\\delta = \\delta e^{\\sigma \\varepsilon}` (``noise_scale="relative"``, a Weber-law
scale: the noise is a fraction of the distance) or :math:`\\tilde\\delta = \\delta + \\sigma
\\varepsilon` (``"absolute"``), :math:`\\varepsilon \\sim N(0, 1)`; a difference below ``band`` is
"the same" (No reward), or with ``comparison="margin"`` only an attempt closer by the fraction
``margin`` is "closer":

.. math::

    r = \\begin{cases} +1 & \\tilde\\delta(x) \\le \\rho \\\\
                       -1 & \\tilde\\delta(x) \\ge \\tilde\\delta(p) + b
                            \\quad (\\text{margin: } \\tilde\\delta(x) \\ge (1 - m)\\,\\tilde\\delta(p)) \\\\
                        0 & \\text{otherwise.} \\end{cases}
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from amd.core.rewards import ERROR_MODELS, flip_rewards
from amd.core.streams import generator
from amd.core.validation import check_array, check_choice, check_real
from amd.core.vectors import row_norms

__all__ = ["DistanceTeacher", "SyntheticTeacher", "NoisyTeacher", "NoisySyntheticTeacher", "Judgement",
           "rewards_from_distances", "NOISE_SCALES", "COMPARISONS"]

#: How a :class:`NoisyTeacher`'s noise scales: a fraction of the distance, or in its units.
NOISE_SCALES = ("relative", "absolute")
#: When a :class:`NoisyTeacher` hears an attempt as closer: beyond an indifference band, or by a margin.
COMPARISONS = ("band", "margin")


def rewards_from_distances(d_attempt: np.ndarray, d_point: np.ndarray, radius: np.ndarray,
                           not_better_is_bad: bool = True) -> np.ndarray:
    """The reward rule of Sec. 3.4 on distances, whatever space they are measured in.

    Good (+1) when the attempt is within ``radius`` (absolute); otherwise Bad (−1) when it is not
    closer than the current point (``≥``, or ``>`` with ``not_better_is_bad=False``); otherwise No
    reward (0).
    """
    good = d_attempt <= radius
    worse = d_attempt >= d_point if not_better_is_bad else d_attempt > d_point
    # Bad is "worse and not Good", i.e. worse > good on booleans; r = good − bad in int64
    return np.subtract(good, worse > good, dtype=np.int64)


class Judgement(NamedTuple):
    """A teacher's answer to one batch of attempts, with the distances it was computed from."""

    true_reward: np.ndarray
    reward: np.ndarray
    attempt_distance: np.ndarray
    point_distance: np.ndarray


class DistanceTeacher:
    """The reward rules of Sec. 3.4 and the error model on a distance that subclasses define.

    Parameters
    ----------
    error_rate : float or array_like
        Probability ``p ∈ [0, 1]`` of a wrong reward (scalar or one per run).
    beta : float
        Good bound factor β > 0: Good when the attempt is within ``β·step_length``.
    not_better_is_bad : bool
        If True (adopted) an attempt exactly as far as the current point is Bad, else No reward.
    error_model : {"uniform", "swap_bad_none"}
        How a wrong reward is chosen, see :func:`amd.core.rewards.corrupt_rewards`.
    fallback_radius : float or array_like, optional
        Good radius for learners without a step length (the convergence radius).
    rng : numpy.random.Generator or int, optional
        Source of the reward errors.
    good_radius : float or array_like, optional
        A predetermined Good bound (scalar or one per run) used *instead of* ``β·step_length`` for
        every learner: Sec. 3.4's "within certain predetermined bounds" read as a fixed bound
        (Chapter 9's fit). ``None`` (default) keeps the step-relative bound.

    Notes
    -----
    Subclasses implement :meth:`_distance` (rows of points → distances, arguments already checked)
    and may override :meth:`_check_points`.
    """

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

    @property
    def error_rate(self) -> np.ndarray:
        """Probability of a wrong reward (a scalar or one per run, checked)."""
        return self._error_rate

    @error_rate.setter
    def error_rate(self, p: np.ndarray) -> None:
        self._error_rate = p
        self._errs = bool(np.any(p > 0))  # else corrupt() draws and spares the comparison

    # -- the distance ----------------------------------------------------------------------------
    def distance(self, points: Any) -> np.ndarray:
        """Distance of each row of ``points`` to its run's target, shape ``(runs,)``."""
        return self._distance(self._check_points(points))

    def _check_points(self, points: Any) -> np.ndarray:
        return np.asarray(points, dtype=float)

    def _distance(self, points: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    # -- the rules -------------------------------------------------------------------------------
    def radius(self, step_length: np.ndarray | None) -> np.ndarray:
        """The Good radius: the predetermined ``good_radius`` if given, else ``β · step_length``, or the
        fallback radius for learners without a step length."""
        if self.fixed_good_radius is not None:
            return self.fixed_good_radius
        if step_length is not None:
            step_length = np.asarray(step_length, dtype=float)
            return step_length if self.beta == 1.0 else self.beta * step_length  # 1·d is d, bit for bit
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

    def true_reward(self, point: np.ndarray, attempt: np.ndarray,
                    step_length: np.ndarray | None) -> np.ndarray:
        """The error-free reward of each attempt [JW03, Sec. 3.4] (ints in {-1, 0, 1})."""
        d_attempt = self.distance(attempt)
        d_point = self.distance(point)
        return rewards_from_distances(d_attempt, d_point, self.radius(step_length), self.not_better_is_bad)

    def __call__(self, point: np.ndarray, attempt: np.ndarray,
                 step_length: np.ndarray | None) -> np.ndarray:
        """The reward the learner receives: the true reward after the error model."""
        return self.corrupt(self.true_reward(point, attempt, step_length))

    def corrupt(self, rewards: np.ndarray) -> np.ndarray:
        """Apply this teacher's error model to true rewards."""
        return flip_rewards(np.asarray(rewards, dtype=np.int64), self._error_rate if self._errs else None,
                            self.rng, self.error_model)

    def keep(self, mask: np.ndarray) -> None:
        """Keep only the runs where ``mask`` is true (mirrors ``BatchedLearner.keep``)."""
        mask = np.asarray(mask, dtype=bool)
        if self.error_rate.ndim == 1:
            self.error_rate = self.error_rate[mask]
        if self.fallback_radius is not None and self.fallback_radius.ndim == 1:
            self.fallback_radius = self.fallback_radius[mask]
        if self.fixed_good_radius is not None and self.fixed_good_radius.ndim == 1:
            self.fixed_good_radius = self.fixed_good_radius[mask]


class SyntheticTeacher(DistanceTeacher):
    """The paper's synthetic teacher: Euclidean distance to a target in the cube [JW03, Sec. 5.5].

    It "has access to the internal parameters" of the learner, which no person has.

    Parameters
    ----------
    target : array_like
        Target point(s) in ``[0, 1]^D``, shape ``(D,)`` or ``(runs, D)``.
    error_rate, beta, not_better_is_bad, error_model, fallback_radius, rng, good_radius :
        As in :class:`DistanceTeacher`.
    """

    def __init__(self, target: Any, error_rate: Any = 0.0, beta: float = 1.0,
                 not_better_is_bad: bool = True, error_model: str = "uniform",
                 fallback_radius: Any = None, rng: np.random.Generator | int | None = None,
                 good_radius: Any = None) -> None:
        self.target = np.atleast_2d(check_array("target", target, low=0.0, high=1.0))
        if self.target.ndim != 2:
            raise ValueError(f"target must have shape (D,) or (runs, D), got {np.shape(target)}")
        super().__init__(error_rate, beta, not_better_is_bad, error_model, fallback_radius, rng, good_radius)

    @property
    def dim(self) -> int:
        """Dimension of the target."""
        return int(self.target.shape[1])

    def _check_points(self, points: Any) -> np.ndarray:
        points = np.asarray(points, dtype=float)
        if points.ndim != 2 or points.shape[1] != self.dim:
            raise ValueError(f"points must have shape (runs, {self.dim}), got {points.shape}")
        return points

    def _distance(self, points: np.ndarray) -> np.ndarray:
        return row_norms(points - self.target)

    def keep(self, mask: np.ndarray) -> None:
        mask = np.asarray(mask, dtype=bool)
        if self.target.shape[0] > 1:
            self.target = self.target[mask]
        super().keep(mask)


class NoisyTeacher(DistanceTeacher):
    """The rules of :class:`DistanceTeacher` on perceived distances (module docstring), Chapter 10.

    Parameters
    ----------
    noise : float or array_like
        Thurstonian noise σ ≥ 0 of every perceived distance (scalar or one per run).
    noise_scale : {"relative", "absolute"}
        σ is a fraction of the distance (log-normal) or in the distance's units (Gaussian).
    band : float or array_like
        Indifference band ``b ≥ 0`` (distance units): a perceived difference below it is "the same".
    comparison : {"band", "margin"}
        Closer means below the reference plus the band, or below ``(1 − margin)`` times it.
    margin : float
        The fraction in ``[0, 1)`` of the margin rule.
    error_rate, beta, not_better_is_bad, error_model, fallback_radius, rng :
        As in :class:`DistanceTeacher` (``error_rate``: lapses, an answer replaced by another).

    Notes
    -----
    :meth:`judge` returns the rewards the teacher means to give (from what it perceived) as
    ``true_reward``, the ones the learner receives after the lapses as ``reward``, and the
    noise-free distances. Noise is drawn only when some σ is positive.
    """

    def __init__(self, noise: Any = 0.0, noise_scale: str = "relative", band: Any = 0.0,
                 comparison: str = "band", margin: float = 0.1, error_rate: Any = 0.0,
                 beta: float = 1.0, not_better_is_bad: bool = True, error_model: str = "uniform",
                 fallback_radius: Any = None, rng: np.random.Generator | int | None = None) -> None:
        super().__init__(error_rate, beta, not_better_is_bad, error_model, fallback_radius, rng)
        self.noise = check_array("noise", noise, low=0.0)
        self.band = check_array("band", band, low=0.0)
        for name, value in (("noise", self.noise), ("band", self.band)):
            if value.ndim > 1:
                raise ValueError(f"{name} must be a scalar or one value per run")
        self.noise_scale = check_choice("noise_scale", noise_scale, NOISE_SCALES)
        self.comparison = check_choice("comparison", comparison, COMPARISONS)
        self.margin = check_real("margin", margin, low=0.0, high=1.0, high_open=True)

    def perceive(self, distance: np.ndarray) -> np.ndarray:
        """One hearing of each distance: the noise-free value blurred by this teacher's noise."""
        if not np.any(self.noise > 0):
            return distance
        eps = self.rng.standard_normal(distance.shape)
        if self.noise_scale == "relative":
            return distance * np.exp(self.noise * eps)
        return distance + self.noise * eps

    def rule(self, attempt: np.ndarray, point: np.ndarray, radius: np.ndarray) -> np.ndarray:
        """The answers to perceived distances of attempts and references (module docstring)."""
        bound = (1.0 - self.margin) * point if self.comparison == "margin" else point + self.band
        return rewards_from_distances(attempt, bound, radius, self.not_better_is_bad)

    def judge(self, point: np.ndarray, attempt: np.ndarray, step_length: np.ndarray | None,
              point_distance: np.ndarray | None = None) -> Judgement:
        d_attempt = self._distance(attempt)
        d_point = self._distance(point) if point_distance is None else point_distance
        return self.judge_distances(d_attempt, d_point, step_length)

    def judge_distances(self, d_attempt: np.ndarray, d_point: np.ndarray,
                        step_length: np.ndarray | None = None) -> Judgement:
        """:meth:`judge` on the noise-free distances of the attempts and the references."""
        heard_attempt = self.perceive(d_attempt)
        heard_point = self.perceive(d_point)
        meant = self.rule(heard_attempt, heard_point, self.good_radius(step_length, heard_point))
        return Judgement(meant, self.corrupt(meant), d_attempt, d_point)

    def good_radius(self, step_length: np.ndarray | None, heard_point: np.ndarray) -> np.ndarray:
        """The Good bound of this judgement (:meth:`radius`; a teacher with a bar of its own
        overrides it, and may read how far it heard the reference)."""
        return self.radius(step_length)

    def keep(self, mask: np.ndarray) -> None:
        mask = np.asarray(mask, dtype=bool)
        if self.noise.ndim == 1:
            self.noise = self.noise[mask]
        if self.band.ndim == 1:
            self.band = self.band[mask]
        super().keep(mask)


class NoisySyntheticTeacher(NoisyTeacher):
    """The paper's synthetic teacher (HL distance to a target in the cube, [JW03, Sec. 5.5]) with
    noisy comparisons: :class:`NoisyTeacher` on :class:`SyntheticTeacher`'s distance (Chapter 13).

    Parameters
    ----------
    target : array_like
        Target point(s) in ``[0, 1]^D``, shape ``(D,)`` or ``(runs, D)``.
    noise, noise_scale, band, comparison, margin, error_rate, beta, not_better_is_bad, error_model, fallback_radius, rng :
        As in :class:`NoisyTeacher`.
    """

    def __init__(self, target: Any, noise: Any = 0.0, noise_scale: str = "relative", band: Any = 0.0,
                 comparison: str = "band", margin: float = 0.1, error_rate: Any = 0.0,
                 beta: float = 1.0, not_better_is_bad: bool = True, error_model: str = "uniform",
                 fallback_radius: Any = None, rng: np.random.Generator | int | None = None) -> None:
        self._cube = SyntheticTeacher(target)
        super().__init__(noise, noise_scale, band, comparison, margin, error_rate, beta,
                         not_better_is_bad, error_model, fallback_radius, rng)

    def _check_points(self, points: Any) -> np.ndarray:
        return self._cube._check_points(points)

    def _distance(self, points: np.ndarray) -> np.ndarray:
        return self._cube._distance(points)

    def keep(self, mask: np.ndarray) -> None:
        self._cube.keep(mask)
        super().keep(mask)
