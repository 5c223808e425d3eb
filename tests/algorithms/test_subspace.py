"""A learner in a subspace (amd.algorithms.subspace): the embedding, ordered formants, state."""

from __future__ import annotations

import numpy as np
import pytest

import dataclasses
import json

from amd.algorithms.bisection import RobustBisection
from amd.algorithms.registry import LEARNERS
from amd.algorithms.subspace import _METRIC_STEP, SubspaceConfig, in_subspace
from amd.core.dudc import DUDC, DUDCConfig
from amd.speech.audible import (AUDIBLE_CUBE_LIMEN, AUDIBLE_DIMS, AUDIBLE_FREQUENCIES, AUDIBLE_LIMEN,
                                AUDIBLE_SUBSPACE, FORMANT_RANGES, NEUTRAL_VOWEL, audible)
from amd.speech.mouth import HL_BOUNDS, HL_NAMES, MIN_FORMANT_GAP, from_normalized, to_normalized
from amd.speech.vowels import VOWEL_POSTURE
from amd.teaching.person import HEARD_SUBSPACE, default_config, make_learner

FORMANT_GAP = MIN_FORMANT_GAP


def test_the_held_posture_and_ranges_are_the_mouths():
    centre = {n: 0.5 * sum(HL_BOUNDS[n]) for n in HL_NAMES}
    np.testing.assert_allclose(NEUTRAL_VOWEL, to_normalized({**centre, **VOWEL_POSTURE}))
    assert [HL_NAMES[d] for d in AUDIBLE_DIMS] == ["f0", "f1", "f2", "f3"]
    assert NEUTRAL_VOWEL == (0.5, 0.5, 0.5, 0.5, 0.5, 0.2, 1.0, 1.0, 0.0, 0.5)  # f0 = 140 Hz, modal, open
    assert FORMANT_RANGES == (None, (200.0, 900.0), (600.0, 2600.0), (1500.0, 3500.0))
    assert AUDIBLE_FREQUENCIES == tuple(HL_BOUNDS[n] for n in ("f0", "f1", "f2", "f3"))
    assert AUDIBLE_SUBSPACE.gap == MIN_FORMANT_GAP and AUDIBLE_SUBSPACE.log
    assert audible(DUDCConfig(), heard=True).metric == AUDIBLE_FREQUENCIES
    assert audible().inner is None and audible().metric is None


def test_one_limen_is_about_three_hundredths_of_the_audible_cube():
    """ln 1.04 over the log-range of F1 and F2 is 0.026-0.027 of the cube's side (F3's is 0.046)."""
    assert AUDIBLE_LIMEN == float(np.log(1.04))
    f1, f2, f3 = (AUDIBLE_LIMEN / np.log(hi / lo) for lo, hi in FORMANT_RANGES[1:])
    assert 0.025 < f1 < f2 < AUDIBLE_CUBE_LIMEN == 0.03 < f3 == pytest.approx(0.0463, abs=1e-4)


def test_a_subspace_has_no_default_and_its_config_needs_dims_and_held():
    with pytest.raises(ValueError, match="no default subspace"):
        in_subspace(DUDC)(10, 1)
    with pytest.raises(TypeError):
        SubspaceConfig()  # type: ignore[call-arg]


def test_plain_embedding_holds_the_other_coordinates_and_is_an_isometry():
    cls = in_subspace(DUDC)
    lrn = cls(10, 4, SubspaceConfig(AUDIBLE_DIMS, NEUTRAL_VOWEL, inner=DUDCConfig(d0=0.1)), rng=0, start=np.array(NEUTRAL_VOWEL))
    a = lrn.propose()
    held = [i for i in range(10) if i not in AUDIBLE_DIMS]
    assert len(held) == 6
    np.testing.assert_array_equal(a[:, held], np.tile(np.array(NEUTRAL_VOWEL)[held], (4, 1)))
    np.testing.assert_allclose(np.linalg.norm(a - lrn.point, axis=1), lrn.step_length)
    lrn.learn([1, 0, -1, 0])
    assert cls.name == "dudc-audible" and lrn.point.shape == (4, 10)


def test_ordered_coordinates_reach_every_ordered_posture_once():
    lrn = make_learner("dudc-audible", 10, 1, np.random.default_rng(0), np.array(NEUTRAL_VOWEL))  # Table 1's use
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
                                       (dict(ranges=(None, (1, 1000), (1, 900), None)), "gap"),
                                       (dict(metric=((80, 200),)), "metric"),
                                       (dict(metric=((80, 200), (200, 900), (600, 2600), (1500, 3000))),
                                        r"metric\[3\] must equal ranges\[3\]"),
                                       (dict(metric=((0, 200), None, None, None)), r"metric\[0\]\[0\]")])
def test_bad_configs_name_the_field(kw, match):
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(AUDIBLE_SUBSPACE, **kw)
    with pytest.raises(ValueError, match="dim must be 10"):
        in_subspace(DUDC)(9, 1, AUDIBLE_SUBSPACE)


def _hz(lrn, u):
    return from_normalized(lrn.embed(u))[:, list(AUDIBLE_DIMS)]


def test_the_heard_metric_is_the_log_frequency_metric_of_the_mouths_hz():
    lrn = make_learner("bisect-robust-audible", 10, 3, np.random.default_rng(0), np.array(NEUTRAL_VOWEL),
                       use="brain")
    u = np.random.default_rng(1).uniform(0.1, 0.9, (3, 4))
    g = lrn.heard_metric(u)
    jac = np.empty((3, 4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = 1e-5
        jac[:, :, j] = (np.log(_hz(lrn, u + e)) - np.log(_hz(lrn, u - e))) / 2e-5
    np.testing.assert_allclose(g, np.einsum("rki,rkj->rij", jac, jac), rtol=1e-4, atol=1e-8)
    # an /e/-like posture: u3 moves ln F3 by ln(3500 / (F2 + 50)) per unit, u2 moves ln F2 by ln(2600 / 600)
    hz = np.array([[120.0, 500.0, 2077.0, 2690.0, 3750, 4, 100, 100, 0, 0]])
    e = lrn.to_inner(to_normalized(hz)[:, list(AUDIBLE_DIMS)])
    g = lrn.heard_metric(e)[0]
    assert np.sqrt(g[3, 3]) == pytest.approx(np.log(3500 / 2127), rel=1e-4)
    assert np.sqrt(g[2, 2]) == pytest.approx(np.hypot(np.log(2600 / 600), (1 - e[0, 3]) * 2077 / 2127
                                                      * np.log(2600 / 600)), rel=1e-4)
    assert g[3, 3] < 0.2 * g[2, 2]   # F3 far less audible per unit of u3 than F2 per unit of u2


@pytest.mark.parametrize("runs", [1, 2, 7, 64])
def test_the_heard_metric_is_the_bits_of_one_displaced_copy_at_a_time(runs):
    """The metric hears its 2k displaced copies in one call; each row is computed on its own, so its
    numbers are those of the loop it replaced (one call per copy), at the cube's faces too."""
    lrn = make_learner("bisect-robust-audible", 10, runs, np.random.default_rng(0), np.array(NEUTRAL_VOWEL),
                       use="brain")
    bounds = lrn.config.metric
    lo = np.array([1.0 if b is None else b[0] for b in bounds])
    span = np.array([1.0 if b is None else b[1] - b[0] for b in bounds])
    freq = np.array([b is not None for b in bounds])
    rng = np.random.default_rng(runs)
    for u in (rng.random((runs, 4)), np.where(rng.random((runs, 4)) < 0.3, 1.0, rng.random((runs, 4))),
              np.where(rng.random((runs, 4)) < 0.3, 0.0, rng.random((runs, 4)))):
        jac = np.empty((runs, 4, 4))
        for j in range(4):
            up, down = u.copy(), u.copy()
            up[:, j] = np.minimum(u[:, j] + _METRIC_STEP, 1.0)
            down[:, j] = np.maximum(u[:, j] - _METRIC_STEP, 0.0)
            width = np.maximum(up[:, j] - down[:, j], 1e-300)
            heard_up, heard_down = (np.where(freq, np.log(lo + lrn.from_inner(p) * span), lrn.from_inner(p))
                                    for p in (up, down))
            jac[:, :, j] = (heard_up - heard_down) / width[:, None]
        want = np.einsum("rki,rkj->rij", jac, jac)
        assert np.array_equal(lrn.heard_metric(u).view(np.uint8), want.view(np.uint8))


def test_the_brain_learner_is_told_the_metric_at_its_point_and_needs_a_metric_learner():
    lrn = make_learner("bisect-robust-audible", 10, 2, np.random.default_rng(0), np.array(NEUTRAL_VOWEL),
                       use="brain")
    assert lrn.config == HEARD_SUBSPACE and lrn.inner.metric is None
    lrn.propose()
    np.testing.assert_array_equal(lrn.inner.metric, lrn.heard_metric(lrn.inner.point))
    lrn.learn([0, -1])
    copy = type(lrn).from_state(lrn.state())
    for _ in range(3):
        np.testing.assert_array_equal(copy.propose(), lrn.propose())
        copy.learn([1, -1])
        lrn.learn([1, -1])
    lrn.keep(np.array([False, True]))
    assert lrn.inner.metric.shape == (1, 4, 4)
    with pytest.raises(ValueError, match="metric"):
        in_subspace(DUDC)(10, 1, audible(DUDCConfig(), heard=True))


def test_a_state_saved_before_the_metric_and_goods_existed_loads_without_them():
    lrn = make_learner("bisect-robust-audible", 10, 1, np.random.default_rng(0), np.array(NEUTRAL_VOWEL),
                       use="session")
    lrn.propose()
    lrn.learn([0])
    state = lrn.state()
    fields = json.loads(state["config"])
    assert fields.pop("metric") is None and fields["inner"].pop("good") == "ignore"
    state["config"] = json.dumps(fields)
    inner = json.loads(state["inner.config"])
    inner.pop("good")
    state["inner.config"] = json.dumps(inner)
    old = type(lrn).from_state(state)
    assert old.config == default_config("bisect-robust-audible", "session")
    assert isinstance(old.inner, RobustBisection) and old.inner.config.good == "ignore"
    np.testing.assert_array_equal(old.propose(), lrn.propose())
