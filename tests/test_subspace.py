"""A learner in a subspace (amd.algorithms.subspace): the embedding, ordered formants, state."""

from __future__ import annotations

import numpy as np
import pytest

from amd.algorithms.registry import LEARNERS, make_learner
from amd.algorithms.subspace import (AUDIBLE_DIMS, FORMANT_GAP, FORMANT_RANGES, NEUTRAL_VOWEL,
                                     SubspaceConfig, in_subspace)
from amd.core.dudc import DUDC, DUDCConfig
from amd.speech.mouth import HL_BOUNDS, HL_NAMES, MIN_FORMANT_GAP, from_normalized, to_normalized
from amd.speech.vowels import VOWEL_POSTURE


def test_the_held_posture_and_ranges_are_the_mouths():
    centre = {n: 0.5 * sum(HL_BOUNDS[n]) for n in HL_NAMES}
    np.testing.assert_allclose(NEUTRAL_VOWEL, to_normalized({**centre, **VOWEL_POSTURE}))
    assert [HL_NAMES[d] for d in AUDIBLE_DIMS] == ["f0", "f1", "f2", "f3"]
    assert FORMANT_RANGES == (None, *(HL_BOUNDS[n] for n in ("f1", "f2", "f3")))
    assert FORMANT_GAP == MIN_FORMANT_GAP


def test_plain_embedding_holds_the_other_coordinates_and_is_an_isometry():
    cls = in_subspace(DUDC)
    lrn = cls(10, 4, SubspaceConfig(ranges=None, inner=DUDCConfig(d0=0.1)), rng=0, start=np.array(NEUTRAL_VOWEL))
    a = lrn.propose()
    held = [i for i in range(10) if i not in AUDIBLE_DIMS]
    assert len(held) == 6
    np.testing.assert_array_equal(a[:, held], np.tile(np.array(NEUTRAL_VOWEL)[held], (4, 1)))
    np.testing.assert_allclose(np.linalg.norm(a - lrn.point, axis=1), lrn.step_length)
    lrn.learn([1, 0, -1, 0])
    assert cls.name == "dudc-audible" and lrn.point.shape == (4, 10)


def test_ordered_coordinates_reach_every_ordered_posture_once():
    lrn = make_learner("dudc-audible", 10, 1, np.random.default_rng(0), np.array(NEUTRAL_VOWEL))
    u = np.random.default_rng(1).random((500, 4))
    y = lrn.from_inner(u)
    np.testing.assert_array_equal(y[:, 0], u[:, 0])  # f0 is not ordered
    hz = from_normalized(lrn.embed(u))[:, 1:4]
    assert np.all(np.diff(hz, axis=1) >= FORMANT_GAP - 1e-9)   # never a mirror image
    np.testing.assert_allclose(lrn.to_inner(y), u, atol=1e-12)   # one to one
    ordered = to_normalized(np.tile([140, 400, 1200, 2800, 3750, 4, 100, 100, 0, 0], (1, 1)))[:, 0:4]
    np.testing.assert_allclose(lrn.from_inner(lrn.to_inner(ordered)), ordered, atol=1e-12)


def test_every_audible_learner_moves_only_f0_to_f3_and_keeps_its_state():
    names = [n for n in LEARNERS if n.endswith("-audible")]
    assert names
    for name in names:
        lrn = make_learner(name, 10, 2, np.random.default_rng(2), np.array(NEUTRAL_VOWEL), use="session")
        for r in ([0, -1], [-1, 0], [0, 0]):
            lrn.propose()
            lrn.learn(r)
        attempt = lrn.propose()
        assert np.all(attempt[:, 4:] == np.array(NEUTRAL_VOWEL)[4:])
        copy = type(lrn).from_state(lrn.state())
        lrn.learn([0, -1])
        copy.learn([0, -1])
        np.testing.assert_array_equal(copy.propose(), lrn.propose())


@pytest.mark.parametrize("kw, match", [(dict(dims=()), "dims"), (dict(dims=(3, 1)), "increasing"),
                                       (dict(held=(0.5, 2.0)), r"held\[1\]"), (dict(dims=(12,)), "length"),
                                       (dict(ranges=((0, 1),)), "ranges"),
                                       (dict(ranges=(None, (1, 1000), (1, 900), None)), "gap")])
def test_bad_configs_name_the_field(kw, match):
    with pytest.raises(ValueError, match=match):
        SubspaceConfig(**kw)
    with pytest.raises(ValueError, match="dim"):
        in_subspace(DUDC)(9, 1)
