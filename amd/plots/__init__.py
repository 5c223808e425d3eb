"""The plots layer: the book's figure helpers. Each takes ``ax=None`` and returns what it drew.

What it is, and how its modules are named: a module is named for what its figures show — the topic
of the chapter that draws them, not the chapter's number — so a chapter may use several and a module
may serve several chapters (its docstring names them):

==========================  ===========================================
module                      chapters
==========================  ===========================================
:mod:`~amd.plots.dudc`      1 (EMMP), 2 (the reversible step, Table 1)
:mod:`~amd.plots.amnesic`   3
:mod:`~amd.plots.hcgs`      4
:mod:`~amd.plots.memory`    5
:mod:`~amd.plots.mouth`     6 (the mouth: waveforms, spectra, formants)
:mod:`~amd.plots.speech`    6 (Fig. 8, Fig. 9, contexts)
:mod:`~amd.plots.teaching`  7 (and the panel's live figures)
:mod:`~amd.plots.beyond`    8
:mod:`~amd.plots.fit`       9
:mod:`~amd.plots.listening` 10, 13 (the noisy cube)
:mod:`~amd.plots.robot`     11 (and the robot panel's view)
:mod:`~amd.plots.voices`    12
==========================  ===========================================

and, for every chapter, the book's figure style (:mod:`~amd.plots.style`), labelled audio players
(:mod:`~amd.plots.audio`) and the static book's notice (:mod:`~amd.plots.notice`).

What it may import: every layer below it (:mod:`amd.core` … :mod:`amd.results`) and matplotlib.
"""
