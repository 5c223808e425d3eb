"""Amnesic vector quantisation (AVQ) of the action space into micro-clusters [JW03, Sec. 4.1, 4.5, Eq. 12–13].

Each context owns a bounded list of at most ``nm`` action micro-clusters. A micro-cluster ``i`` has a
centre ``r(i)`` (an action), a visit count ``f(i)``, an amnesic sample count ``n(i)`` and a Q-value.
An action ``x`` is quantised as follows (Sec. 4.5):

* if it lies farther than the distance threshold from every centre and the list has a free slot, it
  starts a new micro-cluster at ``x``;
* otherwise the nearest centre moves towards it by the amnesic average (Eq. 6),
  ``r ← (1 − w) r + w x`` with ``w = (1 + μ(n))/n``, and ``f`` grows by one.

**Reorganisation** (Sec. 4.5) fights the under-use of most clusters once exploitation dominates. With
the visit-weighted centre (Eq. 12) :math:`L = \\sum_i f_i r_i / \\sum_i f_i`, every centre is pulled
towards it (Eq. 13) :math:`r'_i = (f_i r_i + k L)/(f_i + k)` — rarely visited clusters move most —
and the search box shrinks to enclose the new centres (:func:`enclosing_box`). The alternative keeps
the top-``k`` clusters by Q and frees the other slots (:func:`top_k_mask`).

Everything is batched over runs: centres have shape ``(runs, nm, D)`` and the per-cluster fields
``(runs, nm)``; ``active`` marks the used slots. The functions update the arrays **in place** where
they say so. Chapter 4, *DSKI, CG and HCGS*.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from amd.core.amnesic import AmnesicSchedule, amnesic_update
from amd.core.validation import check_array, check_int, check_real

__all__ = ["Assignment", "nearest_cluster", "assign", "assign_flat", "visit_weighted_centre",
           "pull_towards_centre", "top_k_mask", "enclosing_box"]


class Assignment(NamedTuple):
    """Where each run's action went: the cluster index and whether it created that cluster."""

    index: np.ndarray
    created: np.ndarray


def _check_clusters(centres: np.ndarray, active: np.ndarray) -> tuple[int, int, int]:
    if centres.ndim != 3:
        raise ValueError(f"centres must have shape (runs, nm, D), got {centres.shape}")
    if active.shape != centres.shape[:2] or active.dtype != bool:
        raise ValueError(f"active must be a bool array of shape {centres.shape[:2]}, "
                         f"got {active.dtype} {active.shape}")
    runs, nm, dim = (int(n) for n in centres.shape)
    return runs, nm, dim


def nearest_cluster(centres: np.ndarray, active: np.ndarray,
                    actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of the nearest active centre of each run and its Euclidean distance.

    Parameters
    ----------
    centres : numpy.ndarray, shape (runs, nm, D)
    active : numpy.ndarray of bool, shape (runs, nm)
    actions : array_like, shape (runs, D)

    Returns
    -------
    index, distance : numpy.ndarray, shape (runs,)
        For a run without active clusters the index is 0 and the distance ``inf``.
    """
    runs, _, dim = _check_clusters(centres, active)
    return _nearest_cluster(centres, active, check_array("actions", actions, shape=(runs, dim)))


def _nearest_cluster(centres: np.ndarray, active: np.ndarray,
                     actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`nearest_cluster` on checked arrays."""
    sq = ((centres - actions[:, None, :]) ** 2).sum(axis=2)
    sq = np.where(active, sq, np.inf)
    index = sq.argmin(axis=1)
    return index, np.sqrt(sq[np.arange(len(index)), index])


def assign(centres: np.ndarray, counts: np.ndarray, visits: np.ndarray, active: np.ndarray,
           actions: np.ndarray, threshold: np.ndarray | float,
           schedule: AmnesicSchedule) -> Assignment:
    """Quantise one action per run into its micro-cluster list [JW03, Sec. 4.1, 4.5] (in place).

    Parameters
    ----------
    centres : numpy.ndarray, shape (runs, nm, D)
        Centres ``r(i)``; updated in place.
    counts : numpy.ndarray, shape (runs, nm)
        Amnesic sample counts ``n(i)`` (the ``n`` of μ(n)); updated in place.
    visits : numpy.ndarray, shape (runs, nm)
        Visit counts ``f(i)``; updated in place.
    active : numpy.ndarray of bool, shape (runs, nm)
        Used slots; updated in place when a cluster is created.
    actions : array_like, shape (runs, D)
        The actions taken (finite).
    threshold : float or array_like, shape (runs,)
        Distance beyond which an action starts a new cluster (≥ 0), if a slot is free.
    schedule : AmnesicSchedule
        The μ(n) schedule of the centre update (Eq. 6–7).

    Returns
    -------
    Assignment
        ``index`` (runs,) of the cluster that received each action, ``created`` (runs,) bool.
    """
    runs, _, dim = _check_clusters(centres, active)
    actions = check_array("actions", actions, shape=(runs, dim))
    threshold = np.broadcast_to(check_array("threshold", threshold, low=0.0), (runs,))
    return assign_flat(centres, counts, visits, active, actions, threshold, schedule)


def assign_flat(centres: np.ndarray, counts: np.ndarray, visits: np.ndarray, active: np.ndarray,
                actions: np.ndarray, threshold: np.ndarray, schedule: AmnesicSchedule) -> Assignment:
    """:func:`assign` on checked arrays: ``actions`` float (runs, D) and ``threshold`` float (runs,)
    (HCGS, whose state is checked when it is built or loaded, calls it on every reward)."""
    index, distance = _nearest_cluster(centres, active, actions)
    free = ~active.all(axis=1)
    created = free & (distance > threshold)  # distance is inf for an empty list
    if created.any():
        slot = np.argmin(active, axis=1)  # first free slot
        rows = np.flatnonzero(created)
        index = index.copy()
        index[rows] = slot[rows]
        centres[rows, slot[rows]] = actions[rows]
        counts[rows, slot[rows]] = 1
        visits[rows, slot[rows]] = 1
        active[rows, slot[rows]] = True
    moved = ~created
    if moved.any():
        every = moved.all()
        rows = np.arange(len(index)) if every else np.flatnonzero(moved)
        cols = index[rows]
        count = counts[rows, cols] + 1
        counts[rows, cols] = count
        visits[rows, cols] += 1
        centres[rows, cols] = amnesic_update(centres[rows, cols], actions if every else actions[rows], count,
                                             schedule)
    return Assignment(index, created)


def visit_weighted_centre(centres: np.ndarray, visits: np.ndarray,
                          active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The visit-weighted mean ``L = Σ f_i r_i / Σ f_i`` of each run's centres [JW03, Eq. 12].

    Returns
    -------
    L : numpy.ndarray, shape (runs, D)
        NaN rows where no active cluster has been visited.
    defined : numpy.ndarray of bool, shape (runs,)
        Where ``Σ f_i > 0``.
    """
    _check_clusters(centres, active)
    f = np.where(active, visits, 0.0).astype(float)
    total = f.sum(axis=1)
    defined = total > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        centre = np.einsum("rn,rnd->rd", f, centres) / total[:, None]
    return np.where(defined[:, None], centre, np.nan), defined


def pull_towards_centre(centres: np.ndarray, visits: np.ndarray, active: np.ndarray,
                        weight: float) -> np.ndarray:
    """Eq. 12–13: every active centre moves to ``(f_i r_i + k L)/(f_i + k)``.

    Parameters
    ----------
    centres, visits, active :
        The micro-cluster arrays (not modified).
    weight : float
        ``k`` of Eq. 13, the weight of ``L`` (≥ 0; 0 leaves the centres in place). A cluster with
        ``f_i = 0`` moves onto ``L`` (when ``k > 0``).

    Returns
    -------
    numpy.ndarray, shape (runs, nm, D)
        The new centres; runs without visits (``L`` undefined) and inactive slots are unchanged.
    """
    k = check_real("weight", weight, low=0.0)
    centre, defined = visit_weighted_centre(centres, visits, active)
    f = visits.astype(float)[:, :, None]
    denom = f + k
    with np.errstate(invalid="ignore", divide="ignore"):
        pulled = (f * centres + k * centre[:, None, :]) / denom
    change = active[:, :, None] & defined[:, None, None] & (denom > 0)
    return np.where(change, pulled, centres)


def top_k_mask(q_values: np.ndarray, visits: np.ndarray, active: np.ndarray, k: int) -> np.ndarray:
    """Keep the ``k`` active clusters with the highest Q (ties: more visits, then lower index).

    Returns the new ``active`` mask, shape (runs, nm); a run with at most ``k`` active clusters keeps
    them all [JW03, Sec. 4.5, the top-k alternative].
    """
    k = check_int("k", k, low=1)
    if q_values.shape != active.shape or visits.shape != active.shape:
        raise ValueError("q_values, visits and active must have the same shape (runs, nm)")
    runs, nm = active.shape
    # Sort by (active, Q, visits, -index) descending with a stable lexsort.
    order = np.lexsort((np.broadcast_to(-np.arange(nm), (runs, nm)), visits, q_values, active),
                       axis=1)[:, ::-1]
    keep = np.zeros_like(active)
    np.put_along_axis(keep, order[:, :min(k, nm)], True, axis=1)
    return keep & active


def enclosing_box(centres: np.ndarray, active: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                  margin: float) -> tuple[np.ndarray, np.ndarray]:
    """The reduced search box ``S' ⊆ S`` that encloses the active centres [JW03, Sec. 4.5].

    ``S'`` is the bounding box of the active centres, widened on each side by ``margin`` times the
    old box's width, and intersected with the old box ``[lower, upper]``. Runs without active
    clusters keep their box.

    Parameters
    ----------
    centres : numpy.ndarray, shape (runs, nm, D)
    active : numpy.ndarray of bool, shape (runs, nm)
    lower, upper : numpy.ndarray, shape (runs, D)
        The current box ``S``.
    margin : float
        Relative widening (≥ 0). With 0 a dimension where all centres agree collapses to a point.

    Returns
    -------
    lower, upper : numpy.ndarray, shape (runs, D)
    """
    _check_clusters(centres, active)
    margin = check_real("margin", margin, low=0.0)
    big = np.where(active[:, :, None], centres, np.inf).min(axis=1)
    small = np.where(active[:, :, None], centres, -np.inf).max(axis=1)
    widen = margin * (upper - lower)
    new_lower = np.clip(big - widen, lower, upper)
    new_upper = np.clip(small + widen, lower, upper)
    some = active.any(axis=1)[:, None]
    return np.where(some, new_lower, lower), np.where(some, new_upper, upper)
