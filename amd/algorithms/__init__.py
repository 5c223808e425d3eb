"""The algorithms layer: learners and their algorithmic configurations, and nothing about who rewards them.

What it is: HCGS and its parts — micro-clusters, kernel interpolation, conjugate gradients
(:mod:`~amd.algorithms.hcgs`, :mod:`~amd.algorithms.avq`, :mod:`~amd.algorithms.dski`,
:mod:`~amd.algorithms.cg`; [JW03, Sec. 4]); the peers, (1+1)-ES, confirmed ES and CMA-ES by
rankings (:mod:`~amd.algorithms.peers`, pycma's arithmetic batched in :mod:`~amd.algorithms.cma_es`);
our Gaussian bisection and its noise-aware version (:mod:`~amd.algorithms.bisection`, with the cut
maths in :mod:`~amd.algorithms.cuts` and expectation propagation in
:mod:`~amd.algorithms.expectation`); preferential Bayesian optimisation
(:mod:`~amd.algorithms.pbo`); a particle belief practising by Thompson sampling
(:mod:`~amd.algorithms.particles`); any learner in a subspace (:mod:`~amd.algorithms.subspace`); and
every learner by name with its algorithmic default (:mod:`~amd.algorithms.registry`). One module
per learner family. A person's or a listener's configuration, and the configuration each use gives a
learner, belong to the teaching layer (:mod:`amd.teaching.person`); the audible subspace to the
speech layer (:mod:`amd.speech.audible`).

What it may import: :mod:`amd.core` (and numpy, scipy, pycma).

Which chapters use it: Chapter 4 (HCGS), 8 (the peers, Gaussian bisection), 10 (the noise-aware
bisection, PBO, the subspace), 11 (the particle belief), 13 (the noise-aware bisection with every
answer revisited, on Table 1's cube); Chapters 6 and 7 through the brain and the sessions.
"""
