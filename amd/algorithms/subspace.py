"""Searching only what the teacher can judge: any learner in a subspace of the action space (Chapter 10).

A listener judges F1–F3 [JW03, Sec. 5.1: f1–f4 are the tract's natural frequencies]; f4 and the five
areas and flows barely change what it hears, so a learner that searches all ten HL parameters
pays for directions no answer can tell apart. :class:`Subspace` lets any learner of the registry
search only the coordinates ``dims`` of the cube and holds the others at ``held``:

.. math:: x = E(y), \\qquad x_i = y_{k} \\ (i = \\text{dims}_k), \\qquad x_i = h_i \\ (\\text{otherwise}),

so the inner learner of dimension ``len(dims)`` proposes ``y`` and the teacher hears ``E(y)``. The
embedding is an isometry on the searched coordinates: step lengths and distances keep their meaning.

**Ordered coordinates.** The mouth sorts its formants (:func:`amd.speech.mouth.from_normalized`), so
every posture with ``f2 < f1`` or ``f3 < f2`` sounds like an ordered one elsewhere in the cube: the
plain subspace holds mirror images of every vowel, and a learner can settle in a mirror that sounds
close but never right (Chapter 10 shows it). With ``ranges`` (the physical ``(low, high)`` of each
searched coordinate that must increase, ``None`` for one that need not) and ``gap``, the inner
coordinates ``u ∈ [0, 1]^k`` parametrise only ordered postures, each ordered quantity within what the
previous one leaves:

.. math:: q_1 = l_1 + u_1 (h_1 - l_1), \\qquad q_k = L_k + u_k (h_k - L_k), \\quad
          L_k = \\max(l_k, q_{k-1} + \\text{gap}),

and ``y_k = (q_k − l_k)/(h_k − l_k)`` (continuous, monotone in each ``u_k``, one-to-one onto the
ordered postures; no longer an isometry). With ``log`` (the default) the ordered quantities are
interpolated on a logarithmic scale, :math:`\\ln q_k = \\ln L_k + u_k (\\ln h_k - \\ln L_k)`: a
difference limen is a fixed fraction of a formant's frequency (Chapter 10), so equal steps of ``u``
sound about equally large for every formant (a choice: the learner is told its parameters are
frequencies).

**Heard metric.** Even so a unit of ``u`` is not equally audible along every coordinate: ``f3``'s
range starts above ``f2``, so for /e/ or /i/ a step of ``u₃`` moves F3 by about a third of the log-frequency
the same step moves F1 or F2, and a learner that compares Euclidean distances in ``u`` reads answers
about F3 as if they were as sharp as those about F2: its belief narrows along ``u₃`` below what the
listener can tell, and it may settle with F3 audibly off (Fig. 9 by ear, Chapter 10). With ``metric`` (the physical bounds of each
searched coordinate that is a frequency) the inner learner, if it can use
one (the Gaussian bisections), is told before every proposal and update the local metric of
log-frequency at its reference point, :math:`G = J^\\top J`, :math:`J = \\partial \\ln q / \\partial u`
(a coordinate that is not a frequency counts in cube units): a difference limen is a fixed fraction of
a frequency, so ``‖·‖_G`` is about proportional to the distance a listener hears (a choice too: the
learner is told its parameters are frequencies and that hearing is logarithmic, not the listener's
limens or template).

Nothing here knows what a listener hears: the searched coordinates, the held point, the ordered
ranges and the frequencies are the configuration's. The audible subspace (f0–f3 of the HL vector,
a neutral vowel held) is stated once, in the speech layer (``amd.speech.audible``), and the
configuration each use gives a learner is resolved by the teaching layer (``amd.teaching.person``).

:func:`in_subspace` makes the subspace version of a learner class; the registry lists the versions
it offers (``"<name>-audible"``). Chapter 10.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from amd.core.learner import BatchedLearner
from amd.core.validation import check_int, check_real

__all__ = ["SubspaceConfig", "Subspace", "in_subspace"]

#: Step of the central differences of the heard metric's Jacobian (inner units).
_METRIC_STEP = 1e-6


@dataclass(frozen=True)
class SubspaceConfig:
    """Parameters of a :class:`Subspace` learner.

    Parameters
    ----------
    dims : tuple of int
        The searched coordinates (distinct, increasing, at least one).
    held : tuple of float
        A point of the cube: the values of the coordinates not searched (its ``dims`` entries are
        unused: the searched coordinates start where the learner is started).
    inner : optional
        The inner learner's configuration (``None``: its class default).
    ranges : tuple of (float, float) or None, optional
        Physical ``(low, high)`` of each searched coordinate that must increase (``None`` for one
        that need not): search ordered postures only (module docstring); default ``None``: embed the
        coordinates as they are.
    gap : float
        Least difference between consecutive ordered quantities (≥ 0, physical units; default 0).
    log : bool
        Interpolate the ordered quantities on a logarithmic scale (their lows must be > 0; default).
    metric : tuple of (float, float) or None, optional
        Physical ``(low, high)`` (> 0) of each searched coordinate that is a frequency, ``None`` for one
        that is not: tell the inner learner the log-frequency metric at its reference point (module
        docstring; the coordinates map linearly onto these bounds, so an ordered coordinate's must be its
        ``ranges`` entry). Default ``None``: no metric (the inner learner compares in ``u``).
    """

    dims: tuple[int, ...]
    held: tuple[float, ...]
    inner: Any = None
    ranges: tuple[tuple[float, float] | None, ...] | None = None
    gap: float = 0.0
    log: bool = True
    metric: tuple[tuple[float, float] | None, ...] | None = None

    def __post_init__(self) -> None:
        dims = tuple(self.dims)
        if not dims or any(check_int(f"dims[{k}]", d, low=0) < 0 for k, d in enumerate(dims)):
            raise ValueError("dims must list at least one coordinate")
        if list(dims) != sorted(set(dims)):
            raise ValueError(f"dims must be distinct and increasing, got {dims}")
        for k, h in enumerate(self.held):
            check_real(f"held[{k}]", h, low=0.0, high=1.0)
        if dims[-1] >= len(self.held):
            raise ValueError(f"dims must be below the length of held ({len(self.held)}), got {dims}")
        check_real("gap", self.gap, low=0.0)
        if not isinstance(self.log, bool):
            raise TypeError("log must be a bool")
        if self.ranges is not None:
            if len(self.ranges) != len(dims):
                raise ValueError(f"ranges must give one (low, high) per searched coordinate ({len(dims)})")
            previous = None
            for k, r in enumerate(self.ranges):
                if r is None:
                    continue
                lo, hi = r
                check_real(f"ranges[{k}][1]", hi, low=check_real(f"ranges[{k}][0]", lo,
                                                                 low=0.0, low_open=self.log), low_open=True)
                if previous is not None and previous + self.gap > hi:
                    raise ValueError(f"ranges[{k}]: the high end must leave room for the gap above the "
                                     "previous ordered coordinate's high end")
                previous = hi
        if self.metric is not None:
            if len(self.metric) != len(dims):
                raise ValueError(f"metric must give one (low, high) or None per searched coordinate ({len(dims)})")
            for k, b in enumerate(self.metric):
                if b is None:
                    continue
                lo, hi = b
                check_real(f"metric[{k}][1]", hi, low=check_real(f"metric[{k}][0]", lo, low=0.0, low_open=True),
                           low_open=True)
                ordered = None if self.ranges is None else self.ranges[k]
                if ordered is not None and tuple(ordered) != (lo, hi):
                    raise ValueError(f"metric[{k}] must equal ranges[{k}] {tuple(ordered)} (the coordinate's "
                                     f"physical bounds), got {(lo, hi)}")


class Subspace(BatchedLearner):
    """A learner of the registry that searches only ``config.dims`` (module docstring).

    Subclasses set ``inner_class`` (:func:`in_subspace`). ``point``, ``step_length``, ``keep``,
    ``state`` / ``from_state`` follow the inner learner; ``dim`` must equal ``len(config.held)``. A
    subspace has no default: ``config`` names its coordinates (the audible subspace of Chapter 10 is
    a fact of the speech layer, which builds its configurations).
    """

    name: ClassVar[str] = "subspace"
    config_class: ClassVar[type] = SubspaceConfig
    inner_class: ClassVar[type] = BatchedLearner

    def __init__(self, dim: int, runs: int = 1, config: SubspaceConfig | None = None,
                 rng: np.random.Generator | int | None = None, start: Any = None) -> None:
        if config is None:
            raise ValueError(f"config must be a SubspaceConfig naming the searched dims and the held point: "
                             f"{type(self).__name__} has no default subspace")
        super().__init__(dim, runs, config, rng)
        cfg = self.config
        if self.dim != len(cfg.held):
            raise ValueError(f"dim must be {len(cfg.held)} (the length of held), got {self.dim}")
        self.dims = np.array(cfg.dims, dtype=np.int64)
        self.held = np.array(cfg.held, dtype=float)
        inner_config = self.inner_class.config_class() if cfg.inner is None else cfg.inner
        self.inner = self.inner_class(len(self.dims), self.runs, inner_config, rng=self.rng,
                                      start=self.to_inner(self.start_points(start)[:, self.dims]))
        self._check_metric()

    def _check_metric(self) -> None:
        if self.config.metric is not None and not hasattr(self.inner, "metric"):
            raise ValueError(f"metric needs an inner learner that compares in a metric (the Gaussian "
                             f"bisections), not {self.inner_class.__name__}")

    def from_inner(self, u: np.ndarray) -> np.ndarray:
        """The searched coordinates ``y`` (cube units) of inner points ``u`` (module docstring)."""
        cfg = self.config
        if cfg.ranges is None:
            return u
        y = u.copy()
        previous = np.full(len(u), -np.inf)
        for k, r in enumerate(cfg.ranges):
            if r is None:
                continue
            lo, hi = r
            floor = np.maximum(lo, previous + cfg.gap)
            if cfg.log:
                q = floor * np.exp(u[:, k] * np.log(hi / floor))
            else:
                q = floor + u[:, k] * (hi - floor)
            y[:, k] = (q - lo) / (hi - lo)
            previous = q
        return np.clip(y, 0.0, 1.0)

    def to_inner(self, y: np.ndarray) -> np.ndarray:
        """Inner points of searched coordinates ``y`` (the inverse of :meth:`from_inner` on ordered
        postures; an unordered one is first raised to order, as the mouth does)."""
        cfg = self.config
        if cfg.ranges is None:
            return y
        u = y.copy()
        previous = np.full(len(y), -np.inf)
        for k, r in enumerate(cfg.ranges):
            if r is None:
                continue
            lo, hi = r
            floor = np.maximum(lo, previous + cfg.gap)
            q = np.maximum(lo + y[:, k] * (hi - lo), floor)
            u[:, k] = np.log(q / floor) / np.log(hi / floor) if cfg.log else (q - floor) / (hi - floor)
            previous = q
        return np.clip(u, 0.0, 1.0)

    def heard_metric(self, u: np.ndarray) -> np.ndarray:
        """The log-frequency metric ``G = JᵀJ`` at inner points ``u``, shape ``(runs, k, k)`` (module
        docstring; ``J`` by central differences of :meth:`from_inner`, one-sided at the cube's faces)."""
        bounds = self.config.metric
        if bounds is None:
            raise ValueError("heard_metric needs the config's metric (the searched frequencies' bounds)")
        lo = np.array([1.0 if b is None else b[0] for b in bounds])
        span = np.array([1.0 if b is None else b[1] - b[0] for b in bounds])
        freq = np.array([b is not None for b in bounds])

        def heard(points: np.ndarray) -> np.ndarray:
            y = self.from_inner(points)
            return np.where(freq, np.log(lo + y * span), y)

        n, k = u.shape
        # the 2k displaced copies of u (coordinate j up, then down), heard in one call: each row is
        # computed on its own, so the numbers are those of one call per copy
        shifted = np.tile(u, (2 * k, 1)).reshape(2, k, n, k)
        for j in range(k):
            shifted[0, j, :, j] = np.minimum(u[:, j] + _METRIC_STEP, 1.0)
            shifted[1, j, :, j] = np.maximum(u[:, j] - _METRIC_STEP, 0.0)
        up, down = heard(shifted.reshape(2 * k * n, k)).reshape(2, k, n, k)
        jac = np.empty((n, k, k))
        for j in range(k):
            width = np.maximum(shifted[0, j, :, j] - shifted[1, j, :, j], 1e-300)
            jac[:, :, j] = (up[j] - down[j]) / width[:, None]
        return np.einsum("rki,rkj->rij", jac, jac)

    def _tell_metric(self) -> None:
        if self.config.metric is not None:
            self.inner.metric = self.heard_metric(self.inner.point)

    def embed(self, u: np.ndarray) -> np.ndarray:
        """Points of the full cube from inner points, shape ``(runs, dim)``."""
        x = np.tile(self.held, (len(u), 1))
        x[:, self.dims] = self.from_inner(u)
        return x

    @property
    def point(self) -> np.ndarray:
        return self.embed(self.inner.point)

    @property
    def step_length(self) -> np.ndarray | None:
        return self.inner.step_length

    def _propose(self) -> np.ndarray:
        self._tell_metric()
        return self.embed(self.inner.propose(copy=False))

    def _learn(self, attempts: np.ndarray, rewards: np.ndarray) -> None:
        self._tell_metric()
        self.inner.apply(rewards)
        self.moved_to_attempt = self.inner.moved_to_attempt

    def keep(self, mask: np.ndarray) -> None:
        self.inner.keep(mask)
        super().keep(mask)

    # -- exact state ----------------------------------------------------------------------------
    def _extra_state(self) -> dict[str, Any]:
        return {f"inner.{k}": v for k, v in self.inner.state().items()}

    def _restore_extra(self, state: dict[str, Any]) -> None:
        inner = {k[len("inner."):]: v for k, v in state.items() if k.startswith("inner.")}
        self.inner = self.inner_class.from_state(inner)
        self.rng = self.inner.rng
        self.moved_to_attempt = None
        self._check_metric()

    @classmethod
    def config_from_state(cls, state: dict[str, Any]) -> Any:
        fields = cls.config_fields(state)
        if not {"dims", "held", "inner", "ranges", "gap", "log", "metric"} >= set(fields):
            raise ValueError("state field 'config' must be a JSON object with dims, held and inner")
        inner = fields.get("inner")
        if inner is not None:
            inner = cls.inner_class.config_from_fields(inner)
        def bounds(value: Any) -> Any:
            return None if value is None else tuple(None if r is None else tuple(r) for r in value)

        # a state saved before a field existed gets that field's behaviour of then (no metric, ...)
        return SubspaceConfig(tuple(fields["dims"]), tuple(fields["held"]), inner, bounds(fields.get("ranges")),
                              float(fields.get("gap", 0.0)), bool(fields.get("log", False)),
                              bounds(fields.get("metric")))


def in_subspace(inner: type, suffix: str = "audible") -> type:
    """The :class:`Subspace` version of learner class ``inner``, named ``"<inner.name>-<suffix>"``."""
    if not (isinstance(inner, type) and issubclass(inner, BatchedLearner)):
        raise TypeError(f"inner must be a BatchedLearner class, got {inner!r}")
    return type(f"{inner.__name__}In{suffix.title()}", (Subspace,),
                {"name": f"{inner.name}-{suffix}", "inner_class": inner, "__module__": __name__,
                 "__doc__": f"{inner.__name__} searching only the audible subspace (:class:`Subspace`)."})


