"""DUDC with the reversible step size [JW03, Sec. 3.1–3.3, Eq. 1; NOTES §3]."""

import dataclasses
import numpy as np
import pytest

from amd.core.dudc import DUDC, DUDCConfig


def _centered(config=None, d=None, seed=0, dim=3):
    """A one-run learner in the middle of the cube with a small step, so nothing is clipped."""
    lrn = DUDC(dim, 1, config or DUDCConfig(d0=0.01), rng=seed, start=np.full(dim, 0.5))
    if d is not None:
        lrn.d[:] = d
    return lrn


def test_eq1_by_hand_on_bad():
    cfg = DUDCConfig(d0=0.01, renormalize=False)
    lrn = _centered(cfg)
    c = lrn.c.copy()
    attempt = lrn.propose()
    c_prime = (attempt - 0.5) / 0.01
    assert np.allclose(np.linalg.norm(c_prime), 1.0)
    lrn.learn([-1])
    assert np.allclose(lrn.c, c + 0.1 * -1 * (c_prime - c))


def test_renormalised_after_eq1():
    lrn = _centered()
    c = lrn.c.copy()
    c_prime = (lrn.propose() - 0.5) / 0.01
    lrn.learn([-1])
    expected = c - 0.1 * (c_prime - c)
    assert np.allclose(lrn.c, expected / np.linalg.norm(expected))


def test_no_reward_keeps_c_and_moves():
    lrn = _centered()
    c = lrn.c.copy()
    attempt = lrn.propose()
    lrn.learn([0])
    assert np.allclose(lrn.c, c)
    assert np.allclose(lrn.point, attempt)
    assert lrn.t[0] == 1 and lrn.d[0] == pytest.approx(0.01)


def test_good_shrinks_d_moves_and_restarts():
    lrn = _centered()
    lrn.propose(); lrn.learn([0])
    c = lrn.c.copy()
    attempt = lrn.propose()
    lrn.learn([1])
    assert lrn.d[0] == pytest.approx(0.01 * 0.95)
    assert np.allclose(lrn.point, attempt)
    assert lrn.t[0] == 0
    assert not np.allclose(lrn.c, c)  # a new random direction
    assert np.linalg.norm(lrn.c) == pytest.approx(1.0)


def test_bad_returns_to_previous_point():
    lrn = _centered()
    lrn.propose(); lrn.learn([-1])
    assert np.allclose(lrn.point, 0.5)
    literal = _centered(DUDCConfig.literal(d0=0.01))
    attempt = literal.propose(); literal.learn([-1])
    assert np.allclose(literal.point, attempt)


def test_bad_counter_grows_d_after_T_and_restarts_emmp():
    T = 3
    lrn = _centered(DUDCConfig(d0=0.01, bad_threshold=T))
    for k in range(1, T + 1):
        lrn.propose(); lrn.learn([-1])
        assert lrn.bad_count[0] == k and lrn.d[0] == pytest.approx(0.01) and lrn.t[0] == k
    c = lrn.c.copy()
    lrn.propose(); lrn.learn([-1])  # count T + 1 exceeds T
    assert lrn.d[0] == pytest.approx(0.01 / 0.95)
    assert lrn.bad_count[0] == 0 and lrn.t[0] == 0
    assert not np.allclose(lrn.c, c)


def test_bad_counter_survives_good_unless_configured():
    for reset, expected in (("growth", 1), ("good", 0)):
        lrn = _centered(DUDCConfig(d0=0.01, bad_counter_reset=reset))
        lrn.propose(); lrn.learn([-1])
        lrn.propose(); lrn.learn([1])
        assert lrn.bad_count[0] == expected


def test_irreversible_never_grows():
    lrn = _centered(DUDCConfig(d0=0.01, bad_threshold=1, reversible=False))
    for _ in range(10):
        lrn.propose(); lrn.learn([-1])
    assert lrn.d[0] == pytest.approx(0.01)


def test_step_never_above_cap():
    lrn = _centered(DUDCConfig(d0=0.01, bad_threshold=1, max_step_factor=2.0))
    for _ in range(200):
        lrn.propose(); lrn.learn([-1])
    assert lrn.d[0] == pytest.approx(0.02)


def test_attempts_clipped_to_cube():
    lrn = DUDC(4, 50, rng=1)  # d0 = 4 from the corner: almost every attempt leaves the cube
    a = lrn.propose()
    assert a.min() >= 0.0 and a.max() <= 1.0


def test_out_of_order_calls_are_errors():
    lrn = _centered()
    with pytest.raises(RuntimeError, match="propose"):
        lrn.learn([0])
    lrn.propose()
    with pytest.raises(RuntimeError, match="twice"):
        lrn.propose()
    lrn.learn([1])
    with pytest.raises(RuntimeError):
        lrn.learn([1])  # two rewards for one attempt


@pytest.mark.parametrize("rewards", [[2], [0.5], [np.nan], [0, 0]])
def test_bad_rewards(rewards):
    lrn = _centered()
    lrn.propose()
    with pytest.raises(ValueError, match="rewards"):
        lrn.learn(rewards)
    lrn.learn([0])  # the pending attempt survived the bad call


@pytest.mark.parametrize("field, value", [
    ("d0", 0.0), ("d0", -1.0), ("shrink", 1.0), ("shrink", 0.0), ("bad_threshold", 0),
    ("learning_rate", 0.0), ("tau", -1.0), ("d0", np.nan), ("d0", np.inf), ("max_step_factor", 0.5),
    ("bad_counter_reset", "sometimes"), ("grow", 0.9),
])
def test_config_out_of_range(field, value):
    with pytest.raises(ValueError, match=field):
        DUDCConfig(**{field: value})


@pytest.mark.parametrize("field, value", [("d0", "4"), ("bad_threshold", 2.5), ("renormalize", 1)])
def test_config_wrong_type(field, value):
    with pytest.raises(TypeError, match=field):
        DUDCConfig(**{field: value})


@pytest.mark.parametrize("kw", [{"dim": 0}, {"runs": 0}, {"start": [0.5, 2.0]}, {"start": [0.5]}])
def test_learner_bad_arguments(kw):
    args = {"dim": 2, "runs": 1, **kw}
    with pytest.raises(ValueError):
        DUDC(args.pop("dim"), args.pop("runs"), **args)


def test_state_round_trip_is_exact():
    a = DUDC(5, 4, rng=11)
    rng = np.random.default_rng(5)
    for _ in range(30):
        a.propose(); a.learn(rng.integers(-1, 2, 4))
    b = DUDC.from_state(a.state())
    for _ in range(50):
        xa, xb = a.propose(), b.propose()
        assert np.array_equal(xa, xb)
        r = rng.integers(-1, 2, 4)
        a.learn(r); b.learn(r)
    assert np.array_equal(a.d, b.d) and np.array_equal(a.c, b.c)


def test_keep_drops_runs():
    lrn = DUDC(3, 5, rng=0)
    lrn.propose()
    lrn.keep(np.array([True, False, True, False, False]))
    assert lrn.runs == 2 and lrn.point.shape == (2, 3)
    lrn.learn([0, 1])


def test_many_goods_do_not_freeze_the_step_in_subnormals():
    """Issue #12 (13): 20 000 Goods used to drive d to 5e-324, where d / 0.95 rounds back to d, so
    Bads could never make the step grow again. d now stops at min_step_factor · d0."""
    cfg = DUDCConfig(d0=4.0)
    lrn = _centered(cfg)
    for _ in range(20_000):
        lrn.propose(); lrn.learn([1])
    low, high = cfg.step_bounds
    assert lrn.d[0] == low == 4e-9
    for _ in range(21 * 50):  # 50 growths: T = 20 Bads and one more each
        lrn.propose(); lrn.learn([-1])
    assert lrn.d[0] == pytest.approx(low / 0.95 ** 50, rel=1e-9)
    assert low <= lrn.d[0] <= high


@pytest.mark.parametrize("value", [0.0, -1e-9, 1.5, np.nan])
def test_min_step_factor_out_of_range(value):
    with pytest.raises(ValueError, match="min_step_factor"):
        DUDCConfig(min_step_factor=value)


def test_a_persons_answers_leave_the_step_at_d0():
    """Chapter 10: a person's Good means "sounds right", not "within β d": the person-facing DUDC
    (dudc-audible in a session) keeps d at d0 through any run of Goods or Bads, the paper's rule does not."""
    from amd.speech.audible import NEUTRAL_VOWEL
    from amd.teaching.person import AUDIBLE_DUDC_D0, PERSON_DUDC, default_config, make_learner

    assert default_config("dudc-audible", "session").inner == PERSON_DUDC
    assert default_config("dudc", "table1") == DUDCConfig()  # the paper's defaults are untouched
    paper_rule = dataclasses.replace(PERSON_DUDC, min_step_factor=DUDCConfig().min_step_factor,
                                     max_step_factor=DUDCConfig().max_step_factor)
    steps = {}
    for name, cfg in (("person", None), ("paper", paper_rule)):
        config = None if cfg is None else dataclasses.replace(default_config("dudc-audible", "session"), inner=cfg)
        lrn = make_learner("dudc-audible", 10, 2, np.random.default_rng(3), np.array(NEUTRAL_VOWEL), config,
                           use="session")
        for answer in (1, -1):
            for _ in range(200):
                lrn.propose()
                lrn.learn([answer, answer])
            steps[name, answer] = lrn.step_length
    for answer in (1, -1):
        np.testing.assert_allclose(steps["person", answer], AUDIBLE_DUDC_D0)
    assert np.all(steps["paper", 1] < 0.01 * AUDIBLE_DUDC_D0)  # 200 Goods: 0.95^200
    assert np.all(steps["paper", -1] > steps["paper", 1])  # the Bads grew it again


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def test_an_update_that_cancels_takes_the_first_new_direction_then_the_restarts_theirs():
    """Eq. 1 can cancel C exactly (probability zero; forced here through C'): the specification draws
    that run's new direction first, then one per restarted run, whatever order DUDC computes them in."""
    cfg = DUDCConfig(d0=0.01, restart_on_good=False, bad_threshold=1)
    lrn = DUDC(3, 2, cfg, rng=4, start=np.full(3, 0.5))
    lrn.propose(); lrn.learn([0, -1])  # run 1: one Bad, the next one grows d and restarts EMMP
    lrn.propose()
    lrn.c[0], lrn._c_prime[0] = [1.0, 0.0, 0.0], [-9.0, 0.0, 0.0]  # C + 0.1 (C' - C) = 0 on Good, exactly
    draws = np.random.Generator(np.random.PCG64())
    draws.bit_generator.state = lrn.rng.bit_generator.state
    lrn.learn([1, -1])
    np.testing.assert_array_equal(lrn.c[0], _unit(draws.standard_normal(3)))  # the cancelled run first
    np.testing.assert_array_equal(lrn.c[1], _unit(draws.standard_normal(3)))  # then the restart
    assert lrn.t[1] == 0 and lrn.d[1] == pytest.approx(0.01 / 0.95)
    assert lrn.rng.bit_generator.state == draws.bit_generator.state


def test_with_a_half_a_restarted_run_may_cancel_and_draws_twice():
    cfg = DUDCConfig(d0=0.01, learning_rate=0.5)
    lrn = DUDC(3, 2, cfg, rng=6, start=np.full(3, 0.5))
    lrn.propose()
    lrn._c_prime[0] = -lrn.c[0]  # C + 0.5 (C' - C) = 0 on Good, which restarts EMMP
    c1 = lrn.c[1].copy()
    draws = np.random.Generator(np.random.PCG64())
    draws.bit_generator.state = lrn.rng.bit_generator.state
    lrn.learn([1, 0])
    draws.standard_normal(3)  # the cancelled update's direction, replaced by the restart's
    np.testing.assert_array_equal(lrn.c[0], _unit(draws.standard_normal(3)))
    np.testing.assert_array_equal(lrn.c[1], c1 / np.linalg.norm(c1))
    assert lrn.rng.bit_generator.state == draws.bit_generator.state


def test_a_zero_draw_restarts_on_the_diagonal():
    class Zeros:
        """A generator whose normal draws are all zero (probability zero for a real one)."""

        def __init__(self, rng):
            self.rng = rng

        def random(self, *args, **kwargs):
            return self.rng.random(*args, **kwargs)

        def standard_normal(self, size):
            return np.zeros(size)

    lrn = DUDC(4, 2, DUDCConfig(d0=0.01), rng=1, start=np.full(4, 0.5))
    lrn.rng = Zeros(lrn.rng)
    lrn.propose(); lrn.learn([1, 0])
    np.testing.assert_array_equal(lrn.c[0], np.full(4, 0.5))  # (1, 1, 1, 1) / 2
    assert np.linalg.norm(lrn.c[1]) == pytest.approx(1.0)
