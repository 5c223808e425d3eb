"""Rewards and the error model [JW03, Sec. 3.4; NOTES §3]."""

import numpy as np
import pytest

from amd.core.rewards import Reward, corrupt_rewards, flip_rewards, parse_reward


@pytest.mark.parametrize("value, expected", [
    ("good", Reward.GOOD), ("Good", Reward.GOOD), ("none", Reward.NONE), ("No reward", Reward.NONE),
    ("bad", Reward.BAD), (1, Reward.GOOD), (0, Reward.NONE), (-1, Reward.BAD), (Reward.BAD, Reward.BAD),
])
def test_parse_reward(value, expected):
    assert parse_reward(value) is expected


@pytest.mark.parametrize("value", ["great", 2, 0.5, None, True, float("nan")])
def test_parse_reward_rejects_unknown(value):
    with pytest.raises(ValueError, match="reward must be one of"):
        parse_reward(value)


def test_values_and_labels():
    assert [int(r) for r in (Reward.GOOD, Reward.NONE, Reward.BAD)] == [1, 0, -1]
    assert [r.label for r in (Reward.GOOD, Reward.NONE, Reward.BAD)] == ["Good", "No reward", "Bad"]
    assert Reward.GOOD.is_absolute and not Reward.BAD.is_absolute and not Reward.NONE.is_absolute


@pytest.mark.parametrize("true", [-1, 0, 1])
def test_uniform_error_model_frequencies(true):
    """With p = 0.25 a reward is wrong 25 % of the time, each other value half of that (±5 sigma)."""
    n, p = 200_000, 0.25
    out = corrupt_rewards(np.full(n, true), p, np.random.default_rng(1))
    others = [v for v in (-1, 0, 1) if v != true]
    for value, prob in [(true, 1 - p), (others[0], p / 2), (others[1], p / 2)]:
        freq = np.mean(out == value)
        assert abs(freq - prob) < 5 * np.sqrt(prob * (1 - prob) / n)


def test_zero_error_rate_changes_nothing():
    r = np.array([1, 0, -1] * 100)
    assert np.array_equal(corrupt_rewards(r, 0.0, np.random.default_rng(0)), r)


def test_swap_bad_none_keeps_good():
    out = corrupt_rewards(np.array([1] * 1000 + [0] * 1000), 1.0, np.random.default_rng(0), "swap_bad_none")
    assert np.all(out[:1000] == 1) and np.all(out[1000:] == -1)


@pytest.mark.parametrize("p", [-0.1, 1.5, float("nan")])
def test_bad_error_rate(p):
    with pytest.raises(ValueError, match="error_rate"):
        corrupt_rewards(np.zeros(3), p, np.random.default_rng(0))


@pytest.mark.parametrize("bit_generator", [np.random.PCG64, np.random.MT19937, np.random.Philox])
def test_error_draws_are_those_of_integers_one_to_three(bit_generator):
    """flip_rewards reads the uniform error's shift from random(dtype=float32): the numbers and the
    stream of rng.integers(1, 3, size), the specification, for any batch size (odd sizes leave half a
    word in the generator's buffer) between other draws."""
    ours, spec = np.random.Generator(bit_generator(5)), np.random.Generator(bit_generator(5))
    sizes = np.random.default_rng(0).integers(1, 40, 200)
    for n in sizes:
        rewards = np.resize(np.array([1, 0, -1]), n)
        got = flip_rewards(rewards, np.full(n, 0.5), ours, "uniform")
        wrong = spec.random(n) < 0.5
        want = np.where(wrong, (rewards + 1 + spec.integers(1, 3, size=n)) % 3 - 1, rewards)
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(ours.standard_normal(3), spec.standard_normal(3))
    for draw in (lambda g: g.integers(0, 7, size=5), lambda g: g.bit_generator.random_raw(5)):  # the same state
        np.testing.assert_array_equal(draw(ours), draw(spec))


def test_without_errors_the_draws_are_made_all_the_same():
    ours, spec = np.random.default_rng(2), np.random.default_rng(2)
    rewards = np.array([1, 0, -1, 0, 1])
    assert flip_rewards(rewards, None, ours, "uniform") is rewards
    spec.random(5), spec.integers(1, 3, size=5)
    assert ours.bit_generator.state == spec.bit_generator.state
