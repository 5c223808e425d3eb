"""Expectation propagation for the noise-aware Gaussian bisection: every answer revisited (Chapter 13).

The learner's own update (assumed-density filtering, :mod:`amd.algorithms.bisection`) cuts the belief
once per answer, with the belief of that moment. A lapse early in a run then stays in the belief at
full weight, although the answers after it contradict it. Expectation propagation [Minka 2001]
keeps each answer as a Gaussian *site*, a precision ``τᵢ ≥ 0`` and a shift ``νᵢ`` along its cut
normal ``nᵢ``, and refits the sites. The belief is the prior times the sites,

.. math::

    \\Lambda = \\lambda_0 I + \\sum_i \\tau_i n_i n_i^\\top, \\quad \\eta = \\eta_0 + \\sum_i \\nu_i n_i,
    \\quad \\Sigma = \\Lambda^{-1}, \\quad \\mu = \\Sigma \\eta .

One pass updates every site at once (parallel EP, as for Gaussian-process classification
[Rasmussen & Williams 2006, Sec. 3.6]). It takes the site out of the belief, leaving the cavity
``m₋ᵢ = v₋ᵢ (mᵢ/vᵢ − νᵢ)``, ``v₋ᵢ = 1/(1/vᵢ − τᵢ)``, with ``mᵢ = nᵢᵀμ`` and ``vᵢ = nᵢᵀΣnᵢ``. It then matches
the mean ``m̂`` and variance ``v̂`` of the cavity times the answer's likelihood
``f + (1 − 2f) Φ((nᵢᵀt − cᵢ)/κᵢ)`` (:func:`amd.algorithms.bisection.probit_moments`). The new site is

.. math::

    \\tau_i' = \\max(1/\\hat v - 1/v_{-i}, 0), \\quad \\nu_i' = \\hat m (1/v_{-i} + \\tau_i') - m_{-i}/v_{-i},

damped, ``τᵢ ← (1 − δ) τᵢ + δ τᵢ'`` (and ``νᵢ`` the same way). The clip at 0 keeps ``Λ`` positive
definite: a site whose answer contradicts the rest (a tilted variance above the cavity's) then only
shifts the mean. The mean is matched and the site adds no precision.

The learner's widening of a belief finer than it can trust is a forgetting. It divides the prior and
every site by ``widen²``, which is ``Σ`` times ``widen²``. It also *freezes* those sites, so that no later
pass restores their weight. Only the answers since then are revisited.

References: T. P. Minka, "Expectation propagation for approximate Bayesian inference", UAI 2001;
C. E. Rasmussen, C. K. I. Williams, *Gaussian Processes for Machine Learning*, MIT Press 2006.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

__all__ = ["Sites", "SITE_FIELDS"]

#: The per-run arrays of :class:`Sites` as saved in a learner's state (``sites_`` + name).
SITE_FIELDS = ("normal", "offset", "kappa", "tau", "nu", "active", "frozen")
#: Smallest cavity precision used (a site may not take more than the belief has).
_MIN_CAVITY_PRECISION = 1e-12
#: Smallest fraction of the variance along a cut that an answer keeps (keeps Σ positive definite):
#: of the cavity's here, of the belief's in the learner's own cut (:mod:`amd.algorithms.bisection`).
_MIN_VARIANCE_KEPT = 1e-6


class Sites:
    """The answers of a batch of runs as EP sites, and the belief they make with the prior.

    Parameters
    ----------
    prior_precision : numpy.ndarray, shape (runs,)
        ``λ₀``, the prior's precision ``1/s₀²`` (the prior is isotropic).
    prior_shift : numpy.ndarray, shape (runs, D)
        ``η₀ = λ₀ x₀``, with ``x₀`` the prior's mean.

    Notes
    -----
    Site ``i`` of a run is the cut ``nᵢᵀt > cᵢ`` (oriented towards the answered side, the indifference
    band already in ``cᵢ``) heard with probit scale ``κᵢ``. ``active`` is false where the learner did
    not use the answer (a Good it ignores, a cut of no variance). Every run of the batch has answered
    as often as the others, so the site axis is shared. See the module docstring.
    """

    def __init__(self, prior_precision: np.ndarray, prior_shift: np.ndarray) -> None:
        runs, dim = prior_shift.shape
        self.prior_precision = np.asarray(prior_precision, dtype=float).copy()
        self.prior_shift = np.asarray(prior_shift, dtype=float).copy()
        self.count = 0
        capacity = 64
        self.normal = np.zeros((runs, capacity, dim))
        self.offset = np.zeros((runs, capacity))
        self.kappa = np.ones((runs, capacity))
        self.tau = np.zeros((runs, capacity))
        self.nu = np.zeros((runs, capacity))
        self.active = np.zeros((runs, capacity), dtype=bool)
        self.frozen = np.zeros((runs, capacity), dtype=bool)

    def add(self, normal: np.ndarray, offset: np.ndarray, kappa: np.ndarray, active: np.ndarray) -> None:
        """Append one answer per run as a new site of no weight yet (the next pass gives it one)."""
        if self.count == self.normal.shape[1]:
            grow = max(self.count, 64)
            for name in SITE_FIELDS:
                arr = getattr(self, name)
                extra = np.full((arr.shape[0], grow, *arr.shape[2:]), 1.0 if name == "kappa" else 0, arr.dtype)
                setattr(self, name, np.concatenate([arr, extra], axis=1))
        i = self.count
        self.normal[:, i], self.offset[:, i], self.kappa[:, i], self.active[:, i] = normal, offset, kappa, active
        self.count += 1

    def keep(self, mask: np.ndarray) -> None:
        """Keep only the runs where ``mask`` is true."""
        self.prior_precision, self.prior_shift = self.prior_precision[mask], self.prior_shift[mask]
        for name in SITE_FIELDS:
            setattr(self, name, getattr(self, name)[mask])

    def forget(self, runs: np.ndarray, factor: float) -> None:
        """Divide the prior and every site of ``runs`` (a boolean mask) by ``factor`` (Σ times
        ``factor``) and freeze those sites."""
        n = self.count
        self.prior_precision[runs] /= factor
        self.prior_shift[runs] /= factor
        self.tau[runs, :n] /= factor
        self.nu[runs, :n] /= factor
        self.frozen[runs, :n] = True

    def belief(self) -> tuple[np.ndarray, np.ndarray]:
        """``(μ, Σ)`` of the prior times the sites, shapes ``(runs, D)`` and ``(runs, D, D)``."""
        n = self.count
        normal = self.normal[:, :n]
        dim = normal.shape[-1]
        weighted = np.swapaxes(normal * self.tau[:, :n, None], 1, 2)  # (runs, D, n)
        precision = weighted @ normal + self.prior_precision[:, None, None] * np.eye(dim)
        shift = self.prior_shift + np.einsum("rn,rni->ri", self.nu[:, :n], normal)
        cov = np.linalg.inv(precision)
        cov = 0.5 * (cov + np.swapaxes(cov, 1, 2))
        return np.einsum("rij,rj->ri", cov, shift), cov

    def refit(self, flip: np.ndarray, passes: int, damping: float,
              moments: Callable[..., tuple[np.ndarray, ...]]) -> tuple[np.ndarray, np.ndarray]:
        """Run ``passes`` damped parallel EP passes over the unfrozen active sites and return the belief.

        Parameters
        ----------
        flip : numpy.ndarray, shape (runs,)
            The lapse (flip) probability ``f`` of the likelihood.
        passes : int
            Passes (≥ 1).
        damping : float
            ``δ`` in ``(0, 1]``.
        moments : callable
            ``moments(alpha, rho, f) -> (E[y], Var[y], ...)`` of the standardised projection
            (:func:`amd.algorithms.bisection.probit_moments`).
        """
        n = self.count
        normal, offset, kappa = self.normal[:, :n], self.offset[:, :n], self.kappa[:, :n]
        update = self.active[:, :n] & ~self.frozen[:, :n]
        f = flip[:, None]
        for _ in range(passes):
            mean, cov = self.belief()
            projected = normal @ cov  # (runs, n, D): nᵢᵀΣ (Σ symmetric)
            v = np.maximum(np.einsum("rni,rni->rn", projected, normal), 1e-300)
            m = np.einsum("rni,ri->rn", normal, mean)
            tau, nu = self.tau[:, :n], self.nu[:, :n]
            cavity_precision = np.maximum(1.0 / v - tau, _MIN_CAVITY_PRECISION)
            cavity_var = 1.0 / cavity_precision
            cavity_mean = cavity_var * (m / v - nu)
            scale = np.sqrt(cavity_var + kappa**2)
            shift, var = moments((cavity_mean - offset) / scale, np.sqrt(cavity_var) / scale, f)[:2]
            tilted_mean = cavity_mean + np.sqrt(cavity_var) * shift
            tilted_var = cavity_var * np.maximum(var, _MIN_VARIANCE_KEPT)
            new_tau = np.maximum(1.0 / tilted_var - cavity_precision, 0.0)
            new_nu = tilted_mean * (cavity_precision + new_tau) - cavity_mean * cavity_precision
            self.tau[:, :n] = np.where(update, (1.0 - damping) * tau + damping * new_tau, tau)
            self.nu[:, :n] = np.where(update, (1.0 - damping) * nu + damping * new_nu, nu)
        return self.belief()

    # -- state ----------------------------------------------------------------------------------
    def state(self) -> dict[str, np.ndarray]:
        """The arrays to save (``sites_`` + field, the prior's two and the count implied by the shapes)."""
        n = self.count
        out = {f"sites_{name}": getattr(self, name)[:, :n].copy() for name in SITE_FIELDS}
        out["sites_prior_precision"] = self.prior_precision.copy()
        out["sites_prior_shift"] = self.prior_shift.copy()
        return out

    @classmethod
    def from_state(cls, state: dict[str, Any], runs: int, dim: int, answers: int) -> "Sites":
        """Rebuild from :meth:`state` after checking every array's type, shape and range (at most
        ``answers`` sites: one per answer the learner counted)."""
        def array(name: str, shape: tuple[int, ...], kind: str) -> np.ndarray:
            key = f"sites_{name}"
            if key not in state:
                raise ValueError(f"state field {key!r} is missing")
            arr = np.asarray(state[key])
            if arr.dtype.kind not in kind or arr.shape != shape:
                raise ValueError(f"state field {key!r} must have shape {shape}, got {arr.dtype} {arr.shape}")
            if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
                raise ValueError(f"state field {key!r} must be finite (no NaN or inf)")
            return arr

        raw = np.asarray(state.get("sites_tau", np.zeros((runs, 0))))
        count = raw.shape[1] if raw.ndim == 2 else -1
        if not 0 <= count <= answers:
            raise ValueError(f"state field 'sites_tau' must have shape ({runs}, n) with n in [0, {answers}]")
        obj = cls(array("prior_precision", (runs,), "f"), array("prior_shift", (runs, dim), "f"))
        if np.any(obj.prior_precision <= 0):
            raise ValueError("state field 'sites_prior_precision' must be > 0")
        for name in SITE_FIELDS:
            shape = (runs, count, dim) if name == "normal" else (runs, count)
            arr = array(name, shape, "b" if name in ("active", "frozen") else "f")
            if name in ("kappa", "tau") and np.any(arr < 0):
                raise ValueError(f"state field 'sites_{name}' must be >= 0")
            setattr(obj, name, arr.astype(getattr(obj, name).dtype, copy=True))
        obj.count = count
        return obj
