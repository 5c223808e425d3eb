"""The learner protocol shared by DUDC, HCGS, the peers and the brain [JW03, Sec. 2, Fig. 1].

A learner holds a *batch* of independent runs (an interactive learner is a batch of one) and
alternates strictly between two calls:

``propose() -> attempts``
    one attempt per run, a point of the unit cube ``[0, 1]^D`` (shape ``(runs, D)``);
``learn(rewards)``
    the teacher's answer to exactly those attempts (``(runs,)`` ints in ``{-1, 0, 1}``).

Calling them out of order (two rewards for one attempt, or two attempts without a reward) raises
:class:`RuntimeError` instead of silently updating. ``point`` is the reference each attempt is judged
against (relative rewards), ``step_length`` the learner's current step (``None`` if it has none),
which the teacher uses for the absolute Good bound [JW03, Sec. 3.4]. ``keep(mask)`` drops finished
runs so a batched experiment only pays for the runs still going. ``state()`` returns plain arrays,
numbers and strings (no pickle) from which ``from_state`` rebuilds the learner exactly, random
generator included.
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any, ClassVar

import numpy as np

from amd.core.validation import check_array, check_int

__all__ = ["BatchedLearner", "rng_state", "rng_from_state"]


def rng_state(rng: np.random.Generator) -> str:
    """The generator's exact state as a JSON string."""
    return json.dumps(rng.bit_generator.state)


def rng_from_state(state: str) -> np.random.Generator:
    """Rebuild a generator from :func:`rng_state`."""
    st = json.loads(state)
    bit_gen = getattr(np.random, st["bit_generator"])()
    bit_gen.state = st
    return np.random.Generator(bit_gen)


class BatchedLearner:
    """Base class: bookkeeping of the propose/learn protocol, batching and exact state.

    Subclasses list their per-run arrays (first axis = run) in ``_run_arrays`` and implement
    ``_propose`` and ``_learn``. The config is a frozen dataclass stored as ``self.config``.
    """

    name: ClassVar[str] = "learner"
    _run_arrays: ClassVar[tuple[str, ...]] = ()
    config_class: ClassVar[type] = object
    #: After :meth:`learn`, the runs whose reference point is now exactly their attempt (a learner
    #: that knows sets it; ``None``: unknown). The run loop then reuses the attempt's distance.
    moved_to_attempt: np.ndarray | None = None

    def __init__(self, dim: int, runs: int = 1, config: Any = None,
                 rng: np.random.Generator | int | None = None) -> None:
        self.dim = check_int("dim", dim, low=1)
        self.runs = check_int("runs", runs, low=1)
        if config is None:
            config = self.config_class()
        if not isinstance(config, self.config_class):
            raise TypeError(f"config must be a {self.config_class.__name__}, got {type(config).__name__}")
        self.config = config
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self._pending: np.ndarray | None = None

    def start_points(self, start: Any) -> np.ndarray:
        """Start point of every run, shape ``(runs, dim)``: ``start`` of shape ``(dim,)`` or
        ``(runs, dim)`` inside the unit cube, or ``None`` for the corner ``0`` (Table 1's start)."""
        if start is None:
            return np.zeros((self.runs, self.dim))
        s = check_array("start", start, low=0.0, high=1.0)
        if s.shape not in ((self.dim,), (self.runs, self.dim)):
            raise ValueError(f"start must have shape ({self.dim},) or ({self.runs}, {self.dim}), got {s.shape}")
        return np.broadcast_to(s, (self.runs, self.dim)).copy()

    # -- protocol -------------------------------------------------------------------------------
    def propose(self, copy: bool = True) -> np.ndarray:
        """Return the next attempt of every run, shape ``(runs, dim)``, inside ``[0, 1]^dim``.

        ``copy=False`` returns the pending array itself (the run loop, which never writes to it).
        """
        if self._pending is not None:
            raise RuntimeError("propose() called twice: reward the pending attempt with learn() first")
        attempts = self._propose()
        self._pending = attempts
        return attempts.copy() if copy else attempts

    def learn(self, rewards: Any) -> None:
        """Apply the teacher's rewards (``(runs,)`` in ``{-1, 0, 1}``) to the pending attempts."""
        if self._pending is None:
            raise RuntimeError("learn() called without a pending attempt: call propose() first "
                               "(one reward per attempt)")
        r = np.asarray(rewards)
        if r.shape == () and self.runs == 1:
            r = r.reshape(1)
        if r.shape != (self.runs,):
            raise ValueError(f"rewards must have shape ({self.runs},), got {r.shape}")
        if r.dtype.kind == "f" and not np.all(np.isfinite(r)):
            raise ValueError("rewards must be finite: one of -1, 0, 1")
        valid = ((r >= -1) & (r <= 1)).all() if r.dtype.kind in "iu" else np.isin(r, (-1, 0, 1)).all()
        if not valid:
            raise ValueError("rewards must each be one of -1 (Bad), 0 (No reward), 1 (Good)")
        self.apply(r.astype(np.int64))

    def apply(self, rewards: np.ndarray) -> None:
        """:meth:`learn` for rewards already known to be valid: int64 of shape ``(runs,)`` in
        ``{-1, 0, 1}`` (the run loop's teachers produce nothing else)."""
        if self._pending is None:
            raise RuntimeError("learn() called without a pending attempt: call propose() first "
                               "(one reward per attempt)")
        attempts, self._pending = self._pending, None
        self._learn(attempts, rewards)

    @property
    def pending(self) -> np.ndarray | None:
        """The attempt awaiting a reward, or ``None``."""
        return None if self._pending is None else self._pending.copy()

    @property
    def point(self) -> np.ndarray:
        """Reference point of each run (the relative rewards compare against it)."""
        raise NotImplementedError

    @property
    def step_length(self) -> np.ndarray | None:
        """Current step length of each run, or ``None`` for learners without one."""
        return None

    def keep(self, mask: np.ndarray) -> None:
        """Keep only the runs where ``mask`` is true (batched experiments drop finished runs)."""
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (self.runs,):
            raise ValueError(f"mask must have shape ({self.runs},), got {mask.shape}")
        for name in self._run_arrays:
            setattr(self, name, getattr(self, name)[mask])
        if self._pending is not None:
            self._pending = self._pending[mask]
        if self.moved_to_attempt is not None:
            self.moved_to_attempt = self.moved_to_attempt[mask]
        self.runs = int(mask.sum())

    # -- exact state ----------------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        """Everything needed to continue exactly: config, per-run arrays, generator, pending attempt."""
        out: dict[str, Any] = {
            "learner": self.name,
            "dim": self.dim,
            "runs": self.runs,
            "config": json.dumps(dataclasses.asdict(self.config)),
            "rng": rng_state(self.rng),
        }
        for name in self._run_arrays:
            out[name] = np.array(getattr(self, name))
        if self._pending is not None:
            out["_pending"] = self._pending.copy()
        out.update(self._extra_state())
        return out

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> "BatchedLearner":
        """Rebuild a learner from :meth:`state` (arrays as saved in an ``.npz`` are accepted)."""
        config = cls.config_from_state(state)
        obj = cls(int(np.asarray(state["dim"])), int(np.asarray(state["runs"])), config, 0)
        # The constructor draws from its generator: restore the saved one only afterwards.
        obj.rng = rng_from_state(str(np.asarray(state["rng"])))
        for name in cls._run_arrays:
            ref = getattr(obj, name)
            arr = np.asarray(state[name])
            if arr.shape != np.shape(ref):
                raise ValueError(f"state field {name!r} has shape {arr.shape}, expected {np.shape(ref)}")
            setattr(obj, name, arr.astype(np.asarray(ref).dtype, copy=True))
        if "_pending" in state:
            obj._pending = check_array("_pending", state["_pending"], shape=(obj.runs, obj.dim))
        obj._restore_extra(state)
        return obj

    @classmethod
    def config_from_state(cls, state: dict[str, Any]) -> Any:
        """Check that ``state`` belongs to this learner and rebuild its config."""
        name = str(np.asarray(state["learner"]))
        if name != cls.name:
            raise ValueError(f"state is for learner {name!r}, not {cls.name!r}")
        fields = json.loads(str(np.asarray(state["config"])))
        if not isinstance(fields, dict):
            raise ValueError("state field 'config' must be a JSON object")
        from_dict = getattr(cls.config_class, "from_dict", None)
        return from_dict(fields) if from_dict is not None else cls.config_class(**fields)

    # -- hooks ----------------------------------------------------------------------------------
    def _propose(self) -> np.ndarray:
        raise NotImplementedError

    def _learn(self, attempts: np.ndarray, rewards: np.ndarray) -> None:
        raise NotImplementedError

    def _extra_state(self) -> dict[str, Any]:
        return {}

    def _restore_extra(self, state: dict[str, Any]) -> None:
        return None
