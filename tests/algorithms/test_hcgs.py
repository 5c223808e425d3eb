"""The HCGS learner [JW03, Sec. 4, 5.6]: config checks, the PUQ update, Boltzmann, reorganisation,
protocol, exact state and the Fig. 10 experiment."""

import dataclasses
import io

import numpy as np
import pytest

from amd.cli import main
from amd.core.amnesic import AmnesicSchedule
from amd.algorithms.registry import TABLE1_LEARNERS, make_learner
from amd.results.hcgs import FIG10_COLUMNS, fig10, stagnation
from amd.algorithms.hcgs import HCGS, HCGSConfig, boltzmann_exploration, puq_backup
from amd.core.teacher import SyntheticTeacher


@pytest.mark.parametrize("kwargs, name", [
    ({"n_clusters": 0}, "n_clusters"), ({"new_cluster_distance": -0.1}, "new_cluster_distance"),
    ({"kernel_variance": 0.0}, "kernel_variance"), ({"kernel_variance": -1.0}, "kernel_variance"),
    ({"keep_top": 0}, "keep_top"), ({"pull_weight": 0.0}, "pull_weight"),
    ({"amnesic_n1": 500.0}, "n1"), ({"amnesic_m": 0.0}, "m"), ({"discount": 1.0}, "discount"),
    ({"learning_rate": 0.0}, "learning_rate"), ({"queue_length": 0}, "queue_length"),
    ({"reorganize_mode": "shuffle"}, "reorganize_mode"), ({"box_margin": -0.1}, "box_margin"),
    ({"n_neighbors": 0}, "n_neighbors"), ({"temperature": 0.0}, "temperature")])
def test_bad_config(kwargs, name):
    """Flat ``amnesic_*`` fields (session files of format version 1) go through ``from_dict``."""
    with pytest.raises(ValueError, match=name):
        HCGSConfig.from_dict(kwargs)


def test_config_nests_the_amnesic_schedule_and_reads_the_flat_fields():
    cfg = HCGSConfig(schedule=AmnesicSchedule(n1=10.0, n2=300.0))
    assert HCGSConfig.from_dict(dataclasses.asdict(cfg)) == cfg
    assert HCGSConfig.from_dict({"amnesic_n1": 10.0, "amnesic_n2": 300.0, "amnesic_m": 1000.0,
                                 "amnesic_c": 2.0}) == cfg
    with pytest.raises(TypeError, match="schedule"):
        HCGSConfig(schedule={"n1": 10.0})
    with pytest.raises(ValueError, match="both"):
        HCGSConfig.from_dict({"schedule": {"n1": 10.0}, "amnesic_m": 5.0})


def test_bad_types_and_shapes():
    with pytest.raises(TypeError, match="reorganize"):
        HCGSConfig(reorganize=1)
    with pytest.raises(TypeError, match="config"):
        HCGS(2, config={"n_clusters": 3})
    with pytest.raises(ValueError, match="start"):
        HCGS(3, runs=2, start=np.zeros(2))
    with pytest.raises(ValueError, match="start must be finite"):
        HCGS(2, start=[np.nan, 0.0])


def test_boltzmann_probability_by_hand():
    # P = 1/(1 + exp((kappa(t) * fill - 1)/T)), kappa(t) = ln(1 + t/40)
    assert float(boltzmann_exploration(np.array(1.0), np.array(0.0))) == pytest.approx(1 / (1 + np.exp(-1)))
    t = 40 * (np.e - 1)  # kappa = 1
    assert float(boltzmann_exploration(np.array(1.0), np.array(t))) == pytest.approx(0.5)
    assert float(boltzmann_exploration(np.array(0.5), np.array(t), temperature=0.5)) == pytest.approx(
        1 / (1 + np.exp(-1.0)))
    with pytest.raises(ValueError, match="fill"):
        boltzmann_exploration(np.array(1.5), np.array(0.0))


def _full_and_old(config: HCGSConfig, runs: int, t: float) -> HCGS:
    """A learner whose lists are full, aged to ``t`` iterations: the soak's freeze condition."""
    lrn = HCGS(10, runs=runs, config=config, rng=3, start=np.full(10, 0.5))
    while not lrn.active.all():
        lrn.propose()
        lrn.learn(np.zeros(runs, dtype=int))
    lrn.t[:] = t
    return lrn


def test_exploration_stops_falling_at_the_maturation_cap():
    """Issue #12: unbounded maturity drove P_rand of a full list to ~1e-4 (a frozen learner)."""
    cfg = HCGSConfig()
    floor = 1 / (1 + np.exp(np.log1p(cfg.maturation_cap / cfg.tau) - 1))
    assert floor == pytest.approx(0.0107, abs=1e-4)
    lrn = _full_and_old(cfg, 2, 1e6)
    np.testing.assert_allclose(lrn.exploration_probability(), floor)
    # Below the cap it is the paper's probability exactly (so no reproduced number changes).
    lrn.t[:] = cfg.maturation_cap - 1
    np.testing.assert_array_equal(lrn.exploration_probability(),
                                  boltzmann_exploration(np.ones(2), lrn.t, cfg.temperature, cfg.tau))
    with pytest.raises(ValueError, match="maturation_cap"):
        HCGSConfig(maturation_cap=0.5)


def test_a_learner_driven_to_the_freeze_condition_still_moves():
    """Full lists, 10^6 iterations old, and an exploit action that is the current point itself
    (no CG, No reward keeps the point): only the random action can move it, and it still does."""
    lrn = _full_and_old(HCGSConfig(cg_iterations=0), 20, 1e6)
    attempts = np.empty((1000, 20, 10))
    for i in range(1000):
        attempts[i] = lrn.propose()
        lrn.learn(np.zeros(20, dtype=int))
    moved = np.any(attempts != attempts[:1], axis=(0, 2))
    assert moved.all(), f"{(~moved).sum()} of 20 runs froze"


def test_puq_backup_by_hand():
    q = np.zeros((2, 3))
    queue = np.array([[1, 2, -1], [1, 1, 0]])
    puq_backup(q, queue, rewards=np.array([-1.0, -1.0]), value=np.array([0.5, 0.5]),
               learning_rate=0.5, discount=0.5)
    # run 0: Q1 = 0.5*0 + 0.5*(-1 + 0.5*0.5) = -0.375; Q2 = 0.5*0 + 0.5*0.5*(-0.375) = -0.09375;
    # the empty entry stops the backup.
    np.testing.assert_allclose(q[0], [0.0, -0.375, -0.09375])
    # run 1: Q1 = -0.375, then again Q1 = 0.5*(-0.375) + 0.25*(-0.375) = -0.28125,
    # then Q0 = 0.25*(-0.28125) = -0.0703125
    np.testing.assert_allclose(q[1], [-0.0703125, -0.28125, 0.0])


def test_puq_backup_of_one_run_is_that_run_of_a_batch():
    """A session's single run takes a scalar path; it must give the batch's numbers bit for bit."""
    rng = np.random.default_rng(5)
    for _ in range(200):
        q = rng.normal(size=(3, 6))
        queue = rng.integers(-1, 6, size=(3, 5))
        rewards, value = rng.integers(-1, 2, 3).astype(float), rng.normal(size=3)
        batch = q.copy()
        puq_backup(batch, queue, rewards, value, learning_rate=0.3, discount=0.9)
        for r in range(3):
            alone = q[r:r + 1].copy()
            puq_backup(alone, queue[r:r + 1], rewards[r:r + 1], value[r:r + 1], learning_rate=0.3, discount=0.9)
            np.testing.assert_array_equal(alone[0], batch[r])


def test_first_actions_explore_and_create_clusters():
    lrn = HCGS(3, runs=4, rng=0)
    np.testing.assert_allclose(lrn.exploration_probability(), 1.0)  # empty lists always explore
    attempt = lrn.propose()
    assert attempt.shape == (4, 3) and np.all((attempt >= 0) & (attempt <= 1))
    assert lrn.explored.all()
    lrn.learn(np.array([0, -1, 0, 1]))
    assert lrn.active[:, 0].all() and lrn.active.sum() == 4
    np.testing.assert_allclose(lrn.centres[:, 0], attempt)
    # the point moves unless the reward is Bad
    np.testing.assert_allclose(lrn.point[[0, 2, 3]], attempt[[0, 2, 3]])
    np.testing.assert_allclose(lrn.point[1], 0.0)


def test_learn_applies_eq11_to_the_assigned_cluster():
    cfg = HCGSConfig(n_clusters=5, learning_rate=0.4, discount=0.7)
    lrn = HCGS(2, runs=3, config=cfg, rng=1)
    teacher = SyntheticTeacher(np.full(2, 0.7), fallback_radius=0.05, rng=2)
    checked = 0
    for _ in range(15):
        q_old, active_old = lrn.q.copy(), lrn.active.copy()
        point = lrn.point
        attempt = lrn.propose()
        reward = teacher(point, attempt, None)
        lrn.learn(reward)
        idx = lrn.queue[:, 0]
        rows = np.arange(3)
        created = ~active_old[rows, idx]
        old = np.where(created, 0.0, q_old[rows, idx])
        # V = max Q of the list after the action joined it (a new cluster brings Q = 0)
        v = np.max(np.where(active_old, q_old, -np.inf), axis=1)
        v = np.where(created, np.maximum(v, 0.0), v)
        expected = 0.6 * old + 0.4 * (reward + 0.7 * v)
        dup = np.array([idx[r] in lrn.queue[r, 1:] for r in rows])
        np.testing.assert_allclose(lrn.q[rows[~dup], idx[~dup]], expected[~dup])
        checked += int((~dup).sum())
    assert checked >= 15


def test_cg_action_does_not_lower_g_and_stays_in_the_box():
    lrn = HCGS(2, runs=8, rng=3)
    teacher = SyntheticTeacher(np.full(2, 0.3), fallback_radius=0.01, rng=4)
    for _ in range(60):
        point = lrn.point
        lrn.learn(teacher(point, lrn.propose(), None))
    res = lrn.cg_action()
    from amd.algorithms.dski import dski, top_ranked
    idx, ok = top_ranked(lrn.q, lrn.active, lrn.config.top_ranked)
    cent = np.take_along_axis(lrn.centres, idx[:, :, None], axis=1)
    vals = np.take_along_axis(lrn.q, idx, axis=1)
    g_start = dski(np.clip(lrn.point, lrn.lower, lrn.upper), cent, vals, lrn.config.kernel_variance,
                   lrn.config.n_neighbors, ok).value
    assert np.all(res.value >= g_start - 1e-12)
    assert np.all((res.x >= lrn.lower) & (res.x <= lrn.upper))


def test_reorganize_pull_follows_eq13_resets_and_shrinks_the_box():
    cfg = HCGSConfig(n_clusters=6, reorganize=True, reorganize_every=25, pull_weight=2.0)
    lrn = HCGS(2, runs=3, config=cfg, rng=5)
    teacher = SyntheticTeacher(np.full(2, 0.6), fallback_radius=0.01, rng=6)
    for _ in range(24):
        lrn.learn(teacher(lrn.point, lrn.propose(), None))
    assert np.all(lrn.reorganizations == 0)
    r, f, active = lrn.centres.copy(), lrn.visits.astype(float), lrn.active.copy()
    lrn.reorganize()
    # Eq. 12-13 by hand: L = sum f r / sum f; r' = (f r + k L)/(f + k), k = 2
    fa = np.where(active, f, 0.0)
    centre = (fa[:, :, None] * r).sum(axis=1) / fa.sum(axis=1)[:, None]
    expected = (f[:, :, None] * r + 2.0 * centre[:, None, :]) / (f[:, :, None] + 2.0)
    np.testing.assert_allclose(lrn.centres[active], expected[active])
    assert np.all(lrn.reorganizations == 1) and np.all(lrn.t == 0)
    assert np.all(lrn.visits == 0) and np.all(lrn.q == 0) and np.all(lrn.queue == -1)
    np.testing.assert_array_equal(lrn.active, active)  # no cluster dropped
    assert np.all(lrn.lower >= 0) and np.all(lrn.upper <= 1)
    assert np.all((lrn.upper - lrn.lower) < 1)  # S' is smaller than S in every run
    inside = (lrn.centres >= lrn.lower[:, None]) & (lrn.centres <= lrn.upper[:, None])
    assert np.all(inside.all(axis=2)[active])


def test_reorganisation_is_triggered_by_the_context_count():
    cfg = HCGSConfig(n_clusters=6, reorganize=True, reorganize_every=10)
    lrn = HCGS(2, runs=2, config=cfg, rng=5)
    teacher = SyntheticTeacher(np.full(2, 0.6), fallback_radius=0.01, rng=6)
    for step in range(1, 26):
        lrn.learn(teacher(lrn.point, lrn.propose(), None))
        np.testing.assert_array_equal(lrn.reorganizations, step // 10)
        np.testing.assert_array_equal(lrn.t, step % 10)


def test_reorganize_top_k_keeps_the_best():
    cfg = HCGSConfig(n_clusters=8, reorganize_mode="top_k", keep_top=3)
    lrn = HCGS(2, runs=2, config=cfg, rng=7)
    teacher = SyntheticTeacher(np.full(2, 0.4), fallback_radius=0.01, rng=8)
    for _ in range(40):
        lrn.learn(teacher(lrn.point, lrn.propose(), None))
    q = np.where(lrn.active, lrn.q, -np.inf)
    best = np.sort(q, axis=1)[:, -3:]
    lrn.reorganize()
    assert np.all(lrn.active.sum(axis=1) == 3)
    np.testing.assert_allclose(np.sort(np.where(lrn.active, lrn.q, -np.inf), axis=1)[:, -3:], best)
    for _ in range(5):  # free slots refill from new samples
        lrn.learn(teacher(lrn.point, lrn.propose(), None))


def test_protocol_errors():
    lrn = HCGS(2, rng=0)
    with pytest.raises(RuntimeError):
        lrn.learn(0)
    lrn.propose()
    with pytest.raises(RuntimeError):
        lrn.propose()
    with pytest.raises(ValueError, match="finite"):
        lrn.learn(np.array([np.nan]))
    with pytest.raises(ValueError, match="rewards"):
        lrn.learn(np.array([2]))
    assert lrn.step_length is None


def test_state_round_trip_through_npz_continues_exactly():
    cfg = HCGSConfig(n_clusters=7, reorganize=True, reorganize_every=10)
    teacher_a = SyntheticTeacher(np.full(3, 0.5), fallback_radius=0.01, rng=1)
    lrn = HCGS(3, runs=2, config=cfg, rng=9)
    for _ in range(13):
        lrn.learn(teacher_a(lrn.point, lrn.propose(), None))
    lrn.propose()  # a pending attempt is part of the state
    buf = io.BytesIO()
    np.savez(buf, **lrn.state())
    buf.seek(0)
    with np.load(buf, allow_pickle=False) as data:
        copy = HCGS.from_state(dict(data))
    for _ in range(10):
        reward = np.array([0, -1])
        lrn.learn(reward)
        copy.learn(reward)
        np.testing.assert_array_equal(lrn.propose(), copy.propose())
    np.testing.assert_array_equal(lrn.centres, copy.centres)
    np.testing.assert_array_equal(lrn.q, copy.q)


def test_keep_drops_runs():
    lrn = HCGS(2, runs=3, rng=0)
    lrn.propose()
    lrn.keep(np.array([True, False, True]))
    assert lrn.runs == 2 and lrn.centres.shape[0] == 2 and lrn.queue.shape[0] == 2
    lrn.learn(np.array([0, 0]))


def test_registered_outside_table1():
    lrn = make_learner("hcgs", 2, 2, np.random.default_rng(0))
    assert isinstance(lrn, HCGS)
    assert "hcgs" not in TABLE1_LEARNERS


def test_the_cg_action_helps_in_ten_dimensions():
    # Can fail: with cg_iterations = 0 the exploit action is the current point itself (always Bad),
    # so only the random actions make progress; the CG climb on the Q surface must do better.
    def final(config):
        rows = fig10(runs=40, iterations=300, seed=0, n_clusters=(30,), reorganize=(False,),
                     config=config)
        return stagnation(rows)[0]["final_distance"]
    assert final(HCGSConfig()) < final(HCGSConfig(cg_iterations=0)) - 0.02


def test_fig10_rows_are_seeded_and_complete():
    a = fig10(runs=3, iterations=4, seed=5)
    np.testing.assert_equal(a, fig10(runs=3, iterations=4, seed=5))  # NaN == NaN here
    assert a != fig10(runs=3, iterations=4, seed=6)
    assert len(a) == 4 * 5
    assert set(FIG10_COLUMNS) <= set(a[0])
    assert {(r["nm"], r["reorganize"]) for r in a} == {(30, False), (30, True), (100, False),
                                                       (100, True)}
    starts = {r["mean_distance"] for r in a if r["iteration"] == 0}
    assert len(starts) == 1  # every curve meets the same targets from the same start
    summary = stagnation(a)
    assert len(summary) == 4 and all(s["start_distance"] in starts for s in summary)
    with pytest.raises(ValueError, match="runs"):
        fig10(runs=0)


def test_cli_prints_fig10_csv(capsys):
    assert main(["reproduce", "fig10", "--runs", "2", "--iterations", "2", "--seed", "1"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0] == ",".join(FIG10_COLUMNS)
    assert len(lines) == 1 + 4 * 3


def test_a_curve_of_fig10_defaults_to_the_figures_runs_and_iterations() -> None:
    """:func:`fig10_curve` called without sizes runs Fig. 10's (no ``None`` left to resolve inside)."""
    import inspect

    from amd.results.hcgs import FIG10_ITERATIONS, FIG10_RUNS, fig10_curve

    for func in (fig10, fig10_curve):
        parameters = inspect.signature(func).parameters
        assert (parameters["runs"].default, parameters["iterations"].default) == (FIG10_RUNS, FIG10_ITERATIONS)
