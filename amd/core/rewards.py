"""Rewards: Good / No reward / Bad and the teacher's error model [JW03, Sec. 3.4].

The paper's three rewards carry two kinds of meaning: **Good** is *absolute* (the attempt lies
within a predetermined bound of the target, so the step size may shrink); **Bad** and **No reward**
are *relative* to the previous attempt (worse; unchanged or better but not yet within the bound).
Numerically they are ``+1 / 0 / −1`` in Eq. 1.

The error model (adopted for Table 1, Chapter 2): with probability ``p`` the true reward is replaced
by one of the other two, chosen uniformly. Chapter 2, *Reversible step size and Table 1*.
"""

from __future__ import annotations

import enum
from typing import Any

import numpy as np

from amd.core.validation import check_choice

__all__ = ["Reward", "REWARD_LABELS", "parse_reward", "corrupt_rewards", "flip_rewards", "ERROR_MODELS"]


class Reward(enum.IntEnum):
    """The teacher's three answers and their numeric values in Eq. 1 [JW03, Sec. 3.4]."""

    BAD = -1
    NONE = 0
    GOOD = 1

    @property
    def label(self) -> str:
        """Human-readable label, as on the teaching buttons."""
        return REWARD_LABELS[self]

    @property
    def is_absolute(self) -> bool:
        """Good is absolute (within a fixed bound); No reward and Bad are relative [JW03, Sec. 3.4]."""
        return self is Reward.GOOD


REWARD_LABELS: dict[Reward, str] = {Reward.GOOD: "Good", Reward.NONE: "No reward", Reward.BAD: "Bad"}

_ALIASES: dict[str, Reward] = {
    "good": Reward.GOOD, "+1": Reward.GOOD, "1": Reward.GOOD,
    "none": Reward.NONE, "no reward": Reward.NONE, "no_reward": Reward.NONE, "0": Reward.NONE,
    "bad": Reward.BAD, "-1": Reward.BAD,
}

#: Error models: ``uniform`` (adopted) replaces a reward by either other one; ``swap_bad_none`` only
#: exchanges Bad and No reward (a reading that makes D = 10 diverge, Chapter 8).
ERROR_MODELS = ("uniform", "swap_bad_none")


def parse_reward(value: Any) -> Reward:
    """Return the :class:`Reward` for ``value``.

    Accepts a :class:`Reward`, an integer ``-1, 0, 1`` or a string (``"good"``, ``"none"``,
    ``"no reward"``, ``"bad"``, case-insensitive).

    Raises
    ------
    ValueError
        For any other value, naming the allowed ones.
    """
    if isinstance(value, Reward):
        return value
    if isinstance(value, str):
        key = value.strip().lower()
        if key in _ALIASES:
            return _ALIASES[key]
    elif isinstance(value, (int, np.integer)) and not isinstance(value, bool) and int(value) in (-1, 0, 1):
        return Reward(int(value))
    raise ValueError(f"reward must be one of 'good', 'none', 'bad' (or +1, 0, -1), got {value!r}")


def corrupt_rewards(rewards: np.ndarray, error_rate: float | np.ndarray, rng: np.random.Generator,
                    model: str = "uniform") -> np.ndarray:
    """Apply the teacher's error model to a batch of true rewards.

    Parameters
    ----------
    rewards : numpy.ndarray of int
        True rewards in ``{-1, 0, 1}``, shape ``(runs,)``.
    error_rate : float or numpy.ndarray
        Probability ``p ∈ [0, 1]`` that a reward is wrong (scalar or one per run).
    rng : numpy.random.Generator
        Source of randomness; exactly two draws of shape ``(runs,)`` are consumed.
    model : {"uniform", "swap_bad_none"}
        ``uniform``: a wrong reward is one of the two others with probability ½ each (adopted, Chapter 2).
        ``swap_bad_none``: Bad ↔ No reward, Good unchanged.

    Returns
    -------
    numpy.ndarray of int
        The rewards the learner receives.
    """
    check_choice("model", model, ERROR_MODELS)
    p = np.asarray(error_rate, dtype=float)
    if np.any(~np.isfinite(p)) or np.any(p < 0) or np.any(p > 1):
        raise ValueError("error_rate must be in [0, 1]")
    return flip_rewards(np.asarray(rewards, dtype=np.int64), p, rng, model)


def flip_rewards(rewards: np.ndarray, p: np.ndarray | None, rng: np.random.Generator, model: str) -> np.ndarray:
    """:func:`corrupt_rewards` on arguments already checked (int64 rewards, ``p`` in [0, 1]; ``None``
    when every ``p`` is 0, which spares the comparison: the draws are made all the same).

    The two draws: ``u ~ U[0, 1)`` (wrong when ``u < p``) and the shift ``s ∈ {1, 2}`` of a uniform
    error (``r → (r + 1 + s) mod 3 − 1``), the numbers ``rng.integers(1, 3, size)`` returns. Those are
    read from ``rng.random(size, dtype=float32)``: both take one 32-bit word of the bit generator per
    value, in the same order, and with two values Lemire's method is the word's top bit, which the
    single-precision double keeps (``s = 1 + [w ≥ 0.5]``). The same numbers and the same stream, at a
    fifth of the call's cost, which the run loop pays every step.
    """
    u = rng.random(rewards.shape)
    words = rng.random(rewards.shape, dtype=np.float32)
    if p is None:  # both draws are made all the same: the stream does not depend on the answers
        return rewards
    wrong = u < p
    if not np.count_nonzero(wrong):
        return rewards
    if model == "uniform":
        flipped = (rewards + 2 + (words >= 0.5)) % 3 - 1
    else:
        flipped = np.where(rewards == 1, 1, -1 - rewards)
    return np.where(wrong, flipped, rewards)
