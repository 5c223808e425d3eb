"""The teaching panel: programmatic clicks, one reward per attempt, sound, save/load (amd.app.widgets)."""

from __future__ import annotations

import base64
import io
import re
import wave
from pathlib import Path

import numpy as np
import pytest

from amd.core.rewards import Reward
from amd.teaching.session import Session
from amd.app.widgets import (TeachingPanel, audio_html, continue_session, give_reward, load_session,
                             play_attempt, save_session, status_text)
from amd.teaching.lock import SessionLock, lock_path

LABELS = {"Good": Reward.GOOD, "No reward": Reward.NONE, "Bad": Reward.BAD}


pytestmark = pytest.mark.usefixtures("fallback_folder")


def _wav(audio_value: str) -> tuple[int, np.ndarray]:
    """Decode the base64 WAV inside the panel's <audio> element."""
    src = re.search(r'src="data:audio/wav;base64,([^"]+)"', audio_value).group(1)
    with wave.open(io.BytesIO(base64.b64decode(src))) as w:
        frames = np.frombuffer(w.readframes(w.getnframes()), dtype="<i2")
        return w.getframerate(), frames


def test_exact_button_labels(panel: TeachingPanel) -> None:
    assert {"Good", "No reward", "Bad", "Play", "Play target", "Save", "Load"} <= set(panel.buttons)
    assert [b.description for b in panel.reward_row.children] == ["Good", "No reward", "Bad"]


@pytest.mark.parametrize("label", list(LABELS))
def test_click_changes_the_learner_exactly_as_the_reward_says(panel: TeachingPanel, label: str) -> None:
    for warmup in ("No reward", "Bad"):
        panel.buttons[warmup].click()
    expected = type(panel.session.learner).from_state(panel.session.learner.state())
    shown = panel.session.attempt
    panel.buttons[label].click()
    expected.learn(np.array([int(LABELS[label])]))
    np.testing.assert_array_equal(panel.session.attempt, expected.propose()[0])
    got = panel.session.learner.state()
    for key, value in expected.state().items():
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(got[key], value, err_msg=key)
        else:
            assert got[key] == value, key
    last = panel.session.history[-1]
    assert last.reward is LABELS[label] and last.attempt_id == 2
    np.testing.assert_array_equal(last.attempt, shown)
    assert panel.status.value.startswith("Iteration 3 ")


@pytest.mark.parametrize("label", list(LABELS))
def test_double_click_applies_one_reward(panel: TeachingPanel, label: str) -> None:
    button = panel.buttons[label]
    expected = type(panel.session.learner).from_state(panel.session.learner.state())
    button.click()
    button.click()  # the second click of a double click reaches the same (old) button
    expected.learn(np.array([int(LABELS[label])]))
    np.testing.assert_array_equal(panel.session.attempt, expected.propose()[0])
    assert panel.session.iteration == 1 and len(panel.session.history) == 1
    assert "Ignored a second" in panel.message.value
    assert panel.buttons[label] is not button  # the new attempt has its own buttons
    panel.buttons[label].click()
    assert panel.session.iteration == 2


def test_callback_is_a_plain_function(panel: TeachingPanel) -> None:
    assert give_reward(panel, "good", 0) is True
    assert give_reward(panel, "bad", 0) is False  # attempt 0 already rewarded
    assert give_reward(panel, Reward.BAD, 1) is True
    assert [h.reward for h in panel.session.history] == [Reward.GOOD, Reward.BAD]


def test_next_attempt_is_played(panel: TeachingPanel) -> None:
    assert "autoplay" not in panel.audio.value  # nothing plays before the first click
    panel.buttons["Good"].click()
    value = panel.audio.value
    assert "<audio" in value and " autoplay" in value and 'data-label="attempt 1"' in value
    rate, frames = _wav(value)
    sound = panel.session.audio()
    assert rate == panel.session.sample_rate and len(frames) == len(sound)
    scale = max(1.0, float(np.max(np.abs(sound))))
    np.testing.assert_allclose(frames / 32767, sound / scale, rtol=0, atol=1.0 / 32767 + 1e-12)


def test_play_repeats_the_attempt_and_play_target_the_vowel(panel: TeachingPanel) -> None:
    first = panel.audio.value
    panel.buttons["Play"].click()
    again = panel.audio.value
    assert again != first and 'data-label="attempt 0"' in again  # new nonce: the browser plays again
    assert re.sub(r'data-nonce="\d+"', "", again.replace(" autoplay", "")) == re.sub(
        r'data-nonce="\d+"', "", first)
    panel.buttons["Play target"].click()
    assert 'data-label="target /a/"' in panel.audio.value
    _, frames = _wav(panel.audio.value)
    assert len(frames) == len(panel.session.target_audio())
    assert panel.session.iteration == 0  # playing never rewards


def test_no_target_panel() -> None:
    p = TeachingPanel(target=None, progress=False)
    assert p.buttons["Play target"].disabled and p.hint_box.disabled
    p.buttons["Play target"].click()
    assert "no target" in p.message.value
    p.buttons["Bad"].click()
    assert "distance" not in p.status.value and p.session.iteration == 1
    p.close()


def test_status_line(panel: TeachingPanel) -> None:
    panel.buttons["Good"].click()
    panel.buttons["Bad"].click()
    s = panel.session
    text = status_text(s)
    assert text == panel.status.value
    assert "1 Good, 0 No reward, 1 Bad" in text and "Iteration 2" in text
    heard = s.listener().distance(s.point[None])[0]
    assert f"{heard:.1f} limens from /a/" in text and "recognised as /a/" in text
    assert "step size" not in text  # nothing a person cannot hear


def test_the_buttons_say_what_a_person_can_judge(panel: TeachingPanel) -> None:
    tips = {label: panel.buttons[label].tooltip for label in LABELS}
    assert "sounds right" in tips["Good"] and "closer or the same" in tips["No reward"] and "worse" in tips["Bad"]
    assert all(label in panel.caption.value for label in LABELS)


def test_hint(panel: TeachingPanel) -> None:
    assert panel.hint.value == ""
    panel.hint_box.value = True
    assert panel.session.hint().label in panel.hint.value
    panel.buttons[panel.session.hint().label].click()  # follow it
    assert panel.session.hint().label in panel.hint.value


def test_save_and_load_buttons(panel: TeachingPanel, tmp_path: Path) -> None:
    panel.path.value = "panel"
    panel.buttons["Good"].click()
    panel.buttons["Save"].click()
    assert "Saved 1 rewards to panel.npz" in panel.message.value and panel.file == "panel.npz"
    assert (tmp_path / "panel.npz").is_file()
    saved_attempt = panel.session.attempt
    old_good = panel.buttons["Good"]  # shown for attempt 1 of the running session
    panel.autosave = False
    panel.buttons["Bad"].click()
    panel.buttons["Load"].click()
    assert "Loaded" in panel.message.value and panel.session.iteration == 1
    np.testing.assert_array_equal(panel.session.attempt, saved_attempt)
    assert panel.buttons["Good"] is not old_good
    old_good.click()  # same attempt id, but from before the load: it does not reach the loaded session
    assert panel.session.iteration == 1 and "earlier session" in panel.message.value
    panel.buttons["Good"].click()
    assert panel.session.iteration == 2


def test_failed_load_changes_nothing(panel: TeachingPanel, tmp_path: Path) -> None:
    panel.buttons["Good"].click()
    (tmp_path / "bad.npz").write_bytes(b"PK\x03\x04 truncated")
    session, attempt, buttons = panel.session, panel.session.attempt, panel.buttons["Good"]
    for name in ("bad", "missing", "../etc/passwd", "/etc/passwd"):
        panel.path.value = name
        assert load_session(panel) is False
        assert "Could not load" in panel.message.value
        assert panel.session is session and panel.buttons["Good"] is buttons
        np.testing.assert_array_equal(panel.session.attempt, attempt)


@pytest.mark.parametrize("name", ["/tmp/x.npz", "../x", "a/b", "", ".hidden", "x" * 120, "a\x00b"])
def test_the_file_field_takes_a_name_not_a_path(panel: TeachingPanel, tmp_path: Path, name: str) -> None:
    """Issue #12 (7): any client could write or probe any path through the File field."""
    panel.path.value = name
    assert save_session(panel) is None
    assert "Could not save: name must be a file name" in panel.message.value
    assert "/tmp" not in panel.message.value.replace(name, "")  # no path of the server in the reply


def test_save_never_overwrites_another_session(panel: TeachingPanel, tmp_path: Path) -> None:
    """Issue #12 (11): two tabs shared one default file; tab 2's Save overwrote tab 1's session."""
    other = TeachingPanel(target="a", seed=0, progress=False, folder=tmp_path)
    assert other.file != panel.file and other.file.startswith("session-")
    panel.buttons["Good"].click()
    other.buttons["Bad"].click()
    other.buttons["Bad"].click()
    assert sorted(p.name for p in tmp_path.glob("*.npz")) == sorted([panel.file, other.file])
    before = (tmp_path / panel.file).read_bytes()
    other.path.value = panel.file
    assert save_session(other) is None and "exists already" in other.message.value
    assert (tmp_path / panel.file).read_bytes() == before
    assert Session.load(tmp_path / other.file).iteration == 2
    other.close()


def test_every_reward_is_autosaved_and_a_reload_continues(panel: TeachingPanel, tmp_path: Path) -> None:
    """Issue #12 (11): a reload reset the app to iteration 0 with no autosave and no warning."""
    for label in ("Good", "No reward", "Bad", "Good"):
        panel.buttons[label].click()
        assert Session.load(tmp_path / panel.file).iteration == panel.session.iteration
    expected = panel.session.attempt
    panel.close()  # a reload shuts the old page's kernel down, which releases its file
    reloaded = TeachingPanel(target="a", seed=0, progress=False, folder=tmp_path)  # a new page
    assert reloaded.session.iteration == 0 and reloaded.recent.value == panel.file
    assert not reloaded.continue_button.disabled
    reloaded.buttons["Continue"].click()
    assert reloaded.session.iteration == 4 and reloaded.file == panel.file
    assert "Continuing" in reloaded.message.value
    np.testing.assert_array_equal(reloaded.session.attempt, expected)
    reloaded.buttons["Good"].click()
    assert Session.load(tmp_path / panel.file).iteration == 5
    reloaded.close()


def test_two_tabs_cannot_both_continue_one_file(panel: TeachingPanel, tmp_path: Path) -> None:
    """Issue #12: Continue of one session in two tabs let both autosave to one file."""
    for label in ("Good", "Bad"):
        panel.buttons[label].click()
    other = TeachingPanel(target="a", seed=0, progress=False, folder=tmp_path, lock_wait=0.0)
    assert any(label.endswith("(open in another tab)") for label, name in other.recent.options
               if name == panel.file)
    other.recent.value = panel.file
    own, session = other.file, other.session
    assert "Continue as a copy" not in other.buttons
    assert continue_session(other) is False
    assert "is open in another tab" in other.message.value and "Nothing was changed" in other.message.value
    assert other.session is session and other.file == own and other.session.iteration == 0
    other.path.value = panel.file
    assert load_session(other) is False and other.session is session  # Load is refused the same way
    before = (tmp_path / panel.file).read_bytes()
    other.buttons["Continue as a copy"].click()
    assert other.session.iteration == 2 and other.file not in (own, panel.file)
    assert "Continuing a copy of " + panel.file in other.message.value
    assert "Continue as a copy" not in other.buttons
    np.testing.assert_array_equal(other.session.attempt, panel.session.attempt)
    other.buttons["Good"].click()
    assert (tmp_path / panel.file).read_bytes() == before  # the other tab never writes it
    assert Session.load(tmp_path / other.file).iteration == 3
    panel.buttons["No reward"].click()
    assert [int(h.reward) for h in Session.load(tmp_path / panel.file).history] == [1, -1, 0]
    assert [int(h.reward) for h in Session.load(tmp_path / other.file).history] == [1, -1, 1]
    other.close()
    assert not lock_path(tmp_path / other.file).exists()  # closing the panel releases its file


def test_continue_says_at_once_that_it_waits_for_the_other_tab(panel: TeachingPanel, tmp_path: Path) -> None:
    """A person who clicks Continue on a file another live tab holds is told at once that the panel
    waits (up to ``lock_wait``), then that the file is open elsewhere; nothing changes."""
    panel.buttons["Good"].click()
    other = TeachingPanel(target="a", seed=0, progress=False, folder=tmp_path, lock_wait=0.2)
    said: list[str] = []
    other.message.observe(lambda change: said.append(change["new"]), names="value")
    other.recent.value = panel.file
    assert continue_session(other) is False
    assert len(said) >= 2 and "waiting up to 0.2 s in case that tab is closing" in said[-2]
    assert "is open in another tab" in said[-1] and "Nothing was changed" in said[-1]
    assert other.session.iteration == 0
    other.close()


def test_a_panel_whose_lock_was_taken_over_saves_elsewhere(panel: TeachingPanel, tmp_path: Path) -> None:
    """A tab suspended past the heartbeat loses its file to a new holder; it must not write it."""
    import os
    import time

    panel.buttons["Good"].click()
    mine = panel.file
    past = time.time() - 3600
    os.utime(lock_path(tmp_path / mine), (past, past))
    taker = SessionLock(tmp_path / mine, heartbeat=None)
    taker.acquire()
    before = (tmp_path / mine).read_bytes()
    panel.buttons["Good"].click()
    assert panel.file != mine and f"{mine} is now open in another tab" in panel.message.value
    assert (tmp_path / mine).read_bytes() == before
    assert Session.load(tmp_path / panel.file).iteration == 2
    taker.release()


def test_a_failed_save_as_keeps_the_panel_on_its_own_file(panel: TeachingPanel, tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    panel.buttons["Good"].click()
    mine = panel.file

    def broken(self: Session, path: object) -> None:
        raise OSError("disk full")

    with monkeypatch.context() as m:
        m.setattr(Session, "save", broken)
        panel.path.value = "elsewhere"
        assert save_session(panel) is None and "disk full" in panel.message.value
    assert panel.file == mine and not lock_path(tmp_path / "elsewhere.npz").exists()
    assert lock_path(tmp_path / mine).exists()
    panel.buttons["Bad"].click()  # the autosave still goes to the panel's own file, under its lock
    assert Session.load(tmp_path / mine).iteration == 2 and panel.file == mine


def test_loading_a_nan_file_is_reported_not_silent(panel: TeachingPanel, tmp_path: Path) -> None:
    """Issue #12 (8): a file with NaN in the learner loaded, then the next attempt failed silently."""
    import zipfile

    panel.buttons["Good"].click()
    src = tmp_path / panel.file
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(tmp_path / "nan.npz", "w") as zout:
        for item in zin.infolist():  # NaN in every float array of the learner, whichever it is
            data = zin.read(item)
            if item.filename.startswith("learner.") and item.filename.endswith(".npy"):
                arr = np.lib.format.read_array(io.BytesIO(data), allow_pickle=False)
                if arr.dtype.kind == "f" and arr.size:
                    with zout.open(item.filename, "w") as fh:
                        np.lib.format.write_array(fh, np.full(arr.shape, np.nan))
                    continue
            zout.writestr(item, data)
    session = panel.session
    panel.path.value = "nan"
    assert load_session(panel) is False and panel.session is session
    assert "Could not load" in panel.message.value and "must be finite" in panel.message.value


def test_continue_without_sessions(tmp_path: Path) -> None:
    p = TeachingPanel(target="a", progress=False, folder=tmp_path / "empty")
    assert p.continue_button.disabled and p.recent.value is None
    p.close()


def test_failed_save_reports(panel: TeachingPanel, tmp_path: Path) -> None:
    panel.folder = panel.write_folder = tmp_path / "no-such-dir"
    assert save_session(panel) is None
    assert "Could not save" in panel.message.value


def test_new_session_button(panel: TeachingPanel) -> None:
    panel.buttons["Good"].click()
    panel.target_choice.value = None
    panel.buttons["New session"].click()
    assert panel.session.target is None and panel.session.iteration == 0
    np.testing.assert_array_equal(panel.session.attempt, Session(target=None, seed=0).attempt)


@pytest.mark.parametrize("learner", ["hcgs", "es"])
def test_panel_over_another_learner(panel: TeachingPanel, learner: str) -> None:
    if learner not in panel.learner_choice.options:
        pytest.skip(f"learner {learner!r} is not registered")
    panel.target_choice.value = "i"
    panel.learner_choice.value = learner
    panel.buttons["New session"].click()
    s = panel.session
    assert s.learner_name == learner and s.target == "i"
    expected = type(s.learner).from_state(s.learner.state())
    panel.buttons["Bad"].click()
    expected.learn(np.array([-1]))
    np.testing.assert_array_equal(s.attempt, expected.propose()[0])
    assert s.iteration == 1 and s.history[0].reward is Reward.BAD
    assert "Iteration 1 " in panel.status.value


@pytest.mark.parametrize("target", ["o", None])
def test_progress_view_is_a_png(target: str | None) -> None:
    p = TeachingPanel(target=target, seed=1)
    first = p.progress.value
    p.buttons["Good"].click()
    assert p.progress.value[:8] == b"\x89PNG\r\n\x1a\n" and p.progress.value != first
    p.close()


def test_session_progress_data() -> None:
    from amd.plots.teaching import formants_hz, session_progress

    s = Session(target="u", seed=2)
    for r in ("good", "bad", "none"):
        s.reward(r)
    p = session_progress(s)
    log = s.history_arrays()
    listener = s.listener()  # heard, never read off the HL parameters
    np.testing.assert_array_equal(p["attempts_f12"], listener.heard(log["attempts"]).formants[:, :2])
    np.testing.assert_array_equal(p["points_f12"][-1], listener.heard(s.point[None]).formants[0, :2])
    np.testing.assert_allclose(p["point_distances"][:-1], listener.distance(log["points"]))
    assert p["target_ellipse"].shape[1] == 2 and p["tolerance"] == listener.tolerance
    assert formants_hz(s.point).shape == (1, 2)


def test_audio_html_keeps_quiet_sounds_quiet() -> None:
    t = np.arange(1600) / 16000
    quiet = 0.1 * np.sin(2 * np.pi * 200 * t)
    _, frames = _wav(audio_html(quiet, 16000, autoplay=False, label="x"))
    assert np.max(np.abs(frames)) == pytest.approx(0.1 * 32767, abs=2)
    _, frames = _wav(audio_html(np.zeros(100), 16000, autoplay=False, label="silence"))
    assert np.all(frames == 0)


def test_play_callback_without_click(panel: TeachingPanel) -> None:
    plays = panel.plays
    play_attempt(panel)
    assert panel.plays == plays + 1


def test_panel_rejects_a_non_session() -> None:
    with pytest.raises(TypeError, match="session"):
        TeachingPanel(session="a")


# -- the app (amd.app.server): command line and port handling; the browser test drives the real server --
def test_server_command_binds_loopback_only() -> None:
    from amd.app.server import APP_NOTEBOOK, server_command

    cmd = server_command(8899)
    assert cmd[1:4] == ["-m", "amd.app.guard", str(APP_NOTEBOOK)] and "--port=8899" in cmd
    assert not any("token" in part for part in cmd)  # the token travels in the environment
    assert APP_NOTEBOOK.is_file() and "Panel(" in APP_NOTEBOOK.read_text()  # the robot's panel
    assert "TeachingPanel(" in (APP_NOTEBOOK.parent / "session.ipynb").read_text()
    from amd.app import guard as server

    assert server.HOST == "127.0.0.1" and server._config(8899, 600, 60, 8).Voila.ip == "127.0.0.1"


@pytest.mark.parametrize("port, exc", [(0, ValueError), (70000, ValueError), ("8866", TypeError)])
def test_bad_port(port: object, exc: type) -> None:
    from amd.app.server import serve, server_command

    with pytest.raises(exc, match="port"):
        server_command(port)
    with pytest.raises(exc, match="port"):
        serve(port, open_browser=False)


def test_wait_for_port_and_busy_port() -> None:
    import socket

    from amd.app.server import free_port, serve, wait_for_port

    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        port = server.getsockname()[1]
        assert wait_for_port(port, timeout=5)
        with pytest.raises(ValueError, match="port must be free"):
            serve(port, open_browser=False)
    assert not wait_for_port(free_port(), timeout=0.3)
