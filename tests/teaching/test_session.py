"""Teaching sessions: one reward per attempt, exact save/load, robust file handling (amd.teaching.session)."""

from __future__ import annotations

import json
import pickle
import struct
import zipfile
from pathlib import Path

import numpy as np
import pytest

from amd.core.dudc import DUDC
from amd.core.rewards import Reward
from amd.algorithms.registry import SESSION_LEARNER
from amd.teaching.session import ACTION_DIM, FORMAT_VERSION, SESSION_DUDC_D0, SessionFileError, StaleAttemptError
from amd.teaching.session import Session as _Session
from amd.teaching.session import vowel_point


class Session(_Session):
    """These tests exercise a session of DUDC, the paper's learner (the default is SESSION_LEARNER)."""

    def __init__(self, *args, learner: str = "dudc", **kw) -> None:
        super().__init__(*args, learner=learner, **kw)

CUBE_TARGET = np.linspace(0.2, 0.8, ACTION_DIM)


def twin(session: Session) -> DUDC:
    """An independent copy of the session's learner (state() -> from_state())."""
    return DUDC.from_state(session.learner.state())


def test_new_session_has_an_attempt_in_the_cube() -> None:
    s = Session(target="a", seed=0)
    assert s.attempt.shape == (ACTION_DIM,)
    assert np.all((s.attempt >= 0) & (s.attempt <= 1))
    assert s.attempt_id == s.iteration == 0 and s.history == ()
    assert s.step_length == SESSION_DUDC_D0
    np.testing.assert_array_equal(s.point, np.full(ACTION_DIM, 0.5))
    np.testing.assert_array_equal(s.target_point, vowel_point("a"))


def test_same_seed_same_attempts_other_seed_other_attempts() -> None:
    a, b, c = Session(seed=3), Session(seed=3), Session(seed=4)
    for _ in range(5):
        np.testing.assert_array_equal(a.attempt, b.attempt)
        assert not np.array_equal(a.attempt, c.attempt)
        for s in (a, b, c):
            s.reward("bad")


@pytest.mark.parametrize("given, reward", [("good", Reward.GOOD), ("none", Reward.NONE),
                                           ("bad", Reward.BAD), (Reward.GOOD, Reward.GOOD),
                                           (Reward.BAD, Reward.BAD), ("No reward", Reward.NONE)])
def test_reward_is_exactly_one_learn_step(given: object, reward: Reward) -> None:
    s = Session(target=CUBE_TARGET, seed=1)
    for r in ("none", "bad", "good"):  # move away from the initial state first
        s.reward(r)
    expected = twin(s)
    shown = s.attempt
    s.reward(given)
    expected.learn(np.array([int(reward)]))
    next_attempt = expected.propose()[0]
    np.testing.assert_array_equal(s.attempt, next_attempt)
    got = s.learner.state()
    for key, value in expected.state().items():
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(got[key], value, err_msg=key)
        else:
            assert got[key] == value, key
    last = s.history[-1]
    assert last.reward is reward and last.attempt_id == 3
    np.testing.assert_array_equal(last.attempt, shown)


def test_rewards_act_as_dudc_says() -> None:
    """Good: the point moves to the attempt and d shrinks; No reward: point moves, d and C kept;
    Bad: the point stays and the Bad count grows [JW03, Sec. 3.3-3.4, Eq. 1]."""
    cfg_shrink = Session().learner.config.shrink
    s = Session(target=CUBE_TARGET, seed=2)
    d0, shown = s.step_length, s.attempt
    s.reward("good")
    assert s.step_length == pytest.approx(d0 * cfg_shrink, rel=0, abs=0)
    np.testing.assert_array_equal(s.point, shown)

    c_before, shown, d = s.learner.c.copy(), s.attempt, s.step_length
    s.reward("none")
    np.testing.assert_array_equal(s.point, shown)
    np.testing.assert_array_equal(s.learner.c, c_before)  # Eq. 1 with r = 0
    assert s.step_length == d

    point, bad_count = s.point, int(s.learner.bad_count[0])
    c, c_prime, a = s.learner.c[0].copy(), s.learner._c_prime[0].copy(), s.learner.config.learning_rate
    s.reward("bad")
    np.testing.assert_array_equal(s.point, point)
    assert int(s.learner.bad_count[0]) == bad_count + 1
    c_new = c - a * (c_prime - c)
    np.testing.assert_allclose(s.learner.c[0], c_new / np.linalg.norm(c_new), rtol=0, atol=1e-15)


def test_history_and_counts() -> None:
    s = Session(target="e", seed=0)
    seq = ["good", "bad", "bad", "none", "good"]
    shown, points, dists, steps = [], [], [], []
    for r in seq:
        shown.append(s.attempt)
        points.append(s.point)
        dists.append(float(np.linalg.norm(s.attempt - vowel_point("e"))))
        steps.append(s.step_length)
        s.reward(r)
    log = s.history_arrays()
    np.testing.assert_array_equal(log["attempts"], np.array(shown))
    np.testing.assert_array_equal(log["points"], np.array(points))
    # the reference point moves to the attempt after Good and No reward, stays after Bad
    np.testing.assert_array_equal(points[1], shown[0])
    np.testing.assert_array_equal(points[2], points[1])
    np.testing.assert_array_equal(points[4], shown[3])
    np.testing.assert_array_equal(log["rewards"], [1, -1, -1, 0, 1])
    np.testing.assert_array_equal(log["step_lengths"], steps)
    np.testing.assert_allclose(log["distances"], dists, rtol=0, atol=1e-15)
    assert s.rewards_given == {Reward.GOOD: 2, Reward.NONE: 1, Reward.BAD: 2}
    assert [h.reward.label for h in s.history] == ["Good", "Bad", "Bad", "No reward", "Good"]


def test_stale_attempt_id_changes_nothing() -> None:
    s = Session(seed=0)
    first = s.attempt_id
    s.reward("good", attempt_id=first)
    before = (s.attempt, s.learner.state()["rng"], len(s.history))
    with pytest.raises(StaleAttemptError, match="already rewarded"):
        s.reward("bad", attempt_id=first)
    np.testing.assert_array_equal(s.attempt, before[0])
    assert s.learner.state()["rng"] == before[1] and len(s.history) == before[2]
    s.reward("bad", attempt_id=first + 1)
    assert s.iteration == 2


def test_the_default_learner_is_the_one_that_needs_fewest_rewards_from_a_listener() -> None:
    assert _Session(target="a", seed=0).learner_name == SESSION_LEARNER == "bisect-robust-audible"


def test_the_hint_is_the_listeners_answer() -> None:
    s = Session(target="a", seed=0)
    listener = s.listener()
    assert listener.noise.max() == 0 and listener.error_rate.max() == 0
    for _ in range(20):
        d_point, d_attempt = listener.distance(s.point[None])[0], listener.distance(s.attempt[None])[0]
        expected = (Reward.GOOD if d_attempt <= listener.tolerance else
                    Reward.BAD if d_attempt >= d_point + listener.band[()] else Reward.NONE)
        assert s.hint() is expected
        s.reward(s.hint())
    with pytest.raises(ValueError, match="judge"):
        s.hint("oracle")


def test_hint_is_the_synthetic_teachers_reward() -> None:
    s = Session(target=CUBE_TARGET, seed=0)
    for _ in range(40):
        hint = s.hint("synthetic")
        point, attempt, d = s.point, s.attempt, s.step_length
        da, dp = np.linalg.norm(attempt - CUBE_TARGET), np.linalg.norm(point - CUBE_TARGET)
        expected = Reward.GOOD if da <= d else (Reward.BAD if da >= dp else Reward.NONE)
        assert hint is expected
        s.reward(hint)


def test_follow_hint_gets_closer() -> None:
    s = Session(target="a", seed=0)
    start = s.distance(s.point)
    s.follow_hint(150, judge="synthetic")
    assert s.iteration == 150
    assert s.distance(s.point) < start
    # By ear, over eight sessions (one seeded session's path depends on the machine's floating
    # point: seed 0 ends 4.7 limens from /a/ on one machine, under half its 8.9 on another):
    # every session ends closer than it started, and the typical one within half its start.
    ends, starts = [], []
    for seed in range(8):
        heard = _Session(target="a", seed=seed)
        starts.append(heard.listener().distance(heard.point[None])[0])
        heard.follow_hint(40)
        ends.append(heard.listener().distance(heard.point[None])[0])
    assert np.all(np.array(ends) < np.array(starts))
    assert np.median(ends) < np.median(starts) / 2


def test_no_target() -> None:
    s = Session(target=None, seed=0)
    assert s.target is None and s.target_point is None
    assert s.distance() is None and s.hint() is None and s.target_audio() is None
    s.reward("good")
    assert np.isnan(s.history[0].distance)
    with pytest.raises(ValueError, match="target"):
        s.follow_hint(3)


def test_audio_is_the_mouth_speaking_the_attempt() -> None:
    from amd.speech.mouth import Mouth

    s = Session(target="i", seed=0, duration=0.2)
    np.testing.assert_array_equal(s.audio(), Mouth().speak_normalized(s.attempt, duration=0.2))
    np.testing.assert_array_equal(s.target_audio(), Mouth().speak_normalized(vowel_point("i"), duration=0.2))
    assert s.sample_rate == Mouth().fs


@pytest.mark.parametrize("kwargs, exc, match", [
    ({"target": "x"}, ValueError, r"target must be one of \('a', 'e', 'i', 'o', 'u'\)"),
    ({"target": np.ones(3)}, ValueError, "target"),
    ({"target": np.full(ACTION_DIM, 2.0)}, ValueError, "target"),
    ({"seed": -1}, ValueError, "seed"),
    ({"seed": 1.5}, TypeError, "seed"),
    ({"learner": "nope"}, ValueError, "learner"),
    ({"learner": 3}, TypeError, "learner"),
    ({"voice": "child"}, ValueError, "voice"),
    ({"duration": 0.0}, ValueError, "duration"),
    ({"start": np.zeros(4)}, ValueError, "start"),
])
def test_bad_arguments(kwargs: dict, exc: type, match: str) -> None:
    with pytest.raises(exc, match=match):
        Session(**kwargs)


@pytest.mark.parametrize("bad", ["great", 2, 0.5, None, True])
def test_bad_reward_changes_nothing(bad: object) -> None:
    s = Session(seed=0)
    attempt = s.attempt
    with pytest.raises(ValueError, match="reward"):
        s.reward(bad)
    np.testing.assert_array_equal(s.attempt, attempt)
    assert s.iteration == 0


# -- files ----------------------------------------------------------------------------------------
def _teach(session: Session, steps: int) -> list[np.ndarray]:
    attempts = []
    for _ in range(steps):
        session.reward(session.hint())
        attempts.append(session.attempt)
    return attempts


@pytest.mark.parametrize("target", ["a", None])
def test_save_load_next_100_attempts_bit_identical(tmp_path: Path, target: str | None) -> None:
    rewards = np.random.default_rng(5).integers(-1, 2, size=137)
    saved, never_saved = Session(target=target, seed=7), Session(target=target, seed=7)
    for r in rewards[:37]:
        saved.reward(int(r))
        never_saved.reward(int(r))
    path = saved.save(tmp_path / "s.npz")
    loaded = Session.load(path)
    assert loaded.iteration == 37 and loaded.target == target and loaded.seed == 7
    for a, b in zip(loaded.history, never_saved.history):
        np.testing.assert_array_equal(a.attempt, b.attempt)
        assert (a.reward, a.step_length) == (b.reward, b.step_length)
    for r in rewards[37:]:
        np.testing.assert_array_equal(loaded.attempt, never_saved.attempt)
        assert loaded.step_length == never_saved.step_length
        loaded.reward(int(r))
        never_saved.reward(int(r))
    np.testing.assert_array_equal(loaded.attempt, never_saved.attempt)
    assert loaded.iteration == 137


def test_save_load_with_hint_and_custom_target(tmp_path: Path) -> None:
    s = Session(target=CUBE_TARGET, seed=1)
    _teach(s, 20)
    t = Session.load(s.save(tmp_path / "c.npz"))
    np.testing.assert_array_equal(t.target_point, CUBE_TARGET)
    np.testing.assert_array_equal(np.array(_teach(t, 100)), np.array(_teach(s, 100)))


def test_save_is_json_plus_npy_and_atomic(tmp_path: Path) -> None:
    s = Session(seed=0)
    s.reward("good")
    path = tmp_path / "s.npz"
    s.save(path)
    s.reward("bad")
    s.save(path)  # overwrite
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.npz"]  # no temporary left behind
    with zipfile.ZipFile(path) as zf:
        meta = json.loads(zf.read("session.json"))
        names = zf.namelist()
    assert meta["format"] == "amd-session" and meta["version"] == FORMAT_VERSION
    assert meta["attempt_id"] == 2 and json.loads(meta["learner_scalars"]["rng"])["bit_generator"]
    assert all(n == "session.json" or n.endswith(".npy") for n in names)
    with np.load(path, allow_pickle=False) as npz:
        np.testing.assert_array_equal(npz["history.rewards"], [1, -1])


def test_failed_save_keeps_the_old_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    s = Session(seed=0)
    s.reward("good")
    path = s.save(tmp_path / "s.npz")
    before = path.read_bytes()
    s.reward("bad")

    def broken(*args: object, **kwargs: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(np.lib.format, "write_array", broken)
    with pytest.raises(OSError, match="disk full"):
        s.save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.npz"]


def _rewrite_json(src: Path, dst: Path, **changes: object) -> None:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "session.json":
                meta = json.loads(data)
                meta.update(changes)
                data = json.dumps(meta).encode()
            zout.writestr(item, data)


@pytest.fixture
def saved(tmp_path: Path) -> Path:
    s = Session(target="a", seed=0)
    _teach(s, 5)
    return s.save(tmp_path / "good.npz")


def _bad_files(saved: Path, tmp: Path) -> dict[str, tuple[Path, str]]:
    raw = saved.read_bytes()
    out: dict[str, tuple[Path, str]] = {}
    (tmp / "garbage.npz").write_bytes(b"this is not a session" * 10)
    out["garbage"] = (tmp / "garbage.npz", "not a session file")
    (tmp / "empty.npz").write_bytes(b"")
    out["empty"] = (tmp / "empty.npz", "not a session file")
    (tmp / "truncated.npz").write_bytes(raw[: len(raw) // 2])
    out["truncated"] = (tmp / "truncated.npz", "corrupt or truncated")
    flipped = bytearray(raw)
    with zipfile.ZipFile(saved) as zf:
        info = zf.getinfo("learner.position.npy")
    name_len, extra_len = struct.unpack("<HH", raw[info.header_offset + 26: info.header_offset + 30])
    mid = info.header_offset + 30 + name_len + extra_len + info.compress_size // 2
    flipped[mid] ^= 0xFF
    (tmp / "flipped.npz").write_bytes(bytes(flipped))
    out["flipped"] = (tmp / "flipped.npz", "corrupt or truncated")
    _rewrite_json(saved, tmp / "v2.npz", version=FORMAT_VERSION + 1)
    out["wrong version"] = (tmp / "v2.npz", "version")
    _rewrite_json(saved, tmp / "format.npz", format="something-else")
    out["wrong format"] = (tmp / "format.npz", "not an amd session file")
    _rewrite_json(saved, tmp / "count.npz", attempt_id=99)
    out["inconsistent log"] = (tmp / "count.npz", "reward log")
    _rewrite_json(saved, tmp / "rng.npz", learner_scalars={"learner": "dudc", "dim": 10, "runs": 1,
                                                           "config": "{}", "rng": "{}"})
    out["bad rng"] = (tmp / "rng.npz", "inconsistent")
    with open(tmp / "pickled.npz", "wb") as fh:
        pickle.dump({"format": "amd-session", "version": FORMAT_VERSION}, fh)
    out["pickled"] = (tmp / "pickled.npz", "pickle")
    with zipfile.ZipFile(saved) as zin, zipfile.ZipFile(tmp / "objects.npz", "w") as zout:
        for item in zin.infolist():
            zout.writestr(item, zin.read(item.filename))
        with zout.open("history.extra.npy", "w") as fh:
            np.lib.format.write_array(fh, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    out["pickled member"] = (tmp / "objects.npz", "pickle")
    with zipfile.ZipFile(saved) as zin, zipfile.ZipFile(tmp / "missing.npz", "w") as zout:
        for item in zin.infolist():
            if item.filename != "history.rewards.npy":
                zout.writestr(item, zin.read(item.filename))
    out["missing member"] = (tmp / "missing.npz", "missing")
    return out


BAD_KINDS = ["garbage", "empty", "truncated", "flipped", "wrong version", "wrong format",
             "inconsistent log", "bad rng", "pickled", "pickled member", "missing member"]


@pytest.mark.parametrize("kind", BAD_KINDS)
def test_bad_files_give_a_clear_error(saved: Path, tmp_path: Path, kind: str) -> None:
    path, match = _bad_files(saved, tmp_path)[kind]
    before = path.read_bytes()
    with pytest.raises(SessionFileError, match=match) as info:
        Session.load(path)
    assert str(path) in str(info.value)
    assert path.read_bytes() == before  # loading never writes


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="no session file"):
        Session.load(tmp_path / "nothing.npz")


def test_session_file_error_is_a_value_error() -> None:
    assert issubclass(SessionFileError, ValueError)
