"""The teaching panel's files: Save, Load, Continue, *Recent*, Continue as a copy, New session
(Chapter 7, *Teach it yourself*; the book's appendix *Security*).

Every panel of :mod:`amd.app.widgets` writes one session file, its own, and holds it with a
:class:`~amd.teaching.lock.SessionLock`; these callbacks change which file that is. They are plain
functions of the panel (bound to its buttons with :func:`functools.partial`) and never fail silently:
whatever a file, a lock or the session raises, the panel's message says what could not be done and
why (:func:`reported`), and nothing is changed.

*Two folders.* ``panel.folder`` is the sessions folder (:func:`amd.teaching.store.sessions_dir`): Load
reads from it, *Recent* lists it. ``panel.write_folder`` is where the panel's own file lives: the
sessions folder itself, unless it cannot be written (a read-only mount, a class's shared folder),
then :func:`amd.teaching.store.writable_dir` (the user's own folder); *Recent* lists it too.

*Read-only.* Load or Continue of a session in a place that cannot be written (its lock cannot be
created: ``EROFS``, ``EACCES``, ``EPERM``) opens it **read-only**: the session is shown and can be
taught, the page says why it will not autosave, and **Continue as a copy** goes on from it — with the
rewards given since — as a new file in the writable folder. Continue as a copy of a session another
tab holds reads that tab's file instead (the other tab keeps it).
"""

from __future__ import annotations

import functools
import html
import logging
import os
from pathlib import Path
from typing import Any, Callable

from amd.teaching.lock import SessionLock, SessionLockedError, is_stale, lock_path, read_lock
from amd.teaching.session import Session, SessionFileError
from amd.teaching.store import check_name, is_read_only_error, new_name, recent_sessions, shown_path, writable_dir

__all__ = ["reported", "save_session", "load_session", "continue_session", "continue_as_copy", "new_session",
           "save_own_file", "recent_options", "folder_text"]

_log = logging.getLogger(__name__)


def reported(verb: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Decorate a panel callback so that an exception it did not expect is said in the panel's
    message (``Could not <verb>: <what> (<type>)``) instead of vanishing in the kernel's log (a
    button callback's exception reaches no page); the callback then returns ``None``."""
    def decorate(func: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(func)
        def run(panel: Any, *args: Any, **kwargs: Any) -> Any:
            try:
                return func(panel, *args, **kwargs)
            except Exception as exc:  # noqa: BLE001 - the page must say it, whatever it is
                _log.warning("%s failed: %s: %s", verb, type(exc).__name__, exc)
                text = " ".join(str(exc).split())[:300] or "no reason given"
                panel.message.value = f"Could not {verb}: {html.escape(text)} ({type(exc).__name__})."
                return None
        return run
    return decorate


# -- locks --------------------------------------------------------------------------------------
def _held_elsewhere(path: Path) -> bool:
    try:
        info = read_lock(lock_path(path))
    except OSError:
        return False
    return info is not None and not is_stale(info)


def _holds(panel: Any, name: str) -> bool:
    """Whether the panel holds the lock of ``name`` in its write folder now."""
    lock = panel._lock
    return lock is not None and lock.session == panel.write_folder / name and lock.held()


def _hold(panel: Any, name: str, wait: float) -> bool:
    """Make the panel the holder of ``name``'s lock in its write folder (releasing the one it held);
    ``False`` (and nothing changed) if another live tab holds it after ``wait`` seconds. ``OSError``
    if the lock cannot be created (no such folder, a read-only one)."""
    if _holds(panel, name):
        return True
    lock = SessionLock(panel.write_folder / name)
    try:
        lock.acquire(wait=wait)
    except SessionLockedError:
        return False
    if panel._lock is not None:
        panel._lock.release()
    panel._lock = lock
    return True


def save_own_file(panel: Any) -> Path:
    """Save the panel's session to its own file (``write_folder / file``); if the panel no longer
    holds that file's lock (another tab took it over as stale), to a new name, said in the message."""
    if panel.read_only is not None:
        raise OSError(f"{panel.file} is open read-only: Continue as a copy to save it")
    if not _holds(panel, panel.file):
        lost = panel.file
        if not _hold(panel, lost, wait=0.0):
            panel.file = panel.path.value = check_name(new_name())
            _hold(panel, panel.file, wait=0.0)
            panel.message.value += (f" {html.escape(lost)} is now open in another tab; this session "
                                    f"saves to {html.escape(panel.file)} instead.")
    return panel.session.save(panel.write_folder / panel.file)


# -- what the panel shows -------------------------------------------------------------------------
def folder_text(panel: Any) -> str:
    """The line under *Recent*: the sessions folder, where this session saves itself, or why not."""
    folder = f"Sessions folder: <code>{html.escape(shown_path(panel.folder))}</code>"
    if panel.read_only is not None:
        return (f"{folder}. This session is open read-only: it is not saved; <b>Continue as a copy</b> "
                "saves it and goes on.")
    if panel.write_folder != panel.folder:
        return (f"{folder} (read-only here: its sessions open read-only); this session saves itself in "
                f"<code>{html.escape(shown_path(panel.write_folder))}</code> after every reward.")
    return f"{folder}; this session saves itself after every reward."


def recent_options(panel: Any) -> list[tuple[str, str | None]]:
    """*Recent*: the newest sessions of the sessions folder (by name) and, when the panel writes
    elsewhere, of its write folder (by path); a session another live tab holds is marked."""
    folders = [panel.folder] + ([panel.write_folder] if panel.write_folder != panel.folder else [])
    entries = []
    for folder in folders:
        for e in recent_sessions(folder):
            path = folder / e.name
            mine = folder == panel.write_folder and e.name == panel.file
            label = e.label + ("" if folder == panel.folder else f" (in {shown_path(folder)})")
            label += " (open in another tab)" if not mine and _held_elsewhere(path) else ""
            entries.append((e.mtime, label, e.name if folder == panel.folder else str(path)))
    entries.sort(key=lambda x: x[0], reverse=True)
    return [(label, value) for _, label, value in entries[:10]] or [("no saved sessions yet", None)]


# -- the callbacks ------------------------------------------------------------------------------
def _named(panel: Any, verb: str) -> str | None:
    """The validated name in the File field, or ``None`` (and a message)."""
    try:
        return check_name(panel.path.value)
    except (TypeError, ValueError) as exc:
        panel.message.value = f"Could not {verb}: {html.escape(str(exc))}"
        return None


@reported("save")
def save_session(panel: Any, button: Any = None) -> Path | None:
    """Save the panel's session under the name in its File field (in its write folder).

    A name other than the panel's own file must not belong to an existing session (no silent
    overwrite of another tab's work); the panel then writes (and autosaves) to the new name. A
    session open read-only is saved as a new file of that name in the write folder.
    """
    name = _named(panel, "save")
    if name is None:
        return None
    target = panel.write_folder / name
    own = name == panel.file and panel.read_only is None
    if not own and os.path.lexists(target):
        panel.message.value = (f"Could not save: a session named {html.escape(name)} exists already; Load "
                               "it, or choose another name.")
        return None
    try:
        if not own and not _hold(panel, name, wait=0.0):
            panel.message.value = f"Could not save: {html.escape(name)} is open in another tab; choose another name."
            return None
        path = panel.session.save(target)
    except (OSError, ValueError, TypeError) as exc:
        panel.message.value = f"Could not save: {html.escape(str(exc))}"
        if panel.read_only is None:
            try:
                _hold(panel, panel.file, wait=0.0)  # keep (or take back) the panel's own file
            except OSError:
                pass
        return None
    panel.file = panel.path.value = name
    panel.read_only = None
    panel._offer_copy(None)
    panel.message.value = f"Saved {panel.session.iteration} rewards to {html.escape(name)}."
    panel.update_recent()
    return path


def _read(panel: Any, path: Path, verb: str) -> Session | None:
    """The session at ``path``, or ``None`` and a message saying why not (whatever was raised)."""
    try:
        return Session.load(path)
    except FileNotFoundError:
        panel.message.value = f"Could not {verb}: there is no session named {html.escape(path.name)}."
    except (OSError, SessionFileError) as exc:
        panel.message.value = f"Could not {verb}: {html.escape(str(exc))}"
    except Exception as exc:  # noqa: BLE001 - a file that breaks the loader in a new way
        text = " ".join(str(exc).split())[:300]
        panel.message.value = (f"Could not {verb}: {html.escape(path.name)} could not be read "
                               f"({type(exc).__name__}: {html.escape(text)}).")
    return None


def _locate(panel: Any, name: str) -> Path:
    """Where the session ``name`` is: in the sessions folder, else in the write folder."""
    path = panel.folder / name
    if not os.path.lexists(path) and os.path.lexists(panel.write_folder / name):
        return panel.write_folder / name
    return path


def _show(panel: Any, session: Session, path: Path, read_only: bool) -> None:
    panel.session = session
    panel.file = panel.path.value = path.name
    panel.read_only = path if read_only else None
    if not read_only:
        panel.write_folder = path.parent
    panel._offer_copy(path.name if read_only else None, path if read_only else None)
    panel.folder_label.value = folder_text(panel)
    panel.refresh(autoplay=True, new_buttons=True)


def _open_read_only(panel: Any, path: Path, verb: str, why: OSError) -> bool:
    session = _read(panel, path, verb)
    if session is None:
        return False
    if panel._lock is not None:  # the panel's own file is no longer its own
        panel._lock.release()
        panel._lock = None
    _show(panel, session, path, read_only=True)
    try:
        dest = f" in <code>{html.escape(shown_path(writable_dir(panel.write_folder)))}</code>"
    except OSError:
        dest = ""
    reason = why.strerror or type(why).__name__
    panel.message.value = (f"Opened {html.escape(path.name)} read-only at iteration {session.iteration}: "
                           f"<code>{html.escape(shown_path(path.parent))}</code> cannot be written here "
                           f"({html.escape(reason)}), so this session will not autosave. "
                           f"<b>Continue as a copy</b> saves it{dest} and goes on from there.")
    return True


def _adopt(panel: Any, path: Path, verb: str) -> bool:
    """Make session file ``path`` the panel's: its lock first (or offer a copy; read-only where the
    lock cannot be created), then its contents."""
    previous = panel._lock
    own = path == panel.write_folder / panel.file and panel.read_only is None and _holds(panel, panel.file)
    if own:
        lock = previous
    else:
        lock = SessionLock(path)
        try:
            try:
                lock.acquire()
            except SessionLockedError:
                if panel.lock_wait <= 0:
                    raise
                # said at once (the widget updates while the callback waits): a reloaded tab's old
                # kernel may still be letting go of the file
                panel.message.value = (f"{html.escape(path.name)} is open in another tab; waiting up to "
                                       f"{panel.lock_wait:g} s in case that tab is closing ...")
                lock.acquire(wait=panel.lock_wait)
        except OSError as exc:
            if is_read_only_error(exc) and os.path.lexists(path):
                return _open_read_only(panel, path, verb, exc)
            if not os.path.lexists(path):
                panel.message.value = f"Could not {verb}: there is no session named {html.escape(path.name)}."
            else:
                panel.message.value = f"Could not {verb}: {html.escape(str(exc))}"
            return False
        except SessionLockedError as exc:
            panel._offer_copy(path.name, path)
            panel.message.value = (f"Could not {verb}: {html.escape(str(exc))}. Nothing was changed; "
                                   "<b>Continue as a copy</b> goes on from it as a new session.")
            return False
    session = _read(panel, path, verb)  # never raises: None and a message
    if session is None:
        if lock is not previous:
            lock.release()
        return False
    if lock is not previous and previous is not None:
        previous.release()
    panel._lock = lock
    _show(panel, session, path, read_only=False)
    return True


@reported("load")
def load_session(panel: Any, button: Any = None) -> bool:
    """Replace the panel's session by the one named in the File field; on any error nothing changes."""
    name = _named(panel, "load")
    if name is None or not _adopt(panel, _locate(panel, name), "load"):
        return False
    if panel.read_only is None:
        panel.message.value = f"Loaded {html.escape(name)}: {panel.session.iteration} rewards given."
    return True


@reported("continue")
def continue_session(panel: Any, button: Any = None) -> bool:
    """Continue the session chosen under *Recent* (after a reload: the last one taught)."""
    value = panel.recent.value
    if value is None:
        panel.message.value = "There is no saved session to continue."
        return False
    path = Path(value) if os.sep in value else panel.folder / value
    if not _adopt(panel, path, "continue"):
        return False
    if panel.read_only is None:
        panel.message.value = f"Continuing {html.escape(path.name)} at iteration {panel.session.iteration}."
    return True


@reported("copy")
def continue_as_copy(panel: Any, button: Any = None) -> bool:
    """Continue as a new session, with a fresh name in a folder that can be written, the session
    offered by a refused **Continue** or **Load**: one another tab holds (read from its file; that
    tab keeps it) or the one open read-only (as the panel has it, with the rewards given since)."""
    source = panel._offered
    if source is None:
        panel.message.value = "There is no session to copy."
        return False
    read_only = panel.read_only is not None
    if read_only:
        session, origin = panel.session, panel.read_only
    else:
        origin = panel._offered_path or panel.folder / source
        session = _read(panel, origin, "copy")
        if session is None:
            return False
    try:
        dest = writable_dir(panel.write_folder)
    except OSError as exc:
        panel.message.value = f"Could not copy: {html.escape(str(exc))}"
        return False
    name, old_folder = check_name(new_name()), panel.write_folder
    panel.write_folder = dest
    try:
        taken = not _hold(panel, name, wait=0.0)
    except OSError as exc:
        panel.write_folder = old_folder
        panel.message.value = f"Could not copy: {html.escape(str(exc))}"
        return False
    if taken:  # pragma: no cover - a fresh random name
        panel.write_folder = old_folder
        panel.message.value = f"Could not copy: {html.escape(name)} is taken; try again."
        return False
    panel.read_only = None
    _show(panel, session, dest / name, read_only=False)
    try:
        save_own_file(panel)
    except (OSError, ValueError) as exc:
        panel.message.value = f"Could not save the copy: {html.escape(str(exc))}"
        return False
    panel.update_recent()
    where = "" if dest == origin.parent else f" in <code>{html.escape(shown_path(dest))}</code>"
    kept = "stays as it was" if read_only else "is kept by the other tab"
    panel.message.value = (f"Continuing a copy of {html.escape(origin.name)} as {html.escape(name)}{where} at "
                           f"iteration {session.iteration}; {html.escape(origin.name)} {kept}.")
    return True


@reported("start a new session")
def new_session(panel: Any, button: Any = None) -> None:
    """Start a new session with the target and learner chosen in the panel (same seed and voice), in
    a fresh file of the panel's write folder."""
    old = panel.session
    panel.session = Session(panel.target_choice.value, panel.learner_choice.value, old.seed, voice=old.voice,
                            duration=old.duration)
    name = check_name(new_name())
    panel.read_only = None
    try:
        _hold(panel, name, wait=0.0)
    except OSError:  # no sessions folder: the autosave reports it
        pass
    panel.file = panel.path.value = name
    panel._offer_copy(None)
    panel.folder_label.value = folder_text(panel)
    panel.update_recent()
    target = "none" if panel.session.target is None else f"/{panel.session.target}/"
    panel.message.value = f"New session: target {target}, learner {panel.session.learner_name}."
    panel.refresh(autoplay=True, new_buttons=True)
