"""Preferential Bayesian optimisation (amd.algorithms.pbo): kernel, Laplace posterior, duels, batching."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from scipy import integrate
from scipy.special import ndtr

from amd.algorithms.pbo import PBOConfig, PreferenceBO, expected_improvement, rbf_kernel
from amd.core.loop import converge, step
from amd.core.teacher import NoisySyntheticTeacher, SyntheticTeacher


def test_rbf_kernel_is_the_squared_exponential():
    rng = np.random.default_rng(0)
    a, b = rng.random((2, 4, 3)), rng.random((2, 5, 3))
    k = rbf_kernel(a, b, 0.3, 2.0)
    want = 4.0 * np.exp(-np.sum((a[:, :, None] - b[:, None]) ** 2, axis=-1) / (2 * 0.09))
    np.testing.assert_allclose(k, want, rtol=1e-12)


@pytest.mark.parametrize("mean, sd", [(0.3, 0.5), (-1.0, 0.4), (0.0, 2.0)])
def test_expected_improvement_is_the_mean_of_the_positive_part(mean, sd):
    density = lambda d: max(d, 0.0) * np.exp(-0.5 * ((d - mean) / sd) ** 2) / (sd * np.sqrt(2 * np.pi))
    want = integrate.quad(density, mean - 12 * sd, mean + 12 * sd)[0]
    assert expected_improvement(np.array(mean), np.array(sd)) == pytest.approx(want, abs=1e-9)
    assert expected_improvement(np.array(0.5), np.array(0.0)) == 0.5


def test_a_won_duel_raises_the_winner_above_the_loser():
    lrn = PreferenceBO(2, 1, rng=0, start=[0.5, 0.5])
    attempt = lrn.propose()
    lrn.learn([0])  # No reward: the attempt won
    assert lrn.utility[0, 1] > lrn.utility[0, 0]
    assert np.array_equal(lrn.point[0], attempt[0]) and lrn.moved_to_attempt[0]
    lrn.propose()
    lrn.learn([-1])  # Bad: the incumbent won
    assert lrn.utility[0, 2] < lrn.utility[0, 1]
    np.testing.assert_array_equal(lrn.point[0], attempt[0])


def test_it_finds_a_target_from_the_synthetic_teachers_duels_and_keeps_its_memory():
    rng = np.random.default_rng(3)
    target = np.array([0.3, 0.7, 0.6])
    goal = np.full(8, 0.08)
    teacher = SyntheticTeacher(np.tile(target, (8, 1)), fallback_radius=goal, rng=rng)
    lrn = PreferenceBO(3, 8, PBOConfig(memory=16), rng=rng, start=np.full(3, 0.5))
    res = converge(lrn, teacher, goal, 600)
    assert not res.capped.any() and np.median(res.steps) < 150
    assert np.all(lrn.count <= 16)


def test_state_round_trip_and_bad_config():
    lrn = PreferenceBO(2, 2, rng=5)
    for r in ([0, -1], [-1, -1], [0, 0]):
        lrn.propose()
        lrn.learn(r)
    lrn.propose()
    copy = PreferenceBO.from_state(lrn.state())
    for r in ([0, -1], [-1, 0]):
        lrn.learn(r)
        copy.learn(r)
        np.testing.assert_array_equal(copy.propose(), lrn.propose())
    with pytest.raises(ValueError, match="lapse"):
        PBOConfig(lapse=0.5)
    with pytest.raises(ValueError, match="memory"):
        PBOConfig(memory=2)


def test_global_fraction_decides_how_far_the_candidates_reach():
    """With no uniform candidates every attempt lies within a few local SDs (r ℓ) of the incumbent; with
    only uniform ones the first attempt of an uninformed utility is far (expected improvement favours
    the least known). A person's session searches locally (``PERSON_PBO``, Chapter 10)."""
    from amd.teaching.person import PERSON_PBO, default_config

    start = np.full(4, 0.5)
    reach = {}
    for fraction in (0.0, 1.0):
        lrn = PreferenceBO(4, 200, PBOConfig(global_fraction=fraction), rng=11, start=start)
        reach[fraction] = np.linalg.norm(lrn.propose() - start, axis=1)
    local_sd = PBOConfig().local_scale * PBOConfig().length_scale
    # |z| of a 4-D normal: P(|z| > 6) = 19 exp(-18) < 3e-7 for each of the 200 × 32 candidates.
    assert reach[0.0].max() < 6.0 * local_sd
    assert np.median(reach[1.0]) > 6.0 * local_sd
    assert PERSON_PBO.global_fraction == 0.0 and PERSON_PBO.good == "threshold"
    assert default_config("pbo-audible", "session").inner == PERSON_PBO
    assert default_config("pbo", "table1") == PBOConfig()
    with pytest.raises(ValueError, match="global_fraction"):
        PBOConfig(global_fraction=1.5)


def test_a_threshold_good_beats_the_best_point_answered_outside_the_bar():
    """``good="threshold"``: a Good is no duel while no point was answered outside the bar (the start
    was never answered), then beats the best point answered No reward or Bad — not a Good incumbent."""
    lrn = PreferenceBO(2, 1, PBOConfig(good="threshold"), rng=0, start=[0.5, 0.5])
    lrn.propose()
    lrn.learn([1])
    assert lrn.duel_count[0] == 0 and lrn.count[0] == 2 and not lrn.outside[0, :2].any()
    lrn.propose()
    lrn.learn([-1])  # Bad: the incumbent beats point 2, which is outside the bar
    assert lrn.outside[0, 2] and tuple(lrn.duels[0, 0]) == (lrn.incumbent[0], 2)
    lrn.propose()
    lrn.learn([0])  # No reward: point 3 beats the incumbent, and is outside the bar
    assert tuple(lrn.duels[0, 1])[0] == 3 and lrn.outside[0, 3] and lrn.incumbent[0] == 3
    lrn.propose()
    lrn.learn([1])  # Good: point 4 beats the best point answered outside, 3
    assert tuple(lrn.duels[0, 2]) == (4, 3) and not lrn.outside[0, 4]
    win = PreferenceBO(2, 1, rng=0, start=[0.5, 0.5])
    win.propose()
    win.learn([1])
    assert win.duel_count[0] == 1 and tuple(win.duels[0, 0]) == (1, 0)
    with pytest.raises(ValueError, match="good"):
        PBOConfig(good="sounds right")


def test_a_loaded_state_is_checked_and_an_older_state_still_loads():
    lrn = PreferenceBO(2, 2, PBOConfig(good="threshold"), rng=5)
    for r in ([0, 1], [-1, 1], [1, 0]):
        lrn.propose()
        lrn.learn(r)
    state = lrn.state()
    older = {k: v for k, v in state.items() if k != "outside"}
    assert not PreferenceBO.from_state(older).outside.any()
    for field, value, message in (("incumbent", [0, 9], "incumbent"), ("count", [0, 3], "count"),
                                  ("duels", np.full_like(state["duels"], 7), "duels"),
                                  ("points", np.full_like(state["points"], 1.5), "points")):
        with pytest.raises(ValueError, match=message):
            PreferenceBO.from_state({**state, field: np.asarray(value)})


# -- what a step keeps and recomputes (module docstring, "What a step recomputes") ------------------
def _noisy_steps(lrn: PreferenceBO, steps: int, seed: int, drop: float = 0.0):
    """Step ``lrn`` on a seeded noisy synthetic teacher, dropping a random few runs now and then;
    yields after every step."""
    rng = np.random.default_rng(seed)
    teacher = NoisySyntheticTeacher(rng.random((lrn.runs, lrn.dim)), 0.15, error_rate=np.full(lrn.runs, 0.25),
                                    fallback_radius=np.zeros(lrn.runs), rng=rng)
    for _ in range(steps):
        s = step(lrn, teacher)
        yield s
        mask = rng.random(lrn.runs) >= drop
        if lrn.runs > 1 and mask.any() and not mask.all():
            lrn.keep(mask)
            teacher.keep(mask)


@pytest.mark.parametrize("dim, config", [(2, PBOConfig(memory=8)), (10, PBOConfig(memory=6, good="threshold"))])
def test_the_kept_kernel_is_the_kernel_computed_afresh_bit_for_bit(dim, config):
    """Extended by a row and column per answer, moved when a run keeps half its points, sliced when runs
    are dropped: after every step the kept prior matrix equals rbf_kernel of the shown points, and the
    kept A K and A K Aᵀ (extended by the new point's column and the new duel, built afresh for a run
    that keeps half its points, the other runs' left as they were) those built afresh for every run."""
    lrn = PreferenceBO(dim, 12, config, rng=4, start=np.full(dim, 0.5))
    compactions = 0
    for _ in _noisy_steps(lrn, 60, seed=5, drop=0.03):
        compactions += int(np.sum(lrn.count <= config.memory // 2 + 1))
        n = int(lrn.count.max())
        assert np.array_equal(lrn._kept_table()[:, :n, :n], lrn._prior_of(n))
        kept = lrn._duel_matrices()  # A K and A K Aᵀ, kept and extended from the first step on
        assert all(np.array_equal(a, b) for a, b in zip(kept, lrn._duel_rows(slice(None))))
    assert compactions > 10 and lrn.runs < 12
    cold = PreferenceBO.from_state(lrn.state())  # built afresh from the state
    n = int(lrn.count.max())
    assert np.array_equal(cold._kept_table()[:, :n, :n], lrn._kept_table()[:, :n, :n])


def test_the_duels_terms_are_the_likelihoods_derivative_and_information():
    """Per duel (in its order), ∂ log P / ∂(u_w − u_l) and the Fisher information of the module docstring;
    padded duels give 0."""
    lrn = PreferenceBO(3, 5, PBOConfig(memory=10), rng=2)
    for _ in _noisy_steps(lrn, 25, seed=3):
        pass
    cfg, m = lrn.config, lrn.config.memory
    kd = int(lrn.duel_count.max()) + 2
    used, at_win, at_lose = lrn._duel_index(slice(None), kd)
    diff, dz, info = lrn._duel_terms(lrn.utility, at_win, at_lose, used)
    scale = np.sqrt(2.0) * cfg.noise
    for r in range(lrn.runs):
        k = lrn.duel_count[r]
        assert not used[r, k:].any() and not dz[r, k:].any() and not info[r, k:].any()
        for j, (win, lose) in enumerate(lrn.duels[r, :k]):
            z = (lrn.utility[r, win] - lrn.utility[r, lose]) / scale
            pdf = (1 - 2 * cfg.lapse) * np.exp(-0.5 * z**2) / np.sqrt(2 * np.pi)
            prob = cfg.lapse + (1 - 2 * cfg.lapse) * ndtr(z)
            assert diff[r, j] == pytest.approx(z * scale, rel=1e-15, abs=1e-300)
            assert dz[r, j] == pytest.approx(pdf / prob / scale, rel=1e-13)
            assert info[r, j] == pytest.approx(pdf**2 / (prob * (1 - prob)) / scale**2, rel=1e-13)
    assert np.array_equal(at_win[:, :2] // m, np.arange(lrn.runs)[:, None].repeat(2, axis=1))


def test_a_loaded_state_continues_bit_for_bit():
    """A learner rebuilt from its state (its kernel built afresh) continues with the same utilities and
    attempts as the one that kept its kernel along the way."""
    lrn = PreferenceBO(4, 6, PBOConfig(memory=8), rng=1, start=np.full(4, 0.5))
    steps = _noisy_steps(lrn, 40, seed=6)
    for _ in range(25):
        next(steps)
    copy = PreferenceBO.from_state(lrn.state())
    rng = np.random.default_rng(0)
    for _ in range(15):
        np.testing.assert_array_equal(copy.propose(), lrn.propose())
        answers = rng.integers(-1, 2, size=lrn.runs)
        copy.learn(answers)
        lrn.learn(answers)
        assert np.array_equal(copy.utility, lrn.utility)


def test_the_blocks_of_runs_do_not_change_a_runs_numbers(monkeypatch):
    """The posterior runs block by block; blocks of 7 runs or of all 40 give the same attempts and
    utilities, bit for bit (the matrices are padded to the batch's longest run in every block)."""
    import amd.algorithms.pbo as pbo

    trails = []
    for block in (7, 64):
        monkeypatch.setattr(pbo, "_BLOCK", block)
        lrn = PreferenceBO(3, 40, PBOConfig(memory=10), rng=3, start=np.full(3, 0.5))
        trails.append([(s.attempt, lrn.utility.copy()) for s in _noisy_steps(lrn, 30, seed=4, drop=0.02)])
    assert len(trails[0]) == len(trails[1]) == 30
    for (a, u), (b, v) in zip(*trails):
        assert np.array_equal(a, b) and np.array_equal(u, v)


def test_runs_compacted_together_keep_each_ones_incumbent_and_recent_half():
    """The runs that fill their memory in one step are compacted at once: per run, the incumbent and the
    most recent half of the points move to the front in their order, with their utilities, marks and
    kernel entries, the duels among them follow (renumbered, in their order), the kernel is the
    identity past them, and every slot past the new counts holds what it held."""
    lrn = PreferenceBO(3, 9, PBOConfig(memory=8), rng=5, start=np.full(3, 0.5))
    for _ in _noisy_steps(lrn, 13, seed=6):
        pass
    lrn._kept_table()  # the kept kernel exists
    before = {**lrn.state(), "table": lrn._table.copy()}
    runs = np.flatnonzero(lrn.count >= 5)
    assert len(runs) >= 3 and len(set(lrn.incumbent[runs] >= 4)) == 2  # incumbents old and recent
    lrn._compact(runs)
    m = lrn.config.memory
    for r in runs:
        keep = sorted(set(range(m - m // 2, m)) | {int(before["incumbent"][r])})
        new = {old: i for i, old in enumerate(keep)}
        c = len(keep)
        duels = [(new[w], new[l]) for w, l in before["duels"][r, :before["duel_count"][r]] if w in new and l in new]
        assert lrn.count[r] == c and lrn.incumbent[r] == new[int(before["incumbent"][r])]
        for name in ("points", "utility", "outside"):
            assert np.array_equal(getattr(lrn, name)[r, :c], before[name][r, keep])
            assert np.array_equal(getattr(lrn, name)[r, c:], before[name][r, c:])
        assert lrn.duel_count[r] == len(duels) and lrn.duels[r, :len(duels)].tolist() == [list(d) for d in duels]
        assert np.array_equal(lrn.duels[r, len(duels):], before["duels"][r, len(duels):])
        assert np.array_equal(lrn._table[r, :c, :c], before["table"][r][np.ix_(keep, keep)])
        inside = (np.arange(m) < c)[:, None] & (np.arange(m) < c)[None, :]
        assert np.array_equal(lrn._table[r][~inside], np.eye(m)[~inside])
    others = np.setdiff1d(np.arange(lrn.runs), runs)
    assert np.array_equal(lrn.points[others], before["points"][others])


# -- the posterior against the plain formulas of the module docstring -------------------------------
def _plain_kernel(a, b, cfg):
    return cfg.amplitude**2 * np.exp(-np.sum((a[:, None] - b[None]) ** 2, axis=-1) / (2 * cfg.length_scale**2))


def _plain_posterior(points, duels, f, cfg, iterations, cand=None, inc=None):
    """One run, straight from the module docstring: ``iterations`` Fisher-scoring steps
    ``u ← K (I + WK)⁻¹ (W u + ∇ log p)`` from ``f`` (``W`` and the gradient summed duel by duel, the
    system solved as written), then for candidates ``cand`` the mean ``k_*ᵀ b − u_x`` and variance
    ``Σ_aa + Σ_xx − 2 Σ_ax`` of ``u_a − u_x``, ``Σ_* = K_** − K_*ᵀ (I + WK)⁻¹ W K_*`` with the last
    iteration's ``W``. Returns the utilities, and the means and variances (or ``None``)."""
    n = len(points)
    k = _plain_kernel(points, points, cfg) + 1e-8 * np.eye(n)
    scale = np.sqrt(2.0) * cfg.noise
    for _ in range(iterations):
        grad, w = np.zeros(n), np.zeros((n, n))
        for win, lose in duels:
            z = (f[win] - f[lose]) / scale
            pdf = (1 - 2 * cfg.lapse) * np.exp(-0.5 * z**2) / np.sqrt(2 * np.pi)
            prob = cfg.lapse + (1 - 2 * cfg.lapse) * ndtr(z)
            e = np.zeros(n)
            e[win], e[lose] = 1.0, -1.0
            grad += pdf / prob / scale * e
            w += pdf**2 / (prob * (1 - prob)) / scale**2 * np.outer(e, e)
        b = np.linalg.solve(np.eye(n) + w @ k, w @ f + grad)
        f = k @ b
    if cand is None:
        return f, None, None
    k_star = np.column_stack([_plain_kernel(points, cand, cfg), k[:, inc]])
    shrink = k_star.T @ np.linalg.solve(np.eye(n) + w @ k, w @ k_star)  # K_*ᵀ (I + WK)⁻¹ W K_*
    prior = np.block([[_plain_kernel(cand, cand, cfg), _plain_kernel(cand, points[inc][None], cfg)],
                      [_plain_kernel(points[inc][None], cand, cfg), k[inc, inc]]])
    cov = prior - shrink
    return f, k_star[:, :-1].T @ b - f[inc], np.diag(cov)[:-1] + cov[-1, -1] - 2 * cov[-1, :-1]


class _PlainPBO(PreferenceBO):
    """:class:`PreferenceBO` with its posterior run by run by :func:`_plain_posterior`; ``gaps`` holds, per
    proposal, each run's relative margin of its best candidate's expected improvement over the next."""

    def _block_posterior(self, iterations, rows, cand=None):
        out = [], []
        for i, r in enumerate(range(*rows.indices(self.runs))):
            c = self.count[r]
            f, mean, var = _plain_posterior(self.points[r, :c], self.duels[r, :self.duel_count[r]],
                                            self.utility[r, :c], self.config, iterations,
                                            None if cand is None else cand[i], self.incumbent[r])
            self.utility[r] = 0.0
            self.utility[r, :c] = f
            out[0].append(mean)
            out[1].append(None if var is None else np.sqrt(np.maximum(var, 0.0)))
        if cand is None:
            return None
        gain, sd = np.array(out[0]), np.array(out[1])
        ei = np.sort(expected_improvement(gain, sd), axis=1)
        self.gaps = (ei[:, -1] - ei[:, -2]) / np.maximum(ei[:, -1], 1e-300)
        return gain, sd


def _random_duels(dim, config, runs, steps, seed):
    """A learner after ``steps`` random answers (its own attempts, so its points and duels are those a
    run makes)."""
    lrn = PreferenceBO(dim, runs, config, rng=seed, start=np.full(dim, 0.5))
    rng = np.random.default_rng(seed + 1)
    for _ in range(steps):
        lrn.propose()
        lrn.learn(rng.integers(-1, 2, size=runs))
    return lrn


@pytest.mark.parametrize("dim, config, steps", [(3, PBOConfig(memory=10), 17), (10, PBOConfig(), 29),
                                                (10, PBOConfig(), 45), (4, PBOConfig(memory=12, good="threshold"), 23)])
def test_the_posterior_is_that_of_the_plain_formulas(dim, config, steps):
    """Random duel sets (one compaction or none, in ``win`` and ``threshold`` modes): the mode after a
    proposal's iteration and after an answer's two, and the candidates' posterior mean and variance of
    ``u_a − u_x``, are those of :func:`_plain_posterior` to rtol 1e-9 (absolute 1e-12 for values near 0)."""
    lrn = _random_duels(dim, config, 16, steps, seed=steps)
    assert lrn.duel_count.max() >= 4
    plain = copy.deepcopy(lrn)
    cand = np.random.default_rng(0).random((lrn.runs, config.candidates, dim))
    gain, sd = lrn._duel_moments(slice(None), cand)
    for r in range(lrn.runs):
        c = lrn.count[r]
        f, mean, var = _plain_posterior(plain.points[r, :c], plain.duels[r, :plain.duel_count[r]],
                                        plain.utility[r, :c], config, 1, cand[r], plain.incumbent[r])
        np.testing.assert_allclose(lrn.utility[r, :c], f, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(gain[r], mean, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(sd[r] ** 2, np.maximum(var, 0.0), rtol=1e-9, atol=1e-12)
    before = copy.deepcopy(lrn)
    lrn._posterior(config.newton)
    for r in range(lrn.runs):
        c = lrn.count[r]
        f, _, _ = _plain_posterior(before.points[r, :c], before.duels[r, :before.duel_count[r]],
                                   before.utility[r, :c], config, config.newton)
        np.testing.assert_allclose(lrn.utility[r, :c], f, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("dim, config", [(2, PBOConfig()), (10, PBOConfig()),
                                         (5, PBOConfig(memory=8, good="threshold")),
                                         (3, PBOConfig(memory=12, good="threshold", global_fraction=0.0))])
def test_the_attempts_are_those_of_the_plain_posterior_but_at_near_ties(dim, config):
    """On a seeded noisy teacher the learner and :class:`_PlainPBO` (the same random draws) propose the
    same attempts, step after step, through compactions, with utilities equal to rtol 1e-7. A run whose
    best two candidates were within a relative 1e-9 of each other (a near tie, which last bits may break
    either way: early on, many far candidates are as unknown) may part there, and is compared no more;
    at least 80 % of the 6 runs × 150 steps are compared (all of them, when this was written), every
    run at some steps, each run compacted at least 4 times."""
    runs, steps = 6, 150
    learners = [PreferenceBO(dim, runs, config, rng=8, start=np.full(dim, 0.5)),
                _PlainPBO(dim, runs, config, rng=8, start=np.full(dim, 0.5))]
    teachers = [NoisySyntheticTeacher(np.random.default_rng(7).random((runs, dim)), 0.15,
                                      error_rate=np.full(runs, 0.25), fallback_radius=np.zeros(runs), rng=9)
                for _ in learners]
    alike = np.ones(runs, dtype=bool)
    compared, compactions = np.zeros(runs, dtype=int), np.zeros(runs, dtype=int)
    for _ in range(steps):
        count = learners[0].count.copy()
        fast, plain = (step(lrn, t).attempt for lrn, t in zip(learners, teachers))
        compactions += learners[0].count < count
        clear = learners[1].gaps >= 1e-9
        same = np.all(fast == plain, axis=1)
        assert np.all(same[alike & clear])
        alike &= same
        np.testing.assert_allclose(learners[0].utility[alike], learners[1].utility[alike], rtol=1e-7, atol=1e-10)
        compared += alike
    assert compared.sum() >= 0.8 * runs * steps and compared.min() > 0
    assert compactions.min() >= 4 and learners[0].duel_count.min() > 0
