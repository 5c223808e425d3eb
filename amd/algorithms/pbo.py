"""Preferential Bayesian optimisation: a Gaussian-process utility learnt from the teacher's comparisons.

A peer from the preference-learning literature for Chapter 10 (Chu & Ghahramani 2005, "Preference
learning with Gaussian processes", ICML; González et al. 2017, "Preferential Bayesian
optimization", ICML), written here with numpy and scipy. The teacher's relative answers [JW03, Sec.
3.4] are *duels*: the attempt ``a`` against the learner's point ``x``.

The model
---------
A utility ``u`` over the action space with a Gaussian-process prior,
``u ~ GP(0, s² exp(−‖y − y'‖² / 2ℓ²))``; a duel won by ``w`` against ``l`` has the likelihood

.. math:: P(w \\succ l \\mid u) = \\lambda + (1 - 2\\lambda)\\,\\Phi\\!\\left(\\frac{u_w - u_l}{\\sqrt 2\\,\\sigma}\\right)

(Thurstone–Mosteller's probit with noise σ, and a lapse rate λ that bounds the influence of one
wrong answer). No reward says the attempt won (closer or the same), Bad that the point won. A Good
says the attempt won (``good="win"``), or, for a teacher whose Good is a bar of its own
(``good="threshold"``, a person's session), that the attempt sounds within the bar: it then beats the
best shown point the teacher answered *outside* the bar (No reward or Bad; a bar that only tightens
keeps them outside), and without one it is a point with no duel. A Good says nothing against a point
that was itself Good, nor against the start, which was never answered. The posterior of ``u`` at
the points shown is approximated by Laplace's method at its mode :math:`\\hat u`, found by Fisher
scoring,

.. math:: \\hat u \\leftarrow K (I + W K)^{-1} (W \\hat u + \\nabla \\log p), \\qquad
          W = \\sum_k I_k (e_{w_k} - e_{l_k})(e_{w_k} - e_{l_k})^\\top,

with the Fisher information :math:`I_k = ((1-2\\lambda)\\varphi(z_k))^2 / (P_k (1 - P_k) 2\\sigma^2)`
of duel ``k`` (positive, unlike the Hessian of the lapse likelihood); predictions at new points are
:math:`\\mu_* = k_*^\\top b`, :math:`\\Sigma_* = K_{**} - K_*^\\top (I + WK)^{-1} W K_*` with
:math:`\\hat u = K b`.

The duels it asks for
---------------------
The learner's point is its **incumbent**, the shown point of highest posterior utility. Each step
``candidates`` points are scored — a fraction ``global_fraction`` uniform in the cube (half by
default), the rest near the incumbent (``N(x, (r ℓ)² I)``) — by the expected improvement of the
duel, :math:`\\mathbb E[\\max(0, u_a - u_x)] = \\mu_d
\\Phi(\\mu_d / s_d) + s_d \\varphi(\\mu_d / s_d)` with the posterior mean and SD of
:math:`u_a - u_x`; the best one is the attempt. At most ``memory`` points are kept: a full run keeps
its incumbent and its most recent half, and the duels among them.

The hyperparameters (ℓ, s, σ, λ) are fixed choices, not fitted. Batched over runs (the runs' point
sets are padded to the longest). Registered as ``"pbo"``. Chapter 10.

What a step recomputes
----------------------
The prior kernel matrix of the kept points changes by one point per answer: it is kept between steps
and extended by one row and column (moved with its points when a run keeps half of them), each entry
computed as :func:`rbf_kernel` computes it from the two points alone, so that it holds the numbers a
recomputation would. ``W`` and the gradient are summed by ``numpy.bincount`` in the order of the
duels, whose indices serve every iteration of one posterior; the runs that fill their memory in a step
are compacted together. The linear algebra runs on blocks of runs whose matrices stay in the processor's cache, each
padded to the batch's longest run. The steps' numbers are those of computing everything afresh for
the whole batch, bit for bit (``tests/algorithms/test_pbo.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from amd.core.learner import BatchedLearner, check_state_field
from amd.core.validation import check_choice, check_int, check_real

__all__ = ["PBOConfig", "PreferenceBO", "rbf_kernel", "expected_improvement", "GOODS"]

#: What a Good tells the learner: the attempt beat the incumbent, or it is within the teacher's bar.
GOODS = ("win", "threshold")
_INV_SQRT_2PI = 1.0 / np.sqrt(2.0 * np.pi)
_JITTER = 1e-8
#: Runs per block of the posterior's linear algebra: a block's matrices stay in the processor's cache
#: (the numbers of a run do not depend on the blocks).
_BLOCK = 48


@dataclass(frozen=True)
class PBOConfig:
    """Parameters of :class:`PreferenceBO` (module docstring).

    Parameters
    ----------
    length_scale : float
        ℓ > 0 of the squared-exponential kernel, in units of the cube's side (0.2).
    amplitude : float
        Prior SD ``s > 0`` of the utility (1).
    noise : float
        Probit noise σ > 0 of a duel, in utility units (0.5).
    lapse : float
        Assumed lapse rate λ in [0, ½) (0.1).
    candidates : int
        Candidates scored per step (≥ 2; 32).
    local_scale : float
        ``r > 0``: the local candidates' SD is ``r ℓ`` (0.5).
    global_fraction : float
        Fraction in [0, 1] of the candidates drawn uniformly in the cube (½); the rest are local.
        With a fraction 0 the search stays near the incumbent (a person's session, Chapter 10).
    memory : int
        Most points kept per run (≥ 4; 32).
    newton : int
        Fisher-scoring iterations per answer (≥ 1; 2).
    good : {"win", "threshold"}
        What a Good says (module docstring): the attempt beat the incumbent (``"win"``), or it sounds
        within the teacher's bar and beats the best point answered outside it (``"threshold"``).
    """

    length_scale: float = 0.2
    amplitude: float = 1.0
    noise: float = 0.5
    lapse: float = 0.1
    candidates: int = 32
    local_scale: float = 0.5
    global_fraction: float = 0.5
    memory: int = 32
    newton: int = 2
    good: str = "win"

    def __post_init__(self) -> None:
        check_real("length_scale", self.length_scale, low=0.0, low_open=True)
        check_real("amplitude", self.amplitude, low=0.0, low_open=True)
        check_real("noise", self.noise, low=0.0, low_open=True)
        check_real("lapse", self.lapse, low=0.0, high=0.5, high_open=True)
        check_int("candidates", self.candidates, low=2)
        check_real("local_scale", self.local_scale, low=0.0, low_open=True)
        check_real("global_fraction", self.global_fraction, low=0.0, high=1.0)
        check_int("memory", self.memory, low=4)
        check_int("newton", self.newton, low=1)
        check_choice("good", self.good, GOODS)


def rbf_kernel(a: np.ndarray, b: np.ndarray, length_scale: float, amplitude: float) -> np.ndarray:
    """``s² exp(−‖a_i − b_j‖² / 2ℓ²)`` for batches ``a (runs, n, D)``, ``b (runs, m, D)``.

    ``‖a_i‖² + ‖b_j‖² − 2 a_i·b_j`` with the products by ``matmul``; evaluated in place, in the order of
    ``s² exp(−½ max(·, 0) / ℓ²)``.
    """
    return _from_products(np.sum(a**2, axis=-1)[:, :, None] + np.sum(b**2, axis=-1)[:, None, :],
                          a @ np.swapaxes(b, 1, 2), length_scale, amplitude)


def _from_products(norms: np.ndarray, dot: np.ndarray, length_scale: float, amplitude: float) -> np.ndarray:
    """:func:`rbf_kernel` from ``‖a_i‖² + ‖b_j‖²`` and ``a_i·b_j`` (both overwritten)."""
    dot *= 2.0
    norms -= dot
    np.maximum(norms, 0.0, out=norms)
    norms *= -0.5
    norms /= length_scale**2
    np.exp(norms, out=norms)
    norms *= amplitude**2
    return norms


def _column(points: np.ndarray, new: np.ndarray, length_scale: float, amplitude: float) -> np.ndarray:
    """:func:`rbf_kernel` of ``points (runs, n, D)``, ``n ≥ 2``, against one point per run ``new (runs, D)``.

    The products come from a matrix product with two columns (the point twice): ``matmul`` of a
    matrix with one column is a matrix-vector product, whose products may differ in the last bit from
    those of the matrix products that :func:`rbf_kernel` of the whole set makes.
    """
    twice = np.repeat(new[:, :, None], 2, axis=2)
    dot = (points @ twice)[:, :, 0]
    norms = np.sum(points**2, axis=-1) + np.sum(new**2, axis=-1)[:, None]
    return _from_products(norms, dot, length_scale, amplitude)


def expected_improvement(mean: np.ndarray, sd: np.ndarray) -> np.ndarray:
    """``E[max(0, d)]`` for ``d ~ N(mean, sd²)`` (``sd ≥ 0``; ``max(mean, 0)`` where ``sd = 0``)."""
    from scipy.special import ndtr

    safe = np.maximum(sd, 1e-300)
    z = np.clip(mean / safe, -40.0, 40.0)
    ei = mean * ndtr(z) + safe * np.exp(-0.5 * z**2) * _INV_SQRT_2PI
    return np.where(sd > 0, ei, np.maximum(mean, 0.0))


class PreferenceBO(BatchedLearner):
    """Batched preferential Bayesian optimisation (module docstring).

    Parameters
    ----------
    dim : int
        Dimension ``D`` of the cube ``[0, 1]^D``.
    runs : int
        Independent runs.
    config : PBOConfig, optional
        Parameters.
    rng : numpy.random.Generator or int, optional
        Random source (candidates) or seed.
    start : array_like, optional
        Start point(s) ``(D,)`` or ``(runs, D)`` (the first incumbent); default the corner ``0``.
    """

    name: ClassVar[str] = "pbo"
    config_class: ClassVar[type] = PBOConfig
    _run_arrays: ClassVar[tuple[str, ...]] = ("points", "count", "duels", "duel_count", "utility",
                                              "incumbent", "outside")

    def __init__(self, dim: int, runs: int = 1, config: PBOConfig | None = None,
                 rng: np.random.Generator | int | None = None, start: Any = None) -> None:
        super().__init__(dim, runs, config, rng)
        m = self.config.memory
        self.points = np.zeros((self.runs, m, self.dim))
        self.points[:, 0] = self.start_points(start)
        self.count = np.ones(self.runs, dtype=np.int64)
        #: Duels as (winner, loser) indices into ``points``.
        self.duels = np.zeros((self.runs, m, 2), dtype=np.int64)
        self.duel_count = np.zeros(self.runs, dtype=np.int64)
        self.utility = np.zeros((self.runs, m))
        self.incumbent = np.zeros(self.runs, dtype=np.int64)
        #: Whether each shown point was answered outside the teacher's Good bar (No reward or Bad).
        self.outside = np.zeros((self.runs, m), dtype=bool)
        #: The prior matrix of all ``memory`` slots (the kernel with the jitter, the identity outside
        #: the shown points), derived from ``points`` and ``count``; ``None`` until first needed.
        self._table: np.ndarray | None = None

    @property
    def point(self) -> np.ndarray:
        return self.points[np.arange(self.runs), self.incumbent].copy()

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> "PreferenceBO":
        """:meth:`BatchedLearner.from_state`; a state saved before ``outside`` existed (every Good a
        win) has no point answered outside a bar."""
        if "outside" not in state and "points" in state:
            state = {**state, "outside": np.zeros(np.shape(state["points"])[:2], dtype=bool)}
        return super().from_state(state)  # type: ignore[return-value]

    def _restore_extra(self, state: dict[str, Any]) -> None:
        self._table = None  # built afresh from the restored points when first needed

    def keep(self, mask: np.ndarray) -> None:
        if self._table is not None:
            self._table = self._table[np.asarray(mask, dtype=bool)]
        super().keep(mask)

    def _check_state(self) -> None:
        m = self.config.memory
        check_state_field("points", self.points, low=0.0, high=1.0)
        check_state_field("count", self.count, low=1, high=m - 1, integral=True)
        check_state_field("duel_count", self.duel_count, low=0, high=m - 2, integral=True)
        check_state_field("incumbent", self.incumbent, low=0, high=m - 2, integral=True)
        if np.any(self.incumbent >= self.count):
            raise ValueError("state field 'incumbent' must index a shown point (below 'count')")
        if np.any(self.duel_count >= self.count):
            raise ValueError("state field 'duel_count' must be below 'count' (one duel per answer at most)")
        used = np.arange(m)[None, :] < self.duel_count[:, None]
        shown = np.where(used[..., None], self.duels, 0)
        if np.any(shown < 0) or np.any(shown >= self.count[:, None, None]):
            raise ValueError("state field 'duels' must index shown points (0 to 'count' - 1)")

    # -- the Laplace posterior -------------------------------------------------------------------
    def _prior_of(self, n: int) -> np.ndarray:
        """Kernel matrix of the first ``n`` points, computed afresh (unused slots: identity)."""
        cfg = self.config
        valid = np.arange(n)[None, :] < self.count[:, None]
        x = self.points[:, :n]
        k = rbf_kernel(x, x, cfg.length_scale, cfg.amplitude)
        both = valid[:, :, None] & valid[:, None, :]
        eye = np.eye(n)[None]
        return np.where(both, k + _JITTER * eye, eye)

    def _prior(self, n: int, rows: slice = slice(None)) -> tuple[np.ndarray, np.ndarray]:
        """Kernel matrix of the first ``n`` points of the runs ``rows`` (unused slots: identity) and
        the slot mask.

        The corner of the kept table (:meth:`_prior_of` of all slots, extended point by point); for
        ``n = 1`` the matrix product of :func:`rbf_kernel` is a dot product, computed afresh.
        """
        valid = np.arange(n)[None, :] < self.count[rows, None]
        if n == 1:
            return self._prior_of(1)[rows], valid
        if self._table is None:
            m = self.config.memory
            table = np.broadcast_to(np.eye(m), (self.runs, m, m)).copy()
            top = max(int(self.count.max()), 2)  # two points at least: a matrix product (above)
            table[:, :top, :top] = self._prior_of(top)
            self._table = table
        return np.ascontiguousarray(self._table[rows, :n, :n]), valid

    def _extend_table(self, new: np.ndarray) -> None:
        """Add the row and column of each run's new point ``new`` to the kept table."""
        if self._table is None:
            return
        cfg = self.config
        n = max(int(self.count.max()), 2)
        rows = np.arange(self.runs)
        column = _column(self.points[:, :n], self.points[rows, new], cfg.length_scale, cfg.amplitude)
        column = np.where(np.arange(n)[None, :] < self.count[:, None], column, 0.0)
        column[rows, new] += _JITTER
        self._table[rows, :n, new] = column
        self._table[rows, new, :n] = column

    def _duel_index(self, n: int, rows: slice = slice(None)) -> tuple[np.ndarray, ...] | None:
        """Where the duels of the runs ``rows`` (padded to the most any run holds) read and add in
        :meth:`_likelihood`: the mask of real duels, the winners' and the losers' flat indices into the
        runs' ``n`` utilities, and the bins of the gradient's and of ``W``'s sums (``None``: no duel)."""
        kmax = int(self.duel_count.max()) if self.runs else 0
        if kmax == 0:
            return None
        duels = self.duels[rows, :kmax]
        used = np.arange(kmax)[None, :] < self.duel_count[rows, None]
        win, lose = np.where(used, duels[..., 0], 0), np.where(used, duels[..., 1], 0)
        base = np.arange(len(used))[:, None] * n
        at_win, at_lose = base + win, base + lose  # into (runs, n)
        # Sums in the order of the duels: the winners' terms, then the losers' (as np.add.at would).
        grad_bins = np.concatenate([at_win.ravel(), at_lose.ravel()])
        w_bins = np.concatenate([(at_win * n + win).ravel(), (at_lose * n + lose).ravel(),
                                 (at_win * n + lose).ravel(), (at_lose * n + win).ravel()])
        return used, at_win, at_lose, grad_bins, w_bins

    def _likelihood(self, f: np.ndarray, n: int, rows: slice = slice(None),
                    index: tuple[np.ndarray, ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Gradient of the log likelihood and the Fisher information ``W`` at utilities ``f`` of the
        runs ``rows`` (their duels padded to the most any run holds); ``index`` is
        :meth:`_duel_index` of ``n`` and ``rows`` if known (the duels do not change between the
        iterations of one posterior)."""
        from scipy.special import ndtr

        cfg = self.config
        runs = len(f)
        index = self._duel_index(n, rows) if index is None else index
        if index is None:
            return np.zeros((runs, n)), np.zeros((runs, n, n))
        used, at_win, at_lose, grad_bins, w_bins = index
        scale = np.sqrt(2.0) * cfg.noise
        z = (np.take(f, at_win) - np.take(f, at_lose)) / scale
        pdf = (1.0 - 2.0 * cfg.lapse) * np.exp(-0.5 * z**2) * _INV_SQRT_2PI
        prob = cfg.lapse + (1.0 - 2.0 * cfg.lapse) * ndtr(z)
        dz = np.where(used, pdf / prob, 0.0) / scale
        info = np.where(used, pdf**2 / np.maximum(prob * (1.0 - prob), 1e-300), 0.0) / scale**2
        grad = np.bincount(grad_bins, np.concatenate([dz.ravel(), (-dz).ravel()]), runs * n).reshape(runs, n)
        w = np.bincount(w_bins, np.concatenate([info.ravel(), info.ravel(), (-info).ravel(), (-info).ravel()]),
                        runs * n * n).reshape(runs, n, n)
        return grad, w

    def _blocks(self) -> list[slice]:
        """The runs in blocks of :data:`_BLOCK` (their arrays stay in the cache)."""
        return [slice(i, min(i + _BLOCK, self.runs)) for i in range(0, self.runs, _BLOCK)]

    def _posterior(self, iterations: int) -> None:
        """Fisher scoring from the current utilities of every run, block by block."""
        for block in self._blocks():
            self._block_posterior(iterations, block)

    def _block_posterior(self, iterations: int, rows: slice
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Fisher scoring from the current utilities of the runs ``rows``; returns their ``K``,
        ``B = I + WK``, ``W``, ``b``. The matrices are padded to the most points any run of the batch
        holds, whichever the block (LAPACK's numbers depend on a matrix's size)."""
        n = int(self.count.max())
        k, valid = self._prior(n, rows)
        f = np.where(valid, self.utility[rows, :n], 0.0)
        index = self._duel_index(n, rows)
        for _ in range(iterations):
            grad, w = self._likelihood(f, n, rows, index)
            b_mat = w @ k
            # I + WK by adding 1 to WK's diagonal: the same numbers, as no entry of WK is -0.0 (which
            # 0 + x would make +0.0): W's diagonal is +0.0 or positive and no entry of K is negative
            b_mat.reshape(len(f), n * n)[:, ::n + 1] += 1.0
            b = np.linalg.solve(b_mat, (np.einsum("rij,rj->ri", w, f) + grad)[..., None])[..., 0]
            f = np.where(valid, np.einsum("rij,rj->ri", k, b), 0.0)
        self.utility[rows, :n] = f
        return k, b_mat, w, b

    # -- the protocol ----------------------------------------------------------------------------
    def _propose(self) -> np.ndarray:
        cfg = self.config
        spread_count = int(round(cfg.global_fraction * cfg.candidates))
        x_inc = self.point
        local = x_inc[:, None, :] + cfg.local_scale * cfg.length_scale * self.rng.standard_normal(
            (self.runs, cfg.candidates - spread_count, self.dim))
        spread = self.rng.random((self.runs, spread_count, self.dim))
        cand = np.clip(np.concatenate([local, spread], axis=1), 0.0, 1.0)
        best = np.zeros(self.runs, dtype=np.int64)
        for block in self._blocks():
            best[block] = self._best_candidate(block, cand[block], x_inc[block])
        return cand[np.arange(self.runs), best]

    def _best_candidate(self, rows: slice, cand: np.ndarray, x_inc: np.ndarray) -> np.ndarray:
        """One Fisher-scoring iteration of the runs ``rows``, then the index of each one's candidate of
        highest expected improvement."""
        cfg = self.config
        n = int(self.count.max())
        k, b_mat, w, b = self._block_posterior(1, rows)
        valid = np.arange(n)[None, :] < self.count[rows, None]
        x = self.points[rows, :n]
        r = np.arange(len(x))
        incumbent = self.incumbent[rows]
        k_inc = k[r, :, incumbent]
        # [k_*, k_inc] with k_* = rbf_kernel(x, cand) (0 at unused slots) computed in an array of its own:
        # elementwise operations on the view of a wider array are several times slower. The sums below
        # read the view, as they always have (einsum's order of summation may follow the strides).
        rhs = np.concatenate([rbf_kernel(x, cand, cfg.length_scale, cfg.amplitude) * valid[:, :, None],
                              k_inc[:, :, None]], axis=2)
        k_star = rhs[:, :, :-1]
        v = np.linalg.solve(b_mat, w @ rhs)
        mean = np.einsum("rnc,rn->rc", k_star, b)
        var = cfg.amplitude**2 - np.einsum("rnc,rnc->rc", k_star, v[:, :, :-1])
        var_inc = k[r, incumbent, incumbent] - np.einsum("rn,rn->r", k_inc, v[:, :, -1])
        cross = rbf_kernel(x_inc[:, None, :], cand, cfg.length_scale, cfg.amplitude)[:, 0]
        cov = cross - np.einsum("rnc,rn->rc", k_star, v[:, :, -1])
        sd = np.sqrt(np.maximum(var + var_inc[:, None] - 2.0 * cov, 0.0))
        gain = mean - self.utility[rows][r, incumbent][:, None]
        return np.argmax(expected_improvement(gain, sd), axis=1)

    def _learn(self, attempts: np.ndarray, rewards: np.ndarray) -> None:
        rows = np.arange(self.runs)
        new = self.count.copy()
        self.points[rows, new] = attempts
        self.count += 1
        won = rewards != -1
        loser = self.incumbent.copy()
        duel = np.ones(self.runs, dtype=bool)
        good = rewards == 1
        if self.config.good == "threshold" and good.any():
            n = int(self.count.max())
            valid = (np.arange(n)[None, :] < self.count[:, None] - 1) & self.outside[:, :n]  # not ``new``
            best = np.argmax(np.where(valid, self.utility[:, :n], -np.inf), axis=1)
            loser = np.where(good, best, loser)
            duel = ~good | valid.any(axis=1)
        self.outside[rows, new] = ~good
        d = rows[duel]
        self.duels[d, self.duel_count[d], 0] = np.where(won, new, loser)[d]
        self.duels[d, self.duel_count[d], 1] = np.where(won, loser, new)[d]
        self.duel_count[d] += 1
        self._extend_table(new)
        self.utility[rows, new] = self.utility[rows, self.incumbent]
        self._posterior(self.config.newton)
        n = int(self.count.max())
        valid = np.arange(n)[None, :] < self.count[:, None]
        self.incumbent = np.argmax(np.where(valid, self.utility[:, :n], -np.inf), axis=1)
        self.moved_to_attempt = self.incumbent == new
        full = np.flatnonzero(self.count >= self.config.memory)
        if len(full):
            self._compact(full)

    def _compact(self, runs: np.ndarray) -> None:
        """Keep each run's of ``runs`` incumbent and its most recent half of the points, and their duels
        (all of them at once; a slot not kept holds what it held, as when each run was compacted alone)."""
        m = self.config.memory
        r = np.arange(len(runs))[:, None]
        keep = np.zeros((len(runs), m), dtype=bool)
        keep[:, m - m // 2:] = True
        keep[r[:, 0], self.incumbent[runs]] = True
        count = keep.sum(axis=1)
        index = np.where(keep, np.cumsum(keep, axis=1) - 1, -1)
        slots = np.argsort(~keep, axis=1, kind="stable")  # the kept slots first, in their order
        below = np.arange(m)[None, :] < count[:, None]
        for name in ("points", "utility", "outside"):
            arr = getattr(self, name)
            moved = arr[runs[:, None], slots]
            arr[runs] = np.where(below[..., None] if arr.ndim == 3 else below, moved, arr[runs])
        self.incumbent[runs] = index[r[:, 0], self.incumbent[runs]]
        self.count[runs] = count
        duels = self.duels[runs]
        used = np.arange(m)[None, :] < self.duel_count[runs, None]
        shown = np.where(used[..., None], duels, 0)
        kept = used & keep[r, shown[..., 0]] & keep[r, shown[..., 1]]
        order = np.argsort(~kept, axis=1, kind="stable")  # the kept duels first, in their order
        moved = index[r[..., None], np.take_along_axis(shown, order[..., None], axis=1)]
        length = kept.sum(axis=1)
        self.duels[runs] = np.where((np.arange(m)[None, :] < length[:, None])[..., None], moved, duels)
        self.duel_count[runs] = length
        if self._table is not None:  # the same entries, moved with their points
            part = self._table[runs[:, None, None], slots[:, :, None], slots[:, None, :]]
            self._table[runs] = np.where(below[:, :, None] & below[:, None, :], part, np.eye(m))
