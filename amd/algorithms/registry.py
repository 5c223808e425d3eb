"""Every learner of the book by name, with its default configuration for each use.

One table, written out: nothing registers itself on import. A use is where a learner runs —
``"table1"`` (the cube of Table 1, Chapter 2 and 8), ``"brain"`` (one learner per state of the brain,
Chapter 6) or ``"session"`` (a person teaching, Chapter 7). DUDC's initial step differs by use:
Table 1's ``d0 = 4`` is larger than the cube's diagonal, so the first Goods come at once [JW03,
Sec. 5.5]; in the 10-D HL cube, where the target is about 1 away from the neutral start, a small
first step (brain 0.2, session 0.5) climbs with No-reward moves and shrinks only near the target.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from amd.algorithms.bisection import GaussianBisection, GaussianBisectionConfig, RobustBisection, RobustBisectionConfig
from amd.algorithms.hcgs import HCGS
from amd.algorithms.pbo import PBOConfig, PreferenceBO
from amd.algorithms.peers import ConfirmedES, ConfirmedESConfig, OnePlusOneES, RankedCMA
from amd.algorithms.subspace import AUDIBLE_FREQUENCIES, SubspaceConfig, in_subspace
from amd.core.dudc import DUDC, DUDCConfig
from amd.core.learner import BatchedLearner
from amd.core.validation import check_choice

__all__ = ["USES", "LearnerSpec", "LEARNERS", "TABLE1_LEARNERS", "LISTENING_LEARNERS", "SESSION_LEARNER",
           "BRAIN_DUDC_D0",
           "SESSION_DUDC_D0", "AUDIBLE_DUDC_D0", "AUDIBLE_CUBE_LIMEN", "PERSON_DUDC", "PERSON_ES_CONFIRM", "PERSON_PBO",
           "AUDIBLE_PRIOR_SCALE", "CUBE_BISECTION", "PERSON_BISECTION", "LISTENER_BISECTION", "BRAIN_LISTENER_BISECTION", "AUDIBLE_LIMEN", "HEARD_SUBSPACE",
           "learner_class", "default_config",
           "make_learner", "learner_names"]

#: Where a learner runs.
USES = ("table1", "brain", "session")
#: DUDC's initial step size in the brain (Chapter 6 compares 0.2, 0.5 and Table 1's 4).
BRAIN_DUDC_D0 = 0.2
#: DUDC's initial step in a teaching session: half the cube's side, so a person's first attempts stay
#: near the neutral start (with ``d0 = 4`` the first ~40 attempts are extreme sounds).
SESSION_DUDC_D0 = 0.5
#: In the audible subspace (f0–f3, :mod:`amd.algorithms.subspace`) the five vowels lie 0.3–0.55 from
#: the neutral start (1 in all ten parameters): DUDC's first step there is the brain's 0.2, and the
#: Gaussian-bisection learners start from a prior SD of 0.3 instead of 1.5 (Chapter 10).
AUDIBLE_DUDC_D0 = 0.2
AUDIBLE_PRIOR_SCALE = 0.3
#: About one difference limen of F1–F3 in the audible subspace (its formant axes are logarithmic), in
#: units of the cube's side: finer than a person hears.
AUDIBLE_CUBE_LIMEN = 0.03
#: DUDC for a person in the audible subspace (Chapter 10). Its step-size rule reads the paper's teacher:
#: a Good means "within β d of the target" [JW03, Sec. 5.5], so d shrinks, and T Bads in a row grow it
#: again [JW03, Sec. 3.3]. A person's Good means "sounds right" (a fixed tolerance) or "better than my
#: bar" (shaping) and says nothing about the step: given early or by a lapse, far from the vowel, it
#: shrinks d where nothing calls for it, and the run then crawls (with d floored at one limen, runs
#: with many such Goods still reached the cap). For a person the rule is off: d stays d0, the step bounds
#: ``[d0, d0]``; DUDC learns its direction (Eq. 1) and moves on every answer but Bad. The paper's DUDC
#: defaults (Table 1) are untouched.
PERSON_DUDC = DUDCConfig(d0=AUDIBLE_DUDC_D0, min_step_factor=1.0, max_step_factor=1.0)
#: The confirmed ES for a person (Chapter 10): an offspring answered only Good ("sounds right") is kept but
#: does not count for the 1/5th rule, so Goods given early do not blow its σ up. Its σ stops shrinking at
#: about one limen (:data:`AUDIBLE_CUBE_LIMEN`): under the margin rule ("closer by 10 %") a step a person
#: can barely hear is never 10 % closer, every answer is Bad, the 1/5th rule shrinks σ further and the run
#: stops for good (Chapter 10's robustness table).
PERSON_ES_CONFIRM = ConfirmedESConfig(good_adapts=False, min_sigma=AUDIBLE_CUBE_LIMEN)
#: The noise-aware learner for a listener (Chapter 10): it widens its belief (by 5, not 10) once it is
#: finer than 0.03 of the cube — about one difference limen of F1–F3, finer than a person hears —
#: and expects an indifference band of 0.03 before it has estimated one.
LISTENER_BISECTION = RobustBisectionConfig(prior_scale=AUDIBLE_PRIOR_SCALE, resolution=AUDIBLE_CUBE_LIMEN,
                                           widen=5.0, band=AUDIBLE_CUBE_LIMEN)
#: The noise-aware learner in the cube of Table 1 with noisy comparisons (Chapter 10): it scores 96
#: candidates, not 24, widens its belief (by 5, not 10, as for a listener) once finer than 0.02 of the
#: cube, not 0.01, and refits its belief to every answer so far by three damped passes of expectation
#: propagation after each answer (:mod:`amd.algorithms.expectation`), so that a lapse the later answers
#: contradict loses its weight.
CUBE_BISECTION = RobustBisectionConfig(candidates=96, resolution=0.02, widen=5.0, refit_passes=3)
#: Gaussian bisection for a person in the audible subspace (Chapter 10). A person's Good is their own
#: answer ("sounds right" by their bar), not a teacher's error as before convergence in Table 1: given
#: early, the first answers are all Goods, and counted as errors they drive the learner's error rate to ½
#: within five answers, after which no cut carries anything. Its error rate is instead the prior guess,
#: 0.25: a difference of one limen is heard the wrong way round a quarter of the time (the definition of
#: a difference limen), and the lapses add to it. Like the noise-aware learner it widens its belief once
#: it is finer than one limen (:data:`AUDIBLE_CUBE_LIMEN`), not 0.01 of the cube: a belief that narrow
#: cannot be cut by a person's comparisons, and inside a region where every attempt is Good (Good given
#: early) it stayed there to the cap. The brain keeps the plain prior-scaled configuration.
PERSON_BISECTION = GaussianBisectionConfig(prior_scale=AUDIBLE_PRIOR_SCALE, error_source="prior",
                                           error_prior=0.25, resolution=AUDIBLE_CUBE_LIMEN)
#: Preferential Bayesian optimisation for a person (Chapter 10). Every candidate is near the incumbent,
#: none uniform in the cube: before the utility has learnt anything, expected improvement favours the
#: attempts it knows least about, the far ones, and each such attempt costs a person's answer like a
#: near one. And a Good is read as the person's bar ("sounds right", or better than my bar), not as
#: "better than your last": it beats only the points the person heard outside the bar
#: (``good="threshold"``). Read as a win, every Good of a bar set wide (Good given early) moves the
#: incumbent, in a random direction, and the utility learns that walk.
PERSON_PBO = PBOConfig(global_fraction=0.0, good="threshold")
#: One difference limen of an untrained listener (4 % of a formant, ``data/formant_limens.csv``) as a
#: log-frequency, ``ln 1.04`` (tests check it against :mod:`amd.speech.perception`).
AUDIBLE_LIMEN = float(np.log(1.04))
#: In the brain, which keeps learning long after a vowel is taught (Fig. 9 by ear, Chapter 10), the same
#: learner compares each attempt with its best guess (its belief's mean), scores 48 candidates and
#: refines its belief down to 0.005 of the cube, finer than one limen. It compares in the heard metric
#: (log-frequency, :data:`HEARD_SUBSPACE`), so its prior expectations of the comparisons are a person's
#: in those units: an indifference band of one limen (:data:`AUDIBLE_LIMEN`) and, as noise of a
#: difference of two hearings, the Thurstonian √2 × 1/(√2 Φ⁻¹(0.75)) = 1.48 limens (a difference of one
#: limen heard the right way round 75 % of the time); and it reads a Good as "not worse" (near its vowel
#: the listener's answers are mostly Goods, and a learner that ignores them stops learning once taught).
BRAIN_LISTENER_BISECTION = dataclasses.replace(LISTENER_BISECTION, reference="mean", resolution=0.005,
                                               candidates=48, band=AUDIBLE_LIMEN,
                                               noise_absolute=AUDIBLE_LIMEN / 0.6744897501960817,
                                               noise_relative=0.01, good="not-worse")
#: The brain's audible subspace for :data:`BRAIN_LISTENER_BISECTION`: f0–f3 told as frequencies, so the
#: learner compares in log-frequency (:mod:`amd.algorithms.subspace`, "heard metric").
HEARD_SUBSPACE = SubspaceConfig(inner=BRAIN_LISTENER_BISECTION, metric=AUDIBLE_FREQUENCIES)


@dataclass(frozen=True)
class LearnerSpec:
    """A learner and its default configuration per use.

    Parameters
    ----------
    cls : type
        The :class:`~amd.core.learner.BatchedLearner` subclass.
    defaults : dict
        Use → configuration (an instance of ``cls.config_class``); a use not listed gets the
        class's own default configuration.
    in_table1 : bool
        Compared by ``python -m amd reproduce table1 --learner all`` and in Chapter 8.
    summary : str
        One line for listings.
    """

    cls: type
    defaults: dict[str, Any] = field(default_factory=dict)
    in_table1: bool = True
    summary: str = ""

    def config(self, use: str) -> Any:
        """The default configuration for ``use``."""
        check_choice("use", use, USES)
        return self.defaults.get(use, self.cls.config_class())


LEARNERS: dict[str, LearnerSpec] = {
    "dudc": LearnerSpec(DUDC, {"brain": DUDCConfig(d0=BRAIN_DUDC_D0),
                               "session": DUDCConfig(d0=SESSION_DUDC_D0)},
                        summary="DUDC with EMMP and the reversible step size [JW03, Sec. 3]"),
    "hcgs": LearnerSpec(HCGS, in_table1=False,
                        summary="HCGS: micro-clusters, DSKI and conjugate gradients [JW03, Sec. 4]"),
    "es": LearnerSpec(OnePlusOneES, summary="(1+1)-ES with the 1/5th success rule"),
    "es-confirm": LearnerSpec(ConfirmedES, summary="(1+1)-ES that confirms a success before moving"),
    "cma": LearnerSpec(RankedCMA, summary="CMA-ES ranking by the teacher's comparisons"),
    "bisect": LearnerSpec(GaussianBisection, summary="Gaussian bisection of the target's belief (ours)"),
    "bisect-robust": LearnerSpec(RobustBisection, {"table1": CUBE_BISECTION}, in_table1=False,
                                 summary="Gaussian bisection with noisy comparisons and lapses (ours, Chapter 10)"),
    "pbo": LearnerSpec(PreferenceBO, in_table1=False, summary="preferential Bayesian optimisation: a GP utility from duels"),
}


def _audible(inner: Any, brain: Any = None) -> dict[str, SubspaceConfig]:
    return {"brain": SubspaceConfig(inner=inner) if brain is None else brain,
            "session": SubspaceConfig(inner=inner)}


#: The learners of :data:`TABLE1_LEARNERS` and ours, searching only f0–f3 (Chapter 10).
LEARNERS.update({f"{name}-audible": LearnerSpec(in_subspace(LEARNERS[name].cls), defaults, in_table1=False,
                                                 summary=f"{name}, searching only f0–f3 (Chapter 10)")
                 for name, defaults in (
                     ("dudc", _audible(PERSON_DUDC)),
                     ("es", {}), ("es-confirm", _audible(PERSON_ES_CONFIRM)), ("cma", {}),
                     ("bisect", _audible(PERSON_BISECTION, SubspaceConfig(
                         inner=GaussianBisectionConfig(prior_scale=AUDIBLE_PRIOR_SCALE)))),
                     ("bisect-robust", _audible(LISTENER_BISECTION, HEARD_SUBSPACE)),
                     ("pbo", _audible(PERSON_PBO)))})
#: The learners compared on Table 1, in the book's order.
TABLE1_LEARNERS: tuple[str, ...] = tuple(n for n, s in LEARNERS.items() if s.in_table1)
#: The learner a teaching session starts with: the one that needs the fewest rewards under the
#: listener (Chapter 10).
SESSION_LEARNER = "bisect-robust-audible"
#: The learners Chapter 10 teaches by ear (each also as ``"<name>-audible"``).
LISTENING_LEARNERS: tuple[str, ...] = ("dudc", "es", "es-confirm", "cma", "bisect", "bisect-robust", "pbo")


def learner_names() -> tuple[str, ...]:
    """All learner names."""
    return tuple(LEARNERS)


def learner_class(name: str) -> type:
    """The learner class of ``name``."""
    return LEARNERS[check_choice("learner", name, tuple(LEARNERS))].cls


def default_config(name: str, use: str = "table1") -> Any:
    """The default configuration of learner ``name`` for ``use`` (see :data:`USES`)."""
    return LEARNERS[check_choice("learner", name, tuple(LEARNERS))].config(use)


def make_learner(name: str, dim: int, runs: int, rng: np.random.Generator,
                 start: np.ndarray | None = None, config: Any = None,
                 use: str = "table1") -> BatchedLearner:
    """Build learner ``name``; ``config=None`` takes its default for ``use``."""
    cls = learner_class(name)
    return cls(dim, runs, config=default_config(name, use) if config is None else config, rng=rng,
               start=start)
