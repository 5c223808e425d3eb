"""Associative memory for contexts: IHDR and a brute-force baseline [JW03, Sec. 5.4].

Chapter 5, *IHDR memory*. :class:`IHDR` (:mod:`amd.memory.ihdr`) grows a tree of prototypes
from its parts and equations in :mod:`amd.memory.tree`; :class:`BruteForceMemory`
(:mod:`amd.memory.brute`) scans every prototype. The chapter's experiments are in
:mod:`amd.results.memory`.
"""

from amd.memory.brute import BruteForceMemory
from amd.memory.distances import MAX_MAGNITUDE
from amd.memory.ihdr import IHDR, LEAF_METRICS, EmptyMemoryError
from amd.memory.tree import gram_schmidt, sdnll_weights, split_due, subspace_capture

__all__ = ["IHDR", "BruteForceMemory", "EmptyMemoryError", "LEAF_METRICS", "MAX_MAGNITUDE", "sdnll_weights",
           "gram_schmidt", "split_due", "subspace_capture"]
