"""A classroom's robots in lockstep (Chapter 11): stepped side by side exactly as one by one, and the
references of the book's voice measured when read exactly as when heard."""

from __future__ import annotations

import numpy as np
import pytest

from amd.teaching.classroom import Classroom, respond_together, reward_together
from amd.teaching.robot import Robot
from amd.teaching.vowel_teacher import VowelTeacher


def _same_robot(a: Robot, b: Robot) -> None:
    (meta_a, arrays_a), (meta_b, arrays_b) = a.state(), b.state()
    assert meta_a == meta_b
    assert arrays_a.keys() == arrays_b.keys()
    for k in arrays_a:
        assert np.array_equal(arrays_a[k], arrays_b[k]), k


def test_a_lesson_in_lockstep_is_the_lesson_one_by_one():
    lockstep, plain = Classroom(3, 4, lapse=0.25), Classroom(3, 4, lapse=0.25)
    for heard, wanted, n in (("a", "a", 30), ("i", "i", 30), ("a", "e", 40)):  # and a change of mind
        fast, slow = lockstep.lesson(heard, wanted, rewards=n), plain.lesson(heard, wanted, rewards=n, lockstep=False)
        assert np.array_equal(fast.right, slow.right) and np.array_equal(fast.rewards, slow.rewards)
    beliefs = [lrn for r in plain.robots for lrn in r.learners if lrn is not None]
    assert any(lrn.unmoved[0] < lrn.answers[0] for lrn in beliefs)  # resampled along the way
    for a, b in zip(lockstep.robots, plain.robots):
        _same_robot(a, b)
    assert np.array_equal(lockstep.answers("e"), plain.answers("e"))


def test_fig9s_lesson_in_lockstep_is_the_lesson_one_by_one():
    rooms = [Classroom(2, 1, lapse=0.1, protocol="shaping") for _ in range(2)]
    fast, slow = (room.lesson(["a", "u"], rewards=25, every=10, lockstep=step)
                  for room, step in zip(rooms, (True, False)))
    for got, want in zip(fast, slow):
        assert np.array_equal(got, want)


def test_robots_of_different_beliefs_and_robots_not_ready_step_one_by_one():
    from amd.teaching.robot import robot_learner_config

    robots = [Robot(seed=1), Robot(seed=2, learner_config=robot_learner_config(128))]
    with pytest.raises(RuntimeError, match="heard nothing"):
        respond_together(robots)
    teacher = VowelTeacher(rng=0)
    for robot in robots:
        robot.hear(teacher.speak("u")[0])
    assert respond_together(robots).shape == (2, 10)
    with pytest.raises(RuntimeError, match="awaits"):
        respond_together(robots)
    with pytest.raises(ValueError, match="one reward per robot"):
        reward_together(robots, [1])
    reward_together(robots, [1, -1])
    assert [r.log_reward for r in robots] == [[1], [-1]]


def test_the_references_are_the_features_of_what_the_book_voice_said_in_order():
    robot, teacher = Robot(seed=3), VowelTeacher(rng=2)
    expected: dict[int, list[np.ndarray]] = {}
    for k in range(12):
        sound = np.array(teacher.speak("ao"[k % 2])[0])
        state = robot.hear(sound).state
        expected.setdefault(state, []).append(robot.features_of(sound))
        sound[:] = 0.0  # the caller's array, reused: the reference keeps what was heard
    for state, feats in expected.items():
        total = np.zeros(4)
        for f in feats:
            total += f
        assert np.array_equal(robot.reference_sum[state], total) and robot.reference_count[state] == len(feats)
    assert not robot._unmeasured
