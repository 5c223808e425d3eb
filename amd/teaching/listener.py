"""The listener: a teacher that only hears, and answers as a person can [JW03, Sec. 3.4, 5.2].

The paper's rewards "are obtained from the human teacher" [JW03, Sec. 3.4], but its synthetic
teacher reads the robot's HL parameters and grants Good within the learner's own step size [JW03,
Sec. 5.5] — no person can do either. :class:`Listener` hears only the robot's sound:

* **Hearing.** It hears each attempt the mouth speaks (:func:`amd.speech.steady.held_sounds`, the
  mouth's own samples), measures F1–F3 of its steady frame with the project's LPC and its level
  (:func:`amd.speech.perception.heard_formants`), and hears its own template once: the vowel it wants,
  said by the same mouth. A sound more than :data:`QUIET_DB` below the template, or without three
  formants, is not heard as a vowel: it lies :data:`UNHEARD` limens away. Sounds it has heard are
  remembered (:class:`amd.core.memo.RowMemo`, a batch looked up at once: the learner's current point is
  not synthesised again).
* **Distance.** The distance of a sound to the template in difference limens on the Bark scale,
  :func:`amd.speech.perception.jnd_distance` (1 = one just-noticeable difference along one formant).
* **Comparisons** (:class:`amd.core.teacher.NoisyTeacher`): each hearing is blurred by Thurstonian
  noise of :data:`THURSTONE_SD` × ``noise`` limens — with ``noise = 1`` two sounds one limen apart are
  ordered correctly 75 % of the time, the usual definition of a difference limen — and a perceived
  difference below ``band`` limens (one) is "the same". **No reward** means closer or the same,
  **Bad** worse; with ``comparison="margin"`` only "closer by 10 %" is No reward.
* **Good** is the listener's own: ``protocol="fixed"``, the attempt sounds within ``tolerance``
  limens of its vowel ("sounds like /a/", the paper's "predetermined bounds"); ``"shaping"``, it sounds
  within the listener's bar, which starts at how far it heard the learner's first point and tightens
  by ``shaping_rate`` after each Good it means to give, down to ``shaping_floor`` limens (TAMER-like
  shaping, Knox & Stone 2009). ``early`` multiplies the bar (Good given early). The learner's step
  length is never read.
* **Lapses**: a fraction ``lapse`` of the answers is replaced by one of the two others.

Everything is per run (templates, noise, lapses, protocol), so one listener judges a whole batch of
the run loop; it is seeded and deterministic. Chapter 10.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from amd.core.memo import RowMemo
from amd.core.teacher import COMPARISONS, NoisyTeacher
from amd.core.validation import check_array, check_choice, check_int, check_real
from amd.speech.mouth import DEFAULT_FS
from amd.speech.perception import (FORMANTS_HEARD, HEARING_SEGMENT, LIMEN_Z, LISTENERS, Heard, VowelRecogniser,
                                   heard_formants, jnd_distance, limens_bark, relative_limens)
from amd.speech.steady import held_sounds
from amd.speech.vowels import vowel_point

__all__ = ["Listener", "hear_together", "PROTOCOLS", "THURSTONE_SD", "UNHEARD", "QUIET_DB", "DEFAULT_TOLERANCE",
           "SHAPING_RATE", "SHAPING_FLOOR", "RECOGNISED", "template_points"]

#: How the listener decides Good: a fixed tolerance, or a bar of its own that tightens (shaping).
PROTOCOLS = ("fixed", "shaping")
#: One hearing's noise in limens at ``noise = 1``: ``1 / (√2 Φ⁻¹(0.75))``, so that a difference of one
#: limen between two sounds is heard the right way round 75 % of the time.
THURSTONE_SD = 1.0 / (np.sqrt(2.0) * LIMEN_Z)
#: Distance (limens) of a sound the listener does not hear as a vowel.
UNHEARD = 100.0
#: A sound this many dB below the listener's template is not heard.
QUIET_DB = 30.0
#: The fixed protocol's tolerance: within three limens of the vowel "sounds like" it.
DEFAULT_TOLERANCE = 3.0
#: The shaping bar's factor after each Good, and the bar's floor in limens (as fine as the listener hears).
SHAPING_RATE = 0.8
SHAPING_FLOOR = 1.0
#: Posterior at which the recogniser recognises a sound as the wanted vowel.
RECOGNISED = 0.8


def template_points(vowels: Sequence[str], voice: str = "male") -> np.ndarray:
    """The listener's own vowels as points of ``[0, 1]^10``, one row per entry of ``vowels``."""
    return np.stack([vowel_point(v, voice) for v in vowels])


class Listener(NoisyTeacher):
    """A teacher that hears the robot's sound and answers Good / No reward / Bad like a person.

    Parameters
    ----------
    templates : array_like, shape (runs, 10) or (10,)
        The listener's own vowel for each run as a point of the action space, spoken by the mouth
        and heard once (:func:`template_points`). The robot's points are never compared with it.
    listener : {"untrained", "trained"}
        Whose difference limens (``data/formant_limens.csv``): 4 % or 1.5 % of each formant.
    noise : float or array_like
        Thurstonian noise in units of :data:`THURSTONE_SD` limens (≥ 0; per run or scalar).
    lapse : float or array_like
        Fraction of answers replaced by another one, in [0, 1] (per run or scalar).
    protocol : str or sequence of str
        ``"fixed"`` or ``"shaping"`` (per run or one for all).
    tolerance : float
        Limens within which an attempt sounds like the vowel (> 0; :data:`DEFAULT_TOLERANCE`).
    early : float
        Factor ≥ 1 on the Good bar (3: Good given at three times the tolerance).
    band : float
        Indifference band in limens (≥ 0; 1).
    comparison : {"band", "margin"}
        Closer beyond the band, or closer by ``margin`` (a fraction of the reference's distance).
    margin : float
        The margin rule's fraction in [0, 1) (0.1).
    shaping_rate, shaping_floor : float
        The shaping bar's factor after a Good (in (0, 1)) and its floor in limens (> 0).
    labels : sequence of str, optional
        The vowel each run's template is (names of ``recogniser.vowels``), for :meth:`taught`.
    recogniser : VowelRecogniser, optional
        Tells the vowels apart for :meth:`taught` (default the five of Fig. 9).
    fs : int
        The mouth's sampling rate.
    cache : int
        Sounds remembered (≥ 1).
    rng : numpy.random.Generator or int, optional
        Source of the noise and the lapses.
    """

    no_radius_message = "the listener's Good is its own: it never needs the learner's step length"

    def __init__(self, templates: Any, *, listener: str = "untrained", noise: Any = 1.0, lapse: Any = 0.0,
                 protocol: str | Sequence[str] = "fixed", tolerance: float = DEFAULT_TOLERANCE,
                 early: float = 1.0, band: float = 1.0, comparison: str = "band", margin: float = 0.1,
                 shaping_rate: float = SHAPING_RATE, shaping_floor: float = SHAPING_FLOOR,
                 labels: Sequence[str] | None = None, recogniser: VowelRecogniser | None = None,
                 fs: int = DEFAULT_FS, cache: int = 65536,
                 rng: np.random.Generator | int | None = None) -> None:
        tpl = check_array("templates", templates, low=0.0, high=1.0)
        tpl = tpl.reshape(1, -1) if tpl.ndim == 1 else tpl
        if tpl.ndim != 2 or tpl.shape[1] != 10:
            raise ValueError(f"templates must have shape (runs, 10) or (10,), got {np.shape(templates)}")
        self.listener = check_choice("listener", listener, LISTENERS)
        self.fs = check_int("fs", fs, low=8000, high=48000)
        self.samples = int(round(HEARING_SEGMENT[1] * self.fs))
        self.cache_size = check_int("cache", cache, low=1)
        self._memo = RowMemo(FORMANTS_HEARD + 1, self.cache_size)  # F1-F3 and the level
        noise_units = check_array("noise", noise, low=0.0)
        check_choice("comparison", comparison, COMPARISONS)
        super().__init__(noise_units * THURSTONE_SD, "absolute", check_real("band", band, low=0.0),
                         comparison, margin, check_array("lapse", lapse, low=0.0, high=1.0), rng=rng)
        heard = self.heard(tpl)
        if not np.all(np.isfinite(heard.formants)):
            raise ValueError("templates: the listener must hear three formants in each of its own vowels")
        self.templates = heard.formants
        self.template_level = heard.level_db
        self.limens = limens_bark(self.templates, relative_limens(self.listener))
        runs = len(tpl)
        protocols = [protocol] if isinstance(protocol, str) else list(protocol)
        for p in protocols:
            check_choice("protocol", p, PROTOCOLS)
        if len(protocols) not in (1, runs):
            raise ValueError(f"protocol must be one name or one per run ({runs}), got {len(protocols)}")
        self.shaping = np.broadcast_to(np.array([p == "shaping" for p in protocols]), (runs,)).copy()
        self.tolerance = check_real("tolerance", tolerance, low=0.0, low_open=True)
        self.early = check_real("early", early, low=1.0)
        self.shaping_rate = check_real("shaping_rate", shaping_rate, low=0.0, high=1.0, low_open=True,
                                       high_open=True)
        self.shaping_floor = check_real("shaping_floor", shaping_floor, low=0.0, low_open=True)
        #: The Good bar of each run in limens (NaN until a shaping run hears its first point).
        self.bar = np.where(self.shaping, np.nan, self.tolerance)
        self.recogniser = VowelRecogniser() if recogniser is None else recogniser
        if labels is None:
            self.labels = np.full(runs, -1)
        else:
            names = [labels] if isinstance(labels, str) else list(labels)
            if len(names) not in (1, runs):
                raise ValueError(f"labels must be one vowel or one per run ({runs}), got {len(names)}")
            self.labels = np.broadcast_to(np.array([self.recogniser.index(v) for v in names]), (runs,)).copy()

    @property
    def runs(self) -> int:
        """Runs judged (templates)."""
        return int(self.templates.shape[0])

    # -- hearing ---------------------------------------------------------------------------------
    def heard(self, points: Any) -> Heard:
        """F1–F3 (Hz) and level (dB) of the mouth's utterance of each point, remembered once heard
        (a point given in several rows — e.g. the same template for many runs — is heard once)."""
        pts = self._check_points(points)
        heard = self._memo.values(_hear_missing([(self, pts)])[0])
        self._memo.forget()
        return Heard(heard[:, :FORMANTS_HEARD], heard[:, FORMANTS_HEARD])

    def _check_points(self, points: Any) -> np.ndarray:
        pts = np.atleast_2d(check_array("points", points, low=0.0, high=1.0))
        if pts.ndim != 2 or pts.shape[1] != 10:
            raise ValueError(f"points must have shape (runs, 10), got {np.shape(points)}")
        return pts

    def distance_of(self, heard: Heard) -> np.ndarray:
        """Limens from each run's template of what was heard (:data:`UNHEARD` if not heard)."""
        d = jnd_distance(heard.formants, self.templates, self.limens)
        quiet = heard.level_db < self.template_level - QUIET_DB
        return np.where(np.isfinite(d) & ~quiet, d, UNHEARD)

    def _distance(self, points: np.ndarray) -> np.ndarray:
        return self.distance_of(self.heard(points))

    def taught(self, points: Any) -> np.ndarray:
        """Whether each run's point is taught: recognised as its vowel (posterior ≥ :data:`RECOGNISED`)
        and, heard without noise, within ``tolerance`` limens of the template (Chapter 10). A listener
        of one run judges any number of points against its one vowel."""
        if np.any(self.labels < 0):
            raise ValueError("taught needs the listener's labels (the vowel of each template)")
        heard = self.heard(points)
        n = len(heard.formants)
        labels = np.broadcast_to(self.labels, (n,)) if self.runs == 1 else self.labels
        posterior = self.recogniser.posterior(heard.formants)[np.arange(n), labels]
        return (self.distance_of(heard) <= self.tolerance) & (posterior >= RECOGNISED)

    # -- the listener's own Good -----------------------------------------------------------------
    def good_radius(self, step_length: np.ndarray | None, heard_point: np.ndarray) -> np.ndarray:
        """``early`` × the bar of each run; a shaping run starts its bar at its first point."""
        fresh = np.isnan(self.bar)
        if fresh.any():
            self.bar = np.where(fresh, np.maximum(heard_point, self.shaping_floor), self.bar)
        return self.early * self.bar

    def radius(self, step_length: np.ndarray | None) -> np.ndarray:
        return self.early * np.where(np.isnan(self.bar), np.inf, self.bar)

    def hear(self, sounds: Any) -> np.ndarray:
        """Limens from each run's template of sounds the listener is given (rows, from their start;
        e.g. 0.5 s attempts as the app plays them), noise-free."""
        return self.distance_of(heard_formants(sounds, self.fs))

    def judge_sounds(self, point_sounds: Any, attempt_sounds: Any) -> Any:
        """The answers to attempts heard as sounds, each against the sound of its reference."""
        return self.judge_distances(self.hear(attempt_sounds), self.hear(point_sounds))

    def judge_distances(self, d_attempt: np.ndarray, d_point: np.ndarray,
                        step_length: np.ndarray | None = None) -> Any:
        j = super().judge_distances(d_attempt, d_point, step_length)
        tighten = self.shaping & (j.true_reward == 1)
        if tighten.any():
            self.bar = np.where(tighten, np.maximum(self.shaping_floor, self.shaping_rate * self.bar),
                                self.bar)
        return j

    def keep(self, mask: np.ndarray) -> None:
        mask = np.asarray(mask, dtype=bool)
        for name in ("templates", "template_level", "limens", "shaping", "bar", "labels"):
            setattr(self, name, getattr(self, name)[mask])
        super().keep(mask)


def hear_together(listeners: Sequence[Listener], points: Sequence[Any]) -> None:
    """Let each listener hear the points of its entry of ``points`` that it has not heard yet, all
    listeners' in one batch (Chapter 10: the brains of Fig. 9 by ear, ticked in lockstep).

    What each listener then hears (:meth:`Listener.heard`, :meth:`Listener.distance`) is what it would
    have heard alone, bit for bit: :func:`amd.speech.steady.held_sounds` and
    :func:`amd.speech.perception.heard_formants` treat every row on its own, so one batch of many
    listeners' sounds gives each row the numbers of a batch of one (``tests/teaching`` checks it). A
    point heard by several listeners of one rate is synthesised once.
    """
    if len(listeners) != len(points):
        raise ValueError(f"points must have one entry per listener ({len(listeners)}), got {len(points)}")
    _hear_missing([(lis, lis._check_points(p)) for lis, p in zip(listeners, points)])
    for lis in listeners:
        lis._memo.forget()


def _distinct(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of ``points`` (by their bits) and the index of each row among them."""
    rows = np.ascontiguousarray(points).view(np.dtype((np.void, points.shape[1] * points.itemsize)))[:, 0]
    _, first, inverse = np.unique(rows, return_index=True, return_inverse=True)
    return points[first], inverse.reshape(-1)


def _hear_missing(asked: Sequence[tuple[Listener, np.ndarray]]) -> list[np.ndarray]:
    """Hear, in one batch per rate, the checked points each listener has not remembered (each distinct
    point once), and remember them; the memo slots of every listener's rows."""
    found = [lis._memo.find(pts) for lis, pts in asked]
    batches: dict[tuple[int, int], list[int]] = {}  # (fs, samples) -> the asked entries with points to hear
    for i, ((lis, _), slots) in enumerate(zip(asked, found)):
        if (slots < 0).any():
            batches.setdefault((lis.fs, lis.samples), []).append(i)
    for (fs, samples), entries in batches.items():
        missing = [asked[i][1][found[i] < 0] for i in entries]
        points, inverse = _distinct(np.concatenate(missing))
        fresh = heard_formants(held_sounds(points, samples, fs), fs)
        values = np.column_stack([fresh.formants, fresh.level_db])  # F1-F3 and the level
        start = 0
        for i, rows in zip(entries, missing):
            mine, where = np.unique(inverse[start:start + len(rows)], return_inverse=True)
            start += len(rows)
            found[i][found[i] < 0] = asked[i][0]._memo.add(points[mine], values[mine])[where.reshape(-1)]
    return found
