"""Invariants as property tests (issue #12). The quick profile runs 50 examples each, ``make test``
200 (``--hypothesis-profile=test``) and ``make test-slow`` 1 000 (``pytest -m slow
--hypothesis-profile=slow``) per invariant (tests/conftest.py)."""

from __future__ import annotations

import functools
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterator

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from amd.algorithms.dski import dski_flat
from amd.core.dudc import DUDC, DUDCConfig
from amd.speech import mouth
from amd.speech.mouth import Mouth
from amd.teaching.session import Session

pytestmark = pytest.mark.slow
CUBE_POINT = st.lists(st.floats(0.0, 1.0), min_size=10, max_size=10)
REWARDS = st.lists(st.sampled_from([-1, 0, 1]), min_size=1, max_size=300)
MOUTH = Mouth()


@given(CUBE_POINT)
def test_every_point_of_the_cube_speaks(point: list[float]) -> None:
    hl = mouth.from_normalized(point)
    MOUTH.check(hl)
    assert np.all(np.diff(hl[1:5]) >= mouth.MIN_FORMANT_GAP)


@given(CUBE_POINT, st.integers(0, 2**16))
def test_audio_is_finite_and_within_one(point: list[float], seed: int) -> None:
    x = MOUTH.speak_normalized(point, duration=0.02, seed=seed)
    assert np.all(np.isfinite(x)) and np.max(np.abs(x)) <= 1.0


@given(REWARDS, st.integers(0, 2**16), st.floats(1e-3, 4.0))
def test_dudc_c_is_unit_and_d_within_bounds_after_any_rewards(rewards: list[int], seed: int,
                                                              d0: float) -> None:
    cfg = DUDCConfig(d0=d0)
    low, high = cfg.step_bounds
    lrn = DUDC(10, 1, cfg, rng=seed, start=np.full(10, 0.5))
    for r in rewards:
        lrn.propose()
        lrn.learn([r])
        assert abs(np.linalg.norm(lrn.c[0]) - 1.0) < 1e-12
        assert low <= lrn.d[0] <= high
    lrn.check_state()


@given(st.integers(1, 12), st.integers(1, 5), st.integers(0, 2**16))
def test_dski_weights_sum_to_one(n_centres: int, dim: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    centres = rng.random((2, n_centres, dim))
    values = rng.normal(size=(2, n_centres))
    ok = np.ones((2, n_centres), dtype=bool)
    x = rng.random((2, dim))
    res = dski_flat(x, centres, values, ok, 0.5, min(3, n_centres))
    np.testing.assert_allclose(np.sum(res.weights, axis=-1), 1.0, rtol=0, atol=1e-12)
    assert np.all(res.weights >= 0)
    # the interpolated value is a convex combination of the neighbours' values
    assert np.all(res.value <= values.max(axis=1) + 1e-12) and np.all(res.value >= values.min(axis=1) - 1e-12)


#: The slowest learner per step first (tests/conftest.py runs the slow tests first, in this order).
LEARNERS = ("hcgs", "bisect", "cma", "dudc", "es", "es-confirm")


@pytest.fixture(scope="module")
def session_dir(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """A folder for the saved sessions, in memory (``/dev/shm``) where there is one: 12 300 saves
    (50 streams × 41 save points × 6 learners) each fsync their file (amd.core.atomic), which on a
    disk costs more than the rewards."""
    shm = Path("/dev/shm")
    if shm.is_dir() and os.access(shm, os.W_OK):
        folder = Path(tempfile.mkdtemp(prefix="amd-invariants-", dir=shm))
        try:
            yield folder
        finally:
            shutil.rmtree(folder, ignore_errors=True)
    else:
        yield tmp_path_factory.mktemp("inv")


#: Save points: after 0 … ``BEFORE`` rewards; then the next ``AFTER`` attempts must be the same.
BEFORE, AFTER = 40, 100
#: The reward streams a session is saved from (the stream of seed ``s`` is
#: ``default_rng(s).integers(-1, 2, BEFORE + AFTER)``): with 41 save points each, 2 050 distinct
#: examples to draw the profile's 200 or 1 000 from (distinct draws: every one a new pair).
STREAMS = 50


@functools.lru_cache(maxsize=STREAMS)
def _stream(folder: Path, learner: str, seed: int) -> tuple[np.ndarray, np.ndarray, tuple[bytes, ...]]:
    """One session given all the rewards of stream ``seed`` and saved after each of the first
    ``BEFORE``: the rewards, ``attempts[i]`` (the attempt after ``i`` rewards) and the saved file
    after ``k`` rewards, ``k = 0 … BEFORE``. (Saving must not disturb the session that goes on.)"""
    rewards = np.random.default_rng(seed).integers(-1, 2, BEFORE + AFTER)
    s = Session(target="a", learner=learner, seed=seed)
    attempts, saved = [s.attempt.copy()], []
    path = folder / f"{learner}-stream.npz"
    for i, r in enumerate(rewards):
        if i <= BEFORE:
            path.unlink(missing_ok=True)
            saved.append(s.save(path).read_bytes())
        s.reward(int(r))
        attempts.append(s.attempt.copy())
    return rewards, np.array(attempts), tuple(saved)


#: The examples (learner, stream, save point) that passed in this process.
_CHECKED: set[tuple[str, int, int]] = set()


def _every_save_point(test):
    """Explicit examples (run at every profile, before the drawn ones): each save point
    ``k = 0 … BEFORE`` once, on stream ``k mod STREAMS``."""
    for k in range(BEFORE + 1):
        test = example(seed=k % STREAMS, k=k)(test)
    return test


@pytest.mark.parametrize("learner", LEARNERS)
@given(seed=st.integers(0, STREAMS - 1), k=st.integers(0, BEFORE))
@_every_save_point
def test_save_load_gives_the_same_next_100_attempts(session_dir: Path, learner: str, seed: int,
                                                    k: int) -> None:
    """A session saved after any of its first 40 rewards (``k``, of the reward stream ``seed``) and
    loaded gives the next 100 attempts the saved session gives when it goes on. Each stream's
    session runs once (cached), so an example costs the load and the loaded session's 100 rewards;
    every save point is met (:func:`_every_save_point`), then the profile's examples are drawn.
    (Hypothesis draws the explicit examples again: an example already checked is not run twice,
    being deterministic.)"""
    if (learner, seed, k) in _CHECKED:
        return
    rewards, attempts, saved = _stream(session_dir, learner, seed)
    path = session_dir / f"{learner}.npz"
    path.write_bytes(saved[k])
    loaded = Session.load(path)
    got = [loaded.attempt.copy()]
    for r in rewards[k:k + AFTER]:
        loaded.reward(int(r))
        got.append(loaded.attempt.copy())
    # row i: the attempt after k + i rewards
    np.testing.assert_array_equal(np.array(got), attempts[k:k + AFTER + 1])
    _CHECKED.add((learner, seed, k))
