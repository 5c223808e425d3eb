"""The run loop every experiment steps (amd.core.loop): one step is propose → judge → learn, converge
drops finished runs and measures each distance once per step, trace logs what happened.

The learner here is scripted (its attempts are given in advance; it moves to an attempt unless it is
answered Bad) and the teacher is the paper's synthetic teacher without errors [JW03, Sec. 3.4, 5.5],
so every expected value follows from the reward rules by hand."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pytest

from amd.core.learner import BatchedLearner
from amd.core.loop import Trace, answer, converge, propose, step, trace
from amd.core.teacher import SyntheticTeacher


@dataclass(frozen=True)
class ScriptConfig:
    """The attempts of every run, one row per run (1-D points), and a step length or none."""

    attempts: tuple[tuple[float, ...], ...] = ((0.5,),)
    step: float | None = None
    tells_moves: bool = True


class Scripted(BatchedLearner):
    """Attempts from the script; the point moves to an attempt answered Good or No reward."""

    name: ClassVar[str] = "scripted"
    config_class: ClassVar[type] = ScriptConfig
    _run_arrays: ClassVar[tuple[str, ...]] = ("x", "script", "row")

    def __init__(self, runs: int, config: ScriptConfig, start: Any) -> None:
        super().__init__(1, runs, config, 0)
        self.x = self.start_points(np.reshape(start, (runs, 1)))
        self.script = np.array(config.attempts, dtype=float)
        self.row = np.arange(runs)  # which script row each remaining run follows
        self.n = 0
        self.rewards: list[np.ndarray] = []
        self.kept: list[np.ndarray] = []

    @property
    def point(self) -> np.ndarray:
        return self.x.copy()

    @property
    def step_length(self) -> np.ndarray | None:
        return None if self.config.step is None else np.full(self.runs, self.config.step)

    def _propose(self) -> np.ndarray:
        return self.script[:, self.n][:, None].copy()

    def _learn(self, attempts: np.ndarray, rewards: np.ndarray) -> None:
        moved = rewards >= 0
        self.x = np.where(moved[:, None], attempts, self.x)
        self.moved_to_attempt = moved if self.config.tells_moves else None
        self.rewards.append(rewards.copy())
        self.n += 1

    def keep(self, mask: np.ndarray) -> None:
        self.kept.append(np.asarray(mask, dtype=bool).copy())
        super().keep(mask)


class CountingTeacher(SyntheticTeacher):
    """The synthetic teacher, counting the points whose distance it measures."""

    measured = 0

    def _distance(self, points: np.ndarray) -> np.ndarray:
        self.measured += len(points)
        return super()._distance(points)


def _teacher(runs: int, **kw: Any) -> CountingTeacher:
    return CountingTeacher(np.full((runs, 1), 0.5), **kw)


def test_one_step_proposes_judges_by_the_rules_and_applies_the_answer() -> None:
    # target 0.5, Good within beta * d = 0.1: run 0 closer but not within (No reward), run 1 within
    # (Good), run 2 farther than its point (Bad)
    learner = Scripted(3, ScriptConfig(attempts=((0.3,), (0.45,), (0.8,)), step=0.1), start=[0.0, 1.0, 0.4])
    teacher = _teacher(3)
    s = step(learner, teacher)
    np.testing.assert_array_equal(s.point[:, 0], [0.0, 1.0, 0.4])
    np.testing.assert_array_equal(s.attempt[:, 0], [0.3, 0.45, 0.8])
    np.testing.assert_array_equal(s.step_length, [0.1, 0.1, 0.1])
    np.testing.assert_array_equal(s.true_reward, [0, 1, -1])
    np.testing.assert_array_equal(s.reward, s.true_reward)  # no errors
    np.testing.assert_allclose(s.attempt_distance, [0.2, 0.05, 0.3])
    np.testing.assert_allclose(s.point_distance, [0.5, 0.5, 0.1])
    np.testing.assert_array_equal(learner.rewards[0], [0, 1, -1])  # the learner was told exactly these
    np.testing.assert_array_equal(learner.point[:, 0], [0.3, 0.45, 0.4])  # Bad: it stays
    assert teacher.measured == 6 and learner.pending is None


def test_a_step_is_its_two_halves() -> None:
    """propose (the point, the pending attempt, the step length) then answer (judge, learn) is step: the
    same answers, the same learner after; between them the attempt is pending, unjudged."""
    kw = dict(attempts=((0.3,), (0.45,), (0.8,)), step=0.1)
    whole, halves = (Scripted(3, ScriptConfig(**kw), start=[0.0, 1.0, 0.4]) for _ in range(2))
    s = step(whole, _teacher(3))
    p = propose(halves)
    np.testing.assert_array_equal(halves.pending, p.attempt)
    assert halves.rewards == []
    h = answer(halves, _teacher(3), p)
    for a, b in zip(s, h):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(whole.point, halves.point)
    assert halves.pending is None


def test_a_known_point_distance_is_not_measured_again() -> None:
    learner = Scripted(2, ScriptConfig(attempts=((0.3,), (0.9,)), step=0.1), start=[0.0, 1.0])
    teacher = _teacher(2)
    s = step(learner, teacher, point_distance=np.array([0.5, 0.5]))
    assert teacher.measured == 2  # the attempts only
    np.testing.assert_array_equal(s.true_reward, [0, 0])  # 0.2 and 0.4 from the target: both closer


def test_converge_counts_the_first_attempt_within_the_goal_and_drops_finished_runs() -> None:
    # run 0 is within 0.05 of 0.5 at its 2nd attempt, run 1 never (capped at 4), run 2 at its 1st
    script = ((0.3, 0.46, 0.5, 0.5), (0.1, 0.2, 0.3, 0.4), (0.52, 0.0, 0.0, 0.0))
    learner = Scripted(3, ScriptConfig(attempts=script), start=[0.0, 0.0, 0.0])
    teacher = _teacher(3, fallback_radius=0.01)
    res = converge(learner, teacher, np.full(3, 0.05), cap=4)
    np.testing.assert_array_equal(res.steps, [2, 4, 1])
    np.testing.assert_array_equal(res.capped, [False, True, False])
    # run 2 left after step 1, run 0 after step 2; learner and teacher dropped the same runs
    assert [m.tolist() for m in learner.kept] == [[True, True, False], [False, True]]
    assert learner.runs == 1 and teacher.target.shape == (1, 1)
    # every distance once per step: the points once at the start, then each active run's attempt
    # (the learner says which runs moved to their attempt, whose distance is then the point's)
    assert teacher.measured == (3 + 3) + 2 + 1 + 1


def test_without_the_learners_moves_the_point_is_measured_every_step() -> None:
    script = ((0.3, 0.46, 0.5, 0.5), (0.1, 0.2, 0.3, 0.4), (0.52, 0.0, 0.0, 0.0))
    learner = Scripted(3, ScriptConfig(attempts=script, tells_moves=False), start=[0.0, 0.0, 0.0])
    teacher = _teacher(3, fallback_radius=0.01)
    res = converge(learner, teacher, np.full(3, 0.05), cap=4)
    np.testing.assert_array_equal(res.steps, [2, 4, 1])
    assert teacher.measured == (3 + 3) + (2 + 2) + (1 + 1) + (1 + 1)


def test_reached_replaces_the_goal_test() -> None:
    # "taught" when the learner's point (not the attempt) is within 0.15: run 0's point moves to 0.4
    # at step 2 (No reward), run 1's attempts are all Bad from 0.5 - so its point never moves
    script = ((0.2, 0.4, 0.45), (0.9, 0.95, 0.99))
    learner = Scripted(2, ScriptConfig(attempts=script), start=[0.0, 0.75])
    teacher = _teacher(2, fallback_radius=0.01)
    res = converge(learner, teacher, np.zeros(2), cap=3,
                   reached=lambda lrn, t, s: np.abs(lrn.point[:, 0] - 0.5) <= 0.15)
    np.testing.assert_array_equal(res.steps, [2, 3])
    np.testing.assert_array_equal(res.capped, [False, True])


def test_trace_logs_every_step_and_stops_once_every_run_has_reached_the_goal() -> None:
    script = ((0.3, 0.46, 0.5, 0.5), (0.1, 0.2, 0.3, 0.55))
    learner = Scripted(2, ScriptConfig(attempts=script), start=[0.0, 0.0])
    teacher = _teacher(2, fallback_radius=0.01)
    log = trace(learner, teacher, steps=4, goal=np.full(2, 0.05),
                record=lambda lrn, t: {"x": lrn.point[:, 0].copy()})
    arrays = log.arrays()
    assert len(log) == 4 and set(arrays) == {"distance", "attempt_distance", "step_length", "true_reward",
                                             "reward", "x"}
    np.testing.assert_allclose(arrays["attempt_distance"], [[0.2, 0.4], [0.04, 0.3], [0.0, 0.2], [0.0, 0.05]])
    np.testing.assert_allclose(arrays["distance"], np.abs(arrays["x"] - 0.5))  # the point after the step
    np.testing.assert_array_equal(arrays["reward"], [[0, 0], [0, 0], [1, 0], [1, 0]])
    assert np.isnan(arrays["step_length"]).all()  # a learner without a step length
    # run 1 is never within 0.05 (0.55 is 0.05 + 1 ulp away), so all four steps are logged; with a goal
    # both runs reach by the 2nd step (0.2 and 0.3 within 0.31) the log stops there
    learner = Scripted(2, ScriptConfig(attempts=script), start=[0.0, 0.0])
    assert len(trace(learner, _teacher(2, fallback_radius=0.01), steps=4, goal=np.full(2, 0.31))) == 2


def test_trace_records_fields_that_appear_later() -> None:
    log = Trace(("a",))
    log.append(a=1)
    log.append(a=2, b=5)
    assert log.fields == ("a", "b") and len(log) == 2
    assert log.column("a") == [1, 2] and log.column("b") == [5]
    np.testing.assert_array_equal(log.arrays()["a"], [1, 2])


@pytest.mark.parametrize("kwargs, match", [({"cap": 0}, "cap"), ({"goal": np.zeros(3)}, "goal"),
                                           ({"goal": -np.ones(2)}, "goal")])
def test_bad_arguments_are_named(kwargs: dict, match: str) -> None:
    args = {"goal": np.zeros(2), "cap": 3, **kwargs}
    learner = Scripted(2, ScriptConfig(attempts=((0.5, 0.5, 0.5),) * 2), start=[0.0, 0.0])
    with pytest.raises(ValueError, match=match):
        converge(learner, _teacher(2, fallback_radius=0.01), **args)
    with pytest.raises(ValueError, match="steps"):
        trace(learner, _teacher(2, fallback_radius=0.01), steps=0)
