"""Imitation by ear and the robot's voices (Chapter 12)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from amd.speech import voices
from amd.teaching.imitation import SELF_BAND, SELF_GOOD, self_reward
from amd.teaching.robot import Robot
from amd.teaching.vowel_teacher import VowelTeacher


def test_self_rewards_follow_the_persons_rules():
    assert self_reward(SELF_GOOD, 50.0) == 1
    assert self_reward(SELF_GOOD + 3, SELF_GOOD + 3 + 0.5) == 0       # closer
    assert self_reward(SELF_GOOD + 3, SELF_GOOD + 3 - 0.5 * SELF_BAND) == 0  # the same
    assert self_reward(SELF_GOOD + 3, SELF_GOOD + 3 - 2 * SELF_BAND) == -1   # worse
    assert self_reward(SELF_GOOD + 3, None) == 0


@pytest.mark.parametrize("recording, voice", [("klatt_women_u_1.wav", "klatt_women"), ("espeak_m3_a_2.wav", None)])
def test_imitation_alone_brings_the_heard_distance_down_without_any_reward(recording, voice):
    robot = Robot(seed=4)
    sound = voices.load(recording)[0]
    done = robot.imitate(sound, 60, voice=voice)
    assert robot.turns == 0 and robot.imitations == 60 and len(robot.log_reward) == 0
    first, last = np.median(done.limens[:10]), np.median(done.limens[-10:])
    assert last < first / 2 and last < 4.0, (first, last)
    # the answer now sounds near what was heard, through the robot's own ear
    from amd.teaching.imitation import heard_limens, own_features
    answer = robot.answer_point(done.state)
    assert heard_limens(own_features(answer, 16000), done.target)[0] < 4.0


def test_a_voice_is_heard_and_adapted_only_when_it_speaks():
    robot, teacher = Robot(seed=2), VowelTeacher(rng=2)
    for v in ("a", "i", "u"):
        for _ in range(3):
            robot.hear(teacher.speak(v)[0], label=v)
            robot.respond(speak=False)
            robot.reward(0)
    assert len(robot.references) == robot.n_states and robot.reference_count.sum() == 9
    meta, arrays = robot.state()
    sound = voices.load("klatt_children_i_2.wav")[0]
    robot.answer(sound, speak=False, voice="child", adapt=False)
    assert "child" not in robot.voices  # asked without adapting: nothing kept
    robot.answer(sound, speak=False, voice="child")
    assert len(robot.voices["child"].tokens) == 1
    heard = robot.hear(sound, voice="child", label="i")
    assert robot.labels[heard.state] == "i" and robot.reference_count.sum() == 9  # not a reference
    again = Robot.from_state(*robot.state())
    assert np.array_equal(again.voices["child"].tokens, robot.voices["child"].tokens)
    assert np.array_equal(again.offset("child"), robot.offset("child"))
    mine, theirs = again.voice_map("child"), robot.voice_map("child")  # the map from the tokens alone
    assert all(np.array_equal(a, b) for a, b in zip(mine, theirs))
    assert np.array_equal(again.normalised(sound, "child", adapt=False), robot.normalised(sound, "child", adapt=False))
    assert json.dumps(again.state()[0], sort_keys=True) == json.dumps(robot.state()[0], sort_keys=True)


def test_a_robot_file_saved_before_voices_still_loads(tmp_path):
    robot, teacher = Robot(seed=1), VowelTeacher(rng=1)
    robot.hear(teacher.speak("o")[0])
    robot.respond(speak=False)
    robot.reward(1)
    meta, arrays = robot.state()
    for key in ("voices", "imitations"):
        meta.pop(key)
    old = {k: v for k, v in arrays.items() if not k.startswith(("reference.", "voice."))}
    loaded = Robot.from_state(meta, old)
    assert loaded.voices == {} and loaded.reference_count.tolist() == [0] and loaded.imitations == 0
    with pytest.raises(ValueError, match="voices"):
        Robot.from_state({**meta, "voices": ["x", "x"]}, arrays)
    with pytest.raises(ValueError, match="references"):
        Robot.from_state(meta, {**arrays, "reference.sum": np.full((1, 4), np.nan)})


def test_imitation_becomes_the_untaught_states_prior_and_leaves_a_taught_one():
    robot = Robot(seed=5)
    sound = voices.load("klatt_men_o_1.wav")[0]  # within the mouth's reach: the prior is not cut by its bounds
    done = robot.imitate(sound, 8)
    assert done.shaped and robot.turns == 0
    learner = robot.learners[done.state]
    # the belief is the imitation with the between-talker spread of a vowel (Hillenbrand et al. 1995)
    from amd.speech.normalise import prior
    centre = learner.to_heard(done.best[list(robot.robot_dims)])
    sd = prior().within[1:] / learner.config.unit
    assert np.allclose(learner.particles[0].mean(axis=0), centre, atol=0.5 * sd.max())
    assert np.all(np.abs(learner.particles[0].std(axis=0) / sd - 1) < 0.3)
    from amd.teaching.imitation import heard_limens, own_features
    assert done.limens.min() == heard_limens(own_features(done.best, 16000), done.target)[0]
    # once the teacher has rewarded the state, imitating again leaves its belief as it is
    robot.hear(sound)
    robot.respond(speak=False)
    robot.reward(1)
    before = learner.particles.copy()
    again = robot.imitate(sound, 4)
    assert again.state == done.state and not again.shaped
    assert np.array_equal(robot.learners[done.state].particles, before)
