"""The core layer: the paper's learning loop and everything every other layer stands on [JW03, Sec. 2–4.1, 5.5].

What it is: the reward values and the error model (:mod:`~amd.core.rewards`), the batched learner
protocol with exact state (:mod:`~amd.core.learner`), EMMP and DUDC (:mod:`~amd.core.emmp`,
:mod:`~amd.core.dudc`), amnesic averaging (:mod:`~amd.core.amnesic`), the teachers' reward rules
(:mod:`~amd.core.teacher`), the Table 1 task (:mod:`~amd.core.task`), the run loop
(:mod:`~amd.core.loop`), the random streams (:mod:`~amd.core.streams`), compiled loops and a memo of
rows (:mod:`~amd.core.compiled`, :mod:`~amd.core.memo`), and argument checks, atomic
writes, row norms and the ``data/`` tables (:mod:`~amd.core.validation`, :mod:`~amd.core.atomic`,
:mod:`~amd.core.vectors`, :mod:`~amd.core.tables`).

What it may import: numpy, the standard library and nothing else of :mod:`amd` — it is the bottom
layer (``core → algorithms → speech → memory → teaching → results → plots → app``, checked by
``lint-imports``).

Which chapters use it: Chapter 1 (EMMP), 2 (DUDC, Table 1, the loop), 3 (amnesic averaging); every
other chapter through the layers above (the loop, the teachers, the streams).
"""
