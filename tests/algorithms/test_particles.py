"""The particle belief of Chapter 11: its likelihood, resampling, learning and exact state."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import norm

from amd.algorithms.particles import ParticleBelief, ParticleConfig, answer_likelihood, systematic_resample

FORMANTS = ((200.0, 900.0), (600.0, 2600.0), (1500.0, 3500.0))
UNIT = float(np.log(1.04))


def config(**kw):
    base = dict(particles=256, bounds=FORMANTS, log=True, unit=UNIT, gap=50.0)
    return ParticleConfig(**{**base, **kw})


def test_likelihood_is_the_formula_of_the_module_docstring():
    d_a = np.array([[0.5, 2.0, 7.0]])
    d_x = np.array([[1.0, 1.0, 1.0]])
    tau = np.array([[3.0, 3.0, 3.0]])
    ref = np.array([True])
    sigma, band, lapse = 1.2, 1.0, 0.2
    p_g = norm.cdf((tau - d_a) / sigma)
    p_n = (1 - p_g) * norm.cdf((band - (d_a - d_x)) / (np.sqrt(2) * sigma))
    p_b = 1 - p_g - p_n
    for r, p in ((1, p_g), (0, p_n), (-1, p_b)):
        got = answer_likelihood(d_a, d_x, tau, np.array([r]), ref, sigma, band, lapse)
        np.testing.assert_allclose(got, (1 - lapse) * p + lapse / 2 * (1 - p), rtol=1e-12)
    total = sum(answer_likelihood(d_a, d_x, tau, np.array([r]), ref, sigma, band, lapse) for r in (-1, 0, 1))
    np.testing.assert_allclose(total, 1.0, rtol=1e-12)


def test_without_a_reference_only_good_carries_information():
    d_a = np.array([[8.0, 8.0]])
    d_x = np.array([[0.0, 50.0]])  # the reference's distance must not matter
    got = answer_likelihood(d_a, d_x, np.full((1, 2), 3.0), np.array([0]), np.array([False]), 1.0, 1.0, 0.0)
    assert got[0, 0] == pytest.approx(got[0, 1])


def test_systematic_resampling_keeps_each_particle_its_share():
    rng = np.random.default_rng(0)
    w = rng.dirichlet(np.ones(50), size=4)
    idx = systematic_resample(w, rng.random(4))
    counts = np.stack([np.bincount(i, minlength=50) for i in idx])
    assert np.all(np.abs(counts - 50 * w) < 1.0 + 1e-9)  # systematic: within one of n·w
    one_hot = np.zeros((1, 50))
    one_hot[0, 7] = 1.0
    assert np.all(systematic_resample(one_hot, np.array([0.3])) == 7)


def test_prior_particles_are_ordered_and_inside_the_bounds():
    lrn = ParticleBelief(3, 5, config(), rng=0)
    q = np.exp(lrn.particles * UNIT)
    for k, (lo, hi) in enumerate(FORMANTS):
        assert np.all((q[..., k] >= lo - 1e-9) & (q[..., k] <= hi + 1e-9))
    assert np.all(np.diff(q, axis=-1) >= 50.0 - 1e-9)


def _teach(lrn: ParticleBelief, target: np.ndarray, steps: int, tolerance: float = 3.0, flip: bool = False):
    """A noise-free teacher of the learner's own model: Good within tolerance, else closer / not."""
    t = lrn.to_heard(target)
    for _ in range(steps):
        ref = lrn.to_heard(lrn.point)
        a = lrn.to_heard(lrn.propose())
        d_a, d_x = np.linalg.norm(a - t, axis=1), np.linalg.norm(ref - t, axis=1)
        r = np.where(d_a <= tolerance, 1, np.where(d_a < d_x, 0, -1))
        lrn.learn(r)


def test_consistent_answers_bring_the_answer_within_the_teachers_tolerance():
    target = np.array([[0.55, 0.2, 0.45]] * 6)
    lrn = ParticleBelief(3, 6, config(), rng=1)
    before = np.linalg.norm(lrn.to_heard(lrn.answer) - lrn.to_heard(target), axis=1)
    _teach(lrn, target, 150)
    after = np.linalg.norm(lrn.to_heard(lrn.answer) - lrn.to_heard(target), axis=1)
    assert np.all(after < 3.0), after  # within the teacher's "sounds right"
    assert np.all(after < before / 4)
    assert np.all(lrn.spread < 3.0)  # and the practice attempts stay near it


def test_a_teacher_who_changes_their_mind_is_followed():
    first, second = np.array([[0.55, 0.2, 0.45]] * 4), np.array([[0.2, 0.8, 0.7]] * 4)
    lrn = ParticleBelief(3, 4, config(), rng=2)
    _teach(lrn, first, 150)
    _teach(lrn, second, 250)
    after = np.linalg.norm(lrn.to_heard(lrn.answer) - lrn.to_heard(second), axis=1)
    assert np.all(after < 3.0), after


def test_state_round_trip_continues_bit_exactly():
    lrn = ParticleBelief(3, 2, config(), rng=3)
    _teach(lrn, np.array([[0.5, 0.3, 0.5]] * 2), 20)
    copy = ParticleBelief.from_state(lrn.state())
    for _ in range(30):
        a, b = lrn.propose(), copy.propose()
        assert np.array_equal(a, b)
        r = np.array([0, -1])
        lrn.learn(r)
        copy.learn(r)
    assert np.array_equal(lrn.answer, copy.answer)


def test_bad_configurations_and_states_are_refused():
    with pytest.raises(ValueError, match="log=True needs physical bounds"):
        ParticleConfig()
    with pytest.raises(ValueError, match="lapse"):
        config(lapse=0.9)
    lrn = ParticleBelief(3, 1, config(), rng=0)
    st = lrn.state()
    st["particles"] = st["particles"] * 0 + 100.0  # far outside the formant ranges
    with pytest.raises(ValueError, match="particles"):
        ParticleBelief.from_state(st)


def _taught(hearing, answers=150, seed=0):
    """A belief taught by a teacher who hears only f2 and f3 (Good within 3 units of the target)."""
    lrn = ParticleBelief(3, 8, config(), rng=seed)
    lrn.hearing = hearing
    target = lrn.to_heard(np.array([0.5, 0.5, 0.5]))
    rng = np.random.default_rng(seed)
    before = None
    for _ in range(answers):
        a = lrn.propose()
        s = lrn.to_heard(a)
        d = np.linalg.norm((s - target)[:, 1:], axis=1)
        d_before = d if before is None else before
        r = np.where(d <= 3.0, 1, np.where(d < d_before, 0, -1))
        r = np.where(rng.random(8) < 0.05, rng.integers(-1, 2, 8), r)
        lrn.learn(r)
        before = d
    w = lrn.weights
    mean = np.einsum("rp,rpd->rd", w, lrn.particles)
    return np.sqrt(np.einsum("rp,rpd->rd", w, (lrn.particles - mean[:, None]) ** 2))


def test_a_hearing_map_makes_the_belief_indifferent_where_the_teacher_hears_nothing():
    deaf_to_f1 = lambda s: np.concatenate([np.zeros_like(s[..., :1]), s[..., 1:]], axis=-1)  # noqa: E731
    with_map = _taught(deaf_to_f1)
    without = _taught(None)
    # f1, unheard: the belief stays spread (the prior's f1 spans about 39 units) when it knows the
    # teacher cannot hear it; read as set, Goods and Bads about f1 that carry no information make it
    # confident somewhere
    assert np.median(with_map[:, 0]) > 2 * np.median(without[:, 0]), (with_map[:, 0], without[:, 0])
    # f2 and f3, heard: learnt either way
    assert np.median(with_map[:, 1:]) < 3.0


def _beliefs(hearing, shared):
    """Four one-run beliefs (the last two sharing a generator when ``shared``), as a classroom's."""
    rngs = [np.random.default_rng(s) for s in (11, 12, 13)]
    out = []
    for k in range(4):
        rng = rngs[2] if shared and k == 3 else rngs[min(k, 2)]
        lrn = ParticleBelief(3, 1, config(practice_spread=0.6, drift=0.03, lapse=0.2), rng=rng,
                             start=np.full(3, 0.3 + 0.1 * k))
        lrn.hearing = hearing
        out.append(lrn)
    return out


@pytest.mark.parametrize("hearing", [None, lambda s: s + 0.3 * np.sin(s)])
def test_beliefs_side_by_side_step_exactly_as_one_by_one(hearing):
    from amd.algorithms.particles import learn_together, propose_together

    alone, together = _beliefs(hearing, True), _beliefs(hearing, True)
    teacher = np.random.default_rng(5)
    for n in range(120):
        rewards = teacher.integers(-1, 2, 4) if n < 30 else np.full(4, 1 if n < 80 else -1)  # then a change of mind
        one = [lrn.propose() for lrn in alone]
        both = propose_together(together)
        assert all(np.array_equal(a, b) for a, b in zip(one, both))
        for lrn, r in zip(alone, rewards):
            lrn.learn(np.array([r]))
        learn_together(together, rewards)
    assert sum(lrn.renewals[0] for lrn in alone) > 0  # surprise and resampling were exercised
    for a, b in zip(alone, together):
        for name in ParticleBelief._run_arrays:
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
        assert a.rng.bit_generator.state == b.rng.bit_generator.state


def test_beliefs_side_by_side_are_refused_when_they_differ_or_are_not_ready():
    from amd.algorithms.particles import learn_together, propose_together

    a, b = ParticleBelief(3, 1, config(), rng=0), ParticleBelief(3, 1, config(lapse=0.1), rng=1)
    with pytest.raises(ValueError, match="share"):
        propose_together([a, b])
    with pytest.raises(RuntimeError, match="pending"):
        learn_together([a], np.array([1]))
    propose_together([a])
    with pytest.raises(ValueError, match="rewards"):
        learn_together([a], np.array([2]))
    assert propose_together([]) == [] and learn_together([], []) is None
