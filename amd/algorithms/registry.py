"""Every learner of the book by name, with its algorithmic default configuration.

One table, written out: nothing registers itself on import, so a saved state of any learner loads in
a fresh process. The registry knows algorithms only, never who rewards them: the configuration a
learner gets for a use — Table 1's cube (Chapters 2 and 8), the brain (Chapter 6), a person teaching
(Chapters 7 and 10) — is resolved by :func:`amd.teaching.person.default_config`, which falls back on
:func:`default_config` here. The ``"<name>-audible"`` learners search a subspace
(:mod:`amd.algorithms.subspace`) that the speech layer states; they have no default here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from amd.algorithms.bisection import GaussianBisection, RobustBisection, RobustBisectionConfig
from amd.algorithms.hcgs import HCGS
from amd.algorithms.pbo import PreferenceBO
from amd.algorithms.peers import ConfirmedES, OnePlusOneES, RankedCMA
from amd.algorithms.subspace import Subspace, in_subspace
from amd.core.dudc import DUDC
from amd.core.learner import BatchedLearner
from amd.core.validation import check_choice

__all__ = ["LearnerSpec", "LEARNERS", "TABLE1_LEARNERS", "LISTENING_LEARNERS", "SESSION_LEARNER",
           "CUBE_BISECTION", "learner_class", "default_config", "make_learner", "learner_names"]

#: The noise-aware learner in the cube of Table 1 with noisy comparisons (Chapter 13): it scores 96
#: candidates, not 24, widens its belief (by 5, not 10) once finer than 0.02 of the cube, not 0.01, and
#: refits its belief to every answer so far by three damped passes of expectation propagation after each
#: answer (:mod:`amd.algorithms.expectation`), so that a lapse the later answers contradict loses its weight.
CUBE_BISECTION = RobustBisectionConfig(candidates=96, resolution=0.02, widen=5.0, refit_passes=3)


@dataclass(frozen=True)
class LearnerSpec:
    """A learner and its algorithmic default configuration.

    Parameters
    ----------
    cls : type
        The :class:`~amd.core.learner.BatchedLearner` subclass.
    default : optional
        Its default configuration (an instance of ``cls.config_class``); ``None``: the class's own.
    in_table1 : bool
        Compared by ``python -m amd reproduce table1 --learner all`` and in Chapter 8.
    summary : str
        One line for listings.
    """

    cls: type
    default: Any = None
    in_table1: bool = True
    summary: str = ""


LEARNERS: dict[str, LearnerSpec] = {
    "dudc": LearnerSpec(DUDC, summary="DUDC with EMMP and the reversible step size [JW03, Sec. 3]"),
    "hcgs": LearnerSpec(HCGS, in_table1=False,
                        summary="HCGS: micro-clusters, DSKI and conjugate gradients [JW03, Sec. 4]"),
    "es": LearnerSpec(OnePlusOneES, summary="(1+1)-ES with the 1/5th success rule"),
    "es-confirm": LearnerSpec(ConfirmedES, summary="(1+1)-ES that confirms a success before moving"),
    "cma": LearnerSpec(RankedCMA, summary="CMA-ES ranking by the teacher's comparisons"),
    "bisect": LearnerSpec(GaussianBisection, summary="Gaussian bisection of the target's belief (ours)"),
    "bisect-robust": LearnerSpec(RobustBisection, CUBE_BISECTION, in_table1=False,
                                 summary="Gaussian bisection with noisy comparisons and lapses (ours, Chapter 10)"),
    "pbo": LearnerSpec(PreferenceBO, in_table1=False, summary="preferential Bayesian optimisation: a GP utility from duels"),
}


#: The learners of :data:`TABLE1_LEARNERS` and ours, searching only a subspace: the audible f0–f3 of
#: Chapter 10 (their configurations, :mod:`amd.speech.audible`, come from the layers above).
LEARNERS.update({f"{name}-audible": LearnerSpec(in_subspace(LEARNERS[name].cls), in_table1=False,
                                                 summary=f"{name}, searching only f0–f3 (Chapter 10)")
                 for name in ("dudc", "es", "es-confirm", "cma", "bisect", "bisect-robust", "pbo")})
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


def default_config(name: str) -> Any:
    """The algorithmic default configuration of learner ``name`` (a use's: :mod:`amd.teaching.person`).

    Raises
    ------
    ValueError
        For an unknown name, or a subspace learner (``"<name>-audible"``), whose subspace is stated by
        the speech layer (:func:`amd.teaching.person.default_config` resolves it).
    """
    spec = LEARNERS[check_choice("learner", name, tuple(LEARNERS))]
    if issubclass(spec.cls, Subspace):
        raise ValueError(f"learner {name!r} searches a subspace and has no algorithmic default: pass its "
                         "config (amd.teaching.person.default_config(name, use) gives each use's)")
    return spec.cls.config_class() if spec.default is None else spec.default


def make_learner(name: str, dim: int, runs: int, rng: np.random.Generator,
                 start: np.ndarray | None = None, config: Any = None) -> BatchedLearner:
    """Build learner ``name``; ``config=None`` takes :func:`default_config` (a use's default:
    :func:`amd.teaching.person.make_learner`)."""
    cls = learner_class(name)
    return cls(dim, runs, config=default_config(name) if config is None else config, rng=rng, start=start)
