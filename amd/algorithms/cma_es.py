"""pycma's CMA-ES for many runs at once: the arithmetic of its ``ask`` and ``tell``, without its bookkeeping.

The learner ``"cma"`` of Chapter 8 (:class:`amd.algorithms.peers.RankedCMA`) ranks every generation of
a CMA-ES by the teacher's comparisons. pycma (N. Hansen, ``cma`` 4.6.0) holds one run per object and
spends most of each ``tell`` and ``ask`` on what a ranking-only use never reads: option look-ups,
archives of the solutions sent, the best solution, fitness histories, timers, checks and warnings.
:class:`PycmaBatch` keeps the numbers only, for a batch of runs. For the options
:class:`~amd.algorithms.peers.RankedCMA` gives pycma (the default CMA-ES with active covariance
update and cumulative step-size adaptation, a largest coordinate standard deviation, no bounds),
one generation is, as in pycma [Hansen 2016, "The CMA Evolution Strategy: A Tutorial",
arXiv:1604.00772, Eq. 9–10, 24, 30–31, 43–47]:

.. math::

    x_k = m + \\sigma\\, s \\odot B (D \\odot z_k), \\qquad m' = \\sum_{i \\le \\mu} w_i\\, x_{i:\\lambda},

    p_\\sigma \\leftarrow (1 - c_\\sigma) p_\\sigma + \\sqrt{c_\\sigma (2 - c_\\sigma) \\mu_{\\mathrm{eff}}}\\,
        C^{-1/2} \\frac{m' - m}{\\sigma s}, \\qquad
    p_c \\leftarrow (1 - c_c) p_c + h_\\sigma \\sqrt{c_c (2 - c_c) \\mu_{\\mathrm{eff}}}\\, \\frac{m' - m}{\\sigma s},

    C \\leftarrow \\Big(1 - c_1^a - c_\\mu \\sum_j w_j\\Big) C + c_1 p_c p_c^\\top
        + c_\\mu \\sum_j w_j^\\circ y_j y_j^\\top, \\qquad
    \\sigma \\leftarrow \\sigma \\exp\\Big(\\frac{c_\\sigma}{d_\\sigma}
        \\Big(\\frac{\\lVert p_\\sigma \\rVert}{\\mathrm E\\lVert N(0, I) \\rVert} - 1\\Big)\\Big),

with the negative weights rescaled by the Mahalanobis length of their steps (:math:`w_j^\\circ`), the
eigendecomposition :math:`C = B D^2 B^\\top` renewed before sampling, and the coordinate scaling ``s``
cut so that no standard deviation :math:`\\sigma s_i \\sqrt{C_{ii}}` exceeds pycma's ``maxstd``.

The same numbers, bit for bit
-----------------------------
The constants (weights, learning rates, damping) are read from a pycma strategy built with the same
options. Every operation is pycma's, in pycma's order, on each run's numbers: elementwise
operations batched over the runs give the same results as pycma's on one run; pycma's matrix
products (``numpy.dot`` of one run's arrays) are batched ``matmul`` of arrays in the same memory
layout (``B`` column-major, as pycma's ``B[:, idx]``), which BLAS computes alike; pycma's sums of
Python scalars are summed in their order, and its powers of scalars are the C library's ``pow`` of
each element (``x ** 0.5`` of an array is a square root, of a scalar a ``pow``, and the two differ
in the last bit now and then; NumPy's ``power`` of arrays is a vectorised approximation on processors
with AVX-512, which differs from ``pow`` in about one element in twenty). The same normal draws give the same generations
(``tests/algorithms/test_peers.py`` runs pycma beside it). pycma's move of an ill-conditioned
covariance (a sampler condition above 10¹²) into a linear transformation of the genotypes is not
reproduced: :meth:`PycmaBatch.ask` raises instead.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from amd.core.streams import stream

__all__ = ["PYCMA_VERSION", "PycmaConstants", "PycmaBatch", "reproducible"]

#: The pycma release whose arithmetic :class:`PycmaBatch` performs.
PYCMA_VERSION = "4.6.0"


def _libm_pow(x: float, exponent: float) -> float:
    try:
        return math.pow(x, exponent)
    except OverflowError:  # NumPy's scalars overflow to infinity
        return math.inf


#: The C library's ``pow`` of each element, as NumPy computes a power of two scalars.
_LIBM_POW = np.frompyfunc(_libm_pow, 2, 1)


def _pow(x: np.ndarray | float, exponent: np.ndarray | float) -> np.ndarray:
    """``x ** exponent`` element by element as pycma's scalars compute it: the C library's ``pow``, not
    the square root of arrays nor ``numpy.power`` of arrays (on a processor with AVX-512 NumPy takes a
    vectorised approximation whose last bit differs now and then). The bases are not negative."""
    return np.asarray(_LIBM_POW(x, exponent), dtype=float)


@dataclass(frozen=True)
class PycmaConstants:
    """The constants and the initial distribution of one pycma configuration (:meth:`from_strategy`)."""

    dim: int
    popsize: int
    mu: int
    sigma0: float
    positive_weights: np.ndarray
    weights: tuple[float, ...]
    mueff: float
    cc: float
    cmean: float
    c1: float
    cmu: float
    cs: float
    damps: float
    dampfac: Any
    dampdown: float
    max_delta_log_sigma: float
    chi_n: float
    lazy_gap: float
    maxstd: float
    conditions: tuple[float, float]
    redistribute_sigma_above: float
    redistribute_scaling_above: float
    initial: tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray]  # C, B, D, sigma, scaling

    @classmethod
    def from_strategy(cls, es: Any) -> "PycmaConstants":
        """The constants of a fresh ``cma.CMAEvolutionStrategy`` ``es`` (which stays unchanged)."""
        from cma import evolution_strategy
        from cma.utilities.math import Mh

        probe = copy.deepcopy(es)
        probe.adapt_sigma.initialize(probe)  # pycma does it in the first tell
        sp, sm, opts, adapt = probe.sp, probe.sm, probe.opts, probe.adapt_sigma
        # The first tell finalises the negative weights once more (their last bit may change).
        told = copy.deepcopy(es)
        told.opts["randn"] = stream(0).standard_normal  # any draws: only the weights are read
        solutions = told.ask()
        told.tell(solutions, list(np.arange(len(solutions), dtype=float)))
        c1 = opts["CMA_on"] * opts["CMA_rankone"] * sm.parameters(
            mueff=sp.weights.mueff, lam=sp.weights.lambda_).get("c1", sp.c1)
        cmu = opts["CMA_on"] * opts["CMA_rankmu"] * sm.parameters().get("cmu", sp.cmu)
        return cls(dim=probe.N, popsize=sp.popsize, mu=sp.weights.mu, sigma0=probe.sigma0,
                   positive_weights=told.sp.weights.positive_weights,
                   weights=tuple(told.sp.weights(sp.popsize)), mueff=sp.weights.mueff, cc=sp.cc,
                   cmean=sp.cmean, c1=c1, cmu=cmu, cs=adapt.cs, damps=adapt.damps,
                   dampfac=opts["CSA_dampfac"], dampdown=adapt.dampdown_fac,
                   max_delta_log_sigma=adapt.max_delta_log_sigma, chi_n=Mh.chiN(probe.N),
                   lazy_gap=sm.lazy_update_gap, maxstd=opts["maxstd"],
                   conditions=tuple(opts["conditioncov_alleviate"]),
                   redistribute_sigma_above=evolution_strategy._redistribute_sigma_above,
                   redistribute_scaling_above=evolution_strategy._redistribute_sigma_vec_above,
                   initial=(sm.C, sm.B, sm.D, probe.sigma, np.ones(probe.N) * probe.sigma_vec.scaling))


def reproducible(es: Any) -> bool:
    """Whether :class:`PycmaBatch` performs the arithmetic of the fresh pycma strategy ``es``: pycma
    4.6.0 with the options it reproduces (anything else keeps pycma itself)."""
    import cma
    from cma import boundary_handler, sampler, sigma_adaptation
    from cma.options_parameters import CMAOptions

    opts = es.opts
    checks = (
        cma.__version__ == PYCMA_VERSION, type(es.sm) is sampler.GaussFullSampler,
        type(es.adapt_sigma) is sigma_adaptation.CMAAdaptSigmaCSA,
        type(es.boundary_handler) is boundary_handler.BoundNone, es.gp.isidentity, es.gp.scales == 1,
        es.sp.lam_mirr == 0, es.sp.cmean == 1, not opts["CMA_elitist"], opts["CMA_diagonal"] == 0,
        not opts["CMA_diagonal_decoding"], opts["CMA_active"] is True, not opts["integer_variables"],
        opts["minstd"] == 0, np.isscalar(opts["maxstd"]), opts["mindx"] == 0,
        opts["CSA_clip_length_value"] is None, not opts["CSA_squared"], not opts["CSA_invariant_path"],
        not opts["CSA_disregard_length"], not opts["stall_sigma_change_on_divergence_iterations"],
        not opts["pc_line_samples"], not es.mean_shift_samples, not es.sm.constant_trace,
        es.sm.condition_limit == np.inf, es.sm.eigenmethod is np.linalg.eigh, es.countiter == 0,
        not CMAOptions._ps_for_pc, CMAOptions._hsig, not CMAOptions._stationary_sphere,
        es.c1_dynamic is None and es.cc_dynamic is None and es.cmu_dynamic is None,
        np.size(es.sigma_vec.scaling) in (1, es.N))
    return all(bool(c) for c in checks)


def _eigh(C: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``numpy.linalg.eigh`` of each matrix, and where it failed (no convergence or an eigenvalue ≤ 0)."""
    try:
        D, B = np.linalg.eigh(C)
    except np.linalg.LinAlgError:  # find the matrices that fail, one by one
        D, B = np.zeros(C.shape[:2]), np.zeros(C.shape)
        failed = np.zeros(len(C), dtype=bool)
        for i, c in enumerate(C):
            try:
                D[i], B[i] = np.linalg.eigh(c)
            except np.linalg.LinAlgError:
                failed[i] = True
        return D, B, failed | np.any(D <= 0, axis=1)
    return D, B, np.any(D <= 0, axis=1)


class PycmaBatch:
    """Runs of CMA-ES with the numbers of pycma's ``ask`` and ``tell`` (module docstring).

    Parameters
    ----------
    constants : PycmaConstants
        The configuration, read from a pycma strategy with the same options.
    x0 : array_like, shape (runs, dim)
        The initial means (genotypes).
    generators : sequence of numpy.random.Generator
        Each run's normal draws (pycma's ``randn``: ``standard_normal((popsize, dim))`` per generation).

    Notes
    -----
    ``Bt[r]`` is run ``r``'s ``B`` transposed (``B`` is column-major in pycma, so ``Bt`` is row-major).
    """

    _fields = ("mean", "sigma", "C", "Bt", "D", "pc", "ps", "scaling", "countiter", "count_tell",
               "last_update", "pop")

    def __init__(self, constants: PycmaConstants, x0: Any, generators: list[np.random.Generator]) -> None:
        k = self.k = constants
        self.mean = np.array(x0, dtype=float)
        runs, n = self.mean.shape
        C, B, D, sigma, scaling = constants.initial
        self.sigma = np.full(runs, sigma)
        self.C = np.repeat(C[None], runs, axis=0)
        self.Bt = np.repeat(B.T[None], runs, axis=0)
        self.D = np.repeat(D[None], runs, axis=0)
        self.pc = np.zeros((runs, n))
        self.ps = np.zeros((runs, n))
        self.scaling = np.repeat(scaling[None], runs, axis=0)
        self.countiter = np.zeros(runs, dtype=np.int64)
        self.count_tell = np.zeros(runs, dtype=np.int64)
        self.last_update = np.zeros(runs, dtype=np.int64)
        self.pop = np.zeros((runs, k.popsize, n))
        self.generators = list(generators)
        # What depends on h_σ only, computed as pycma computes it (h_σ a numpy bool).
        per_hsig = []
        for hsig in (np.False_, np.True_):
            c1a = k.c1 * (1 - (1 - hsig**2) * k.cc * (2 - k.cc))
            weights = np.array([c1a] + [k.cmu * w for w in k.weights], copy=True)
            per_hsig.append((weights, 1 + 0 - sum(weights), (k.c1 / (c1a + 1e-23))**0.5))
        self._weights = np.stack([p[0] for p in per_hsig])
        self._decay = np.array([p[1] for p in per_hsig])
        self._pc_factor = np.array([p[2] for p in per_hsig])
        self._negative = np.flatnonzero(self._weights[1] < 0)
        if not np.array_equal(self._negative, np.flatnonzero(self._weights[0] < 0)):
            raise ValueError("the negative weights must not depend on h_sigma")

    def keep(self, mask: np.ndarray) -> None:
        """Keep only the runs where ``mask`` is true."""
        for name in self._fields:
            setattr(self, name, getattr(self, name)[mask])
        self.generators = [g for g, m in zip(self.generators, mask) if m]

    # -- ask ----------------------------------------------------------------------------------------
    def ask(self, rows: np.ndarray) -> np.ndarray:
        """The next generation of the runs ``rows``, ``(len(rows), popsize, dim)`` genotypes."""
        k = self.k
        variances = np.diagonal(self.C[rows], axis1=1, axis2=2)
        condition = k.conditions[0]
        if condition and np.isfinite(condition):
            ill = np.max(variances, axis=1) / np.min(variances, axis=1) >= condition
            if ill.any():
                self._alleviate_in_coordinates(rows[ill])
        if k.conditions[-1] and np.any((self.D[rows, -1] / self.D[rows, 0])**2 >= k.conditions[-1]):
            raise NotImplementedError("a covariance's condition exceeds pycma's limit for a geno-pheno "
                                      "transformation, which PycmaBatch does not reproduce")
        self._update_now(rows, k.lazy_gap)
        arz = np.stack([self.generators[r].standard_normal((k.popsize, k.dim)) for r in rows])
        B = np.swapaxes(self.Bt[rows], 1, 2)
        ary = np.swapaxes(B @ np.swapaxes(self.D[rows][:, None, :] * arz, 1, 2), 1, 2)
        ary = self.scaling[rows][:, None, :] * ary
        pop = self.mean[rows][:, None, :] + self.sigma[rows][:, None, None] * ary
        self.pop[rows] = pop
        return pop

    def _update_now(self, rows: np.ndarray, gap: float) -> None:
        told, last = self.count_tell[rows], self.last_update[rows]
        stale = ~((told < last + gap) | ((gap == told - last) & (told - last == 0)))
        due = rows[stale]
        if len(due):
            self._decompose(due)
            self.last_update[due] = self.count_tell[due]

    def _decompose(self, rows: np.ndarray) -> None:
        """pycma's ``_decompose_C`` of the runs ``rows``: symmetrise, eigendecompose, sort, roots."""
        C = self.C[rows]
        C = (C + np.swapaxes(C, 1, 2)) / 2
        d_old = self.D[rows]
        D, B, failed = _eigh(C)
        self.C[rows] = C
        if failed.any():  # pycma's repair: lift the diagonal by the smallest variance, decompose again
            bad = rows[failed]
            min_di2 = _pow(np.min(d_old[failed], axis=1), 2.0)
            diagonal = np.arange(self.k.dim)
            self.C[bad[:, None], diagonal, diagonal] += min_di2[:, None]
            self.D[bad] = (d_old[failed]**2 + min_di2[:, None])**0.5
            self._decompose(bad)
            rows, D, B = rows[~failed], D[~failed], B[~failed]
        idx = np.argsort(D, axis=1)
        D = np.take_along_axis(D, idx, axis=1)
        B = np.take_along_axis(B, idx[:, None, :], axis=2)
        D **= 0.5
        self.D[rows] = D
        self.Bt[rows] = np.swapaxes(B, 1, 2)

    def _alleviate_in_coordinates(self, rows: np.ndarray) -> None:
        """pycma's ``alleviate_conditioning_in_coordinates``: the variances move into the scaling."""
        self._update_now(rows, 0)
        C = self.C[rows]
        factors = np.diagonal(C, axis1=1, axis2=2)**0.5
        c = C.copy()
        for i in range(c.shape[1]):
            fac = _pow(c[:, i, i], 0.5)
            c[:, :, i] /= fac[:, None]
            c[:, i, :] /= fac[:, None]
        self.C[rows] = (c + np.swapaxes(c, 1, 2)) / 2.0
        self._decompose(rows)
        self.scaling[rows] *= factors
        self.pc[rows] /= factors

    # -- tell ---------------------------------------------------------------------------------------
    def tell(self, rows: np.ndarray, order: np.ndarray) -> None:
        """Update the runs ``rows`` from the ranking of their last generation: ``order[j, i]`` is run
        ``rows[j]``'s candidate ranked ``i`` (pycma's ``tell`` with the ranks as function values)."""
        k = self.k
        n = k.dim
        self.countiter[rows] += 1
        pop = np.take_along_axis(self.pop[rows], order[:, :, None], axis=1)
        mold, sigma, scaling = self.mean[rows], self.sigma[rows], self.scaling[rows]
        Bt, D = self.Bt[rows], self.D[rows]
        B = np.swapaxes(Bt, 1, 2)
        mean = k.positive_weights @ pop[:, :k.mu]
        # CSA's path from the isotropic mean shift (B and D from before the update), and h_σ
        inner = (Bt @ ((mean - mold) / scaling)[:, :, None])[:, :, 0]
        shift = (B @ (inner / D)[:, :, None])[:, :, 0]
        shift *= (k.mueff**0.5 / sigma / k.cmean)[:, None]
        ps = self.ps[rows] * (1 - k.cs)
        ps += np.sqrt(k.cs * (2 - k.cs)) * shift
        squared_sum = np.sum(ps**2, axis=1) / (1 - _pow(1 - k.cs, 2.0 * self.countiter[rows]))
        hsig = squared_sum / n - 1 < 1 + 4. / (n + 1)
        h = hsig.astype(np.int64)
        pc = (1 - k.cc) * self.pc[rows] + (hsig * (
            (k.cc * (2 - k.cc) * k.mueff)**0.5 / sigma / k.cmean))[:, None] * (mean - mold) / scaling
        encoded = (pop - mold[:, None, :]) / (sigma[:, None] * scaling)[:, None, :]
        vectors = np.concatenate([(self._pc_factor[h][:, None] * pc)[:, None, :], encoded], axis=1)
        weights = self._weights[h]
        C = self.C[rows] * self._decay[h][:, None, None]
        steps = (Bt[:, None] @ vectors[:, self._negative, :, None])[..., 0] / D[:, None, :]
        squares = steps**2
        total = 0 + squares[..., 0]
        for j in range(1, n):
            total = total + squares[..., j]
        norms = _pow(total, 0.5)
        weights[:, self._negative] *= n / _pow(norms + 1e-9, 2.0)
        C += (weights[:, None, :] * np.swapaxes(vectors, 1, 2)) @ vectors
        if np.any(np.diagonal(C, axis1=1, axis2=2) < 0):
            raise RuntimeError("a sampler variance has become negative after the update")
        # the step size
        s = np.sqrt(np.sum(np.square(ps), axis=1)) / k.chi_n - 1
        s *= k.cs / k.damps
        s /= k.dampfac
        s = np.where(s < 0, s / k.dampdown, s)
        limit = k.max_delta_log_sigma
        s = np.where(s < -limit, -limit, np.where(s > limit, limit, s))
        sigma = sigma * np.exp(s)
        self.mean[rows], self.ps[rows], self.pc[rows], self.C[rows] = mean, ps, pc, C
        self.sigma[rows] = sigma
        self.count_tell[rows] += 1
        self._stds_into_limits(rows)
        self._redistribute_sigma(rows)

    def _stds_into_limits(self, rows: np.ndarray) -> None:
        """pycma's ``_stds_into_limits``: cut the scaling where a standard deviation exceeds ``maxstd``."""
        k = self.k
        bound = np.where(self.countiter[rows] <= 2, k.maxstd * np.exp(1e-4), k.maxstd * 1)
        scaling = self.scaling[rows]
        stds = (self.sigma[rows] * 1)[:, None] * (scaling * np.sqrt(np.diagonal(self.C[rows], axis1=1, axis2=2)))
        cut = (stds > bound[:, None]) & (stds != 0) & np.isfinite(scaling * k.maxstd)
        self.scaling[rows] = np.where(cut, scaling * k.maxstd / np.where(cut, stds, 1.0), scaling)
        low = np.min(self.scaling[rows], axis=1)
        high = rows[(low > k.redistribute_scaling_above) & (k.redistribute_scaling_above > 1)]
        if len(high):
            fac = np.min(self.scaling[high], axis=1)
            self.sigma[high] *= fac
            self.scaling[high] /= fac[:, None]

    def _redistribute_sigma(self, rows: np.ndarray) -> None:
        """pycma's move of a step size above ``1e9 σ₀`` into the covariance."""
        k = self.k
        if not k.redistribute_sigma_above > 1:
            return
        for r in rows[self.sigma[rows] > k.redistribute_sigma_above * k.sigma0]:
            alpha = float(self.sigma[r] / max(np.diagonal(self.C[r]))**0.5)
            if alpha > 1:
                self.C[r] *= alpha
                self.D[r] *= alpha**0.5
                self.sigma[r] /= alpha**0.5
