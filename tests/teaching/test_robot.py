"""The robot a person raises (Chapter 11): the turn, memory across vowels, the robot file."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from amd.speech.vowels import VOWELS
from amd.teaching.classroom import Classroom, kept_at
from amd.teaching.robot import Robot
from amd.teaching.robot_file import RobotFileError, is_robot_file
from amd.teaching.vowel_teacher import VowelTeacher


def _turns(robot: Robot, teacher: VowelTeacher, vowel: str, n: int, rewards=(0, -1, 1)) -> list[np.ndarray]:
    out = []
    for k in range(n):
        robot.hear(teacher.speak(vowel)[0], label=vowel)
        out.append(robot.respond(speak=False).point)
        robot.reward(rewards[k % len(rewards)])
    return out


def test_a_turn_is_hear_respond_reward_in_that_order():
    robot, teacher = Robot(seed=0), VowelTeacher(rng=0)
    with pytest.raises(RuntimeError, match="heard nothing"):
        robot.respond()
    with pytest.raises(RuntimeError, match="no attempt awaits"):
        robot.reward("Good")
    robot.hear(teacher.speak("a")[0])
    first = robot.respond()
    assert robot.respond() is first  # playing it again is the same attempt
    assert first.sound is not None and first.sound.ndim == 1
    with pytest.raises(RuntimeError, match="awaits a reward"):
        robot.hear(teacher.speak("a")[0])
    with pytest.raises(ValueError, match="reward must be one of"):
        robot.reward("maybe")
    assert robot.reward("No reward") == 0 and robot.turns == 1
    with pytest.raises(ValueError, match="too short"):
        robot.hear(np.zeros(100))


def test_answer_neither_explores_nor_learns():
    robot, teacher = Robot(seed=1), VowelTeacher(rng=1)
    _turns(robot, teacher, "a", 10)
    sound = teacher.speak("a", 0)[0]
    meta, arrays = robot.state()
    first, _ = robot.answer(sound, speak=False)
    second, _ = robot.answer(sound, speak=False)
    assert np.array_equal(first, second)
    meta2, arrays2 = robot.state()
    assert json.dumps(meta, sort_keys=True) == json.dumps(meta2, sort_keys=True)
    assert all(np.array_equal(arrays[k], arrays2[k]) for k in arrays)


def test_every_vowel_gets_its_own_state_and_teaching_one_leaves_the_others():
    robot, teacher = Robot(seed=2), VowelTeacher(rng=2)
    _turns(robot, teacher, "a", 30)
    a_answer = robot.answer(teacher.speak("a", 0)[0], speak=False)[0]
    a_states = robot.n_states
    for v in VOWELS[1:]:
        _turns(robot, teacher, v, 30)
    assert robot.n_states >= len(VOWELS)
    assert set(robot.labels[s] for s in range(a_states)) == {"a"}
    assert np.array_equal(robot.answer(teacher.speak("a", 0)[0], speak=False)[0], a_answer)


def test_the_robot_file_continues_bit_exactly_in_a_fresh_process(tmp_path):
    robot, teacher = Robot(seed=3), VowelTeacher(rng=3)
    for v in ("a", "i", "u"):
        _turns(robot, teacher, v, 15)
    robot.hear(teacher.speak("i")[0])
    robot.respond(speak=False)  # an attempt awaits its reward in the file
    path = tmp_path / "raised.robot.npz"
    robot.save(path)
    assert is_robot_file(path)
    sounds = np.array([teacher.speak(v, k % 8)[0] for k, v in zip(range(100), "aiuea" * 20)])
    np.save(tmp_path / "sounds.npy", sounds)

    def continued(r: Robot) -> np.ndarray:
        out = [r.pending.point]
        r.reward(0)
        for k, s in enumerate(sounds):
            r.hear(s)
            out.append(r.respond(speak=False).point)
            r.reward((k % 3) - 1)
        return np.array(out)

    here = continued(robot)
    script = textwrap.dedent(f"""
        import numpy as np
        from amd.teaching.robot import Robot
        r = Robot.load({str(path)!r})
        sounds = np.load({str(tmp_path / 'sounds.npy')!r})
        out = [r.pending.point]
        r.reward(0)
        for k, s in enumerate(sounds):
            r.hear(s)
            out.append(r.respond(speak=False).point)
            r.reward((k % 3) - 1)
        np.save({str(tmp_path / 'there.npy')!r}, np.array(out))
    """)
    subprocess.run([sys.executable, "-c", script], check=True, timeout=300)
    there = np.load(tmp_path / "there.npy")
    assert there.shape == (101, 10)
    assert np.array_equal(here, there)


def test_broken_robot_files_are_refused_with_a_reason(tmp_path):
    robot, teacher = Robot(seed=4), VowelTeacher(rng=4)
    _turns(robot, teacher, "o", 5)
    path = tmp_path / "r.robot.npz"
    robot.save(path)
    data = path.read_bytes()
    (tmp_path / "cut.robot.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(RobotFileError):
        Robot.load(tmp_path / "cut.robot.npz")
    (tmp_path / "text.robot.npz").write_text("hello")
    with pytest.raises(RobotFileError, match="not a"):
        Robot.load(tmp_path / "text.robot.npz")
    (tmp_path / "other.txt").write_text("not ours")
    with pytest.raises(RobotFileError, match="will not replace"):
        robot.save(tmp_path / "other.txt")
    assert (tmp_path / "other.txt").read_text() == "not ours"


def test_kept_is_sixteen_of_the_next_twenty():
    right = np.zeros((3, 60), dtype=bool)
    right[0, 10:26] = True   # attempts 11-26 right: the window of attempts 7-26 is the first with 16
    right[1, ::2] = True     # every other one: never 16 of 20
    right[2, 30:50] = True
    right[2, 32:36] = False  # 16 of attempts 31-50: kept after 30 rewards, not before
    assert list(kept_at(right)) == [6, -1, 30]


def test_the_teacher_who_changes_their_mind_is_followed_and_relearnt():
    room = Classroom(runs=3, seed=5, lapse=0.1)
    room.lesson("o", rewards=120)
    changed = room.lesson("o", "e", rewards=200)
    assert np.all(kept_at(changed.right) >= 0), "every robot relearns /e/ for /o/"
    _, ok, _ = room.heard_as(room.answers("o"), "e")
    assert ok.mean() >= 2 / 3


def test_every_belief_hears_through_the_robots_own_voice_also_after_a_reload(tmp_path):
    import dataclasses

    from amd.speech.own_hearing import own_hearing
    from amd.teaching.robot import ROBOT_LEARNER, hearing_for

    robot = Robot(seed=5)
    teacher = VowelTeacher(rng=np.random.default_rng(0))
    for v in ("a", "i"):
        robot.hear(teacher.speak(v)[0], label=v)
        robot.respond(speak=False)
        robot.reward(0)
    learnt = [lrn for lrn in robot.learners if lrn is not None]
    assert learnt and all(lrn.hearing is own_hearing() for lrn in learnt)
    path = tmp_path / "r.npz"
    robot.save(path)
    again = Robot.load(path)
    assert all(lrn.hearing is own_hearing() for lrn in again.learners if lrn is not None)
    # a belief measured in other units than the map's hears as set
    assert hearing_for(dataclasses.replace(ROBOT_LEARNER, unit=2 * ROBOT_LEARNER.unit)) is None
