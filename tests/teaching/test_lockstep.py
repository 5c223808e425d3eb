"""Tests of the brains stepped in lockstep (:func:`amd.teaching.brain.tick_together`) and of listeners
hearing together (:func:`amd.teaching.listener.hear_together`) [JW03, Sec. 5.5, Fig. 9; Chapters 6,
10]: the same numbers, bit for bit, as every brain ticked alone."""

from __future__ import annotations

import numpy as np
import pytest

import amd.teaching.listener as listener_module
from amd.results.vowels import fig9_points
from amd.teaching.brain import Brain, tick_together
from amd.teaching.listener import Listener, hear_together, template_points
from amd.teaching.vowel_teacher import VowelTeacher
from oracles import fig9_points_per_brain

#: Small Fig. 9s, one per judge and context (and the listener's learner of Chapter 10).
CASES = {
    "hl, ear context, recorded": dict(iterations=12, runs=2, judge="hl", vowels=("a", "i", "o"), record=(1, 12)),
    "hl, HL context": dict(iterations=12, runs=2, context="hl", vowels=("e", "o")),
    "acoustic": dict(iterations=6, runs=2, judge="acoustic", vowels=("a", "u")),
    "listener, audible bisection": dict(iterations=12, runs=2, judge="listener", learner="bisect-robust-audible",
                                        listener=dict(protocol="shaping"), record=(2,)),
    "listener, DUDC, noisy margin": dict(iterations=12, runs=3, judge="listener", vowels=("i", "u"),
                                         listener=dict(protocol="fixed", noise=0.5, comparison="margin")),
}


@pytest.mark.parametrize("case", list(CASES))
def test_fig9_points_in_lockstep_are_those_of_each_brain_alone(case):
    """Every output of fig9_points — points, targets, states, recorded sounds — equals the plain loop's
    (each brain ticked alone to the end, tests/oracles.py), bit for bit."""
    kw = CASES[case]
    got, want = fig9_points(seed=5, **kw), fig9_points_per_brain(seed=5, **kw)
    assert list(got) == list(want)
    for key in want:
        if key == "vowels":
            assert got[key] == want[key]
            continue
        assert got[key].dtype == want[key].dtype and got[key].shape == want[key].shape, key
        assert np.array_equal(got[key], want[key]), key


def _brains(judge, learner="dudc", lapse=0.0):
    """Three brains and their teachers (two of /a/, one of /i/), each with its own generator."""
    vowels = ("a", "a", "i")
    teachers = [VowelTeacher({v: v}, judge=judge, error_rate=lapse, rng=np.random.default_rng(k))
                for k, v in enumerate(vowels)]
    brains = [Brain(learner=learner, rng=t.rng) for t in teachers]
    return brains, teachers, vowels


def test_ticks_together_are_the_ticks_of_each_brain():
    """tick_together's ticks (state, attempt, reward, sound) are each brain's own Brain.tick, with
    listeners that lapse (their draws stay in each run's order)."""
    together, alone = _brains("listener", lapse=0.2), _brains("listener", lapse=0.2)
    for n in range(15):
        speak = [n % 5 == 0, False, True]
        ticks = tick_together(*together, speak=speak)
        for brain, teacher, vowel, s, tick in zip(*alone, speak, ticks):
            want = brain.tick(teacher, vowel, speak=s)
            assert (tick.state, tick.created, tick.reward) == (want.state, want.created, want.reward)
            assert np.array_equal(tick.attempt, want.attempt) and np.array_equal(tick.point, want.point)
            assert (tick.sound is None) == (want.sound is None)
            if s:
                assert np.array_equal(tick.sound, want.sound)
    for b, c in zip(together[0], alone[0]):
        assert b.n_states == c.n_states and b.ticks == c.ticks == 15


def test_tick_together_checks_its_arguments():
    brains, teachers, vowels = _brains("hl")
    with pytest.raises(ValueError, match="same length"):
        tick_together(brains, teachers[:2], vowels)
    with pytest.raises(ValueError, match="one entry per brain"):
        tick_together(brains, teachers, vowels, speak=[True])
    with pytest.raises(ValueError, match="brains 0 and 1 share"):
        tick_together(brains[:2], [teachers[0], teachers[0]], vowels[:2])
    with pytest.raises(ValueError, match="brains 0 and 2 share"):
        tick_together([brains[0], brains[1], Brain(rng=teachers[0].rng)], teachers, vowels)


def test_listeners_hearing_together_hear_what_each_hears_alone(monkeypatch):
    """Three listeners (one with a cache of one sound) hear overlapping points together: each then
    hears every point as a listener that heard it alone, and a point asked by several listeners is
    synthesised once."""
    rng = np.random.default_rng(3)
    points = rng.random((6, 10))
    points[:, 4:] = 0.5
    asked = [points[:4], points[2:], np.concatenate([points[:1], points[:1], points[5:]])]
    listeners = [Listener(template_points([v]), rng=0, cache=c) for v, c in (("a", 64), ("i", 64), ("u", 1))]
    rows = []
    held = listener_module.held_sounds
    monkeypatch.setattr(listener_module, "held_sounds", lambda pts, *a: rows.append(len(pts)) or held(pts, *a))
    hear_together(listeners, asked)
    assert rows == [6]  # each distinct point once, in one batch
    for lis, pts in zip(listeners, asked):
        want, got = Listener(template_points(["a"]), rng=0).heard(pts), lis.heard(pts)
        assert np.array_equal(got.formants, want.formants, equal_nan=True)
        assert np.array_equal(got.level_db, want.level_db)
    assert len(listeners[2]._memo) == 1
    with pytest.raises(ValueError, match="one entry per listener"):
        hear_together(listeners, asked[:2])
