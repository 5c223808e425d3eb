"""The robot's panel: a person raises the robot by voice and reward [JW03, Sec. 3.4, 5.2].

The teacher chooses a vowel under **Target** and presses **Play target**: the teacher says it (the
example vowel plays, ``<audio>`` ``target /a/``), the robot hears it and responds (its attempt,
``attempt N``). The teacher rewards the attempt — **Good**: sounds right; **No reward**: closer than
the attempt before, or the same; **Bad**: worse than the attempt before (the robot reads the answers
the same way, :mod:`amd.teaching.robot`) — and the robot hears the vowel again and makes its next
attempt, which plays at once. **Play** repeats the attempt. **Ask** makes the teacher say the chosen
vowel and the robot answer without exploring (``answer to /a/``). Context learning is the teacher's
to choose: reward /e/ when saying /o/, or change your mind later.

*Speak to it*: the microphone (:class:`amd.app.microphone.Microphone`: **Speak**, **Upload a sound**)
hands a person's recording to :func:`hear_recording`: the robot hears it in the person's voice
(normalised, Chapter 12), answers it without exploring (``answer to what you said``) and practises it
in the next turns. A recording it cannot use is refused on the page and nothing is learnt.

*What it knows*: for every vowel it has been taught, its answer (playable, ``answer to /a/``) and
how a listener hears it — recognised as which vowel, limens away — on a vowel chart beside the
teacher's vowels, drawn again every :data:`KNOWS_EVERY` rewards and whenever the teacher speaks or asks (:mod:`amd.teaching.knows`, :func:`amd.plots.robot.knows_png`).

*Files*: the robot lives in one file in the sessions folder (:mod:`amd.teaching.robot_file`),
written after **every reward**, as soon as the next attempt is on its way to the page (the next
click is handled only once the file is written; a kernel killed in between loses that one reward,
never the file, which is replaced atomically); after a reload, **Continue** brings
back the robot chosen under *Recent robots* (the newest first), with all it learnt over every sitting.
One tab holds a robot file at a time (:class:`amd.teaching.lock.SessionLock`); a robot held by
another live tab is not taken over. Callbacks are plain functions (:func:`reward_robot`,
:func:`speak_target`, :func:`ask_robot`, :func:`continue_robot`, :func:`new_robot`). Chapter 11;
the app: ``app/teach.ipynb``.
"""

from __future__ import annotations

import html
import os
import secrets
import time
from functools import partial
from pathlib import Path
from typing import Any

import ipywidgets as widgets
import numpy as np

from amd.app.microphone import Microphone
from amd.core.rewards import REWARD_LABELS, Reward, parse_reward
from amd.plots.audio import audio_element_html
from amd.plots.robot import knows_png
from amd.speech.recording import Recording, RecordingError
from amd.speech.vowels import VOWELS
from amd.teaching.knows import teacher_example, what_it_heard, what_it_knows
from amd.teaching.lock import SessionLock, SessionLockedError
from amd.teaching.robot import Robot
from amd.teaching.robot_file import ROBOT_SUFFIX, RobotFileError, robot_summary
from amd.teaching.store import MAX_NAME_LENGTH, newest_files, sessions_dir, shown_path

__all__ = ["RobotPanel", "reward_robot", "speak_target", "play_robot", "ask_robot", "continue_robot",
           "new_robot", "recent_robots", "new_robot_name", "ROBOT_MEANINGS", "KNOWS_EVERY"]

#: What each button means to the person who clicks it, and to the robot.
ROBOT_MEANINGS = {Reward.GOOD: "sounds right", Reward.NONE: "closer than the attempt before, or the same",
                  Reward.BAD: "worse than the attempt before"}
#: The view of what it knows is drawn again after this many rewards (and whenever the teacher asks,
#: speaks or continues): drawing it takes longer than a turn.
KNOWS_EVERY = 10
#: The voice the panel's microphone is heard as (one person per page; the normaliser adapts to it).
PERSON = "person"
_ORDER = (Reward.GOOD, Reward.NONE, Reward.BAD)
_STYLES = {Reward.GOOD: "success", Reward.NONE: "", Reward.BAD: "danger"}


def new_robot_name(now: float | None = None) -> str:
    """A fresh unique robot file name: ``robot-YYYYmmdd-HHMMSS-<6 hex>.robot.npz``."""
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(time.time() if now is None else now))
    return f"robot-{stamp}-{secrets.token_hex(3)}{ROBOT_SUFFIX}"


def recent_robots(folder: Path, limit: int = 10) -> list[tuple[str, str]]:
    """``(label, name)`` of the newest robot files of ``folder``, newest first (regular files only)."""
    found = newest_files(folder, lambda name: name.endswith(ROBOT_SUFFIX) and len(name) <= MAX_NAME_LENGTH)
    out = []
    for mtime, name in found[:100]:
        meta = robot_summary(folder / name)
        if meta is None:
            continue
        labels = sorted(set(str(v) for v in (meta.get("labels") or {}).values()))
        knows = " ".join(f"/{v}/" for v in labels) or "nothing yet"
        when = time.strftime("%d %b %H:%M", time.localtime(mtime))
        out.append((f"{name} — {meta.get('turns', '?')} rewards, knows {knows}, {when}", name))
        if len(out) >= limit:
            break
    return out


class RobotPanel:
    """The robot raised in a notebook or the app (module docstring; Chapter 11).

    Parameters
    ----------
    robot : Robot, optional
        The robot to raise; default a new ``Robot(seed)``.
    seed : int
        Seed of a new robot.
    folder : path-like, optional
        The sessions folder (default :func:`amd.teaching.store.sessions_dir`).
    name : str, optional
        The robot file's name in it (default a fresh one, :func:`new_robot_name`).
    autosave : bool
        Write the robot file after every reward.
    knows : bool
        Draw the view of what it knows (off: faster turns).
    microphone : bool
        Offer *Speak* and *Upload a sound* (off in the static book, whose widget manager cannot load
        the microphone's module).

    Attributes
    ----------
    widget : ipywidgets.VBox
        The panel.
    buttons : dict of str to ipywidgets.Button
        ``"Good"``, ``"No reward"``, ``"Bad"`` (bound to the current attempt), ``"Play"``,
        ``"Play target"``, ``"Ask"``, ``"Continue"``, ``"New robot"``.
    """

    def __init__(self, robot: Robot | None = None, *, seed: int = 0, folder: str | os.PathLike[str] | None = None,
                 name: str | None = None, autosave: bool = True, knows: bool = True,
                 microphone: bool = True) -> None:
        if robot is not None and not isinstance(robot, Robot):
            raise TypeError(f"robot must be an amd.teaching.robot.Robot, got {type(robot).__name__}")
        self.folder = sessions_dir() if folder is None else Path(folder).expanduser().absolute()
        self.robot = Robot(seed=seed) if robot is None else robot
        self.file = new_robot_name() if name is None else _check_robot_name(name)
        self.autosave = bool(autosave)
        self.draw_knows = bool(knows)
        self._lock: SessionLock | None = None
        self.plays = 0
        self.heard_vowel: str | None = None
        #: What the person said last through the microphone (the robot hears it again each turn).
        self.spoken: np.ndarray | None = None
        self._examples: dict[str, np.ndarray] = {}
        self.title = widgets.HTML("<b>Raise the robot</b> — say a vowel, hear it answer, reward it")
        self.teacher_audio = widgets.HTML(layout=widgets.Layout(min_height="40px"))
        self.robot_audio = widgets.HTML(layout=widgets.Layout(min_height="40px"))
        self.teacher_audio.add_class("amd-teacher-audio")
        self.robot_audio.add_class("amd-robot-audio")
        self.reward_row = widgets.HBox()
        self._old_rewards: list[widgets.Button] = []
        self._shown_attempt = -1
        self.caption = widgets.HTML(" · ".join(f"<b>{html.escape(REWARD_LABELS[r])}</b>: {html.escape(ROBOT_MEANINGS[r])}"
                                               for r in _ORDER))
        self.target_choice = widgets.Dropdown(options=[(f"/{v}/", v) for v in VOWELS], value="a",
                                              description="Target", layout=widgets.Layout(width="180px"))
        self.target_button = widgets.Button(description="Play target",
                                            tooltip="the teacher says the chosen vowel; the robot hears it and answers")
        self.play_button = widgets.Button(description="Play", tooltip="hear the robot's attempt again")
        self.ask_button = widgets.Button(description="Ask",
                                         tooltip="the teacher says the chosen vowel; the robot answers without exploring")
        self.status = widgets.HTML()
        self.knows_table = widgets.HTML()
        self.chart = widgets.Image(format="png", layout=widgets.Layout(max_width="520px"))
        self.recent = widgets.Dropdown(description="Recent robots", layout=widgets.Layout(width="560px"),
                                       style={"description_width": "initial"})
        self.continue_button = widgets.Button(description="Continue",
                                              tooltip="continue the robot chosen under Recent robots")
        self.new_button = widgets.Button(description="New robot", tooltip="start a new robot that knows nothing")
        self.folder_label = widgets.HTML()
        self.message = widgets.HTML()
        self.microphone = Microphone(on_recording=partial(hear_recording, self)) if microphone else None
        self.speak_audio = widgets.HTML()
        self.speak_audio.add_class("amd-speak-audio")
        self.target_button.on_click(partial(speak_target, self))
        self.play_button.on_click(partial(play_robot, self))
        self.ask_button.on_click(partial(ask_robot, self))
        self.continue_button.on_click(partial(continue_robot, self))
        self.new_button.on_click(partial(new_robot, self))
        self.widget = widgets.VBox([
            self.title, widgets.HBox([self.target_choice, self.target_button, self.ask_button]),
            widgets.HTML("<i>The teacher:</i>"), self.teacher_audio,
            widgets.HTML("<i>The robot:</i>"), self.robot_audio, self.reward_row, self.caption,
            widgets.HBox([self.play_button]), self.status,
            *([widgets.HTML("<b>Speak to it</b> — say a vowel yourself (<i>Speak</i>, then <i>Stop</i>) or upload "
                            "a recording: the robot hears you and answers; its next attempts answer what you "
                            "said. The recording goes only to this page's kernel; the robot keeps features of "
                            "it, never the sound."), self.microphone, self.speak_audio]
              if self.microphone is not None else []),
            widgets.HTML("<b>What it knows</b>"), self.knows_table, self.chart,
            widgets.HBox([self.recent, self.continue_button, self.new_button]), self.folder_label, self.message,
        ])
        self.widget.add_class("amd-robot-panel")
        self._hold(self.file)
        self.update_recent()
        self.refresh(autoplay=False)

    # -- files -----------------------------------------------------------------------------------
    def _hold(self, name: str) -> bool:
        """Hold the lock of robot file ``name`` (releasing the one held); ``False`` if another tab does."""
        lock = SessionLock(self.folder / name)
        try:
            lock.acquire(wait=0.0)
        except SessionLockedError:
            return False
        except OSError:
            return True  # no such folder yet: the first save says why it cannot write
        if self._lock is not None:
            self._lock.release()
        self._lock = lock
        return True

    def save(self) -> Path:
        """Write the robot to its file in the folder (atomic)."""
        path = self.folder / self.file
        self.robot.save(path)
        return path

    def update_recent(self) -> None:
        """List the newest robot files under *Recent robots*."""
        entries = recent_robots(self.folder)
        self.recent.options = entries or [("no robots saved yet", None)]
        self.recent.value = entries[0][1] if entries else None
        self.continue_button.disabled = not entries
        self.folder_label.value = (f"Robots folder: <code>{html.escape(shown_path(self.folder))}</code>; this robot "
                                   f"is <code>{html.escape(self.file)}</code> and saves itself after every reward.")

    @property
    def buttons(self) -> dict[str, widgets.Button]:
        """The current buttons by their labels."""
        out = {b.description: b for b in self.reward_row.children}
        for b in (self.play_button, self.target_button, self.ask_button, self.continue_button, self.new_button):
            out[b.description] = b
        return out

    def example(self, vowel: str) -> np.ndarray:
        """The teacher's example of ``vowel`` (said once, then remembered)."""
        if vowel not in self._examples:
            self._examples[vowel] = teacher_example(vowel, self.robot.mouth, self.robot.duration)
        return self._examples[vowel]

    # -- showing ---------------------------------------------------------------------------------
    def refresh(self, autoplay: bool = True, knows: bool = True) -> None:
        """Show the pending attempt (reward buttons, sound), the status and (``knows``) what the
        robot knows."""
        if self.robot.heard_state is not None:
            self.robot.respond()  # the attempt for what it heard (the pending one, if any)
        pending = self.robot.pending
        if pending is None:
            self.reward_row.children = ()
            self._shown_attempt = -1
            self.robot_audio.value = "<i>(nothing yet: choose a vowel and press Play target)</i>"
        else:
            if self._shown_attempt != pending.number:
                self._new_reward_buttons(pending.number)
            self._play_attempt(autoplay)
        self.play_button.disabled = pending is None
        self.status.value = html.escape(self.status_text())
        if self.draw_knows and knows:
            self.update_knows()

    def status_text(self) -> str:
        """Rewards given, states, what the robot is answering and what the attempt is compared with."""
        r = self.robot
        counts = {label: sum(1 for x in r.log_reward if x == int(rw)) for rw, label in REWARD_LABELS.items()}
        parts = [f"{r.turns} rewards ({', '.join(f'{n} {k}' for k, n in counts.items())})",
                 f"{r.n_states} situations in memory"]
        if r.pending is not None:
            heard = self.heard_vowel or (r.labels.get(r.pending.state) if r.pending else None)
            parts.append(f"attempt {r.pending.number} answers {'/' + heard + '/' if heard else 'what it heard'}")
            parts.append(f"compared with attempt {r.last_number}" if r.last_number is not None
                         else "its first attempt (nothing before to compare with)")
        return " · ".join(parts)

    def update_knows(self) -> None:
        """The table and the chart of what the robot knows (as a listener hears it)."""
        rows = what_it_knows(self.robot)
        if not rows:
            self.knows_table.value = "<i>nothing yet</i>"
            self.chart.layout.display = "none"
            return
        self.chart.layout.display = None
        cells = []
        for row in rows:
            heard = "none of the five" if row["recognised"] is None else f"/{row['recognised']}/"
            verdict = "sounds right" if row["right"] else "not yet"
            self.plays += 1
            player = audio_element_html(row["sound"], self.robot.mouth.fs, f"answer to /{row['vowel']}/",
                                        nonce=self.plays)
            cells.append(f"<tr><td>/{html.escape(row['vowel'])}/</td><td>{player}</td><td>{html.escape(heard)}</td>"
                         f"<td style='text-align:right'>{row['limens']:.1f}</td><td>{verdict}</td></tr>")
        style = "<style>.amd-knows td, .amd-knows th {padding: 2px 14px 2px 0; text-align: left}</style>"
        self.knows_table.value = (style + "<table class='amd-knows'><tr><th>vowel</th><th>its answer</th>"
                                  "<th>heard as</th><th>limens away</th><th></th></tr>" + "".join(cells) + "</table>")
        self.chart.value = knows_png(rows)

    def _new_reward_buttons(self, number: int) -> None:
        row = []
        for reward in _ORDER:
            b = widgets.Button(description=REWARD_LABELS[reward], button_style=_STYLES[reward],
                               tooltip=f"{REWARD_LABELS[reward]}: {ROBOT_MEANINGS[reward]} (attempt {number})")
            b.on_click(partial(reward_robot, self, reward, number))
            row.append(b)
        for old in self._old_rewards:
            old.close()
        self._old_rewards = list(self.reward_row.children)
        self.reward_row.children = tuple(row)
        self._shown_attempt = number

    def _play_attempt(self, autoplay: bool) -> None:
        attempt = self.robot.respond()
        self._set(self.robot_audio, attempt.sound, f"attempt {attempt.number}", autoplay)

    def _set(self, target: widgets.HTML, samples: np.ndarray, label: str, autoplay: bool) -> None:
        self.plays += 1
        target.value = audio_element_html(samples, self.robot.mouth.fs, label, autoplay=autoplay, nonce=self.plays)

    def close(self) -> None:
        """Close the panel's widgets and release its robot file."""
        for old in self._old_rewards:
            old.close()
        for w in (self.widget, *self.widget.children):
            w.close()
        if self._lock is not None:
            self._lock.release()
            self._lock = None

    def _repr_mimebundle_(self, **kwargs: Any) -> Any:
        return self.widget._repr_mimebundle_(**kwargs)


def _check_robot_name(name: str) -> str:
    if (not isinstance(name, str) or not name.endswith(ROBOT_SUFFIX) or "/" in name or ".." in name
            or name.startswith(".") or len(name) > MAX_NAME_LENGTH):
        raise ValueError(f"name must be a file name ending in {ROBOT_SUFFIX!r}, without '/' or '..', of at "
                         f"most {MAX_NAME_LENGTH} characters; got {str(name)[:120]!r}")
    return name


# -- callbacks -----------------------------------------------------------------------------------
def speak_target(panel: RobotPanel, button: Any = None) -> None:
    """The teacher says the chosen vowel: it plays, the robot hears it and responds."""
    vowel = panel.target_choice.value
    sound = panel.example(vowel)
    panel._set(panel.teacher_audio, sound, f"target /{vowel}/", autoplay=True)
    unrewarded = panel.robot.pending
    panel.robot.withdraw()  # the teacher spoke instead of judging it: it is dropped, nothing learnt
    _hear(panel, vowel)
    panel.refresh(autoplay=False)
    dropped = "" if unrewarded is None else f" (attempt {unrewarded.number} was not rewarded: it is dropped)"
    panel.message.value = (f"The robot heard /{vowel}/ and answered: press ▶ on attempt {panel.robot.pending.number}."
                           + dropped)


def _hear(panel: RobotPanel, vowel: str | None) -> None:
    if vowel is None:  # the person's own voice, what they said last
        panel.robot.hear(panel.spoken, voice=PERSON)
    else:
        panel.robot.hear(panel.example(vowel), label=vowel)
    panel.heard_vowel = vowel


def hear_recording(panel: RobotPanel, recording: Recording) -> str:
    """The person spoke (or uploaded a sound): the robot hears it in the person's voice (normalised,
    Chapter 12), answers it without exploring (``answer to what you said``), and its next practice
    attempts answer it. A recording it cannot hear is refused with the reason; nothing is learnt."""
    robot = panel.robot
    try:
        point, answer = robot.answer(recording.samples, voice=PERSON)
    except ValueError as exc:
        raise RecordingError(f"the robot could not hear it: {exc}") from exc
    unrewarded = robot.pending
    robot.withdraw()
    panel.spoken = np.array(recording.samples, copy=True)
    _hear(panel, None)
    panel._set(panel.speak_audio, answer, "answer to what you said", autoplay=True)
    row = what_it_heard(answer, robot.mouth.fs)
    panel.refresh(autoplay=False)
    dropped = "" if unrewarded is None else f" (attempt {unrewarded.number} was not rewarded: it is dropped)"
    panel.message.value = (f"The robot heard you and answered; a listener hears its answer as {html.escape(row)}. "
                           f"Attempt {robot.pending.number} answers what you said: reward it.{dropped}")
    return "The robot heard you and answered (below)."


def reward_robot(panel: RobotPanel, reward: Any, number: int, button: Any = None) -> bool:
    """Reward attempt ``number``; the robot hears the vowel again and its next attempt plays.
    A reward for an attempt already rewarded (a double click) changes nothing."""
    reward = parse_reward(reward)
    pending = panel.robot.pending
    if pending is None or pending.number != number:
        panel.message.value = f"Ignored {reward.label} for attempt {number}: it already has its reward."
        return False
    panel.robot.reward(int(reward))
    note = ""
    vowel = panel.heard_vowel
    try:
        if vowel is not None or panel.spoken is not None:
            _hear(panel, vowel)
        panel.refresh(autoplay=True, knows=panel.robot.turns % KNOWS_EVERY == 0)
    except (ValueError, RuntimeError) as exc:  # never fail silently in the app
        note += f" The next attempt cannot be made: {html.escape(str(exc))}"
    if panel.autosave:  # after the next attempt is on its way: the next click waits for the file
        try:
            panel.save()
        except (OSError, ValueError) as exc:
            note += f" Autosave failed: {html.escape(str(exc))}"
    panel.message.value = f"{reward.label} for attempt {number}." + note
    return True


def play_robot(panel: RobotPanel, button: Any = None) -> None:
    """Play the robot's attempt again."""
    if panel.robot.pending is not None:
        panel._play_attempt(autoplay=True)


def ask_robot(panel: RobotPanel, button: Any = None) -> None:
    """The teacher says the chosen vowel; the robot answers without exploring (``answer to /v/``)."""
    vowel = panel.target_choice.value
    sound = panel.example(vowel)
    panel._set(panel.teacher_audio, sound, f"target /{vowel}/", autoplay=False)
    point, answer = panel.robot.answer(sound)
    panel._set(panel.robot_audio, answer, f"answer to /{vowel}/", autoplay=True)
    knows = {row["vowel"]: row for row in what_it_knows(panel.robot, (vowel,))}
    row = knows[vowel]
    heard = "none of the five vowels" if row["recognised"] is None else f"/{row['recognised']}/"
    panel.message.value = (f"Asked /{vowel}/: its answer is heard as {html.escape(heard)}, {row['limens']:.1f} limens "
                           f"from /{vowel}/. Play it again above; rewards still go to the attempt it is waiting on.")


def continue_robot(panel: RobotPanel, button: Any = None) -> bool:
    """Continue the robot chosen under *Recent robots* (after a reload: the last one raised)."""
    name = panel.recent.value
    if name is None:
        panel.message.value = "There is no saved robot to continue."
        return False
    if name != panel.file and not panel._hold(name):
        panel.message.value = f"Could not continue: {html.escape(name)} is open in another tab. Nothing was changed."
        return False
    try:
        robot = Robot.load(panel.folder / name)
    except FileNotFoundError:
        panel.message.value = f"Could not continue: there is no robot named {html.escape(name)}."
        return False
    except (OSError, RobotFileError) as exc:
        panel.message.value = f"Could not continue {html.escape(name)}: {html.escape(str(exc))}. Nothing was changed."
        return False
    panel.robot, panel.file = robot, name
    panel.heard_vowel = robot.labels.get(robot.heard_state) if robot.heard_state is not None else None
    panel._shown_attempt = -1
    panel.update_recent()
    panel.refresh(autoplay=False)
    panel.message.value = f"Continuing {html.escape(name)}: {robot.turns} rewards, {robot.n_states} situations."
    return True


def new_robot(panel: RobotPanel, button: Any = None) -> None:
    """Start a new robot that knows nothing, in a new file."""
    seed = panel.robot.seed
    panel.robot = Robot(seed=seed)
    panel.file = new_robot_name()
    panel.heard_vowel = None
    panel._hold(panel.file)
    panel._shown_attempt = -1
    panel.update_recent()
    panel.refresh(autoplay=False)
    panel.message.value = "A new robot: it knows nothing yet."
