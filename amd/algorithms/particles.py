"""A particle belief about what the teacher wants, practising by Thompson sampling (Chapter 11).

The learner holds, per run, ``P`` weighted particles ``s_i`` — guesses of the target in the
teacher's own units (``s = ln q / u`` for a physical quantity ``q`` heard on a logarithmic scale, so
that one unit is one just-noticeable step) — each with its own guess ``τ_i`` of the teacher's
"sounds right" radius. The answer ``r`` to the attempt ``a`` against the reference ``x`` (the
attempt before) has, for a particle, the likelihood of a teacher who hears each sound with noise
``σ``, says Good within ``τ``, calls a difference below the band ``b`` "the same" and lapses with
probability ``ℓ`` (replacing the answer by one of the two others):

.. math::

    d_a = \\lVert s_i - a \\rVert, \\quad d_x = \\lVert s_i - x \\rVert, \\qquad
    P_G = \\Phi\\Big(\\frac{\\tau_i - d_a}{\\sigma}\\Big), \\quad
    P_N = (1 - P_G)\\, \\Phi\\Big(\\frac{b - (d_a - d_x)}{\\sqrt 2\\, \\sigma}\\Big), \\quad
    P_B = 1 - P_G - P_N,

    w_i \\leftarrow w_i \\big[(1 - \\ell) P_r + \\tfrac{\\ell}{2} (1 - P_r)\\big].

The attempt with no attempt before (the first) is judged by its Good alone. The weights are those of
a sequential Monte Carlo filter: when the effective sample size ``1 / Σ w_i²`` falls below
``resample_below × P``, the particles are resampled (systematic) and moved by the shrinkage kernel of
Liu & West (2001), :math:`s \\leftarrow \\bar a\\, s + (1 - \\bar a)\\, \\bar s + h\\, L z + \\delta\\sqrt{k}\\, z'`, ``LLᵀ``
the particles' covariance, :math:`\\bar a = \\sqrt{1 - h^2}`, and ``k`` answers since they last moved:
the target may drift by ``δ = drift`` units per answer (a random walk), so the belief never becomes
certain beyond what the answers keep confirming. A fraction ``renewal`` of them is drawn afresh
from the prior.

**Practice and answer.** A practice attempt is one particle drawn by its weight (Thompson sampling,
Thompson 1933): the learner explores only as far as its own uncertainty reaches — a belief spread
over the whole space tries anything, a belief inside the teacher's "sounds right" region mostly
says something that sounds right. The *answer* (:attr:`ParticleBelief.answer`), what it says when
asked, is the weighted mean, without exploring.

**A teacher who changes their mind.** The evidence of each answer, ``Z = Σ w_i p(r | s_i)``, is
averaged over the last answers (weight ``surprise_rate``); when the average falls below ``surprise``
— answers the belief explains only as lapses, again and again — half the particles are drawn
afresh from the prior, and the belief searches again.

**Heard coordinates.** With a ``hearing`` map (an attribute, supplied by whoever makes the learner),
the distances ``d_a``, ``d_x`` are taken between the points as the teacher hears them,
``‖h(s_i) − h(a)‖``: where several settings sound alike, the belief spreads over all of them instead
of mistaking the teacher's region for a ball. The particles, attempts and answer stay settings.

**Physical coordinates.** The learner's points are the unit cube ``[0, 1]^D`` (the protocol of
:mod:`amd.core.learner`); ``bounds`` maps them linearly onto physical quantities ``q`` (e.g. the
formant frequencies of the mouth), ``log`` says the teacher hears them on a log scale, ``unit`` is
one unit of the teacher's distance on that scale, and ``gap`` keeps the quantities increasing (the
formants of a vowel are ordered). None of it names who the teacher is: the teaching layer supplies a
person's values (Chapter 11).

**Side by side.** :func:`propose_together` and :func:`learn_together` step several beliefs of one
config at once — a classroom's robots, each with its own belief and generator, in lockstep
(Chapter 11) — with every belief's numbers exactly those it would have alone: the arithmetic of all
of them is done on their stacked arrays, and each belief draws from its own generator, in order
(a single belief's :meth:`~amd.core.learner.BatchedLearner.learn` is the same code with one).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Sequence

import numpy as np

from amd.core.learner import BatchedLearner, check_state_field
from amd.core.validation import check_int, check_real

__all__ = ["ParticleConfig", "ParticleBelief", "systematic_resample", "answer_likelihood", "propose_together",
           "learn_together"]

_SQRT2 = np.sqrt(2.0)
_NDTR: list[Any] = []


def _ndtr(x: np.ndarray) -> np.ndarray:
    """``scipy.special.ndtr``, imported on first use (scipy is heavy)."""
    if not _NDTR:
        from scipy.special import ndtr

        _NDTR.append(ndtr)
    return _NDTR[0](x)


@dataclass(frozen=True)
class ParticleConfig:
    """Parameters of :class:`ParticleBelief` (module docstring).

    Parameters
    ----------
    particles : int
        Particles per run, ``P ≥ 16`` (512).
    bounds : tuple of (float, float), optional
        Physical ``(low, high)`` of each coordinate (``0 < low < high`` with ``log``); ``None``: the
        cube itself (then ``log`` must be off).
    log : bool
        Whether the teacher hears the physical quantities on a logarithmic scale (True).
    unit : float
        One unit of the teacher's distance, on that scale (> 0; 1).
    gap : float, optional
        Each physical coordinate at least ``gap`` above the previous one (≥ 0); ``None``: unordered.
    noise : float
        SD ``σ`` of one hearing, in units (> 0; 1).
    band : float
        Indifference band ``b`` in units (≥ 0; 1).
    lapse : float
        Lapse rate ``ℓ`` assumed, in ``[0, 2/3)`` (0.2).
    tolerance : (float, float)
        Range of the prior guesses of the Good radius ``τ``, log-uniform, in units (3, 3·2).
    resample_below : float
        Resample when the effective sample size falls below this fraction of ``P``, in (0, 1] (0.5).
    kernel : float
        Liu–West ``h`` in (0, 1) (0.2).
    drift : float
        SD of the target's random walk per answer, in units (≥ 0; 0.1).
    renewal : float
        Fraction of the particles drawn afresh from the prior at each resampling, in [0, 1) (0.01).
    surprise : float
        Mean evidence below which the belief searches again, in [0, 1) (0.2; 0 never).
    surprise_rate : float
        Weight of each new answer in that mean, in (0, 1] (0.2).
    practice_spread : float
        A practice attempt is ``s̄ + k (s_i − s̄)`` for the drawn particle ``s_i``, ``k`` in (0, 1]
        (1: plain Thompson sampling).
    """

    particles: int = 512
    bounds: tuple[tuple[float, float], ...] | None = None
    log: bool = True
    unit: float = 1.0
    gap: float | None = None
    noise: float = 1.0
    band: float = 1.0
    lapse: float = 0.2
    tolerance: tuple[float, float] = (3.0, 6.0)
    resample_below: float = 0.5
    kernel: float = 0.2
    drift: float = 0.1
    renewal: float = 0.01
    surprise: float = 0.2
    surprise_rate: float = 0.2
    practice_spread: float = 1.0

    def __post_init__(self) -> None:
        check_int("particles", self.particles, low=16)
        if self.bounds is not None:
            for k, (lo, hi) in enumerate(self.bounds):
                check_real(f"bounds[{k}][0]", lo, low=0.0, low_open=self.log)
                check_real(f"bounds[{k}][1]", hi, low=lo, low_open=True)
        elif self.log:
            raise ValueError("log=True needs physical bounds (the cube's 0 has no logarithm)")
        check_real("unit", self.unit, low=0.0, low_open=True)
        if self.gap is not None:
            check_real("gap", self.gap, low=0.0)
        check_real("noise", self.noise, low=0.0, low_open=True)
        check_real("band", self.band, low=0.0)
        check_real("lapse", self.lapse, low=0.0, high=2.0 / 3.0, high_open=True)
        lo, hi = self.tolerance
        check_real("tolerance[0]", lo, low=0.0, low_open=True)
        check_real("tolerance[1]", hi, low=lo)
        check_real("resample_below", self.resample_below, low=0.0, high=1.0, low_open=True)
        check_real("kernel", self.kernel, low=0.0, high=1.0, low_open=True, high_open=True)
        check_real("drift", self.drift, low=0.0)
        check_real("renewal", self.renewal, low=0.0, high=1.0, high_open=True)
        check_real("surprise", self.surprise, low=0.0, high=1.0, high_open=True)
        check_real("surprise_rate", self.surprise_rate, low=0.0, high=1.0, low_open=True)
        check_real("practice_spread", self.practice_spread, low=0.0, high=1.0, low_open=True)

    @classmethod
    def from_dict(cls, fields: dict[str, Any]) -> "ParticleConfig":
        """Rebuild from :func:`dataclasses.asdict` (JSON turns tuples into lists)."""
        fields = dict(fields)
        if fields.get("bounds") is not None:
            fields["bounds"] = tuple(tuple(b) for b in fields["bounds"])
        if "tolerance" in fields:
            fields["tolerance"] = tuple(fields["tolerance"])
        return cls(**fields)


def answer_likelihood(d_attempt: np.ndarray, d_reference: np.ndarray, tolerance: np.ndarray,
                      rewards: np.ndarray, has_reference: np.ndarray, noise: float, band: float,
                      lapse: float) -> np.ndarray:
    """``p(r | s)`` of the module docstring for distances ``(runs, P)`` and rewards ``(runs,)``."""
    p_good = _ndtr((tolerance - d_attempt) / noise)
    closer = _ndtr((band - (d_attempt - d_reference)) / (_SQRT2 * noise))
    closer = np.where(has_reference[:, None], closer, 0.5)
    p_none = (1.0 - p_good) * closer
    r = rewards[:, None]
    p_true = np.where(r == 1, p_good, np.where(r == 0, p_none, 1.0 - p_good - p_none))
    return (1.0 - lapse) * p_true + 0.5 * lapse * (1.0 - p_true)


def systematic_resample(weights: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Indices ``(runs, P)`` of systematic resampling of normalised ``weights`` ``(runs, P)``, one
    uniform offset ``u`` in [0, 1) per run (Kitagawa 1996)."""
    runs, n = weights.shape
    cum = np.cumsum(weights, axis=1)
    cum[:, -1] = 1.0
    positions = (u[:, None] + np.arange(n)[None, :]) / n
    offset = np.arange(runs)[:, None]
    idx = np.searchsorted((cum + offset).ravel(), (positions + offset).ravel(), side="right")
    return (idx.reshape(runs, n) - offset * n).clip(0, n - 1)


class ParticleBelief(BatchedLearner):
    """Batched learner: a particle belief about the target, practising by Thompson sampling.

    Parameters
    ----------
    dim : int
        Dimension ``D`` of the cube.
    runs : int
        Independent runs.
    config : ParticleConfig, optional
        Parameters.
    rng : numpy.random.Generator or int, optional
        Random source.
    start : array_like, optional
        The reference of the first attempt (``(D,)`` or ``(runs, D)``): what the learner said
        before; the first answer of a run is read by its Good alone. Default the cube's centre.

    Notes
    -----
    ``point`` is the reference (the attempt before); :attr:`answer` is the belief's mean, what it
    says when asked; :attr:`spread` its uncertainty in the teacher's units. Registered as
    ``"particles"``. Chapter 11, *Raising the robot*.
    """

    name: ClassVar[str] = "particles"
    config_class: ClassVar[type] = ParticleConfig
    _run_arrays: ClassVar[tuple[str, ...]] = ("particles", "log_tolerance", "log_weights", "reference",
                                              "has_reference", "evidence", "answers", "renewals", "unmoved")

    def __init__(self, dim: int, runs: int = 1, config: ParticleConfig | None = None,
                 rng: np.random.Generator | int | None = None, start: Any = None) -> None:
        super().__init__(dim, runs, config, rng)
        cfg = self.config
        if cfg.bounds is not None and len(cfg.bounds) != self.dim:
            raise ValueError(f"config.bounds must give {self.dim} (low, high) pairs, got {len(cfg.bounds)}")
        self._low = np.array([b[0] for b in cfg.bounds]) if cfg.bounds else np.zeros(self.dim)
        self._high = np.array([b[1] for b in cfg.bounds]) if cfg.bounds else np.ones(self.dim)
        self._s_low, self._s_high = self._heard(self._low), self._heard(self._high)
        self.reference = self.start_points(np.full(self.dim, 0.5) if start is None else start)
        self.has_reference = np.zeros(self.runs, dtype=bool)
        self.particles = self._prior((self.runs, cfg.particles))
        lo, hi = np.log(cfg.tolerance)
        self.log_tolerance = self.rng.uniform(lo, hi, (self.runs, cfg.particles))
        self.log_weights = np.full((self.runs, cfg.particles), -np.log(cfg.particles))
        #: Running mean of the evidence of the answers (starts at the neutral 1/3).
        self.evidence = np.full(self.runs, 1.0 / 3.0)
        self.answers = np.zeros(self.runs)
        #: How often each run's belief searched again (surprise).
        self.renewals = np.zeros(self.runs)
        #: How the teacher hears a point given in the teacher's units: a map ``(..., D)`` → ``(..., D)``
        #: in the same units (``None``: as it is set). Not part of the state: whoever makes the
        #: learner supplies it (the robot, its own voice's map, Chapter 11).
        self.hearing: Any = None
        self._heard_particles: np.ndarray | None = None
        self._heard_of: np.ndarray | None = None
        #: Answers since the particles last moved: the drift they have not yet been given.
        self.unmoved = np.zeros(self.runs)

    # -- coordinates ----------------------------------------------------------------------------
    def _heard(self, q: np.ndarray) -> np.ndarray:
        """Physical quantities to the teacher's units."""
        return (np.log(q) if self.config.log else np.asarray(q, dtype=float)) / self.config.unit

    def _physical(self, s: np.ndarray) -> np.ndarray:
        v = s * self.config.unit
        return np.exp(v) if self.config.log else v

    def to_heard(self, points: Any) -> np.ndarray:
        """Cube points ``(..., D)`` in the teacher's units."""
        x = np.asarray(points, dtype=float)
        return self._heard(self._low + x * (self._high - self._low))

    def to_cube(self, s: np.ndarray) -> np.ndarray:
        """The teacher's units back to the cube (clipped into it)."""
        return ((self._physical(s) - self._low) / (self._high - self._low)).clip(0.0, 1.0)

    def _ordered(self, s: np.ndarray) -> np.ndarray:
        """Which particles keep their physical coordinates ``gap`` apart and increasing."""
        if self.config.gap is None:
            return np.ones(s.shape[:-1], dtype=bool)
        q = self._physical(s)
        return np.all(np.diff(q, axis=-1) >= self.config.gap, axis=-1)

    def _prior(self, shape: tuple[int, ...]) -> np.ndarray:
        """Draws of the prior: uniform in the teacher's units within the bounds, ordered."""
        out = self.rng.uniform(self._s_low, self._s_high, shape + (self.dim,))
        bad = ~self._ordered(out)
        for _ in range(200):
            if not bad.any():
                return out
            out[bad] = self.rng.uniform(self._s_low, self._s_high, (int(bad.sum()), self.dim))
            bad = ~self._ordered(out)
        raise ValueError("config.bounds and config.gap leave (almost) no ordered point to draw")

    # -- what the learner says ------------------------------------------------------------------
    @property
    def weights(self) -> np.ndarray:
        """Normalised particle weights, ``(runs, P)``."""
        w = np.exp(self.log_weights - self.log_weights.max(axis=1, keepdims=True))
        return w / w.sum(axis=1, keepdims=True)

    @property
    def point(self) -> np.ndarray:
        return self.reference.copy()

    @property
    def answer(self) -> np.ndarray:
        """What each run says when asked: the belief's weighted mean, in the cube ``(runs, D)``."""
        mean = np.einsum("rp,rpd->rd", self.weights, self.particles)
        return self.to_cube(mean)

    @property
    def spread(self) -> np.ndarray:
        """The belief's spread ``√tr Cov`` per run, in the teacher's units."""
        w = self.weights
        mean = np.einsum("rp,rpd->rd", w, self.particles)
        return np.sqrt(np.einsum("rp,rpd->r", w, (self.particles - mean[:, None]) ** 2))

    def set_reference(self, points: Any) -> None:
        """Tell the learner what the teacher last heard from it (e.g. an attempt of another state):
        the next attempt is compared with it."""
        x = np.asarray(points, dtype=float)
        self.reference = np.broadcast_to(x, (self.runs, self.dim)).clip(0.0, 1.0).copy()
        self.has_reference[:] = True

    def _propose(self) -> np.ndarray:
        return _propose_together([self])

    # -- learning -------------------------------------------------------------------------------
    def _learn(self, attempts: np.ndarray, rewards: np.ndarray) -> None:
        _learn_together([self], attempts, rewards)

    def renew(self, fraction: float) -> None:
        """Resample every run's belief and draw ``fraction`` of its particles afresh from the prior:
        a belief borrowed from a similar situation, kept open to being another one (Chapter 11)."""
        fraction = check_real("fraction", fraction, low=0.0, high=1.0)
        every = np.ones(self.runs, dtype=bool)
        self._resample(every, self.weights, np.full(self.runs, fraction))
        self.evidence[:] = 1.0 / 3.0

    def _resample(self, runs: np.ndarray, w: np.ndarray, renew: np.ndarray) -> None:
        """Resample the runs ``runs`` (mask), move them by the Liu–West kernel, renew a fraction."""
        cfg = self.config
        n = cfg.particles
        idx = systematic_resample(w, self.rng.random(len(w)))
        rows = np.flatnonzero(runs)[:, None]
        s = self.particles[rows, idx]
        t = self.log_tolerance[rows, idx]
        h = cfg.kernel
        shrink = np.sqrt(1.0 - h**2)
        mean = s.mean(axis=1, keepdims=True)
        centred = s - mean
        cov = np.einsum("rpi,rpj->rij", centred, centred) / n + 1e-12 * np.eye(self.dim)
        root = np.linalg.cholesky(cov)
        # the kernel, and the random walk of the target over the answers since the particles last moved
        walk = self.config.drift * np.sqrt(self.unmoved[runs])[:, None, None]
        z = self.rng.standard_normal((2,) + s.shape)
        moved = shrink * s + (1.0 - shrink) * mean + h * np.einsum("rij,rpj->rpi", root, z[0]) + walk * z[1]
        t_mean = t.mean(axis=1, keepdims=True)
        t_sd = t.std(axis=1, keepdims=True)
        lo, hi = np.log(cfg.tolerance)
        t = (shrink * t + (1.0 - shrink) * t_mean + h * t_sd * self.rng.standard_normal(t.shape)).clip(lo, hi)
        fresh = self.rng.random(s.shape[:2]) < renew[:, None]
        if fresh.any():
            s_prior = self._prior((int(fresh.sum()),))
            moved[fresh] = s_prior
            s[fresh] = s_prior
            t[fresh] = self.rng.uniform(lo, hi, int(fresh.sum()))
        keep = self._inside(moved)
        s = np.where(keep[..., None], moved, s)
        full_p = self.particles.copy()
        full_p[runs] = s
        self.particles = full_p
        full_t = self.log_tolerance.copy()
        full_t[runs] = t
        self.log_tolerance = full_t
        self.log_weights[runs] = -np.log(n)
        self.unmoved[runs] = 0.0

    def _inside(self, s: np.ndarray) -> np.ndarray:
        return np.all((s >= self._s_low) & (s <= self._s_high), axis=-1) & self._ordered(s)

    def inside(self, s: Any) -> np.ndarray:
        """Whether points ``(..., D)`` in the teacher's units lie within the bounds, ordered."""
        return self._inside(np.asarray(s, dtype=float))

    @property
    def physical_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The physical ``(low, high)`` of each coordinate (copies)."""
        return self._low.copy(), self._high.copy()

    def set_particles(self, particles: Any) -> None:
        """Replace every run's particles ``(runs, P, D)`` (teacher's units, each :meth:`inside`), with
        equal weights and a fresh evidence: a belief given from elsewhere (e.g. imitation by ear,
        Chapter 12). The guesses of the Good radius and the reference stay."""
        s = np.array(particles, dtype=float)
        if s.shape != self.particles.shape:
            raise ValueError(f"particles must have shape {self.particles.shape}, got {s.shape}")
        if not np.all(self._inside(s)):
            raise ValueError("particles must lie within the bounds, ordered")
        self.particles = s
        self.log_weights = np.full(s.shape[:2], -np.log(s.shape[1]))
        self.evidence = np.full(self.runs, 1.0 / 3.0)
        self.unmoved = np.zeros(self.runs)

    # -- state ----------------------------------------------------------------------------------
    def _check_state(self) -> None:
        cfg = self.config
        if self.particles.shape != (self.runs, cfg.particles, self.dim):
            raise ValueError("state field 'particles' has the wrong shape")
        check_state_field("reference", self.reference, low=0.0, high=1.0)
        lo, hi = np.log(cfg.tolerance)
        check_state_field("log_tolerance", self.log_tolerance, low=lo - 1e-9, high=hi + 1e-9)
        check_state_field("log_weights", self.log_weights, high=1e-9)
        check_state_field("evidence", self.evidence, low=0.0, high=1.0)
        check_state_field("answers", self.answers, low=0.0, integral=True)
        check_state_field("renewals", self.renewals, low=0.0, integral=True)
        check_state_field("unmoved", self.unmoved, low=0.0, integral=True)
        if not np.all(self._inside(self.particles)):
            raise ValueError("state field 'particles' must lie within the bounds, ordered")


# -- beliefs side by side ---------------------------------------------------------------------------
def _normalised(log_weights: np.ndarray) -> np.ndarray:
    """:attr:`ParticleBelief.weights` of log-weights ``(runs, P)``."""
    w = np.exp(log_weights - log_weights.max(axis=1, keepdims=True))
    return w / w.sum(axis=1, keepdims=True)


def _stacked(learners: Sequence[ParticleBelief], name: str) -> np.ndarray:
    arrays = [getattr(lrn, name) for lrn in learners]
    return arrays[0] if len(arrays) == 1 else np.concatenate(arrays)


def _rows(learners: Sequence[ParticleBelief]) -> list[slice]:
    ends = np.cumsum([lrn.runs for lrn in learners]).tolist()
    return [slice(end - lrn.runs, end) for lrn, end in zip(learners, ends)]


def _check_together(learners: Sequence[ParticleBelief], pending: bool) -> None:
    first = learners[0]
    for lrn in learners:
        if not isinstance(lrn, ParticleBelief):
            raise TypeError(f"learners must be ParticleBeliefs, got {type(lrn).__name__}")
        if lrn.config != first.config or lrn.dim != first.dim or lrn.hearing is not first.hearing:
            raise ValueError("beliefs side by side must share their config, dimension and hearing")
        if (lrn._pending is not None) != pending:
            raise RuntimeError("learn_together needs every belief's pending attempt" if pending else
                               "propose_together: a belief's attempt awaits its reward")


def _propose_together(learners: Sequence[ParticleBelief]) -> np.ndarray:
    """The practice attempts ``(runs, D)`` of beliefs of one config, stacked (module docstring): each
    draws its uniform from its own generator, in order."""
    first = learners[0]
    w, particles = _normalised(_stacked(learners, "log_weights")), _stacked(learners, "particles")
    cum = np.cumsum(w, axis=1)
    u = np.concatenate([lrn.rng.random(lrn.runs) for lrn in learners])
    idx = np.minimum((cum < u[:, None]).sum(axis=1), cum.shape[1] - 1)
    drawn = particles[np.arange(len(u)), idx]
    k = first.config.practice_spread
    if k < 1.0:
        mean = np.einsum("rp,rpd->rd", w, particles)
        drawn = mean + k * (drawn - mean)
    return first.to_cube(drawn)


def _learn_together(learners: Sequence[ParticleBelief], attempts: np.ndarray, rewards: np.ndarray) -> None:
    """:meth:`ParticleBelief.learn` of beliefs of one config side by side: the answers' likelihood
    of every belief at once, then each belief resamples alone (with its own generator, in order)."""
    first, cfg = learners[0], learners[0].config
    a = first.to_heard(attempts)[:, None, :]
    x = first.to_heard(_stacked(learners, "reference"))[:, None, :]
    if first.hearing is not None:  # distances between the sounds as heard, not as set
        for lrn in learners:
            if lrn._heard_of is not lrn.particles:  # the particles moved since they were last heard
                lrn._heard_particles, lrn._heard_of = lrn.hearing(lrn.particles), lrn.particles
        s = _stacked(learners, "_heard_particles")
        a, x = np.split(first.hearing(np.concatenate([a, x], axis=1)), 2, axis=1)
    else:
        s = _stacked(learners, "particles")
    d_a = np.sqrt(np.sum((s - a) ** 2, axis=-1))
    d_x = np.sqrt(np.sum((s - x) ** 2, axis=-1))
    like = answer_likelihood(d_a, d_x, np.exp(_stacked(learners, "log_tolerance")), rewards,
                             _stacked(learners, "has_reference"), cfg.noise, cfg.band, cfg.lapse)
    log_weights = _stacked(learners, "log_weights")
    evidence = np.einsum("rp,rp->r", _normalised(log_weights), like)
    evidence = (1.0 - cfg.surprise_rate) * _stacked(learners, "evidence") + cfg.surprise_rate * evidence
    log_weights = log_weights + np.log(like)
    log_weights -= log_weights.max(axis=1, keepdims=True)
    w = _normalised(log_weights)
    ess = 1.0 / np.sum(w**2, axis=1)
    surprised = evidence < cfg.surprise
    due = (ess < cfg.resample_below * cfg.particles) | surprised
    single = len(learners) == 1
    for lrn, rows in zip(learners, _rows(learners)):
        lrn.evidence = evidence if single else evidence[rows].copy()
        lrn.log_weights = log_weights if single else log_weights[rows].copy()
        lrn.reference = attempts.copy() if single else attempts[rows].copy()
        lrn.has_reference[:] = True
        lrn.answers += 1.0
        lrn.unmoved += 1.0
        if due[rows].any():
            lrn._resample(due[rows], w[rows][due[rows]], np.where(surprised[rows][due[rows]], 0.5, cfg.renewal))
        if surprised[rows].any():
            lrn.evidence[surprised[rows]] = 1.0 / 3.0
            lrn.renewals += surprised[rows]


def propose_together(learners: Sequence[ParticleBelief]) -> list[np.ndarray]:
    """:meth:`~amd.core.learner.BatchedLearner.propose` of several beliefs of one config (and
    hearing) at once, each attempt ``(runs, D)`` exactly the one it would make alone — each belief
    draws from its own generator, in the order given (Chapter 11: a classroom's robots in lockstep)."""
    if not learners:
        return []
    _check_together(learners, pending=False)
    attempts = _propose_together(learners)
    out = []
    for lrn, rows in zip(learners, _rows(learners)):
        lrn._pending = attempts[rows].copy()
        out.append(lrn._pending.copy())
    return out


def learn_together(learners: Sequence[ParticleBelief], rewards: Any) -> None:
    """:meth:`~amd.core.learner.BatchedLearner.learn` of several beliefs of one config at once:
    ``rewards`` ``(total runs,)`` in ``{-1, 0, 1}``, the beliefs' runs in the order given; each belief
    ends exactly as it would alone."""
    if not learners:
        return
    _check_together(learners, pending=True)
    r = np.asarray(rewards)
    total = sum(lrn.runs for lrn in learners)
    if r.shape != (total,) or r.dtype.kind not in "iu" or not ((r >= -1) & (r <= 1)).all():
        raise ValueError(f"rewards must be {total} whole numbers, each -1, 0 or 1")
    attempts = np.concatenate([lrn._pending for lrn in learners])
    for lrn in learners:
        lrn._pending = None
    _learn_together(learners, attempts, r.astype(np.int64))
