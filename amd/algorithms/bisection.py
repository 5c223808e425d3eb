"""Gaussian bisection: each answer of the teacher cuts a Gaussian belief (Chapter 8, *Beyond Table 1*).

The belief about the target ``t`` is ``N(μ, Σ)``, from the prior ``N(x₀, s₀² I)`` at the start. The
answer to the attempt ``a`` against the reference ``x`` (the previous attempt) [JW03, Sec. 3.4] is a cut,

.. math:: \\lVert a - t \\rVert < \\lVert x - t \\rVert \\iff n^\\top t > c, \\quad n = a - x, \\quad
          c = \\tfrac12 (\\lVert a \\rVert^2 - \\lVert x \\rVert^2).

No reward says "closer", Bad "not closer" (a Good before convergence is an error). With likelihood 1
on the answer's side and ``ε = (p/2)/(1 − p)`` on the other, ``v = nᵀΣn``, ``α = (nᵀμ − c)/√v`` and
``y = (nᵀt − nᵀμ)/√v`` (``α, y → −α, −y`` for "not closer"), assumed-density filtering matches

.. math::

    Z = \\varepsilon + (1-\\varepsilon)\\Phi(\\alpha), \\quad
    \\mathbb E[y] = \\frac{(1-\\varepsilon)\\varphi(\\alpha)}{Z}, \\quad
    \\mathbb E[y^2] = \\frac{\\varepsilon + (1-\\varepsilon)(\\Phi(\\alpha) - \\alpha\\varphi(\\alpha))}{Z},
    \\qquad \\mu \\leftarrow \\mu + \\Sigma n \\frac{\\mathbb E[y]}{\\sqrt v}, \\quad
    \\Sigma \\leftarrow \\Sigma + \\Sigma n\\, n^\\top \\Sigma \\, \\frac{\\operatorname{Var}[y] - 1}{v}.

The next attempt is, of ``candidates`` draws from ``N(μ, spread² Σ)`` and ``μ`` itself (whose score is
multiplied by ``1 + mean_bonus``), the one with the largest expected reduction of ``tr Σ``,
:math:`\\lVert\\Sigma n\\rVert^2/v \\cdot (P_{none}\\,\\mathbb E_{none}[y]^2 + P_{bad}\\,\\mathbb E_{bad}[y]^2)`.
``p̂ = 2 (Goods + w p₀/2)/(answers + w)`` is kept in ``[error_floor, ½]``, the mean within
``mean_margin`` standard deviations of the cube, and a belief narrower than ``resolution`` is widened
by ``widen``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from amd.core.learner import BatchedLearner, check_state_field
from amd.core.validation import check_int, check_real

__all__ = ["GaussianBisectionConfig", "GaussianBisection", "bisector", "side_moments",
           "answer_probabilities", "expected_variance_reduction", "ERROR_CEILING"]

#: The largest error rate the learner assumes (beyond ½ a wrong answer would be as likely as a
#: right one on the answered side).
ERROR_CEILING = 0.5
_INV_SQRT_2PI = 1.0 / np.sqrt(2.0 * np.pi)
#: Smallest ``nᵀΣn`` for which a cut is used (an attempt equal to its reference carries nothing).
_MIN_CUT_VARIANCE = 1e-24
#: Smallest fraction of the variance along a cut that an answer keeps (keeps Σ positive definite).
_MIN_VARIANCE_KEPT = 1e-6


@dataclass(frozen=True)
class GaussianBisectionConfig:
    """Parameters of :class:`GaussianBisection` (see the module docstring for their roles).

    Parameters
    ----------
    prior_scale : float
        Standard deviation ``s₀ > 0`` of the prior belief around the start, in units of the
        cube's side (1.5).
    candidates : int
        Random candidate attempts per step (≥ 1; 24), plus the belief's mean.
    candidate_spread : float
        Candidates are drawn from ``N(μ, spread² Σ)``, spread > 0 (0.7).
    mean_bonus : float
        The mean's score is multiplied by ``1 + mean_bonus`` (≥ 0; 1).
    error_prior : float
        Prior guess ``p₀`` of the teacher's error rate, in ``[error_floor, ½]`` (0.1).
    error_prior_weight : float
        How many answers the prior guess is worth, ≥ 0 (10).
    error_floor : float
        Smallest error rate assumed, in (0, ½] (0.02).
    mean_margin : float
        The mean stays in ``[−k σᵢ, 1 + k σᵢ]`` per coordinate, ``k = mean_margin ≥ 0`` (1).
    resolution : float
        Widen the belief when its largest standard deviation falls below this, ≥ 0 (0.01; 0
        disables it).
    widen : float
        Factor > 1 on the standard deviations when the belief is widened (10).
    """

    prior_scale: float = 1.5
    candidates: int = 24
    candidate_spread: float = 0.7
    mean_bonus: float = 1.0
    error_prior: float = 0.1
    error_prior_weight: float = 10.0
    error_floor: float = 0.02
    mean_margin: float = 1.0
    resolution: float = 0.01
    widen: float = 10.0

    def __post_init__(self) -> None:
        check_real("prior_scale", self.prior_scale, low=0.0, low_open=True)
        check_int("candidates", self.candidates, low=1)
        check_real("candidate_spread", self.candidate_spread, low=0.0, low_open=True)
        check_real("mean_bonus", self.mean_bonus, low=0.0)
        check_real("error_floor", self.error_floor, low=0.0, high=ERROR_CEILING, low_open=True)
        check_real("error_prior", self.error_prior, low=self.error_floor, high=ERROR_CEILING)
        check_real("error_prior_weight", self.error_prior_weight, low=0.0)
        check_real("mean_margin", self.mean_margin, low=0.0)
        check_real("resolution", self.resolution, low=0.0)
        check_real("widen", self.widen, low=1.0, low_open=True)


def bisector(reference: np.ndarray, attempt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The cut of an answer: ``attempt`` is closer to ``t`` than ``reference`` iff ``n·t > c``.

    Parameters
    ----------
    reference, attempt : numpy.ndarray, shape (..., D)
        The compared points (broadcast against each other).

    Returns
    -------
    n : numpy.ndarray, shape (..., D)
        ``attempt − reference``.
    c : numpy.ndarray, shape (...)
        ``(‖attempt‖² − ‖reference‖²) / 2``.
    """
    n = attempt - reference
    c = 0.5 * (np.sum(attempt**2, axis=-1) - np.sum(reference**2, axis=-1))
    return n, c


def side_moments(alpha: np.ndarray, eps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and variance of the standardised projection after a "closer" answer.

    For ``y ~ N(0, 1)`` and the likelihood ``ε + (1 − ε) 1[y > −α]`` (module docstring):

    Returns
    -------
    mean, var, evidence : numpy.ndarray
        ``E[y]``, ``Var[y]`` and ``Z = ε + (1 − ε) Φ(α)``. For the "not closer" answer use
        ``-alpha`` and negate the mean.
    """
    alpha = np.asarray(alpha, dtype=float)
    eps = np.asarray(eps, dtype=float)
    from scipy.special import ndtr  # heavy (0.17 s): loaded by the first update only

    cdf = ndtr(alpha)
    pdf = np.exp(-0.5 * alpha**2) * _INV_SQRT_2PI
    evidence = eps + (1.0 - eps) * cdf
    mean = (1.0 - eps) * pdf / evidence
    second = (eps + (1.0 - eps) * (cdf - alpha * pdf)) / evidence
    return mean, np.maximum(second - mean**2, 0.0), evidence


def answer_probabilities(closer: np.ndarray, error_rate: np.ndarray) -> tuple[np.ndarray, ...]:
    """Probabilities of No reward, Bad and Good given the probability ``q`` of "closer".

    Under the uniform error model a wrong answer is either other answer with probability ``p/2``;
    a true Good is impossible before convergence for a learner without a step length.
    """
    q, p = np.asarray(closer, dtype=float), np.asarray(error_rate, dtype=float)
    none = (1.0 - p) * q + 0.5 * p * (1.0 - q)
    bad = 0.5 * p * q + (1.0 - p) * (1.0 - q)
    return none, bad, np.broadcast_to(0.5 * p, np.shape(none))


def expected_variance_reduction(m: np.ndarray, v: np.ndarray, c: np.ndarray, sigma_n_sq: np.ndarray,
                                error_rate: np.ndarray) -> np.ndarray:
    """Expected decrease of ``tr Σ`` from the answer to a cut ``n·t > c`` (module docstring).

    Parameters
    ----------
    m, v : numpy.ndarray
        Mean ``nᵀμ`` and variance ``nᵀΣn > 0`` of the projection.
    c : numpy.ndarray
        Offset of the cut.
    sigma_n_sq : numpy.ndarray
        ``‖Σn‖²``.
    error_rate : numpy.ndarray
        The error rate ``p`` the learner assumes.
    """
    p = np.asarray(error_rate, dtype=float)
    eps = 0.5 * p / (1.0 - p)
    alpha = (m - c) / np.sqrt(v)
    shift_none, _, _ = side_moments(alpha, eps)
    shift_bad, _, _ = side_moments(-alpha, eps)
    from scipy.special import ndtr

    p_none, p_bad, _ = answer_probabilities(ndtr(alpha), p)
    return sigma_n_sq / v * (p_none * shift_none**2 + p_bad * shift_bad**2)


class GaussianBisection(BatchedLearner):
    """Batched Bayesian learner: a Gaussian belief about the target, cut by every answer.

    Parameters
    ----------
    dim : int
        Dimension ``D`` of the cube ``[0, 1]^D``.
    runs : int
        Independent runs in the batch.
    config : GaussianBisectionConfig, optional
        Parameters (default :class:`GaussianBisectionConfig`).
    rng : numpy.random.Generator or int, optional
        Random source (candidates) or seed.
    start : array_like, optional
        Start point(s) ``(D,)`` or ``(runs, D)``; default the corner ``0``.

    Notes
    -----
    ``point`` is the previous attempt (initially the start), ``step_length`` is ``None``. See the
    module docstring for the update, the choice of attempts and the safeguards.
    """

    name: ClassVar[str] = "bisect"
    config_class: ClassVar[type] = GaussianBisectionConfig
    _run_arrays: ClassVar[tuple[str, ...]] = ("mean", "cov", "reference", "goods", "answers")

    def __init__(self, dim: int, runs: int = 1, config: GaussianBisectionConfig | None = None,
                 rng: np.random.Generator | int | None = None, start: Any = None) -> None:
        super().__init__(dim, runs, config, rng)
        begin = self.start_points(start)
        self.reference = begin
        self.mean = begin.copy()
        prior = self.config.prior_scale**2 * np.eye(self.dim)
        self.cov = np.broadcast_to(prior, (self.runs, self.dim, self.dim)).copy()
        self.goods = np.zeros(self.runs)
        self.answers = np.zeros(self.runs)

    @property
    def point(self) -> np.ndarray:
        return self.reference.copy()

    def _check_state(self) -> None:
        check_state_field("reference", self.reference, low=0.0, high=1.0)
        check_state_field("goods", self.goods, low=0.0, integral=True)
        check_state_field("answers", self.answers, low=0.0, integral=True)
        if np.any(self.goods > self.answers):
            raise ValueError("state field 'goods' must not exceed 'answers'")
        if not np.allclose(self.cov, np.swapaxes(self.cov, 1, 2), rtol=0.0, atol=1e-12):
            raise ValueError("state field 'cov' must be symmetric")
        scale = max(1.0, float(np.max(np.abs(self.cov))))
        if np.any(np.linalg.eigvalsh(self.cov) < -1e-9 * scale):
            raise ValueError("state field 'cov' must be positive semi-definite")
        margin = self.config.mean_margin * np.sqrt(np.maximum(np.einsum("rii->ri", self.cov), 0.0))
        if np.any(self.mean < -margin - 1e-12) or np.any(self.mean > 1.0 + margin + 1e-12):
            raise ValueError("state field 'mean' must lie within mean_margin standard deviations "
                             "of the cube")

    @property
    def error_rate_estimate(self) -> np.ndarray:
        """The error rate ``p̂`` each run assumes (estimated from the Goods received)."""
        cfg = self.config
        false_goods = self.goods + 0.5 * cfg.error_prior_weight * cfg.error_prior
        total = self.answers + cfg.error_prior_weight
        rate = np.where(total > 0, 2.0 * false_goods / np.where(total > 0, total, 1.0),
                        cfg.error_prior)
        return np.clip(rate, cfg.error_floor, ERROR_CEILING)

    def _propose(self) -> np.ndarray:
        cfg = self.config
        eigval, eigvec = np.linalg.eigh(self.cov)
        eigval = np.maximum(eigval, 0.0)
        if cfg.resolution > 0:
            coarse = eigval[:, -1] < cfg.resolution**2
            if coarse.any():
                self.cov[coarse] *= cfg.widen**2
                eigval[coarse] *= cfg.widen**2
        root = eigvec * np.sqrt(eigval)[:, None, :]
        z = self.rng.standard_normal((self.runs, cfg.candidates, self.dim))
        drawn = self.mean[:, None, :] + cfg.candidate_spread * np.einsum("rij,rmj->rmi", root, z)
        cand = np.clip(np.concatenate([self.mean[:, None, :], drawn], axis=1), 0.0, 1.0)
        n, c = bisector(self.reference[:, None, :], cand)
        sigma_n = np.einsum("rij,rmj->rmi", self.cov, n)
        v = np.einsum("rmi,rmi->rm", n, sigma_n)
        usable = v > _MIN_CUT_VARIANCE
        v_safe = np.where(usable, v, 1.0)
        m = np.einsum("rmi,ri->rm", n, self.mean)
        score = expected_variance_reduction(m, v_safe, c, np.sum(sigma_n**2, axis=-1),
                                            self.error_rate_estimate[:, None])
        score[:, 0] *= 1.0 + cfg.mean_bonus
        score = np.where(usable, score, -np.inf)
        best = np.argmax(score, axis=1)
        return cand[np.arange(self.runs), best]

    def _learn(self, attempts: np.ndarray, rewards: np.ndarray) -> None:
        cfg = self.config
        p = self.error_rate_estimate
        n, c = bisector(self.reference, attempts)
        side = np.where(rewards == -1, -1.0, 1.0)  # orient the cut towards the answered side
        n, c = n * side[:, None], c * side
        sigma_n = np.einsum("rij,rj->ri", self.cov, n)
        v = np.einsum("ri,ri->r", n, sigma_n)
        informative = (rewards != 1) & (v > _MIN_CUT_VARIANCE)
        v_safe = np.where(informative, v, 1.0)
        alpha = (np.einsum("ri,ri->r", n, self.mean) - c) / np.sqrt(v_safe)
        shift, var, _ = side_moments(alpha, 0.5 * p / (1.0 - p))
        var = np.maximum(var, _MIN_VARIANCE_KEPT)
        gain_mean = np.where(informative, shift / np.sqrt(v_safe), 0.0)
        gain_cov = np.where(informative, (var - 1.0) / v_safe, 0.0)
        self.mean = self.mean + sigma_n * gain_mean[:, None]
        self.cov = self.cov + np.einsum("ri,rj->rij", sigma_n, sigma_n) * gain_cov[:, None, None]
        self.cov = 0.5 * (self.cov + np.swapaxes(self.cov, 1, 2))
        margin = cfg.mean_margin * np.sqrt(np.maximum(np.einsum("rii->ri", self.cov), 0.0))
        self.mean = np.clip(self.mean, -margin, 1.0 + margin)
        self.reference = attempts.copy()
        self.goods += rewards == 1
        self.answers += 1.0
