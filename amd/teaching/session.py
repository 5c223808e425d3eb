"""Teaching sessions: a person (or a script) rewards a learner's vowel attempts [JW03, Sec. 3.4, 5.2].

A :class:`Session` holds one learner of the ten normalised HL parameters (a batch of one, see
:mod:`amd.core.learner`), the attempt it is waiting to have judged, and the full reward log. Each call

.. math::

    r_n = \\text{reward}(x_n) \\in \\{+1, 0, -1\\}, \\qquad
    \\text{learn}(r_n), \\qquad x_{n+1} = \\text{propose}()

applies exactly one reward to the attempt ``x_n`` it was shown for and makes the next attempt; the
rewards mean what they mean for the synthetic teacher [JW03, Sec. 3.4]. The learner never sees the
target (``target=None`` is allowed); a known target only feeds the progress view and the error-free
hint (:class:`amd.core.teacher.SyntheticTeacher`). A session is written atomically to one ``.npz``
ZIP (``session.json`` with the learner's scalar state and exact generator state, ``.npy`` members for
its arrays and the reward log) and read with ``allow_pickle=False``; after :meth:`Session.load` the
next attempts are bit-identical. Chapter 7, *Teach it yourself*.

**Files you can trust.** :meth:`Session.save` writes atomically (temporary file, fsync, rename),
keeps the mode of the file it replaces, and replaces only a regular file that is itself a session
file (checked with ``lstat``: never a symlink, FIFO, device or foreign file); it removes the
orphaned temporary files of saves that were killed (older than a minute) in that folder.
:meth:`Session.load` validates before it allocates: the file's size, the number of ZIP members and
their sizes and compression ratio (:data:`LIMITS`), each ``.npy`` header (dtype and shape × itemsize)
before its data is read, every scalar's type (a bool is not an int), every array's shape, finiteness
and range (through the learner's own ``check_state``), the reward log, and the number of steps
(at most :data:`MAX_STEPS`). A refused file raises :class:`SessionFileError` naming what is wrong,
and nothing changes. No pickle is ever read or written.
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
import struct
import zipfile
import zlib
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np

from amd.algorithms.registry import LEARNERS, SESSION_DUDC_D0, learner_class, make_learner
from amd.algorithms.registry import default_config as _registry_default
from amd.core.atomic import atomic_write, remove_orphans
from amd.core.learner import BatchedLearner
from amd.core.loop import Trace
from amd.core.rewards import Reward, parse_reward
from amd.core.task import CONVERGENCE_FACTOR
from amd.core.teacher import SyntheticTeacher
from amd.core.validation import check_array, check_choice, check_int, check_real
from amd.speech.mouth import Mouth
from amd.speech.vowels import VOICES, VOWELS, vowel_point

__all__ = ["Session", "Step", "SessionFileError", "StaleAttemptError", "FORMAT_NAME",
           "FORMAT_VERSION", "READABLE_VERSIONS", "ACTION_DIM", "VOWELS", "VOICES", "vowel_point",
           "default_config", "SESSION_DUDC_D0", "DEFAULT_DURATION", "MAX_STEPS", "LIMITS",
           "is_session_file", "session_summary", "TEMP_SUFFIX"]

#: Name and version written into every session file. Version 2 nests HCGS's amnesic schedule in
#: its config; version-1 files still load.
FORMAT_NAME = "amd-session"
FORMAT_VERSION = 2
READABLE_VERSIONS = (1, 2)
#: The mouth's ten HL parameters, normalised to the unit cube [JW03, Sec. 5.1].
ACTION_DIM = 10
#: Length of each attempt's sound in seconds (the paper's system works in steps of one second,
#: [JW03, Sec. 5.1]; half a second keeps a lesson brisk).
DEFAULT_DURATION = 0.5

_JSON_MEMBER = "session.json"
_LEARNER_PREFIX = "learner."
_HISTORY_FIELDS = ("attempts", "points", "rewards", "step_lengths", "distances")

#: Most rewards a session file may hold (a day of teaching at one reward per second). It also bounds
#: the replay of learners whose state is their reward history (CMA-ES: about 9 s for 10^5 steps).
MAX_STEPS = 100_000
#: What :meth:`Session.load` reads at most. A session of :data:`MAX_STEPS` rewards takes about 20 MB
#: uncompressed, well inside them.
LIMITS = {
    "file_bytes": 64 * 2**20,        # the whole file
    "members": 64,                   # ZIP members
    "member_bytes": 32 * 2**20,      # one member, uncompressed (and one array's data)
    "total_bytes": 128 * 2**20,      # all members, uncompressed
    "json_bytes": 2**20,             # session.json
    "compression_ratio": 100,        # uncompressed / compressed, once more than 1 MiB is unpacked
    "config_int": 10_000,            # any integer of a learner's configuration
}
#: Suffix of the temporary files of :meth:`Session.save` (orphans are found by it).
TEMP_SUFFIX = ".amd-session.tmp"
#: The dtypes a session writes; a member of any other dtype is refused.
_DTYPES = (np.dtype("<f8"), np.dtype("<i8"), np.dtype("|i1"), np.dtype("|b1"))
_ARRAY_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")
#: Scalars of a learner's state and their types (the learner's arrays are members of their own).
_LEARNER_SCALARS = {"learner": str, "dim": int, "runs": int, "config": str, "rng": str}


class SessionFileError(ValueError):
    """A session file that cannot be loaded (corrupt, truncated, wrong version, pickled, out of
    range, too large, ...), or a path :meth:`Session.save` refuses to replace."""


class StaleAttemptError(RuntimeError):
    """A reward for an attempt that has already been rewarded (e.g. a double click)."""


@dataclass(frozen=True)
class Step:
    """One entry of the reward log.

    Attributes
    ----------
    attempt_id : int
        Index of the attempt (0 for the first one).
    attempt : numpy.ndarray
        The attempt, a point of ``[0, 1]^10``.
    point : numpy.ndarray
        The learner's reference point the attempt was judged against (:attr:`Session.point`).
    reward : Reward
        The reward it received.
    step_length : float
        The learner's step length when it made the attempt (NaN if it has none).
    distance : float
        Euclidean distance of the attempt to the target in the unit cube (NaN without a target).
    """

    attempt_id: int
    attempt: np.ndarray
    point: np.ndarray
    reward: Reward
    step_length: float
    distance: float


def default_config(learner: str) -> Any:
    """The learner configuration a session uses when none is given (the registry's ``"session"`` use;
    DUDC: ``d0 =`` :data:`~amd.algorithms.registry.SESSION_DUDC_D0`)."""
    return _registry_default(learner, "session")


class Session:
    """A learner being taught, one reward at a time [JW03, Sec. 3.4, 5.2].

    Parameters
    ----------
    target : {"a", "e", "i", "o", "u"}, array_like of shape (10,), or None
        The vowel the teacher has in mind (only for the progress view, the hint and *Play target*;
        the learner never sees it), a point of ``[0, 1]^10``, or ``None``.
    learner : str
        A learner of :data:`amd.algorithms.registry.LEARNERS`, default ``"dudc"``.
    seed : int
        Seed (≥ 0) of the learner's random generator: same seed, same attempts.
    voice : {"male", "female"}
        Voice of the target vowel.
    start : array_like of shape (10,), optional
        First reference point; default the centre of the cube (a neutral vowel).
    config : optional
        Learner configuration; default :func:`default_config`.
    duration : float
        Length of each attempt's sound in seconds, in (0, 5].

    Examples
    --------
    >>> s = Session(target="a", seed=0)
    >>> first = s.attempt
    >>> s.reward("good")          # Good for the attempt just heard; a new attempt is made
    1
    >>> len(s.history), s.history[0].reward.label
    (1, 'Good')
    """

    def __init__(self, target: Any = "a", learner: str = "dudc", seed: int = 0, *,
                 voice: str = "male", start: Any = None, config: Any = None,
                 duration: float = DEFAULT_DURATION) -> None:
        self._voice = check_choice("voice", voice, VOICES)
        self._target, self._target_point = _resolve_target(target, voice)
        if not isinstance(learner, str):
            raise TypeError(f"learner must be a string, one of {tuple(LEARNERS)}, got {type(learner).__name__}")
        self._seed = check_int("seed", seed, low=0)
        self._duration = check_real("duration", duration, low=0.0, high=5.0, low_open=True)
        start_point = (np.full(ACTION_DIM, 0.5) if start is None
                       else check_array("start", start, shape=(ACTION_DIM,), low=0.0, high=1.0))
        config = default_config(learner) if config is None else config
        lrn = make_learner(learner, ACTION_DIM, 1, np.random.default_rng(self._seed),
                           start_point, config, use="session")
        self._start_point = start_point
        self._set_state(learner, lrn, _empty_history())
        self._learner.propose()

    # -- what the teacher sees ------------------------------------------------------------------
    @property
    def attempt(self) -> np.ndarray:
        """The current attempt (awaiting a reward), a point of ``[0, 1]^10``."""
        return self._learner.pending[0]

    @property
    def attempt_id(self) -> int:
        """Index of the current attempt; equals the number of rewards given so far."""
        return len(self._log)

    @property
    def iteration(self) -> int:
        """Number of rewards given so far (the learner's iteration)."""
        return len(self._log)

    @property
    def step_length(self) -> float | None:
        """The learner's current step length, or ``None`` if it has none."""
        step = self._learner.step_length
        return None if step is None else float(step[0])

    @property
    def point(self) -> np.ndarray:
        """The learner's reference point (the attempt is judged against it)."""
        return self._learner.point[0]

    @property
    def target(self) -> str | None:
        """The target vowel (or ``None``; ``"custom"`` for a target given as a point)."""
        return self._target

    @property
    def target_point(self) -> np.ndarray | None:
        """The target as a point of ``[0, 1]^10``, or ``None``."""
        return None if self._target_point is None else self._target_point.copy()

    @property
    def learner_name(self) -> str:
        """Registered name of the learner."""
        return self._learner_name

    @property
    def seed(self) -> int:
        """The seed the session was started with."""
        return self._seed

    @property
    def voice(self) -> str:
        """Voice of the target vowel."""
        return self._voice

    @property
    def duration(self) -> float:
        """Length of each attempt's sound in seconds."""
        return self._duration

    @property
    def learner(self) -> BatchedLearner:
        """The learner (a batch of one); read it, do not drive it directly."""
        return self._learner

    def distance(self, point: Any = None) -> float | None:
        """Euclidean distance of ``point`` (default the current attempt) to the target in the cube."""
        if self._target_point is None:
            return None
        p = self.attempt if point is None else check_array("point", point, shape=(ACTION_DIM,))
        return float(np.linalg.norm(p - self._target_point))

    @property
    def rewards_given(self) -> dict[Reward, int]:
        """How many of each reward have been given."""
        counts = Counter(int(r) for r in self._log.column("rewards"))
        return {r: counts.get(int(r), 0) for r in (Reward.GOOD, Reward.NONE, Reward.BAD)}

    @property
    def history(self) -> tuple[Step, ...]:
        """The reward log, one :class:`Step` per rewarded attempt."""
        return tuple(Step(i, a.copy(), p.copy(), Reward(int(r)), float(s), float(d))
                     for i, (a, p, r, s, d) in enumerate(zip(*(self._log.column(f) for f in _HISTORY_FIELDS))))

    def history_arrays(self) -> dict[str, np.ndarray]:
        """The reward log as arrays: ``attempts`` and ``points`` ``(n, 10)``, ``rewards``,
        ``step_lengths``, ``distances`` (of the attempts to the target) ``(n,)``."""
        return {
            "attempts": np.array(self._log.column("attempts"), dtype=float).reshape(-1, ACTION_DIM),
            "points": np.array(self._log.column("points"), dtype=float).reshape(-1, ACTION_DIM),
            "rewards": np.array(self._log.column("rewards"), dtype=np.int64),
            "step_lengths": np.array(self._log.column("step_lengths"), dtype=float),
            "distances": np.array(self._log.column("distances"), dtype=float),
        }

    # -- sound ----------------------------------------------------------------------------------
    def audio(self) -> np.ndarray:
        """The current attempt's sound (``amd.speech.mouth.Mouth.speak_normalized``; cached per attempt)."""
        if self._audio_cache is None or self._audio_cache[0] != self.attempt_id:
            self._audio_cache = (self.attempt_id, self._mouth().speak_normalized(
                self.attempt, duration=self._duration))
        return self._audio_cache[1]

    def target_audio(self) -> np.ndarray | None:
        """The teacher's example: the target vowel spoken by the same mouth (``None`` without target)."""
        if self._target_point is None:
            return None
        return self._mouth().speak_normalized(self._target_point, duration=self._duration)

    @property
    def sample_rate(self) -> int:
        """Sample rate of :meth:`audio` in Hz."""
        return int(self._mouth().fs)

    # -- teaching -------------------------------------------------------------------------------
    def reward(self, r: Any, attempt_id: int | None = None) -> int:
        """Apply reward ``r`` to the current attempt and make the next one.

        Parameters
        ----------
        r : {"good", "none", "bad"}, Reward or {1, 0, -1}
            The teacher's judgement of the attempt just heard.
        attempt_id : int, optional
            The attempt the reward was given for. If it is not the current attempt (a second click
            on an attempt already rewarded) nothing changes and :class:`StaleAttemptError` is raised.

        Returns
        -------
        int
            The id of the new current attempt.
        """
        reward = parse_reward(r)
        if attempt_id is not None:
            check_int("attempt_id", attempt_id, low=0)
            if attempt_id != self.attempt_id:
                raise StaleAttemptError(f"attempt {attempt_id} was already rewarded; the current attempt "
                                        f"is {self.attempt_id}")
        attempt, point, step, dist = self.attempt, self.point, self.step_length, self.distance()
        self._learner.learn(np.array([int(reward)]))
        self._log.append(attempts=attempt, points=point, rewards=int(reward),
                         step_lengths=np.nan if step is None else step, distances=np.nan if dist is None else dist)
        self._learner.propose()
        return self.attempt_id

    def hint(self) -> Reward | None:
        """What the error-free synthetic teacher would answer for the current attempt [JW03, Sec. 3.4].

        ``None`` without a target. Good when the attempt is within the step length of the target,
        Bad when it is not closer than the reference point, No reward otherwise.
        """
        if self._target_point is None:
            return None
        radius = np.linalg.norm(self._start_point - self._target_point) / CONVERGENCE_FACTOR
        teacher = SyntheticTeacher(self._target_point, 0.0, fallback_radius=radius)
        r = teacher.true_reward(self._learner.point, self._learner.pending, self._learner.step_length)
        return Reward(int(r[0]))

    def follow_hint(self, steps: int) -> None:
        """Give the hint as the reward ``steps`` times (a scripted synthetic teacher)."""
        check_int("steps", steps, low=0)
        if self._target_point is None:
            raise ValueError("follow_hint needs a target: the session was started with target=None")
        for _ in range(steps):
            self.reward(self.hint())

    # -- files ----------------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the session to ``path`` atomically (JSON + ``.npy`` members in one ``.npz`` ZIP).

        Returns the absolute path written. An existing file is replaced only if it is a regular
        session file (:func:`is_session_file`), only once the new one is complete (a failed save
        leaves it intact), and keeps its permission bits. Orphaned temporary files of earlier saves
        in the folder (killed mid-write, older than a minute) are removed.

        Raises
        ------
        SessionFileError
            If something other than a session file is at ``path`` (a symlink, FIFO, device,
            folder or any other file): it is left untouched.
        OSError
            If the folder does not exist or cannot be written.
        """
        path = Path(path).expanduser().absolute()
        _check_replaceable(path)
        meta, arrays = self._to_file_parts()
        _write_atomically(path, meta, arrays)
        remove_orphans(path.parent, TEMP_SUFFIX)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> "Session":
        """Read a session written by :meth:`save`.

        Raises
        ------
        FileNotFoundError
            If there is no such file.
        SessionFileError
            If the file is not a session file, is corrupt or truncated, has another format version,
            or contains pickled data. Nothing is changed in that case.
        """
        path = Path(path).expanduser()
        try:
            with _open_regular(path) as fh:
                meta, arrays = _read_file(fh)
            return cls._from_file_parts(meta, arrays)
        except SessionFileError as exc:
            raise SessionFileError(f"cannot load session from {str(path)!r}: {exc}") from exc.__cause__

    # -- internals ------------------------------------------------------------------------------
    def _set_state(self, learner: str, lrn: BatchedLearner, history: dict[str, np.ndarray]) -> None:
        self._learner_name = learner
        self._learner = lrn
        self._log = Trace(_HISTORY_FIELDS)
        for a, p, r, s, d in zip(*(history[f] for f in _HISTORY_FIELDS)):
            self._log.append(attempts=np.array(a), points=np.array(p), rewards=int(r), step_lengths=float(s),
                             distances=float(d))
        self._audio_cache: tuple[int, np.ndarray] | None = None
        self._mouth_obj: Any = None

    def _mouth(self) -> Any:
        if self._mouth_obj is None:
            self._mouth_obj = Mouth()
        return self._mouth_obj

    def _to_file_parts(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        state = self._learner.state()
        arrays = {f"{_LEARNER_PREFIX}{k}": v for k, v in state.items() if isinstance(v, np.ndarray)}
        scalars = {k: v for k, v in state.items() if not isinstance(v, np.ndarray)}
        arrays.update({f"history.{k}": v for k, v in self.history_arrays().items()})
        arrays["start_point"] = self._start_point.copy()
        if self._target_point is not None:
            arrays["target_point"] = self._target_point.copy()
        meta = {
            "format": FORMAT_NAME, "version": FORMAT_VERSION,
            "target": self._target, "voice": self._voice, "learner": self._learner_name,
            "seed": self._seed, "duration": self._duration, "attempt_id": self.attempt_id,
            "learner_scalars": _jsonable(scalars),
            "learner_arrays": sorted(k[len(_LEARNER_PREFIX):] for k in arrays if k.startswith(_LEARNER_PREFIX)),
        }
        return meta, arrays

    @classmethod
    def _from_file_parts(cls, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> "Session":
        _require(meta.get("format") == FORMAT_NAME, f"not an amd session file (format {meta.get('format')!r})")
        version = meta.get("version")
        _require(type(version) is int and version in READABLE_VERSIONS,
                 f"format version {version!r} is not supported (this amd reads versions {READABLE_VERSIONS})")
        for key, kinds in (("target", (str, type(None))), ("voice", (str,)), ("learner", (str,)),
                           ("seed", (int,)), ("duration", (int, float)), ("attempt_id", (int,)),
                           ("learner_scalars", (dict,)), ("learner_arrays", (list,))):
            _require(key in meta and type(meta[key]) in kinds,
                     f"field {key!r} is missing or has the wrong type (expected "
                     f"{' or '.join(k.__name__ for k in kinds)})")
        n = meta["attempt_id"]
        _require(0 <= n <= MAX_STEPS, f"field 'attempt_id' must be in [0, {MAX_STEPS}], got {n}")
        name = meta["learner"]
        _require(name in LEARNERS, f"learner {name!r} is not available (known: {tuple(LEARNERS)})")
        scalars = meta["learner_scalars"]
        for key, kind in _LEARNER_SCALARS.items():
            _require(type(scalars.get(key)) is kind,
                     f"learner field {key!r} is missing or is not a {kind.__name__}")
        _require(scalars["learner"] == name, f"learner field 'learner' is {scalars['learner']!r}, "
                                             f"the session's learner is {name!r}")
        _require(scalars["dim"] == ACTION_DIM and scalars["runs"] == 1,
                 f"the learner must be one run of dimension {ACTION_DIM}, got runs = {scalars['runs']}, "
                 f"dim = {scalars['dim']}")
        _check_config_sizes(scalars["config"])
        names = meta["learner_arrays"]
        _require(all(isinstance(a, str) and _ARRAY_NAME.fullmatch(a) for a in names),
                 "field 'learner_arrays' must list array names")
        missing = [k for k in (*(f"{_LEARNER_PREFIX}{a}" for a in names),
                               *(f"history.{f}" for f in _HISTORY_FIELDS), "start_point") if k not in arrays]
        _require(not missing, f"members missing: {missing}")
        state: dict[str, Any] = dict(scalars)
        state.update({a: arrays[f"{_LEARNER_PREFIX}{a}"] for a in names})
        _require("_pending" in state, "the learner has no pending attempt")
        if "history" in state:  # a learner rebuilt by replaying its rewards (CMA-ES)
            _require(np.shape(state["history"]) == (1, n),
                     f"learner array 'history' has shape {np.shape(state['history'])}, expected "
                     f"(1, {n}): one entry per reward of the log")
        history = {f: arrays[f"history.{f}"] for f in _HISTORY_FIELDS}
        has_target = "target_point" in arrays
        _require((meta["target"] is None) != has_target, "target and target_point disagree")
        _check_history(history, n, has_target)
        try:
            voice = check_choice("voice", meta["voice"], VOICES)
            seed = check_int("seed", meta["seed"], low=0)
            duration = check_real("duration", meta["duration"], low=0.0, high=5.0, low_open=True)
            start_point = check_array("start_point", arrays["start_point"], shape=(ACTION_DIM,),
                                      low=0.0, high=1.0)
            target_point = (None if not has_target else
                            check_array("target_point", arrays["target_point"], shape=(ACTION_DIM,),
                                        low=0.0, high=1.0))
            if meta["target"] not in (None, "custom"):
                check_choice("target", meta["target"], VOWELS)
            lrn = learner_class(name).from_state(state)
        except (KeyError, TypeError, ValueError, AttributeError, OverflowError) as exc:
            raise SessionFileError(f"inconsistent contents: {exc}") from exc
        _require(lrn.dim == ACTION_DIM and lrn.runs == 1 and lrn.pending is not None,
                 f"the learner must be one run of dimension {ACTION_DIM} with a pending attempt")
        obj = cls.__new__(cls)
        obj._voice, obj._seed, obj._duration = voice, seed, duration
        obj._start_point, obj._target, obj._target_point = start_point, meta["target"], target_point
        obj._set_state(name, lrn, history)
        return obj


def _resolve_target(target: Any, voice: str) -> tuple[str | None, np.ndarray | None]:
    if target is None:
        return None, None
    if isinstance(target, str):
        return check_choice("target", target, VOWELS), vowel_point(target, voice)
    return "custom", check_array("target", target, shape=(ACTION_DIM,), low=0.0, high=1.0)


def _empty_history() -> dict[str, np.ndarray]:
    return {"attempts": np.zeros((0, ACTION_DIM)), "points": np.zeros((0, ACTION_DIM)),
            "rewards": np.zeros(0, dtype=np.int64),
            "step_lengths": np.zeros(0), "distances": np.zeros(0)}


def _require(condition: bool, reason: str) -> None:
    if not condition:
        raise SessionFileError(reason)


def _jsonable(values: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for key, value in values.items():
        if isinstance(value, np.generic):
            value = value.item()
        if not isinstance(value, (str, int, float, bool, type(None))):
            raise TypeError(f"learner state field {key!r} is neither an array nor a JSON scalar")
        out[key] = value
    return out


def _check_config_sizes(config: str) -> None:
    """Refuse a learner configuration whose integers would make the learner allocate or loop without
    bound (a crafted ``n_clusters`` or ``popsize`` of 10^9) before the learner is built."""
    _require(len(config) <= 65536, "learner field 'config' is too long")
    try:
        values = json.loads(config, parse_constant=_refuse_constant)
    except (ValueError, RecursionError) as exc:
        raise SessionFileError(f"learner field 'config' is not JSON ({exc})") from exc
    _require(isinstance(values, dict), "learner field 'config' must be a JSON object")
    limit = LIMITS["config_int"]
    nested = [(f"{k}.{k2}", v2) for k, v in values.items() if type(v) is dict for k2, v2 in v.items()]
    for key, value in [*((k, v) for k, v in values.items() if type(v) is not dict), *nested]:
        if type(value) is int:
            _require(abs(value) <= limit, f"config field {key!r} = {value} is outside [-{limit}, {limit}]")
        else:  # one level of nesting (HCGS's amnesic schedule, format version 2), no deeper
            _require(value is None or type(value) in (str, float, bool),
                     f"config field {key!r} must be a number, a string, a bool or null")


def _refuse_constant(name: str) -> Any:
    raise SessionFileError(f"the file contains {name}, which is not a number")


def _check_history(history: dict[str, np.ndarray], n: int, has_target: bool) -> None:
    a, p, r, s, d = (history[f] for f in _HISTORY_FIELDS)
    _require(a.shape == p.shape == (n, ACTION_DIM) and r.shape == s.shape == d.shape == (n,),
             f"the reward log does not hold {n} attempts")
    _require(all(x.dtype.kind == "f" for x in (a, p, s, d)) and r.dtype.kind == "i",
             "the reward log has the wrong dtypes")
    _require(bool(np.all(np.isfinite(a)) and np.all((a >= 0) & (a <= 1)) and np.all(np.isfinite(p))
                  and np.all((p >= 0) & (p <= 1))),
             "the logged attempts and points must lie in [0, 1]^10")
    _require(bool(np.all(np.isin(r, (-1, 0, 1)))), "the logged rewards must be -1, 0 or 1")
    _require(bool(np.all(np.isnan(s) | (np.isfinite(s) & (s > 0)))),
             "the logged step lengths must be positive and finite (or NaN: no step)")
    diagonal = math.sqrt(ACTION_DIM)
    ok = (np.isfinite(d) & (d >= 0) & (d <= diagonal)) if has_target else np.isnan(d)
    _require(bool(np.all(ok)), f"the logged distances must lie in [0, {diagonal:.4g}] with a target "
                               "and be NaN without one")


def _write_atomically(path: Path, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    """Write the ZIP to a temporary file beside ``path``, fsync it, then rename it over ``path``."""
    with atomic_write(path, "wb", suffix=TEMP_SUFFIX) as fh:
        with zipfile.ZipFile(fh, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            zf.writestr(_JSON_MEMBER, json.dumps(meta, indent=1, sort_keys=True))
            for key, value in arrays.items():
                with zf.open(f"{key}.npy", "w") as member:
                    np.lib.format.write_array(member, np.asarray(value), allow_pickle=False)


_PICKLE_MAGIC = b"\x80"
_ZIP_MAGIC = b"PK\x03\x04"
_FILE_KINDS = ((stat.S_ISLNK, "a symbolic link"), (stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"),
               (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
               (stat.S_ISSOCK, "a socket"))


def _kind(mode: int) -> str:
    return next((name for test, name in _FILE_KINDS if test(mode)), "not a regular file")


def _open_regular(path: Path) -> IO[bytes]:
    """Open ``path`` for reading only if it is a regular file no larger than the file limit
    (without blocking on a FIFO)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise FileNotFoundError(f"no session file at {str(path)!r}") from None
    except OSError as exc:
        raise SessionFileError(f"cannot open the file ({exc.strerror})") from exc
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        raise SessionFileError(f"not a session file: it is {_kind(st.st_mode)}")
    if st.st_size > LIMITS["file_bytes"]:
        os.close(fd)
        raise SessionFileError(f"the file has {st.st_size} bytes, more than the limit of "
                               f"{LIMITS['file_bytes']}")
    return os.fdopen(fd, "rb")


def _check_replaceable(path: Path) -> None:
    """Raise unless nothing is at ``path`` or it is a regular session file (checked with lstat)."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return
    if not stat.S_ISREG(st.st_mode):
        raise SessionFileError(f"will not replace {str(path)!r}: it is {_kind(st.st_mode)}, "
                               "not a session file")
    if not is_session_file(path):
        raise SessionFileError(f"will not replace {str(path)!r}: it is not an amd session file")


def is_session_file(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a regular file (not a symlink) holding a ZIP whose ``session.json`` names
    the session format. Reads at most the ZIP directory and that member; never raises."""
    return session_summary(path) is not None


def session_summary(path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """``session.json`` of a session file (format, learner, target, ``attempt_id``, ...), or ``None``
    if ``path`` is not a regular session file (symlinks are not followed)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0))
    except OSError:
        return None
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode) or st.st_size > LIMITS["file_bytes"]:
        os.close(fd)
        return None
    with os.fdopen(fd, "rb") as fh:
        try:
            if fh.read(4) != _ZIP_MAGIC:
                return None
            fh.seek(0)
            with zipfile.ZipFile(fh) as zf:
                meta = _read_json(zf)
        except (SessionFileError, zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError,
                RecursionError, NotImplementedError, struct.error):
            return None
    return meta if meta.get("format") == FORMAT_NAME else None


def _read_json(zf: zipfile.ZipFile) -> dict[str, Any]:
    try:
        info = zf.getinfo(_JSON_MEMBER)
    except KeyError:
        raise SessionFileError(f"member {_JSON_MEMBER!r} is missing") from None
    _require(info.file_size <= LIMITS["json_bytes"],
             f"member {_JSON_MEMBER!r} has {info.file_size} bytes, more than the limit of "
             f"{LIMITS['json_bytes']}")
    with zf.open(info) as member:
        raw = member.read(LIMITS["json_bytes"] + 1)
    _require(len(raw) <= LIMITS["json_bytes"], f"member {_JSON_MEMBER!r} is too large")
    try:
        meta = json.loads(raw.decode("utf-8"), parse_constant=_refuse_constant)
    except RecursionError as exc:
        raise SessionFileError(f"{_JSON_MEMBER} is nested too deeply") from exc
    except json.JSONDecodeError as exc:
        raise SessionFileError(f"{_JSON_MEMBER} is not JSON ({exc})") from exc
    _require(isinstance(meta, dict), f"{_JSON_MEMBER} must hold a JSON object")
    return meta


def _check_members(infos: list[zipfile.ZipInfo], file_size: int) -> None:
    """ZIP-level limits, from the central directory, before anything is decompressed."""
    _require(len(infos) <= LIMITS["members"],
             f"the file has {len(infos)} members, more than the limit of {LIMITS['members']}")
    names = [i.filename for i in infos]
    _require(len(set(names)) == len(names), "the file has duplicate member names")
    for info in infos:
        _require(info.filename == _JSON_MEMBER or info.filename.endswith(".npy"),
                 f"unexpected member {info.filename!r}")
        _require(info.compress_type in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED),
                 f"member {info.filename!r} uses an unsupported compression")
        _require(info.file_size <= LIMITS["member_bytes"],
                 f"member {info.filename!r} unpacks to {info.file_size} bytes, more than the limit "
                 f"of {LIMITS['member_bytes']}")
    total = sum(i.file_size for i in infos)
    _require(total <= LIMITS["total_bytes"],
             f"the members unpack to {total} bytes, more than the limit of {LIMITS['total_bytes']}")
    packed = max(1, sum(i.compress_size for i in infos), file_size // 2)
    ratio = LIMITS["compression_ratio"]
    _require(total <= 2**20 or total <= ratio * packed,
             f"the members unpack to {total} bytes from {packed}: a compression ratio above {ratio} "
             "(a ZIP bomb?)")


def _read_npy(zf: zipfile.ZipFile, info: zipfile.ZipInfo) -> np.ndarray:
    """One ``.npy`` member: header first (dtype, shape × itemsize checked), then exactly its data."""
    with zf.open(info) as member:
        version = np.lib.format.read_magic(member)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(member)
        elif version == (2, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(member)
        else:
            raise SessionFileError(f"member {info.filename!r} has .npy version {version}")
        if dtype.hasobject:
            raise SessionFileError("a member contains pickled data (sessions never use pickle)")
        _require(dtype in _DTYPES and not fortran,
                 f"member {info.filename!r} has dtype {dtype}{' (Fortran order)' if fortran else ''}; "
                 f"sessions use {', '.join(str(d) for d in _DTYPES)}")
        _require(len(shape) <= 3 and all(type(k) is int and k >= 0 for k in shape),
                 f"member {info.filename!r} has shape {shape}")
        nbytes = math.prod(shape) * dtype.itemsize
        _require(nbytes <= LIMITS["member_bytes"],
                 f"member {info.filename!r} declares shape {shape} of {dtype}: {nbytes} bytes, more "
                 f"than the limit of {LIMITS['member_bytes']}")
        data = member.read(nbytes + 1)
    _require(len(data) == nbytes, f"member {info.filename!r} holds {len(data)} bytes of data, its "
                                  f"header declares {nbytes}")
    return np.frombuffer(data, dtype=dtype).reshape(shape).copy()


def _read_file(fh: IO[bytes]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Read and decode every member within :data:`LIMITS`; any failure is a :class:`SessionFileError`."""
    head = fh.read(4)
    if head[:1] == _PICKLE_MAGIC:
        raise SessionFileError("the file contains pickled data (sessions never use pickle)")
    if head != _ZIP_MAGIC:
        raise SessionFileError("not a session file (expected a .npz ZIP written by Session.save)")
    size = fh.seek(0, os.SEEK_END)
    fh.seek(0)
    try:
        with zipfile.ZipFile(fh) as zf:
            infos = zf.infolist()
            _check_members(infos, size)
            meta = _read_json(zf)
            arrays = {i.filename[:-len(".npy")]: _read_npy(zf, i) for i in infos
                      if i.filename != _JSON_MEMBER}
    except SessionFileError:
        raise
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, UnicodeDecodeError, ValueError,
            NotImplementedError, struct.error) as exc:
        raise SessionFileError(f"corrupt or truncated file ({type(exc).__name__}: {exc})") from exc
    return meta, arrays
