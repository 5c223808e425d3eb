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

Both are computed in the duels' own coordinates (Rasmussen & Williams 2006, *Gaussian processes for
machine learning*, Alg. 3.2, with ``W = Aᵀ diag(I) A`` for the rows ``e_w − e_l`` of ``A``): with
:math:`c = I \\odot A\\hat u + \\partial \\log p / \\partial (A u)` and the symmetric positive-definite
:math:`S = I + I^{1/2} A K A^\\top I^{1/2} = L L^\\top` (a duel per row), :math:`b = A^\\top a`,
:math:`a = c - I^{1/2} S^{-1} I^{1/2} A K A^\\top c`, and
:math:`K_*^\\top (I + WK)^{-1} W K_* = \\lVert L^{-1} I^{1/2} A K_* \\rVert^2` (Woodbury's identity):
the same posterior, to rounding (``tests/algorithms/test_pbo.py`` holds it to the plain formulas above).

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
and duel sets are padded to the longest). Registered as ``"pbo"``. Chapter 10.

What a step recomputes
----------------------
A step runs three Fisher-scoring iterations: one when it proposes (at the utilities the last answer
left), whose factor also scores the candidates, and ``newton`` (2) when it learns the answer. The prior
kernel matrix of the kept points changes by one point per answer: it is kept between steps and extended
by one row and column (moved with its points when a run keeps half of them), each entry computed as
:func:`rbf_kernel` computes it from the two points alone, so that it holds the numbers a recomputation
would. So are ``A K`` and ``A K Aᵀ``: the new point's column and the new duel's row and column are added
(built afresh for the runs a compaction moved, the others' left as they are: in a batch whose runs fill
their memories at different steps some run compacts at nearly every step, and rebuilding every run's
then cost a seventh of the 10-D cube of Chapter 13). Each iteration then computes the duels' terms,
``S`` bordered by :math:`I^{1/2} A K A^\\top c` and its Cholesky factor (LAPACK, batched: the border's
row is :math:`L^{-1}` of it), one back substitution (the scaling and the substitution compiled,
:mod:`amd.algorithms._kernels`, the same bits as in NumPy), and ``u = (A K)ᵀ a``; the candidates add their
kernel column, gathered at the duels, and one triangular solve with it (BLAS, run by run). The numbers
of a step differ from those of :math:`(I + WK)^{-1}` solved as written only in the last bits; the runs'
blocks (:data:`_BLOCK`) do not change them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from amd.algorithms._kernels import back_substitution, scaled_duels
from amd.core.learner import BatchedLearner, check_state_field
from amd.core.validation import check_choice, check_int, check_real

__all__ = ["PBOConfig", "PreferenceBO", "rbf_kernel", "expected_improvement", "GOODS"]

#: What a Good tells the learner: the attempt beat the incumbent, or it is within the teacher's bar.
GOODS = ("win", "threshold")
_INV_SQRT_2PI = 1.0 / np.sqrt(2.0 * np.pi)
_JITTER = 1e-8
#: Runs per block of the posterior (its loops over the rows of a factor run once per block; the numbers
#: of a run do not depend on the blocks).
_BLOCK = 128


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

    As ``s² exp(min(a_i·b_j / ℓ² − (‖a_i‖² + ‖b_j‖²) / 2ℓ², 0))``, the products by ``matmul``,
    in place (the same numbers for ``a`` and ``b`` swapped).
    """
    return _from_products(_half_norms(a, length_scale), _half_norms(b, length_scale),
                          a @ np.swapaxes(b, 1, 2), length_scale, amplitude)


def _half_norms(a: np.ndarray, length_scale: float) -> np.ndarray:
    """``‖a_i‖² / 2ℓ²`` for ``a (runs, n, D)``."""
    return np.einsum("rnd,rnd->rn", a, a) * (0.5 / length_scale**2)


def _from_products(left: np.ndarray, right: np.ndarray, dot: np.ndarray, length_scale: float,
                   amplitude: float) -> np.ndarray:
    """:func:`rbf_kernel` from ``‖a_i‖² / 2ℓ²``, ``‖b_j‖² / 2ℓ²`` and ``a_i·b_j`` (overwritten)."""
    dot *= 1.0 / length_scale**2
    dot -= left[:, :, None] + right[:, None, :]  # a sum, the same for a and b swapped
    np.minimum(dot, 0.0, out=dot)
    np.exp(dot, out=dot)
    dot *= amplitude**2
    return dot


def _column(points: np.ndarray, new: np.ndarray, length_scale: float, amplitude: float) -> np.ndarray:
    """:func:`rbf_kernel` of ``points (runs, n, D)``, ``n ≥ 2``, against one point per run ``new (runs, D)``.

    The products come from a matrix product with two columns (the point twice): ``matmul`` of a
    matrix with one column is a matrix-vector product, whose products may differ in the last bit from
    those of the matrix products that :func:`rbf_kernel` of the whole set makes.
    """
    twice = np.repeat(new[:, None, :], 2, axis=1)
    return _from_products(_half_norms(points, length_scale), _half_norms(twice, length_scale),
                          points @ np.swapaxes(twice, 1, 2), length_scale, amplitude)[:, :, 0]


def expected_improvement(mean: np.ndarray, sd: np.ndarray) -> np.ndarray:
    """``E[max(0, d)]`` for ``d ~ N(mean, sd²)`` (``sd ≥ 0``; ``max(mean, 0)`` where ``sd = 0``)."""
    from scipy.special import ndtr

    safe = np.maximum(sd, 1e-300)
    z = np.clip(mean / safe, -40.0, 40.0)
    ei = mean * ndtr(z) + safe * np.exp(-0.5 * z**2) * _INV_SQRT_2PI
    return np.where(sd > 0, ei, np.maximum(mean, 0.0))


def _forward(low: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``L⁻¹ rhs`` in place for the lower triangle ``L`` of ``low[:, :k, :k]`` and ``rhs (runs, k, c)``:
    BLAS's triangular solve, run by run (numpy has no batched one)."""
    from scipy.linalg.blas import dtrsm

    k = rhs.shape[1]
    low = np.ascontiguousarray(low[:, :k, :k])
    for r in range(len(rhs)):
        # Yᵀ Lᵀ = Bᵀ: Lᵀ is L read in Fortran order (upper), Bᵀ rhs[r] (solved in place)
        rhs[r] = dtrsm(1.0, low[r].T, rhs[r].T, side=1, lower=0, overwrite_b=1).T
    return rhs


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
        #: :meth:`_duel_matrices`, ``None`` until first needed.
        self._dk: np.ndarray | None = None
        self._dkd: np.ndarray | None = None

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
        self._table = self._dk = self._dkd = None  # built afresh from the restored state when first needed

    def keep(self, mask: np.ndarray) -> None:
        mask = np.asarray(mask, dtype=bool)
        if self._table is not None:
            self._table = self._table[mask]
        if self._dk is not None:
            self._dk, self._dkd = self._dk[mask], self._dkd[mask]  # type: ignore[index]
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

    def _kept_table(self) -> np.ndarray:
        """The kept prior matrix of all ``memory`` slots, built from the points when first needed."""
        if self._table is None:
            m = self.config.memory
            table = np.broadcast_to(np.eye(m), (self.runs, m, m)).copy()
            top = max(int(self.count.max()), 2)  # two points at least: a matrix product (rbf_kernel)
            table[:, :top, :top] = self._prior_of(top)
            self._table = table
        return self._table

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

    def _duel_index(self, rows: slice, kd: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The first ``kd`` duel slots of the runs ``rows``: the mask of real duels and the winners' and
        losers' flat indices ``run · memory + slot`` (a slot past a run's duels: slot 0 against itself)."""
        m = self.config.memory
        used = np.arange(kd)[None, :] < self.duel_count[rows, None]
        base = np.arange(len(used))[:, None] * m
        return (used, base + np.where(used, self.duels[rows, :kd, 0], 0),
                base + np.where(used, self.duels[rows, :kd, 1], 0))

    def _duel_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``A K`` and ``A K Aᵀ`` of every run, ``A`` the rows ``e_w − e_l`` of its duels (``(runs, memory,
        memory)`` each; 0 past a run's duels): kept like the kernel table, built afresh when first needed,
        with ``(A K Aᵀ)[j, i] = (A K)[i, w_j] − (A K)[i, l_j]``."""
        if self._dk is None:
            self._dk, self._dkd = self._duel_rows(slice(None))
        return self._dk, self._dkd  # type: ignore[return-value]

    def _duel_rows(self, rows: slice | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_duel_matrices` of the runs ``rows`` alone, from the kept table: each entry a
        difference of two of its entries (so the same numbers as for all runs at once)."""
        m = self.config.memory
        _, at_win, at_lose = self._duel_index(rows, m)
        table = self._kept_table()[rows].reshape(-1, m)  # the runs' rows of K, one after another
        dk = table.take(at_win, axis=0) - table.take(at_lose, axis=0)
        dt = np.ascontiguousarray(np.swapaxes(dk, 1, 2)).reshape(-1, m)  # K Aᵀ, row by row
        return dk, dt.take(at_win, axis=0) - dt.take(at_lose, axis=0)

    def _extend_duels(self, new: np.ndarray, duel: np.ndarray) -> None:
        """Update the kept :meth:`_duel_matrices` for each run's new point ``new`` and, where ``duel``, its
        new duel (the last one): the new point's column of ``A K``, the new duel's row of ``A K`` and its
        row and column of ``A K Aᵀ``, each entry as :meth:`_duel_matrices` computes it."""
        if self._dk is None:
            return
        m = self.config.memory
        rows = np.arange(self.runs)
        used, at_win, at_lose = self._duel_index(slice(None), m)
        table, dk, dkd = self._table.reshape(-1), self._dk, self._dkd  # type: ignore[union-attr]
        dk[rows[:, None], np.arange(m), new[:, None]] = np.where(
            used, table.take(at_win * m + new[:, None]) - table.take(at_lose * m + new[:, None]), 0.0)
        r, k = rows[duel], self.duel_count[duel] - 1
        w, lo = at_win[r, k] - r * m, at_lose[r, k] - r * m
        dk[r, k] = self._table[r, w] - self._table[r, lo]  # type: ignore[index]
        dkd[r, k] = dk[r, :, w] - dk[r, :, lo]
        dkd[r, :, k] = np.where(used[r], np.take_along_axis(dk[r, k], at_win[r] - r[:, None] * m, axis=1)
                                - np.take_along_axis(dk[r, k], at_lose[r] - r[:, None] * m, axis=1), 0.0)

    def _duel_terms(self, f: np.ndarray, at_win: np.ndarray, at_lose: np.ndarray, used: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per duel (a padded one gives 0s), at utilities ``f (runs, memory)``: ``u_w − u_l``,
        ``∂ log P_k / ∂(u_w − u_l)`` and the Fisher information ``I_k`` (module docstring)."""
        from scipy.special import ndtr

        cfg = self.config
        scale = np.sqrt(2.0) * cfg.noise
        diff = np.where(used, f.take(at_win) - f.take(at_lose), 0.0)
        z = diff / scale
        pdf = (1.0 - 2.0 * cfg.lapse) * _INV_SQRT_2PI * np.exp(-0.5 * z**2)
        prob = cfg.lapse + (1.0 - 2.0 * cfg.lapse) * ndtr(z)
        dz = np.where(used, pdf / prob, 0.0) / scale
        info = np.where(used, pdf**2 / np.maximum(prob * (1.0 - prob), 1e-300), 0.0) / scale**2
        return diff, dz, info

    def _posterior(self, iterations: int) -> None:
        """Fisher scoring from the current utilities of every run, block by block."""
        for block in self._blocks():
            self._block_posterior(iterations, block)

    def _blocks(self) -> list[slice]:
        """The runs in blocks of :data:`_BLOCK`."""
        return [slice(i, min(i + _BLOCK, self.runs)) for i in range(0, self.runs, _BLOCK)]

    def _block_posterior(self, iterations: int, rows: slice, cand: np.ndarray | None = None
                         ) -> tuple[np.ndarray, np.ndarray] | None:
        """Fisher scoring from the current utilities of the runs ``rows`` (module docstring, "What a step
        recomputes"); given candidates ``cand (runs, c, D)``, returns the posterior mean and SD of
        ``u_a − u_x`` for each against the incumbent ``x``, from the last iteration's factor."""
        cfg = self.config
        m = cfg.memory
        kd = max(int(self.duel_count.max()), 1)
        used, at_win, at_lose = self._duel_index(rows, kd)
        dk, dkd = self._duel_matrices()
        d, e = dk[rows, :kd], np.ascontiguousarray(dkd[rows, :kd, :kd])
        runs = len(used)
        valid = np.arange(m)[None, :] < self.count[rows, None]
        f = np.where(valid, self.utility[rows], 0.0)
        for _ in range(iterations):
            diff, dz, info = self._duel_terms(f, at_win, at_lose, used)
            s = np.sqrt(info)
            c = info * diff + dz  # A (W u + ∇ log p) = Aᵀ-coefficients of the right-hand side
            t = s * (e @ c[:, :, None])[:, :, 0]
            x = np.empty((runs, kd + 1, kd + 1))  # [[S, ·], [tᵀ, 1 + tᵀt]], its lower triangle
            scaled_duels(e, s, x[:, :kd, :kd])  # e · (s_i s_j), compiled
            x.reshape(runs, -1)[:, :kd * (kd + 2):kd + 2] += 1.0
            x[:, kd, :kd] = t
            x[:, kd, kd] = 1.0 + np.einsum("rk,rk->r", t, t)
            low = np.linalg.cholesky(x)  # its last row is [(L⁻¹ t)ᵀ, ·]
            a = c - s * back_substitution(low, low[:, kd, :kd])  # b = Aᵀ a
            f = np.where(valid, (a[:, None, :] @ d)[:, 0], 0.0)
        self.utility[rows] = f
        if cand is None:
            return None
        n, width = int(self.count.max()), cand.shape[1]
        k_star = rbf_kernel(self.points[rows, :n], cand, cfg.length_scale, cfg.amplitude).reshape(-1, width)
        inc = np.arange(runs) * m + self.incumbent[rows]
        to_n = np.arange(runs)[:, None] * (n - m)  # from run · memory + slot to run · n + slot
        h = k_star.take(at_win + to_n, axis=0) - k_star.take(at_lose + to_n, axis=0)  # A (k_a − k_x)
        h -= np.take_along_axis(d, self.incumbent[rows, None, None], axis=2)
        gain = (a[:, None, :] @ h)[:, 0]
        h *= s[:, :, None]
        q = _forward(low, h)
        prior = (cfg.amplitude**2 + self._table[rows].reshape(-1, m).take(inc * m + self.incumbent[rows])[:, None]
                 - 2.0 * k_star.take(inc + to_n[:, 0], axis=0))
        return gain, np.sqrt(np.maximum(prior - np.einsum("rkc,rkc->rc", q, q), 0.0))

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
            best[block] = np.argmax(expected_improvement(*self._duel_moments(block, cand[block])), axis=1)
        return cand[np.arange(self.runs), best]

    def _duel_moments(self, rows: slice, cand: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One Fisher-scoring iteration of the runs ``rows``, then the posterior mean and SD of
        ``u_a − u_x`` for each of their candidates ``cand (runs, c, D)`` against the incumbent ``x``."""
        return self._block_posterior(1, rows, cand)  # type: ignore[return-value]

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
        self._extend_duels(new, duel)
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
        if self._dk is not None:  # the compacted runs' duel matrices afresh; the others' are unchanged
            self._dk[runs], self._dkd[runs] = self._duel_rows(runs)  # type: ignore[index]
