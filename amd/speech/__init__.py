"""The speech layer: the robot's mouth and ear, and what a person hears [JW03, Sec. 5.1–5.3].

What it is: the HL parameters (:mod:`~amd.speech.hl`), the Klatt synthesizer they drive
(:mod:`~amd.speech.klatt`) and the mouth, owner of the sampling rate (:mod:`~amd.speech.mouth`); held
postures sounded at once (:mod:`~amd.speech.steady`); LPC and formants (:mod:`~amd.speech.lpc`); the
ear's cepstra (:mod:`~amd.speech.ear`) and the normalised contexts (:mod:`~amd.speech.context`); the
vowel targets and tokens (:mod:`~amd.speech.vowels`); what a person hears — Bark, formant limens,
the vowel recogniser (:mod:`~amd.speech.perception`) — and the audible subspace with one limen
(:mod:`~amd.speech.audible`); other voices (:mod:`~amd.speech.voices`), hearing across voices
(:mod:`~amd.speech.normalise`) and a person's recording (:mod:`~amd.speech.recording`); the loops
of the mouth and the hearing that run compiled, and the LPC roots (:mod:`~amd.speech._kernels`). Each constant of this layer is
defined once, here, and imported wherever it is used.

What it may import: :mod:`amd.core` and :mod:`amd.algorithms` (the audible subspace is a
:class:`~amd.algorithms.subspace.SubspaceConfig`), and numpy, scipy and numba.

Which chapters use it: Chapter 6 (the mouth, the ear, the contexts), 7 (the sessions' sounds), 10
(perception, the audible subspace), 11 (the robot hears and speaks), 12 (voices and recordings).
"""
