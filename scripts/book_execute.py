"""Executing the book's chapters: one at a time in a kernel, several at once, on a Dask cluster.

Used by ``scripts/build_book.py`` (it is not a command of its own).

* :func:`execute_notebook` runs one notebook with papermill in a kernel that talks over IPC sockets
  in a folder of this process's own (:func:`kernel_config`).
* :func:`run_chapter` executes one chapter in a fresh interpreter (``build_book.py --execute-chapter``),
  its output in a log, and returns the executed notebook's text with when and where it ran. The child
  first checks that the chapter's inputs are those the build planned with (a file edited during the
  build, or a Dask worker whose checkout differs, fails the chapter instead of recording a wrong
  provenance).
* :func:`run_all` runs a list of chapters ``jobs`` at a time, longest first: on a pool of threads each
  waiting for its child interpreter (default), or as tasks of the Dask cluster at ``scheduler``
  (every worker needs the repository at the same path, with the virtualenv). The chapters read
  nothing another writes, so their order never changes a number.
* :func:`schedule_lines` says which chapters ran together.
* :func:`start_compiling` / :func:`finish_compiling` (:func:`compile_kernels`: both) compile the package's Numba
  loops once, two child interpreters at once, before the processes that use them start (unless they
  are cached already, :func:`kernels_cached`).
"""

from __future__ import annotations

import atexit
import concurrent.futures
import functools
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

EXECUTION_TIMEOUT = 3600  # seconds per cell, full size
LOG_TAIL = 20_000         # characters of a failed chapter's log sent back


#: The package's Numba loops in two groups of about equal compile time, each compiled by calling it once
#: (``amd/speech/_kernels.py``: the held sounds' flow, filter chain and ``lfilter``; the Levinson
#: recursion and the LPC roots, with the preferential learner's loops of ``amd/algorithms/_kernels.py``).
KERNEL_GROUPS = {
    "sounds": "from amd.speech.steady import held_sounds; held_sounds(np.full(10, 0.5), 200)",
    "hearing": ("from amd.speech.lpc import levinson, polynomial_roots; "
                "from amd.algorithms._kernels import back_substitution, scaled_duels; "
                "levinson(np.array([[1.0, 0.5]])); polynomial_roots(np.array([[1.0, 0.5, 0.25]])); "
                "f = np.eye(3)[None]; back_substitution(f, f[:, 2, :2]); "
                "scaled_duels(np.ones((1, 2, 2)), np.ones((1, 2)), np.empty((1, 3, 3))[:, :2, :2])"),
}


def kernels_cached(package: Path | None = None) -> bool:
    """Whether every loop of the package marked ``@compiled`` (``amd.core.compiled``) has a Numba cache
    index next to its module at least as new as the module, for this Python: then the processes
    started after load the machine code and :func:`start_compiling` has nothing to do. (Numba names an
    index ``<module>.<function>-<line of the decorator>.py<XY>.nbi`` in the module's ``__pycache__``; an
    index this check accepts that Numba then finds stale only costs the compile at the loop's first
    call, as without the check.)"""
    package = Path(__file__).resolve().parents[1] / "amd" if package is None else package
    tag = f"py{sys.version_info.major}{sys.version_info.minor}.nbi"
    for module in package.rglob("*.py"):
        text = module.read_text(encoding="utf-8")
        if "@compiled" not in text:
            continue
        lines = [i for i, line in enumerate(text.splitlines(), 1) if line.startswith("@compiled")]
        built = module.stat().st_mtime
        for line in lines:
            found = list((module.parent / "__pycache__").glob(f"{module.stem}.*-{line}.{tag}"))
            if not any(index.stat().st_mtime >= built for index in found):
                return False
    return True


def start_compiling() -> list[subprocess.Popen[bytes]]:
    """Start compiling the package's Numba loops, a child interpreter per :data:`KERNEL_GROUPS` entry, at
    once; :func:`finish_compiling` waits for them. Numba caches the machine code next to each module,
    so that the processes started after (the chapters' kernels, the Dask workers, the test workers)
    load it instead of each compiling it at the same moment: in a fresh clone the loops cost about
    5 s of a core, half of it in each child. When they are cached already (:func:`kernels_cached`)
    no child starts (each would spend about a second of a core loading them)."""
    if kernels_cached():
        return []
    return [subprocess.Popen([sys.executable, "-c", "import numpy as np; " + code], stdin=subprocess.DEVNULL)
            for code in KERNEL_GROUPS.values()]


def finish_compiling(children: list[subprocess.Popen[bytes]]) -> None:
    """Wait for :func:`start_compiling`'s children; a failure is reported (the processes that use a
    loop then compile it themselves)."""
    for child, name in zip(children, KERNEL_GROUPS):
        if child.wait() != 0:
            print(f"warning: compiling the {name} loops failed (exit {child.returncode})", file=sys.stderr)


def compile_kernels() -> None:
    """:func:`start_compiling`, then :func:`finish_compiling`."""
    finish_compiling(start_compiling())


@functools.cache
def _ipc_folder() -> str:
    """A folder of this process's own for its kernels' sockets, removed at exit. (Without it the
    sockets are ``kernel-ipc-1``, ``-2``, … in the working directory: two processes that start a
    kernel at the same moment, e.g. two test workers, pick the same names and each client then
    talks to the other's kernel — "Invalid Signature".)"""
    folder = tempfile.mkdtemp(prefix="amd-kernels-")
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    return folder


def kernel_config() -> Any:
    """Kernel over IPC sockets in a folder of this process (:func:`_ipc_folder`): nothing listens
    on TCP (and ipykernel's "running over TCP without encryption" warning, printed once per kernel,
    stays away); the kernel keeps jsonschema's slow optional import out (``amd.app.lean_imports``)."""
    from traitlets.config import Config

    from amd.app.lean_imports import KERNEL_ARGUMENTS

    config = Config()
    config.KernelManager.transport = "ipc"
    config.KernelManager.ip = os.path.join(_ipc_folder(), "kernel")
    config.NotebookClient.extra_arguments = list(KERNEL_ARGUMENTS)
    return config


def execute_notebook(source: Path, output: Path, parameters: dict[str, Any] | None = None,
                     timeout: int = EXECUTION_TIMEOUT) -> float:
    """Execute ``source`` with papermill into ``output`` (written only when the run succeeds; a run
    that fails leaves its notebook, to the failing cell, beside it as ``NAME.partial.ipynb``);
    returns the seconds it took. ``parameters=None`` injects nothing (the chapter's own values).
    The kernel inherits this process's environment (without ``AMD_FAST``) and standard error."""
    import papermill

    output.parent.mkdir(parents=True, exist_ok=True)
    partial = output.with_name(output.stem + ".partial.ipynb")
    env_fast = os.environ.pop("AMD_FAST", None)
    start = time.perf_counter()
    try:
        # the notebook is written once, at the end (or at the failing cell): papermill's default
        # rewrites the whole notebook after every cell, which cost a chapter up to 2 s of a core
        papermill.execute_notebook(str(source), str(partial), parameters=parameters or {},
                                   kernel_name="python3", cwd=str(source.parent), progress_bar=False,
                                   execution_timeout=timeout, config=kernel_config(),
                                   request_save_on_cell_execute=False)
    finally:
        if env_fast is not None:
            os.environ["AMD_FAST"] = env_fast
    os.replace(partial, output)
    return time.perf_counter() - start


# ---------------------------------------------------------------------------------------------
# One chapter in a child interpreter


def run_chapter(script: str, root: str, name: str, expect: str,
                env: dict[str, str] | None = None) -> dict[str, Any]:
    """Execute chapter ``name`` of the repository at ``root`` in a fresh interpreter.

    ``script`` is the path of ``build_book.py``, ``expect`` the digest of the chapter's inputs the
    build planned with. Runs as a Dask task too (then on the worker: only built-in types in and out).

    Returns
    -------
    dict
        ``ok``, ``notebook`` (the executed notebook's text, or None), ``log`` (the child's output, its
        tail when it failed), ``start`` and ``end`` (epoch seconds) and ``host``.
    """
    _secede()
    child_env = {k: v for k, v in os.environ.items() if k != "AMD_FAST"}
    child_env.update(env or {})
    with tempfile.TemporaryDirectory(prefix="amd-chapter-") as tmp:
        out = Path(tmp) / f"{name}.ipynb"
        log = Path(tmp) / "log.txt"
        cmd = [sys.executable, script, "--root", root, "--execute-chapter", name, "--output", str(out),
               "--expect", expect]
        start = time.time()
        with open(log, "w", encoding="utf-8") as fh:
            code = subprocess.call(cmd, stdout=fh, stderr=subprocess.STDOUT, env=child_env,
                                   stdin=subprocess.DEVNULL)
        end = time.time()
        text = log.read_text(encoding="utf-8", errors="replace")
        ok = code == 0 and out.is_file()
        return {"ok": ok, "notebook": out.read_text(encoding="utf-8") if ok else None,
                "log": text if ok else text[-LOG_TAIL:], "code": code, "start": start, "end": end,
                "host": socket.gethostname()}


def _secede() -> None:
    """On a Dask worker, give the task's slot back while the chapter runs: its kernel is a process
    of its own, and its sweeps may be tasks of the same cluster (``AMD_SCHEDULER``), which would
    otherwise wait for the slot their chapter holds."""
    try:
        from distributed import get_worker, secede
    except ImportError:
        return
    try:
        get_worker()
    except ValueError:  # not on a worker
        return
    secede()


# ---------------------------------------------------------------------------------------------
# Many chapters at once


@dataclass
class Chapter:
    """One chapter to execute: its name, the digest of its inputs and how long it took last time."""

    name: str
    expect: str
    estimate: float = 0.0
    result: dict[str, Any] = field(default_factory=dict)
    job: int = 0


def run_all(chapters: Sequence[Chapter], script: str, root: str, jobs: int, scheduler: str | None = None,
            on_start: Callable[[Chapter], None] = lambda c: None,
            on_done: Callable[[Chapter], bool] = lambda c: True,
            task: Callable[..., dict[str, Any]] | None = None, sweeps: str | None = None) -> list[Chapter]:
    """Execute ``chapters`` ``jobs`` at a time, longest (``estimate``) first.

    ``on_start(chapter)`` is called as a chapter starts, ``on_done(chapter)`` as it ends (its
    ``result`` set, see :func:`run_chapter`); when ``on_done`` returns False (a failure) no further
    chapter starts and those running are waited for. ``task`` replaces :func:`run_chapter` (tests).
    ``scheduler``: the address of a Dask scheduler on whose workers the chapters run (at most
    ``jobs`` at once); default this machine. The chapters' kernels see ``AMD_SCHEDULER``: that
    scheduler, or ``sweeps`` (the cluster of :func:`local_cluster`) for their sweeps. Returns the
    chapters in the order they ended.
    """
    from amd.results.engine import PRIORITY_VARIABLE as priority

    task = run_chapter if task is None else task
    queue = sorted(chapters, key=lambda c: -c.estimate)
    client = None
    if scheduler is not None:
        import cloudpickle
        from dask.distributed import Client

        # This module is no package's: the workers receive the task's code itself.
        module = sys.modules.get(task.__module__)
        if module is not None and module.__name__ != "__main__":
            cloudpickle.register_pickle_by_value(module)
        client = Client(scheduler)
    env = {"AMD_SCHEDULER": scheduler or sweeps} if scheduler or sweeps else {}
    pool = None if client else concurrent.futures.ThreadPoolExecutor(max_workers=jobs)
    running: dict[Any, Chapter] = {}
    free = list(range(jobs, 0, -1))
    ended: list[Chapter] = []
    failed = False
    try:
        while queue or running:
            while queue and free and not failed:
                chapter = queue.pop(0)
                chapter.job = free.pop()
                on_start(chapter)
                # the longest chapters' sweeps first on the shared cluster (amd.results.engine.task_priority)
                args = (script, root, chapter.name, chapter.expect, {**env, priority: str(round(chapter.estimate))})
                future = (client.submit(task, *args, pure=False, key=f"chapter-{chapter.name}-{time.time_ns()}")
                          if client else pool.submit(task, *args))
                running[future] = chapter
            if not running:
                break
            done = _wait_first(list(running), client)
            for future in done:
                chapter = running.pop(future)
                free.append(chapter.job)
                try:
                    chapter.result = future.result()
                except Exception as exc:  # the task itself failed (a lost worker, ...)
                    now = time.time()
                    chapter.result = {"ok": False, "notebook": None, "log": f"{type(exc).__name__}: {exc}",
                                      "code": -1, "start": now, "end": now, "host": "?"}
                ended.append(chapter)
                if not on_done(chapter):
                    failed = True
            if failed:
                queue.clear()
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
        if client is not None:
            client.close()
    return ended


def _wait_first(futures: list[Any], client: Any) -> list[Any]:
    if client is None:
        done, _ = concurrent.futures.wait(futures, return_when=concurrent.futures.FIRST_COMPLETED)
        return list(done)
    from dask.distributed import wait

    return list(wait(futures, return_when="FIRST_COMPLETED").done)


def local_cluster(workers: int) -> Any:
    """A Dask ``LocalCluster`` of ``workers`` single-threaded worker processes, quiet as the fit's
    (:data:`amd.results.engine.WORKER_CONFIG`), for the sweeps of the chapters executing at once: one
    cluster for the build, so that its chapters share the machine's cores instead of each starting
    its own. Close it after."""
    import dask
    from dask.distributed import LocalCluster

    from amd.results.engine import WORKER_CONFIG

    with dask.config.set(WORKER_CONFIG):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0")


def beside(chapters: Sequence[Chapter]) -> dict[str, list[str]]:
    """For each chapter, those whose execution overlapped its own in time."""
    out = {}
    for c in chapters:
        out[c.name] = sorted(o.name for o in chapters if o is not c
                             and o.result["start"] < c.result["end"] and c.result["start"] < o.result["end"])
    return out


def clock(seconds: float) -> str:
    """``m:ss`` (or ``h:mm:ss``)."""
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"


def schedule_lines(chapters: Sequence[Chapter], t0: float) -> list[str]:
    """One line per job: its chapters in order, each with its start, end and time."""
    lines = []
    for job in sorted({c.job for c in chapters}):
        mine = sorted((c for c in chapters if c.job == job), key=lambda c: c.result["start"])
        lines.append(f"  job {job}: " + ", ".join(
            f"{c.name} {clock(c.result['start'] - t0)}–{clock(c.result['end'] - t0)}" for c in mine))
    return lines
