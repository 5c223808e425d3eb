"""HCGS: High-dimensional Conjugate Gradient Search [JW03, Sec. 4, 5.6, Eq. 6–13, Fig. 4, Fig. 10].

For one context, :class:`HCGS` keeps a bounded list of action micro-clusters with Q-values (AVQ,
:mod:`amd.algorithms.avq`, Sec. 4.1), interpolates Q over the action space with DSKI
(:mod:`amd.algorithms.dski`, Sec. 4.2), climbs that surface by conjugate gradients without line
minimisation (:mod:`amd.algorithms.cg`) and mixes the CG action with a uniform one in the search box
by a Boltzmann choice (Sec. 4.4); with ``φ`` the fill fraction of the list and ``κ(t) = ln(1 + t/τ)``
the maturity (Eq. 2),

.. math:: P_{rand} = \\frac{e^{1/T}}{e^{1/T} + e^{\\kappa(t)\\varphi/T}}
          = \\frac{1}{1 + \\exp\\big((\\kappa(t)\\varphi - 1)/T\\big)} .

Q is learnt over the Prototype Updating Queue, the clusters of the last actions, newest first
(Sec. 4.3, Eq. 11, whose reward term was lost in the paper's extraction, as read in Chapter 4):

.. math::

    Q(a_0) \\leftarrow (1-\\alpha)Q(a_0) + \\alpha\\,(r + \\gamma \\max_i Q(i)), \\qquad
    Q(a_j) \\leftarrow (1-\\alpha)Q(a_j) + \\alpha\\,\\gamma\\, Q(a_{j-1}),\\; j \\ge 1 .

Our one bound: the maturity stops growing after ``maturation_cap`` iterations (10 000, the longest
HCGS run of the book). Unbounded, ``κ(t)`` makes ``P_rand ≈ e·τ/t`` vanish once the list is full
(one random action per ~800 attempts after 85 000), while the CG action from a point on top of the
DSKI surface is that point again: a long teaching session froze on one attempt. With the cap a full
list still explores about once per 94 attempts at ``T = 1``; no run of the book reaches it.

The optional reorganisation (Sec. 4.5, Eq. 12–13, the paper's future work) pulls the centres towards
their visit-weighted mean and shrinks the search box. Every choice the paper leaves open is a field
of :class:`HCGSConfig`; the adopted values, and the Fig. 10 task of :mod:`amd.results.hcgs`, are
stated in Chapter 4, *DSKI plus CG, and HCGS*.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from amd.core.amnesic import AmnesicSchedule
from amd.algorithms.avq import assign_flat, enclosing_box, pull_towards_centre, top_k_mask
from amd.algorithms.cg import SHRINK, CGResult, search
from amd.algorithms.dski import Surface, top_ranked_flat
from amd.core.emmp import TAU, maturity
from amd.core.learner import BatchedLearner, check_state_field
from amd.core.validation import check_array, check_choice, check_int, check_real

__all__ = ["HCGSConfig", "HCGS", "REORGANIZE_MODES", "puq_backup", "boltzmann_exploration"]

#: ``"pull"``: Eq. 12–13 and reset; ``"top_k"``: keep the best ``keep_top`` clusters [JW03, Sec. 4.5].
REORGANIZE_MODES = ("pull", "top_k")


@dataclass(frozen=True)
class HCGSConfig:
    """Parameters of :class:`HCGS`. The paper gives only ``nm ≈ 30``, top-11 and ``n = 3``; the
    rest are our documented choices.

    Parameters
    ----------
    n_clusters : int
        ``nm``, the capacity of the micro-cluster list (≥ 1; paper ≈ 30, Fig. 10: 30 and 100).
    new_cluster_distance : float
        Distance threshold for a new cluster, as a fraction of the search box diagonal (≥ 0).
    top_ranked : int
        How many clusters with the highest Q form the DSKI sample set (≥ 1; paper 11).
    n_neighbors : int
        ``n`` of Eq. 8–10 (≥ 1; paper 3).
    kernel_variance : float
        ``k`` of Eq. 9 (> 0).
    step_factor : float
        CG initial step = ``step_factor · s`` at the start point (> 0).
    cg_iterations : int
        CG trial steps per action (≥ 0; 0 proposes the start point itself).
    learning_rate : float
        ``α`` of Eq. 11, in (0, 1].
    discount : float
        ``γ`` of Eq. 11, in [0, 1).
    queue_length : int
        Length of the PUQ (≥ 1).
    temperature : float
        Boltzmann temperature ``T`` (> 0).
    tau : float
        Maturation constant τ of ``κ(t) = ln(1 + t/τ)`` (> 0; the paper's 40).
    maturation_cap : float
        Iterations after which ``κ(t)`` stops growing (≥ 1; ours, not the paper's): ``P_rand`` of a
        full list stays ≥ ``1/(1 + exp((ln(1 + cap/τ) − 1)/T))``, 0.0107 at ``T = 1``, so the learner
        never freezes. 10 000 is the longest HCGS run of the book (Chapter 4), which it leaves as the
        paper's algorithm.
    reorganize : bool
        Reorganise the list every ``reorganize_every`` iterations.
    reorganize_every : int
        Iterations of the context between reorganisations (≥ 1).
    reorganize_mode : {"pull", "top_k"}
        Eq. 12–13 with reset, or keep the top-``keep_top`` clusters.
    pull_weight : float
        ``k`` of Eq. 13, the weight of the visit-weighted centre ``L`` (> 0).
    keep_top : int
        Clusters kept by the ``"top_k"`` reorganisation (≥ 1; all of them if ``n_clusters`` is
        smaller).
    box_margin : float
        The reduced box is widened by this fraction of the old width on each side (≥ 0).
    schedule : AmnesicSchedule
        The μ(n) schedule of the centres' amnesic averages (Eq. 7).
    """

    n_clusters: int = 30
    new_cluster_distance: float = 0.1
    top_ranked: int = 11
    n_neighbors: int = 3
    kernel_variance: float = 0.5
    step_factor: float = 1.0
    cg_iterations: int = 5
    learning_rate: float = 0.5
    discount: float = 0.5
    queue_length: int = 5
    temperature: float = 1.0
    tau: float = TAU
    maturation_cap: float = 10_000.0
    reorganize: bool = False
    reorganize_every: int = 200
    reorganize_mode: str = "pull"
    pull_weight: float = 1.0
    keep_top: int = 10
    box_margin: float = 0.1
    schedule: AmnesicSchedule = AmnesicSchedule()

    def __post_init__(self) -> None:
        check_int("n_clusters", self.n_clusters, low=1)
        check_real("new_cluster_distance", self.new_cluster_distance, low=0.0)
        check_int("top_ranked", self.top_ranked, low=1)
        check_int("n_neighbors", self.n_neighbors, low=1)
        check_real("kernel_variance", self.kernel_variance, low=0.0, low_open=True)
        check_real("step_factor", self.step_factor, low=0.0, low_open=True)
        check_int("cg_iterations", self.cg_iterations, low=0)
        check_real("learning_rate", self.learning_rate, low=0.0, high=1.0, low_open=True)
        check_real("discount", self.discount, low=0.0, high=1.0, high_open=True)
        check_int("queue_length", self.queue_length, low=1)
        check_real("temperature", self.temperature, low=0.0, low_open=True)
        check_real("tau", self.tau, low=0.0, low_open=True)
        check_real("maturation_cap", self.maturation_cap, low=1.0)
        if not isinstance(self.reorganize, bool):
            raise TypeError("reorganize must be a bool")
        check_int("reorganize_every", self.reorganize_every, low=1)
        check_choice("reorganize_mode", self.reorganize_mode, REORGANIZE_MODES)
        check_real("pull_weight", self.pull_weight, low=0.0, low_open=True)
        check_int("keep_top", self.keep_top, low=1)
        check_real("box_margin", self.box_margin, low=0.0)
        if not isinstance(self.schedule, AmnesicSchedule):
            raise TypeError(f"schedule must be an AmnesicSchedule, got {type(self.schedule).__name__}")

    @classmethod
    def from_dict(cls, fields: dict[str, Any]) -> "HCGSConfig":
        """Rebuild a config from ``dataclasses.asdict`` output; also reads the flat
        ``amnesic_n1 … amnesic_c`` fields of session files of format version 1."""
        fields = dict(fields)
        flat = {k: fields.pop(f"amnesic_{k}") for k in ("n1", "n2", "m", "c") if f"amnesic_{k}" in fields}
        schedule = fields.pop("schedule", None)
        if flat and schedule is not None:
            raise ValueError("config has both 'schedule' and the flat amnesic_* fields")
        if isinstance(schedule, dict):
            schedule = AmnesicSchedule(**schedule)
        elif flat:
            schedule = AmnesicSchedule(**flat)
        return cls(**fields) if schedule is None else cls(schedule=schedule, **fields)


def boltzmann_exploration(fill: np.ndarray, t: np.ndarray, temperature: float = 1.0,
                          tau: float = TAU) -> np.ndarray:
    """Probability of the random action, ``1/(1 + exp((κ(t)·φ − 1)/T))`` [JW03, Sec. 4.4].

    Parameters
    ----------
    fill : array_like
        Fill fraction ``φ ∈ [0, 1]`` of the micro-cluster list (the list's status).
    t : array_like
        Iterations since the start or the last reorganisation (the maturation).
    temperature : float
        ``T > 0``.
    tau : float
        Maturation constant.
    """
    temperature = check_real("temperature", temperature, low=0.0, low_open=True)
    fill = check_array("fill", fill, low=0.0, high=1.0)
    return _boltzmann(maturity(t, tau), fill, temperature)


def _boltzmann(kappa: np.ndarray, fill: np.ndarray, temperature: float) -> np.ndarray:
    """:func:`boltzmann_exploration` from the maturity ``κ(t)`` and checked arguments."""
    exploit_value = kappa * fill
    return 1.0 / (1.0 + np.exp((exploit_value - 1.0) / temperature))


def puq_backup(q_values: np.ndarray, queue: np.ndarray, rewards: np.ndarray, value: np.ndarray,
               learning_rate: float, discount: float) -> None:
    """Q-learning over the Prototype Updating Queue, in place [JW03, Sec. 4.3, Eq. 11 as read in Chapter 4].

    Parameters
    ----------
    q_values : numpy.ndarray, shape (runs, nm)
        Q of every micro-cluster; updated in place.
    queue : numpy.ndarray of int, shape (runs, L)
        Cluster indices of the last ``L`` actions, newest first; ``-1`` marks an empty entry.
    rewards : numpy.ndarray, shape (runs,)
        The reward ``r`` of the newest action.
    value : numpy.ndarray, shape (runs,)
        ``V``, the maximum Q of the currently retrieved state.
    learning_rate, discount : float
        ``α`` and ``γ``.

    Notes
    -----
    Entry 0: ``Q ← (1 − α)Q + α(r + γV)``. Entry ``j ≥ 1``: ``Q ← (1 − α)Q + αγ Q'_{j−1}`` where
    ``Q'_{j−1}`` is the value entry ``j − 1`` has just received. The entries are processed newest
    first, so a cluster that appears twice in the queue is updated twice. The backup stops at the
    first empty entry.
    """
    if q_values.shape[0] == 1:  # one run (a session): the same operations on float64 scalars
        row = q_values[0]
        target = np.float64(np.asarray(rewards)[0]) + discount * np.float64(np.asarray(value)[0])
        for c in queue[0].tolist():
            if c < 0:
                break
            backed = (1.0 - learning_rate) * row[c] + learning_rate * target
            row[c] = backed
            target = discount * backed
        return
    # ``live``: the runs whose queue is filled up to entry j, ``target`` their backed-up values.
    live = np.arange(q_values.shape[0])
    target = np.asarray(rewards, dtype=float) + discount * np.asarray(value, dtype=float)
    for j in range(queue.shape[1]):
        c = queue[live, j]
        filled = c >= 0
        if not filled.all():
            live, c, target = live[filled], c[filled], target[filled]
            if not live.size:
                break
        backed = (1.0 - learning_rate) * q_values[live, c] + learning_rate * target
        q_values[live, c] = backed
        target = discount * backed


class HCGS(BatchedLearner):
    """Batched HCGS learner for one context [JW03, Sec. 4, Fig. 4].

    Parameters
    ----------
    dim : int
        Dimension ``D`` of the action space (the unit cube ``[0, 1]^D``).
    runs : int
        Number of independent runs in the batch.
    config : HCGSConfig, optional
        Parameters (defaults documented in :class:`HCGSConfig`).
    rng : numpy.random.Generator or int, optional
        Random source (or a seed).
    start : array_like, optional
        Start point(s), shape ``(D,)`` or ``(runs, D)`` in the cube; default the corner 0.

    Notes
    -----
    The state of run ``r`` is ``centres[r]`` (nm, D), ``q``, ``visits`` (f), ``counts`` (the amnesic
    n), ``active`` (used slots), the search box ``lower``/``upper``, the point ``position``, the
    maturity counter ``t``, the PUQ ``queue`` and the number of ``reorganizations`` so far.
    """

    name: ClassVar[str] = "hcgs"
    config_class: ClassVar[type] = HCGSConfig
    _run_arrays: ClassVar[tuple[str, ...]] = ("position", "centres", "q", "visits", "counts", "active",
                                              "lower", "upper", "t", "queue", "reorganizations",
                                              "explored")

    def __init__(self, dim: int, runs: int = 1, config: HCGSConfig | None = None,
                 rng: np.random.Generator | int | None = None, start: Any = None) -> None:
        super().__init__(dim, runs, config, rng)
        cfg = self.config
        self.position = self.start_points(start)
        nm = cfg.n_clusters
        self.centres = np.zeros((self.runs, nm, self.dim))
        self.q = np.zeros((self.runs, nm))
        self.visits = np.zeros((self.runs, nm), dtype=np.int64)
        self.counts = np.zeros((self.runs, nm), dtype=np.int64)
        self.active = np.zeros((self.runs, nm), dtype=bool)
        self.lower = np.zeros((self.runs, self.dim))
        self.upper = np.ones((self.runs, self.dim))
        self.t = np.zeros(self.runs)
        self.queue = np.full((self.runs, cfg.queue_length), -1, dtype=np.int64)
        self.reorganizations = np.zeros(self.runs, dtype=np.int64)
        self.explored = np.zeros(self.runs, dtype=bool)
        self._schedule = cfg.schedule

    # -- protocol -------------------------------------------------------------------------------
    @property
    def point(self) -> np.ndarray:
        return self.position.copy()

    @property
    def step_length(self) -> None:
        """HCGS has no step length: the teacher's Good bound is its fallback radius."""
        return None

    def _check_state(self) -> None:
        cfg = self.config
        for name in ("position", "centres", "lower", "upper"):
            check_state_field(name, getattr(self, name), low=0.0, high=1.0)
        if np.any(self.lower > self.upper):
            raise ValueError("state field 'lower' must not exceed 'upper' (the search box)")
        q_bound = 1.0 / (1.0 - cfg.discount) + 1e-9  # |Q| ≤ max|r| / (1 − γ) under Eq. 11
        check_state_field("q", self.q, low=-q_bound, high=q_bound)
        for name in ("visits", "counts", "reorganizations"):
            check_state_field(name, getattr(self, name), low=0)
        check_state_field("t", self.t, low=0.0, integral=True)
        check_state_field("queue", self.queue, low=-1, high=cfg.n_clusters - 1)

    def exploration_probability(self) -> np.ndarray:
        """``P_rand`` of each run for the next action (Sec. 4.4); 1 for an empty list.

        The maturation is ``min(t, maturation_cap)`` (:class:`HCGSConfig`): below the cap this is
        the paper's probability exactly, above it the probability stops falling.
        """
        cfg = self.config
        fill = self.active.sum(axis=1) / cfg.n_clusters
        p = _boltzmann(maturity(np.minimum(self.t, cfg.maturation_cap), cfg.tau), fill, float(cfg.temperature))
        return np.where(self.active.any(axis=1), p, 1.0)

    def _propose(self) -> np.ndarray:
        explore = self.rng.random(self.runs) < self.exploration_probability()
        attempts = self.lower + self.rng.random((self.runs, self.dim)) * (self.upper - self.lower)
        exploit = np.flatnonzero(~explore)
        if exploit.size:
            attempts[exploit] = self.cg_action(exploit).x
        self.explored = explore
        return attempts.clip(0.0, 1.0)

    def cg_action(self, rows: np.ndarray | None = None) -> CGResult:
        """CG ascent of the DSKI surface from the current point (the exploit action) for ``rows``.

        Returns the :class:`~amd.algorithms.cg.CGResult` (end point, ``G`` there, path, final step).
        """
        cfg = self.config
        rows = np.arange(self.runs) if rows is None else np.asarray(rows)
        idx, ok = top_ranked_flat(self.q[rows], self.active[rows], cfg.top_ranked)
        # the gathers of np.take_along_axis as one fancy index each (the same values)
        centres = self.centres[rows[:, None], idx]
        values = self.q[rows[:, None], idx]
        lower, upper = self.lower[rows], self.upper[rows]
        start = self.position[rows].clip(lower, upper)
        # the centres and every CG point lie in the unit cube: a bounded surface (amd.algorithms.dski)
        dski = Surface(centres, values, ok, float(cfg.kernel_variance), cfg.n_neighbors, bounded=True)
        first = dski.evaluate(start)
        # conjugate_gradient(dski, start, step, cg_iterations, lower, upper, maximize=True,
        # initial=first) without re-checking what HCGS guarantees (a box, finite steps ≥ 0)
        sign = -1.0
        return search(dski.value, dski.gradient, start, sign * first.value, sign * first.gradient,
                      cfg.step_factor * np.sqrt(first.sparseness_sq), cfg.cg_iterations, lower, upper, sign,
                      SHRINK)

    def _learn(self, attempts: np.ndarray, rewards: np.ndarray) -> None:
        cfg = self.config
        width = self.upper - self.lower
        # np.linalg.norm(width, axis=1), the same operations
        threshold = cfg.new_cluster_distance * np.sqrt((width * width).sum(axis=1))
        placed = assign_flat(self.centres, self.counts, self.visits, self.active, attempts, threshold,
                             self._schedule)
        value = np.where(self.active, self.q, -np.inf).max(axis=1)
        self.queue = np.concatenate([placed.index[:, None], self.queue[:, :-1]], axis=1)
        puq_backup(self.q, self.queue, rewards, value, cfg.learning_rate, cfg.discount)
        moves = rewards != -1
        self.position[moves] = attempts[moves]
        self.t += 1.0
        if cfg.reorganize:
            due = self.t >= cfg.reorganize_every
            if due.any():
                self.reorganize(np.flatnonzero(due))

    def reorganize(self, rows: np.ndarray | None = None) -> None:
        """Reorganise the micro-clusters of ``rows`` now (Sec. 4.5, Eq. 12–13, as specified in Chapter 4)."""
        cfg = self.config
        rows = np.arange(self.runs) if rows is None else np.asarray(rows)
        active = self.active[rows]
        if cfg.reorganize_mode == "pull":
            centres = pull_towards_centre(self.centres[rows], self.visits[rows], active, cfg.pull_weight)
            self.centres[rows] = centres
            self.q[rows] = 0.0
            self.visits[rows] = 0
            self.counts[rows] = active.astype(np.int64)
        else:
            keep = top_k_mask(self.q[rows], self.visits[rows], active, cfg.keep_top)
            dropped = active & ~keep
            self.active[rows] = keep
            self.q[rows] = np.where(dropped, 0.0, self.q[rows])
            self.visits[rows] = np.where(dropped, 0, self.visits[rows])
            self.counts[rows] = np.where(dropped, 0, self.counts[rows])
            self.centres[rows] = np.where(dropped[:, :, None], 0.0, self.centres[rows])
            active = keep
        self.lower[rows], self.upper[rows] = enclosing_box(self.centres[rows], active, self.lower[rows],
                                                           self.upper[rows], cfg.box_margin)
        self.queue[rows] = -1
        self.t[rows] = 0.0
        self.reorganizations[rows] += 1
