"""DUDC: Direct Update on Direction Cosines with the reversible step size [JW03, Sec. 3].

An action is ``d·C'``: the direction cosines ``C`` (a unit vector) perturbed by EMMP
(:mod:`amd.core.emmp`), times the step size ``d``. After the teacher's reward ``r ∈ {+1, 0, −1}``

.. math::

    C \\leftarrow C + a\\, r\\, (C' - C), \\qquad a = 0.1 \\qquad \\text{[JW03, Eq. 1]}

and the *reversible step-size rule* (Sec. 3.3): a Good reward (the attempt is within the bound of
this step size) shrinks ``d`` and restarts EMMP; Bad rewards are counted and, when the count exceeds
the threshold ``T``, ``d`` grows again and EMMP restarts, so a false Good cannot freeze the search.

The paper leaves most of the mechanics unstated. :class:`DUDCConfig` makes each choice a named
field whose default is the specification adopted in Chapter 2 (it reproduces Table 1), and
:meth:`DUDCConfig.literal` is the paper read literally (the point always moves to the attempt, as in
Fig. 2, and ``C`` is never renormalised), which drifts into corners for ``D ≥ 5``.
Chapter 2, *Reversible step size and Table 1*.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from amd.core.emmp import TAU, perturb_checked, random_unit_vectors, unit_rows
from amd.core.learner import BatchedLearner, check_state_field
from amd.core.validation import check_choice, check_int, check_real
from amd.core.vectors import row_norms

__all__ = ["DUDCConfig", "DUDC", "BAD_COUNTER_RESETS", "T_COUNTS", "C_INITS"]

#: When the cumulative Bad counter is reset: only when d grows (adopted), also on Good, or never.
BAD_COUNTER_RESETS = ("growth", "good", "never")
#: How EMMP's age ``t`` is counted: iterations since the last restart (adopted), iterations since
#: the run began (never reset), or only the iterations whose attempt was kept (since the last restart).
T_COUNTS = ("restart", "run", "moves")
#: How ``C`` starts: a random unit vector at the start and at every restart (adopted); random at the
#: start and kept at restarts (only ``t`` restarts); or the diagonal ``(1, …, 1)/√D`` at the start and
#: random at restarts.
C_INITS = ("random", "keep", "diagonal")


@dataclass(frozen=True)
class DUDCConfig:
    """The DUDC learner's parameters; defaults are the adopted specification (Chapter 2).

    Parameters
    ----------
    learning_rate : float
        ``a`` in Eq. 1, in (0, 1]; paper: 0.1.
    tau : float
        Maturation constant τ of Eq. 2, > 0; paper: 40.
    d0 : float
        Initial step size, > 0 (unstated; adopted 4, larger than the cube's diagonal for D ≤ 10 so
        the first Goods come at once and ``d`` shrinks geometrically to the right scale).
    shrink : float
        Factor on ``d`` after Good, in (0, 1) (unstated; adopted 0.95; halving collapses at 25 % error).
    grow : float or None
        Factor on ``d`` when the Bad counter exceeds ``T``, > 1; ``None`` means ``1/shrink``.
    max_step_factor : float
        ``d`` never exceeds ``max_step_factor · d0`` (≥ 1; adopted 4).
    min_step_factor : float
        ``d`` never falls below ``min_step_factor · d0``, in (0, 1] (default 1e-9, a numerical
        guard, not part of the paper: without it a long run of Goods drives ``d`` into the
        subnormal numbers, where ``d / 0.95`` rounds back to ``d`` and the step can never grow
        again. Table 1's runs converge at ``d ≈ 0.2 d0`` at the smallest and never reach it).
    bad_threshold : int
        ``T``: ``d`` grows when the Bad count *exceeds* it (≥ 1; adopted 20).
    bad_counter_reset : {"growth", "good", "never"}
        When the Bad counter restarts from 0: only when ``d`` grows (adopted), also on every Good,
        or never (then every Bad after the first ``T`` grows ``d``).
    return_after_bad : bool
        After Bad, go back to the previous point (the attempt is not kept). Adopted True; the
        literal reading (Fig. 2: the end of one action is the start of the next) is False.
    renormalize : bool
        Renormalise ``C`` to unit length after Eq. 1 (adopted True; unstated in the paper).
    reversible : bool
        The reversible step-size rule of Sec. 3.3: ``d`` grows when the Bad count exceeds ``T``.
        With False, ``d`` only ever shrinks (the rule switched off, to show what it protects from).
    restart_on_good : bool
        A Good restarts EMMP (t = 0, new random ``C``) because ``d`` changed (Sec. 3: "the learning of
        the direction cosines starts afresh with every change in the step size").
    t_count : {"restart", "run", "moves"}
        How the age ``t`` of Eq. 2 is counted, see :data:`T_COUNTS` (adopted ``"restart"``).
    c_init : {"random", "keep", "diagonal"}
        How ``C`` starts and restarts, see :data:`C_INITS` (adopted ``"random"``).
    """

    learning_rate: float = 0.1
    tau: float = TAU
    d0: float = 4.0
    shrink: float = 0.95
    grow: float | None = None
    max_step_factor: float = 4.0
    min_step_factor: float = 1e-9
    bad_threshold: int = 20
    bad_counter_reset: str = "growth"
    return_after_bad: bool = True
    renormalize: bool = True
    reversible: bool = True
    restart_on_good: bool = True
    t_count: str = "restart"
    c_init: str = "random"

    def __post_init__(self) -> None:
        check_real("learning_rate", self.learning_rate, low=0.0, high=1.0, low_open=True)
        check_real("tau", self.tau, low=0.0, low_open=True)
        check_real("d0", self.d0, low=0.0, low_open=True)
        check_real("shrink", self.shrink, low=0.0, high=1.0, low_open=True, high_open=True)
        if self.grow is not None:
            check_real("grow", self.grow, low=1.0, low_open=True)
        check_real("max_step_factor", self.max_step_factor, low=1.0)
        check_real("min_step_factor", self.min_step_factor, low=0.0, high=1.0, low_open=True)
        check_int("bad_threshold", self.bad_threshold, low=1)
        check_choice("bad_counter_reset", self.bad_counter_reset, BAD_COUNTER_RESETS)
        check_choice("t_count", self.t_count, T_COUNTS)
        check_choice("c_init", self.c_init, C_INITS)
        for flag in ("return_after_bad", "renormalize", "reversible", "restart_on_good"):
            if not isinstance(getattr(self, flag), bool):
                raise TypeError(f"{flag} must be a bool")

    @property
    def step_bounds(self) -> tuple[float, float]:
        """``(min_step_factor · d0, max_step_factor · d0)``: the range ``d`` always stays in."""
        return self.min_step_factor * self.d0, self.max_step_factor * self.d0

    @property
    def grow_factor(self) -> float:
        """The factor actually applied when ``d`` grows."""
        return 1.0 / self.shrink if self.grow is None else float(self.grow)

    @classmethod
    def literal(cls, **overrides: Any) -> "DUDCConfig":
        """The paper read literally: the point always moves to the attempt, ``C`` not renormalised."""
        return cls(**{"return_after_bad": False, "renormalize": False, **overrides})


class DUDC(BatchedLearner):
    """Batched DUDC learner with EMMP and the reversible step size [JW03, Sec. 3.1–3.4].

    Parameters
    ----------
    dim : int
        Dimension ``D`` of the action space (the unit cube ``[0, 1]^D``).
    runs : int
        Number of independent runs held in the batch.
    config : DUDCConfig, optional
        Parameters; defaults to the adopted specification.
    rng : numpy.random.Generator or int, optional
        Random source (or a seed).
    start : array_like, optional
        Start point(s), shape ``(D,)`` or ``(runs, D)`` inside the cube; default the corner ``0``.

    Notes
    -----
    One iteration: ``propose`` draws ``C' = EMMP(C, t)`` and returns ``clip(p + d C', 0, 1)``; ``learn``
    applies Eq. 1 with the received reward, then (Good) shrinks ``d`` and restarts, or (Bad) counts
    and, past ``T``, grows ``d`` and restarts; ``d`` stays within :attr:`DUDCConfig.step_bounds`. ``t`` counts iterations since the last restart.
    """

    name: ClassVar[str] = "dudc"
    config_class: ClassVar[type] = DUDCConfig
    _run_arrays: ClassVar[tuple[str, ...]] = ("position", "c", "d", "t", "bad_count", "_c_prime")

    def __init__(self, dim: int, runs: int = 1, config: DUDCConfig | None = None,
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

    def _check_state(self) -> None:
        low, high = self.config.step_bounds
        check_state_field("position", self.position, low=0.0, high=1.0)
        check_state_field("d", self.d, low=low, high=high)
        check_state_field("t", self.t, low=0.0, integral=True)
        check_state_field("bad_count", self.bad_count, low=0)
        if self.config.renormalize and not np.allclose(np.linalg.norm(self.c, axis=1), 1.0,
                                                       rtol=0.0, atol=1e-9):
            raise ValueError("state field 'c' must hold unit vectors (‖C‖ = 1)")

    def _propose(self) -> np.ndarray:
        # t ≥ 0 by construction: the maturity κ(t) = ln(1 + t/τ) needs no check here (Eq. 2)
        self._c_prime = perturb_checked(self.c, np.log1p(self.t / self.config.tau), self.rng)
        # clip(p + d C', 0, 1) in one array (products and sums commute: the same doubles)
        attempt = self._c_prime * self.d[:, None]
        attempt += self.position
        np.maximum(attempt, 0.0, out=attempt)
        return np.minimum(attempt, 1.0, out=attempt)

    def _learn(self, attempts: np.ndarray, rewards: np.ndarray) -> None:
        cfg = self.config
        good = rewards == 1
        bad = rewards == -1
        moves = ~bad if cfg.return_after_bad else np.ones_like(bad)
        np.copyto(self.position, attempts, where=moves[:, None])
        self.moved_to_attempt = moves
        self.t += moves if cfg.t_count == "moves" else 1.0
        self.bad_count += bad
        n_good = np.count_nonzero(good)
        if n_good:  # Good: d shrinks (Sec. 3.3)
            if cfg.bad_counter_reset == "good":
                self.bad_count[good] = 0
            self.d = np.where(good, np.maximum(self.d * cfg.shrink, cfg.step_bounds[0]), self.d)
        # A reward is Good or Bad, never both: growth only ever follows Bad (and a count past T).
        grow = self.bad_count > cfg.bad_threshold if cfg.reversible else None
        n_grow = 0
        if grow is not None:
            grow &= bad
            n_grow = np.count_nonzero(grow)
        if n_grow:
            self.d = np.where(grow, np.minimum(self.d * cfg.grow_factor, cfg.step_bounds[1]), self.d)
            if cfg.bad_counter_reset != "never":
                self.bad_count[grow] = 0
            restart = grow | good if cfg.restart_on_good else grow
            n_restart = np.count_nonzero(restart)
        else:
            restart, n_restart = (good, n_good) if cfg.restart_on_good else (None, 0)
        if n_restart and cfg.t_count != "run":
            self.t[restart] = 0.0
        fresh = restart if n_restart and cfg.c_init != "keep" else None
        self._directions(rewards, fresh, n_restart if fresh is not None else 0)

    def _directions(self, rewards: np.ndarray, fresh: np.ndarray | None, k: int) -> None:
        """Eq. 1, ``C ← C + a r (C' − C)``, renormalised, and new random directions for the ``k``
        runs ``fresh`` (an EMMP restart, Sec. 3.3); ``C`` is updated in place.

        The draws are those of the specification: a new direction for each run whose update cancelled
        exactly (``‖C‖ = 0``, probability zero, but the stream must not depend on it), then one per
        restarted run. A restarted run's update cannot cancel unless ``a = ½`` (r = −1: ``‖(1 + a)C −
        aC'‖ ≥ 1``; r = +1: ``‖(1 − a)C + aC'‖ ≥ |1 − 2a|``, for the unit vectors ``C`` and ``C'``), so
        otherwise its new direction is drawn into ``C`` before the norms are taken and every row is
        divided by its norm at once (a row's norm is the same in any array).
        """
        cfg = self.config
        c = self.c
        delta = self._c_prime - c
        delta *= (cfg.learning_rate * rewards)[:, None]
        c += delta  # Eq. 1
        if not cfg.renormalize:
            if k:
                c[fresh] = random_unit_vectors(self.rng, k, self.dim)
            return
        if k and abs(cfg.learning_rate - 0.5) < 1e-6:  # a restarted run's update may cancel
            self._renormalise(c, None, 0)
            c[fresh] = random_unit_vectors(self.rng, k, self.dim)
            return
        if k:
            c[fresh] = self.rng.standard_normal((k, self.dim))
        self._renormalise(c, fresh, k)

    def _renormalise(self, c: np.ndarray, fresh: np.ndarray | None, k: int) -> None:
        """Divide each row of ``c`` by its norm in place; the ``k`` rows ``fresh`` hold normal draws
        (new directions). A row of ``c`` that cancelled (norm 0) takes a new direction, drawn before
        the ``fresh`` rows' in the specification: they come first in the stream, the rest follows."""
        norm = row_norms(c, keepdims=True)
        if np.count_nonzero(norm) == len(norm):
            c /= norm
            return
        zero = norm[:, 0] == 0
        cancelled = zero if fresh is None else zero & ~fresh
        n_cancelled = int(np.count_nonzero(cancelled))
        draws = c[fresh] if k else np.empty((0, self.dim))
        if n_cancelled:
            draws = np.concatenate([draws, self.rng.standard_normal((n_cancelled, self.dim))])
        norm[zero] = 1.0
        c /= norm
        c[cancelled] = unit_rows(draws[:n_cancelled])
        if k:
            c[fresh] = unit_rows(draws[n_cancelled:])
