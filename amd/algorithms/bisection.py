"""Gaussian bisection: each answer of the teacher cuts a Gaussian belief (Chapter 8, *Beyond Table 1*).

The belief about the target ``t`` is ``N(μ, Σ)``, from the prior ``N(x₀, s₀² I)`` at the start. The
answer to the attempt ``a`` against the reference ``x`` (the previous attempt) [JW03, Sec. 3.4] is a cut,

.. math:: \\lVert a - t \\rVert < \\lVert x - t \\rVert \\iff n^\\top t > c, \\quad n = a - x, \\quad
          c = \\tfrac12 (\\lVert a \\rVert^2 - \\lVert x \\rVert^2).

No reward says "closer", Bad "not closer" (a Good before convergence is an error; with ``good="not-worse"``
it says what No reward says). With likelihood 1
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
``p̂ = 2 (Goods + w p₀/2)/(answers + w)`` (``p̂ = p₀`` with ``error_source="prior"``, for a teacher
whose Goods are not errors, Chapter 10) is kept in ``[error_floor, ½]``, the mean within
``mean_margin`` standard deviations of the cube, and a belief narrower than ``resolution`` is widened
by ``widen``.

**Metric.** The cut assumes the teacher compares Euclidean distances in the learner's coordinates. A
wrapper that knows how a listener hears them (:class:`amd.algorithms.subspace.Subspace` with
``metric``: log-frequency, Chapter 10) sets :attr:`GaussianBisection.metric`, a symmetric positive
semi-definite ``G`` per run, before each proposal and update; the cut of "closer in ``‖·‖_G``" is then
``n = G (a − x)``, ``c = ½ (aᵀGa − xᵀGx)`` (:func:`bisector`), and every other formula is unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from amd.algorithms.cuts import (_probit, _sum, answer_probabilities, bisector, expected_probit_reduction,
                                expected_variance_reduction, probit_moments, side_moments)
from amd.algorithms.expectation import _MIN_VARIANCE_KEPT, Sites
from amd.core.learner import BatchedLearner, check_state_field
from amd.core.validation import check_choice, check_int, check_real

__all__ = ["GaussianBisectionConfig", "GaussianBisection", "RobustBisectionConfig", "RobustBisection",
           "bisector", "side_moments", "probit_moments", "answer_probabilities",
           "expected_variance_reduction", "expected_probit_reduction", "ERROR_CEILING", "FLIP_CEILING", "REFERENCES",
           "GOODS", "ERROR_SOURCES"]

#: The largest error rate the learner assumes (beyond ½ a wrong answer would be as likely as a
#: right one on the answered side).
ERROR_CEILING = 0.5
#: What an attempt is compared with: the previous attempt, or the belief's mean.
REFERENCES = ("attempt", "mean")
#: What a Good tells the learner: nothing (a Good before convergence is an error, Table 1), or that
#: the attempt is not worse than its reference — the answer No reward gives (a teacher with a Good bar
#: of its own, such as the listener, gives its best answer to an attempt within it; Chapter 10).
GOODS = ("ignore", "not-worse")
#: Where the error rate ``p̂`` comes from: the Goods received (each a teacher's error, as in Table 1,
#: where a Good ends the run), or the prior guess ``p₀`` alone (a person's Good is their own answer,
#: "sounds right", not an error; Chapter 10).
ERROR_SOURCES = ("goods", "prior")
#: Smallest ``nᵀΣn`` for which a cut is used (an attempt equal to its reference carries nothing).
_MIN_CUT_VARIANCE = 1e-24
#: The largest probability that a relative answer is on the wrong side, the noise-aware learner assumes.
FLIP_CEILING = 0.45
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
    reference : {"attempt", "mean"}
        What the next attempt is compared with (the learner's ``point``): the previous attempt
        (adopted for Table 1) or the belief's mean clipped to the cube (the learner's best guess,
        what it would answer if asked; Chapter 10).
    good : {"ignore", "not-worse"}
        What a Good tells the learner (:data:`GOODS`): nothing (default), or "not worse than the
        reference", the cut of a No reward. A listener near its vowel gives mostly Goods (its bar is
        one limen), so a learner that ignores them stops learning once it is taught (Chapter 10).
    error_source : {"goods", "prior"}
        Where the error rate ``p̂`` comes from (:data:`ERROR_SOURCES`): the Goods received, each
        counted as a teacher's error (default; before convergence a Good of Table 1's teacher is
        one), or the prior guess ``p₀`` alone. A person gives Good by a bar of their own, and given
        early ("Good early", Chapter 10) the first answers are all Goods: counted as errors they
        drive ``p̂`` to ½ within a few answers, after which no cut carries anything.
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
    reference: str = "attempt"
    good: str = "ignore"
    error_source: str = "goods"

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
        check_choice("reference", self.reference, REFERENCES)
        check_choice("good", self.good, GOODS)
        check_choice("error_source", self.error_source, ERROR_SOURCES)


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
    ``point`` is the previous attempt (initially the start; with ``reference="mean"`` the belief's
    mean), ``step_length`` is ``None``. See the module docstring for the update, the choice of
    attempts and the safeguards. :attr:`metric` (``None``: Euclidean) is not part of the state: a
    wrapper that uses it sets it before every :meth:`propose` and :meth:`learn`.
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
        #: The metric ``G`` of the teacher's comparisons, ``(runs, D, D)``, or ``None`` (Euclidean;
        #: module docstring).
        self.metric: np.ndarray | None = None
        #: ``(Σ as bytes, eigenvalues, eigenvectors)`` of the last proposal (not part of the state).
        self._eigh_cache: tuple[bytes, np.ndarray, np.ndarray] | None = None

    @property
    def point(self) -> np.ndarray:
        return self.reference.copy()

    def keep(self, mask: np.ndarray) -> None:
        mask = np.asarray(mask, dtype=bool)
        if self.metric is not None:
            self.metric = self.metric[mask]
        super().keep(mask)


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
        """The error rate ``p̂`` each run assumes: estimated from the Goods received, or the prior
        guess ``p₀`` with ``error_source="prior"`` (clipped to ``[error_floor, ½]``)."""
        cfg = self.config
        if cfg.error_source == "prior":
            return np.full(self.runs, cfg.error_prior)  # validated within [error_floor, ½]
        false_goods = self.goods + 0.5 * cfg.error_prior_weight * cfg.error_prior
        total = self.answers + cfg.error_prior_weight
        positive = total > 0
        if positive.all():  # the masks would select every entry
            rate = 2.0 * false_goods / total
        else:
            rate = np.where(positive, 2.0 * false_goods / np.where(positive, total, 1.0), cfg.error_prior)
        return rate.clip(cfg.error_floor, ERROR_CEILING)

    def _propose(self) -> np.ndarray:
        cfg = self.config
        # A belief no answer has cut since the last proposal (a Good it ignores) has the same Σ, bit
        # for bit: its eigendecomposition is kept rather than computed again.
        key = self.cov.tobytes()
        if self._eigh_cache is not None and self._eigh_cache[0] == key:
            eigval, eigvec = self._eigh_cache[1], self._eigh_cache[2]
        else:
            eigval, eigvec = np.linalg.eigh(self.cov)
            self._eigh_cache = (key, eigval, eigvec)
        eigval = np.maximum(eigval, 0.0)
        if cfg.resolution > 0:
            coarse = eigval[:, -1] < cfg.resolution**2
            if coarse.any():
                self._widen(coarse)
                eigval[coarse] *= cfg.widen**2
        root = eigvec * np.sqrt(eigval)[:, None, :]
        z = self.rng.standard_normal((self.runs, cfg.candidates, self.dim))
        drawn = self.mean[:, None, :] + cfg.candidate_spread * np.einsum("rij,rmj->rmi", root, z)
        cand = np.concatenate([self.mean[:, None, :], drawn], axis=1).clip(0.0, 1.0)
        n, c = bisector(self.reference[:, None, :], cand, self.metric)
        sigma_n = np.einsum("rij,rmj->rmi", self.cov, n)
        v = np.einsum("rmi,rmi->rm", n, sigma_n)
        usable = v > _MIN_CUT_VARIANCE
        every = usable.all()  # then the masks below select every entry
        v_safe = v if every else np.where(usable, v, 1.0)
        m = np.einsum("rmi,ri->rm", n, self.mean)
        score = self._score(cand, m, v_safe, c, _sum(sigma_n**2, axis=-1))
        score[:, 0] *= 1.0 + cfg.mean_bonus
        if not every:
            score = np.where(usable, score, -np.inf)
        best = np.argmax(score, axis=1)
        return cand[np.arange(self.runs), best]

    def _learn(self, attempts: np.ndarray, rewards: np.ndarray) -> None:
        cfg = self.config
        p = self.error_rate_estimate
        n, c = bisector(self.reference, attempts, self.metric)
        side = np.where(rewards == -1, -1.0, 1.0)  # orient the cut towards the answered side
        n, c = n * side[:, None], c * side
        sigma_n = np.einsum("rij,rj->ri", self.cov, n)
        v = np.einsum("ri,ri->r", n, sigma_n)
        cut = rewards != 1 if cfg.good == "ignore" else np.ones(len(rewards), dtype=bool)
        informative = cut & (v > _MIN_CUT_VARIANCE)
        every = informative.all()  # then the masks below select every entry
        v_safe = v if every else np.where(informative, v, 1.0)
        root_v = np.sqrt(v_safe)
        alpha = (np.einsum("ri,ri->r", n, self.mean) - c) / root_v
        shift, var = self._answer_moments(alpha, v_safe, attempts, informative, p, side)
        var = np.maximum(var, _MIN_VARIANCE_KEPT)
        gain_mean, gain_cov = shift / root_v, (var - 1.0) / v_safe
        if not every:
            gain_mean, gain_cov = np.where(informative, gain_mean, 0.0), np.where(informative, gain_cov, 0.0)
        self.mean = self.mean + sigma_n * gain_mean[:, None]
        self.cov = self.cov + np.einsum("ri,rj->rij", sigma_n, sigma_n) * gain_cov[:, None, None]
        self.cov = 0.5 * (self.cov + np.swapaxes(self.cov, 1, 2))
        self._revisit(n, c, informative)
        margin = cfg.mean_margin * np.sqrt(np.maximum(np.einsum("rii->ri", self.cov), 0.0))
        self.mean = self.mean.clip(-margin, 1.0 + margin)
        self.reference = attempts.copy() if cfg.reference == "attempt" else self.mean.clip(0.0, 1.0)
        self.goods += rewards == 1
        self.answers += 1.0

    # -- hooks of the noise-aware learner ---------------------------------------------------------
    def _widen(self, coarse: np.ndarray) -> None:
        """Widen the belief of the runs ``coarse`` (a boolean mask) by ``widen``."""
        self.cov[coarse] *= self.config.widen**2

    def _revisit(self, n: np.ndarray, c: np.ndarray, informative: np.ndarray) -> None:
        """After an answer's cut ``nᵀt > c`` (oriented to its side): nothing here; the noise-aware
        learner may refit its belief to every answer so far."""

    def _score(self, cand: np.ndarray, m: np.ndarray, v: np.ndarray, c: np.ndarray,
               sigma_n_sq: np.ndarray) -> np.ndarray:
        """Expected variance reduction of each candidate (exact comparisons, error rate from Goods)."""
        return expected_variance_reduction(m, v, c, sigma_n_sq, self.error_rate_estimate[:, None])

    def _answer_moments(self, alpha: np.ndarray, v: np.ndarray, attempts: np.ndarray,
                        informative: np.ndarray, p: np.ndarray,
                        side: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mean and variance of the standardised projection after the answers (exact comparisons;
        ``side`` is +1 for "closer", −1 for "not closer")."""
        shift, var, _ = side_moments(alpha, 0.5 * p / (1.0 - p))
        return shift, var


@dataclass(frozen=True)
class RobustBisectionConfig(GaussianBisectionConfig):
    """Parameters of :class:`RobustBisection`: those of :class:`GaussianBisectionConfig` and the
    comparison noise it starts from and estimates.

    Parameters
    ----------
    noise_absolute, noise_relative : float
        Prior noise of a perceived distance difference, ``σ = σ_a + σ_r h`` with ``h`` the mean of
        the two points' expected distances to the target (cube units; > 0; 0.02 and 0.1).
    noise_bounds : (float, float, float, float)
        ``σ_a`` in ``[b₀, b₁]`` and ``σ_r`` in ``[b₂, b₃]`` (all > 0).
    noise_rate : float
        Step of the online updates of ``log σ_a``, ``log σ_r`` and ``log b`` (> 0; 0.05).
    band : float
        Prior indifference band ``b`` (cube units, within ``band_bounds``; 0.01): a listener
        calls an attempt up to ``b`` farther than the reference "the same", not worse.
    band_bounds : (float, float)
        ``b`` in ``[b₀, b₁]`` (both > 0).
    refit_passes : int
        Passes of expectation propagation over every answer so far after each answer (≥ 0; 0, the
        learner's cut alone). :mod:`amd.algorithms.expectation`.
    refit_damping : float
        Damping ``δ`` of those passes, in ``(0, 1]`` (0.5).
    """

    noise_absolute: float = 0.02
    noise_relative: float = 0.1
    noise_bounds: tuple[float, float, float, float] = (1e-4, 0.3, 1e-3, 1.0)
    noise_rate: float = 0.05
    band: float = 0.01
    band_bounds: tuple[float, float] = (1e-4, 0.2)
    refit_passes: int = 0
    refit_damping: float = 0.5

    def __post_init__(self) -> None:
        super().__post_init__()
        lo_a, hi_a, lo_r, hi_r = (check_real(f"noise_bounds[{i}]", b, low=0.0, low_open=True)
                                  for i, b in enumerate(self.noise_bounds))
        check_real("noise_absolute", self.noise_absolute, low=lo_a, high=hi_a)
        check_real("noise_relative", self.noise_relative, low=lo_r, high=hi_r)
        check_real("noise_rate", self.noise_rate, low=0.0, low_open=True)
        lo_b, hi_b = (check_real(f"band_bounds[{i}]", b, low=0.0, low_open=True)
                      for i, b in enumerate(self.band_bounds))
        check_real("band", self.band, low=lo_b, high=hi_b)
        check_int("refit_passes", self.refit_passes, low=0)
        check_real("refit_damping", self.refit_damping, low=0.0, high=1.0, low_open=True)

    @classmethod
    def from_dict(cls, fields: dict[str, Any]) -> "RobustBisectionConfig":
        """Rebuild from :func:`dataclasses.asdict` (JSON turns the bounds into a list)."""
        fields = dict(fields)
        for key in ("noise_bounds", "band_bounds"):
            if key in fields:
                fields[key] = tuple(fields[key])
        return cls(**fields)


class RobustBisection(GaussianBisection):
    """Gaussian bisection for a teacher whose comparisons are noisy and who lapses (Chapter 10).

    The belief, the cuts and the choice of attempts are those of :class:`GaussianBisection`; what
    changes is the likelihood of an answer. A comparison of the attempt ``a`` with the reference
    ``x`` is heard through noise: the listener says "closer" with probability
    ``Φ((‖x − t‖ − ‖a − t‖)/σ)``, which near the belief is ``Φ((nᵀt − c)/κ)`` with ``κ = σ h`` and
    ``h`` the mean of the expected distances ``√(‖·− μ‖² + tr Σ)`` of ``x`` and ``a``; then the answer
    is on the wrong side with probability ``f`` (a lapse). Moments: :func:`probit_moments`.

    Both are estimated online from the answers' consistency, never from Goods (which it ignores, so
    it does not depend on what Good means):

    * ``f``: the expected number of flipped answers, each answer's responsibility
      ``f (1 − q) / (f + (1 − 2f) q)`` under the belief before it (``q = Φ(α)`` the probability of
      its side), plus the prior's ``w f₀`` (``f₀ = (p₀/2)/(1 − p₀/2)`` from ``error_prior``), over
      the relative answers plus ``w``; kept in ``[f_floor, FLIP_CEILING]`` (``f_floor`` from
      ``error_floor`` the same way);
    * ``σ = σ_a + σ_r h``: a step of ``noise_rate`` along the gradient of the answer's log evidence
      with respect to ``log σ_a`` and ``log σ_r`` (surprising answers widen σ, expected ones narrow
      it), kept in ``noise_bounds``.

    With ``refit_passes > 0`` every answer is kept as a site of expectation propagation and the belief
    is refitted to all of them after each answer (:class:`amd.algorithms.expectation.Sites`), so that
    a lapse contradicted by later answers loses its weight; the cube's configuration does (Chapter 13).

    Registered as ``"bisect-robust"``. Chapter 10.
    """

    name: ClassVar[str] = "bisect-robust"
    config_class: ClassVar[type] = RobustBisectionConfig
    _run_arrays: ClassVar[tuple[str, ...]] = (*GaussianBisection._run_arrays, "flips", "compared",
                                              "log_noise", "log_band")

    def __init__(self, dim: int, runs: int = 1, config: RobustBisectionConfig | None = None,
                 rng: np.random.Generator | int | None = None, start: Any = None) -> None:
        super().__init__(dim, runs, config, rng, start)
        cfg = self.config
        self.flips = np.zeros(self.runs)
        self.compared = np.zeros(self.runs)
        self.log_noise = np.tile(np.log([cfg.noise_absolute, cfg.noise_relative]), (self.runs, 1))
        self.log_band = np.full(self.runs, np.log(cfg.band))
        lo_a, hi_a, lo_r, hi_r = cfg.noise_bounds
        #: The bounds of ``log σ`` and ``log b`` (from the config, computed once).
        self._log_noise_bounds = (np.log([lo_a, lo_r]), np.log([hi_a, hi_r]))
        self._log_band_bounds = tuple(np.log(cfg.band_bounds))
        #: Every answer as a site of expectation propagation (``None`` unless ``refit_passes > 0``).
        self.sites: Sites | None = None
        if cfg.refit_passes > 0:
            precision = 1.0 / cfg.prior_scale**2
            self.sites = Sites(np.full(self.runs, precision), precision * self.mean)
        #: The probit scale and the band's shift of the offset of the last answer (for its site).
        self._last_site: tuple[np.ndarray, np.ndarray] | None = None

    def keep(self, mask: np.ndarray) -> None:
        if self.sites is not None:
            self.sites.keep(np.asarray(mask, dtype=bool))
        super().keep(mask)

    def _extra_state(self) -> dict[str, Any]:
        return {} if self.sites is None else self.sites.state()

    def _restore_extra(self, state: dict[str, Any]) -> None:
        if self.sites is not None:
            answers = int(self.answers.max()) if self.runs else 0
            self.sites = Sites.from_state(state, self.runs, self.dim, answers)

    def _widen(self, coarse: np.ndarray) -> None:
        super()._widen(coarse)
        if self.sites is not None:
            self.sites.forget(coarse, self.config.widen**2)

    def _revisit(self, n: np.ndarray, c: np.ndarray, informative: np.ndarray) -> None:
        if self.sites is None or self._last_site is None:
            return
        kappa, band_shift = self._last_site
        self.sites.add(n, c - band_shift, kappa, informative)
        self.mean, self.cov = self.sites.refit(self.flip_rate_estimate, self.config.refit_passes,
                                               self.config.refit_damping, _probit)

    @property
    def flip_rate_estimate(self) -> np.ndarray:
        """The probability ``f`` each run assumes that a relative answer is on the wrong side."""
        cfg = self.config
        prior, floor = (0.5 * p / (1.0 - 0.5 * p) for p in (cfg.error_prior, cfg.error_floor))
        rate = (self.flips + cfg.error_prior_weight * prior) / (self.compared + cfg.error_prior_weight)
        return rate.clip(floor, FLIP_CEILING)

    @property
    def noise_estimate(self) -> np.ndarray:
        """``(σ_a, σ_r)`` of each run, shape ``(runs, 2)``."""
        return np.exp(self.log_noise)

    def _trace(self) -> np.ndarray:
        """``tr Σ`` of each run (``tr GΣ`` with a metric), shape ``(runs,)``."""
        if self.metric is None:
            return np.einsum("rii->r", self.cov)
        return np.einsum("rij,rji->r", self.metric, self.cov)

    def _spread(self, points: np.ndarray, trace: np.ndarray | None = None) -> np.ndarray:
        """Expected distance ``√(‖y − μ‖² + tr Σ)`` to the target of points ``(runs, ..., D)``
        (``√(‖y − μ‖²_G + tr GΣ)`` with a metric); ``trace`` is :meth:`_trace` if known."""
        extra = (points.ndim - 2) * (None,)
        centred = points - self.mean[(slice(None), *extra, slice(None))]
        total = (self._trace() if trace is None else trace)[(slice(None), *extra)]
        if self.metric is None:
            return np.sqrt(_sum(centred**2, axis=-1) + np.maximum(total, 0.0))
        g = self.metric.reshape(self.metric.shape[:1] + (1,) * (points.ndim - 2) + self.metric.shape[1:])
        quad = np.einsum("...i,...ij,...j->...", centred, g, centred)
        return np.sqrt(np.maximum(quad, 0.0) + np.maximum(total, 0.0))

    def _kappa(self, candidates: np.ndarray,
               sigma: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Probit scale κ of comparing each candidate with the reference, and its parts
        (``sigma``: :attr:`noise_estimate` if known)."""
        trace = self._trace()
        sigma = self.noise_estimate if sigma is None else sigma
        if candidates.ndim == 3:
            h_ref = self._spread(self.reference, trace)[:, None]
            sigma = sigma[:, None, :]
        else:
            h_ref = self._spread(self.reference, trace)
        h = 0.5 * (h_ref + self._spread(candidates, trace))
        noise = sigma[..., 0] + sigma[..., 1] * h
        return noise * h, h, noise

    @property
    def band_estimate(self) -> np.ndarray:
        """The indifference band ``b`` each run assumes (cube units)."""
        return np.exp(self.log_band)

    def _score(self, cand: np.ndarray, m: np.ndarray, v: np.ndarray, c: np.ndarray,
               sigma_n_sq: np.ndarray) -> np.ndarray:
        kappa, h, _ = self._kappa(cand)
        shifted = c - self.band_estimate[:, None] * h
        return expected_probit_reduction(m, v, shifted, kappa, sigma_n_sq, self.flip_rate_estimate[:, None])

    def _answer_moments(self, alpha: np.ndarray, v: np.ndarray, attempts: np.ndarray,
                        informative: np.ndarray, p: np.ndarray,
                        side: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cfg = self.config
        sigma = self.noise_estimate
        kappa, h, noise = self._kappa(attempts, sigma)
        scale = np.sqrt(v + kappa**2)
        band = self.band_estimate
        a = (alpha * np.sqrt(v) + side * band * h) / scale
        f = self.flip_rate_estimate
        shift, var, evidence, q, pdf = _probit(a, np.sqrt(v) / scale, f)
        self._last_site = (kappa, side * band * h)
        # online estimates from the answer's consistency (the belief before it)
        self.flips += np.where(informative, f * (1.0 - q) / evidence, 0.0)
        self.compared += informative
        kept = 1.0 - 2.0 * f
        d_log_kappa = kept * pdf * (-a * kappa**2 / scale**2) / evidence
        parts = np.empty_like(sigma)  # np.stack([σ_a, σ_r h], axis=1)
        parts[:, 0] = sigma[:, 0]
        parts[:, 1] = sigma[:, 1] * h
        parts = parts / noise[:, None]
        step = cfg.noise_rate * np.where(informative, d_log_kappa, 0.0)[:, None] * parts
        self.log_noise = (self.log_noise + step).clip(*self._log_noise_bounds)
        d_log_band = kept * pdf * side * band * h / scale / evidence
        self.log_band = (self.log_band + cfg.noise_rate * np.where(informative, d_log_band, 0.0)).clip(
            *self._log_band_bounds)
        return shift, var
