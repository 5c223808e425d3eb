"""The Dask engine: batched Table 1 evaluations on a cluster, cached on disk [JW03, Sec. 5.5, Table 1].

One *task* is one batched evaluation — one specification (:mod:`amd.results.family`) × the 18 cells
× ``runs`` runs of one seed, run by :func:`amd.results.evaluation.evaluate_spec` through the batched
runner :func:`amd.results.table1.table1` — or, for the existing studies, one variation of the
sensitivity study or one learner × dimension of the peer table (:meth:`Engine.map`).

:class:`Engine` runs tasks in-process (``scheduler="inprocess"``), on a
``dask.distributed.LocalCluster`` sized to the machine (``scheduler=None``: one single-threaded
worker process per core) or on an existing cluster (``scheduler="tcp://host:port"``). Results are
returned in the order asked, whatever order the workers finish in, and every task's result depends
only on its inputs, so scheduling never changes a number.

**The disk cache.** A cached task is keyed by the SHA-256 of its JSON description: the
specification, the cells, the seed, the runs, the cap and the *code version*
(:func:`amd.results.evaluation.code_version`, a hash of the source files that decide a Table 1
number). Each result is one JSON file (no pickle), written atomically by the driver as soon as the
task finishes, so a fit that is killed resumes where it stopped (every finished task is read back,
not recomputed) and a repeated fit is free. A progress bar on standard error shows the tasks done
and the best loss so far; it is silent when standard error is not a terminal.

Dask is imported only when a cluster is used, so ``import amd`` stays light. Chapter 9, *What the
paper ran*; the command line runs results that declare ``distributed`` on it (``--scheduler``).
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence


from amd.core.atomic import atomic_write
from amd.core.validation import check_int
from amd.results.evaluation import code_version, evaluate_spec

__all__ = ["Engine", "DiskCache", "DEFAULT_CACHE", "ProgressBar", "PRIORITY_VARIABLE", "PRIORITY_TURN",
           "task_priority"]

#: The default cache folder (``$AMD_CACHE`` overrides it): ``.cache/fit`` in the repository.
DEFAULT_CACHE = Path(__file__).resolve().parent.parent.parent / ".cache" / "fit"


#: The environment variable of a chapter's Dask priority (:func:`task_priority`).
PRIORITY_VARIABLE = "AMD_PRIORITY"
#: The priorities of a map call's successive tasks lie this far apart (:meth:`Engine.map`), beyond any
#: chapter's priority (its last time in seconds), so that the calls of chapters running at once take
#: turns task by task and a chapter's priority only orders the tasks of one turn.
PRIORITY_TURN = 1_000_000


def task_priority() -> int:
    """The Dask priority of this process's tasks: the integer in ``$AMD_PRIORITY``, 0 without it
    (higher runs first among tasks of the same turn, :meth:`Engine.map`; ``make book`` sets a
    chapter's last time in seconds). It must lie within :data:`PRIORITY_TURN` of 0."""
    text = os.environ.get(PRIORITY_VARIABLE, "").strip()
    if not text:
        return 0
    try:
        value = int(text)
    except ValueError:
        raise ValueError(f"${PRIORITY_VARIABLE} must be an integer (a Dask priority), got {text!r}") from None
    if abs(value) >= PRIORITY_TURN:
        raise ValueError(f"${PRIORITY_VARIABLE} must lie between -{PRIORITY_TURN - 1} and {PRIORITY_TURN - 1} "
                         f"(a chapter's time in seconds), got {value}")
    return value


#: Dask settings of the LocalCluster's workers (see :attr:`Engine.client`). A task holds the GIL
#: for a second or more in numpy's many small operations, and each time one of the worker's
#: periodic callbacks wakes its event loop the task's thread has to hand the GIL over. Dask's
#: defaults wake the loop about 65 times a second besides the statistical profiler's 100: the
#: event-loop "tick" (every 20 ms; it only measures how long the loop was blocked), the memory
#: monitor (100 ms) and the system monitor (500 ms, for the dashboard). Measured side by side
#: (``benchmarks/bench_fit.py``), that made an evaluation on one worker a third slower than a
#: direct call. With the profiler and GIL monitor off and the rest at most once a second (the
#: memory limits are still enforced, at most a second later), the loop wakes about 5 times a second.
WORKER_CONFIG = {"distributed.worker.profile.enabled": False,
                 "distributed.admin.system-monitor.gil.enabled": False,
                 "distributed.admin.tick.interval": "1s",
                 "distributed.worker.memory.monitor-interval": "1s",
                 "distributed.admin.system-monitor.interval": "10s"}


class DiskCache:
    """One JSON file per task under ``root/<2 hex>/<key>.json``, written atomically.

    Parameters
    ----------
    root : path-like or None
        The folder (created when needed); ``None`` disables caching.
    version : str, optional
        The code version mixed into every key (default :func:`code_version`).
    """

    def __init__(self, root: str | os.PathLike[str] | None, version: str | None = None) -> None:
        self.root = None if root is None else Path(root)
        self.version = code_version() if version is None else str(version)

    def key(self, payload: Mapping[str, Any]) -> str:
        """SHA-256 of the payload's canonical JSON and the code version."""
        text = json.dumps({"payload": payload, "code": self.version}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()

    def _path(self, key: str) -> Path:
        assert self.root is not None
        return self.root / key[:2] / f"{key}.json"

    def get(self, key: str) -> dict[str, Any] | None:
        """The cached result, or ``None`` (also for an unreadable file, which is then recomputed)."""
        if self.root is None:
            return None
        path = self._path(key)
        try:
            with open(path, encoding="utf-8") as fh:
                return json.load(fh)["result"]
        except (OSError, ValueError, KeyError):
            return None

    def put(self, key: str, payload: Mapping[str, Any], result: Mapping[str, Any]) -> None:
        """Store ``result`` atomically (the payload is kept beside it, for provenance)."""
        if self.root is None:
            return
        path = self._path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_write(path, "w") as fh:
            json.dump({"key": key, "code": self.version, "payload": payload, "result": result}, fh,
                      sort_keys=True)

    def __len__(self) -> int:
        return 0 if self.root is None or not self.root.is_dir() else sum(1 for _ in self.root.glob("*/*.json"))


class ProgressBar:
    """Tasks done and the best loss so far on standard error; silent when it is not a terminal."""

    def __init__(self, total: int | None = None, desc: str = "fit", enabled: bool | None = None) -> None:
        self.enabled = sys.stderr.isatty() if enabled is None else bool(enabled)
        self.bar = None
        if self.enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=desc, file=sys.stderr, dynamic_ncols=True)
        self.best = float("inf")

    def update(self, n: int = 1) -> None:
        if self.bar is not None:
            self.bar.update(n)

    def best_loss(self, loss: float) -> None:
        """Report a loss; the bar shows the smallest one seen."""
        if loss < self.best:
            self.best = float(loss)
            if self.bar is not None:
                self.bar.set_postfix_str(f"best loss {self.best:.4f}")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class Engine:
    """Runs batched evaluations in-process, on a LocalCluster or on an existing Dask cluster.

    Parameters
    ----------
    scheduler : str or None
        ``None``: start a ``LocalCluster`` with ``workers`` single-threaded worker processes;
        ``"inprocess"``: no Dask, run every task here in order; otherwise the address of a running
        scheduler (``tcp://host:port``).
    workers : int, optional
        Worker processes of the LocalCluster (≥ 1); default one per core (``os.cpu_count()``).
    cache : path-like, None or False
        The cache folder; ``None`` means :data:`DEFAULT_CACHE` (or ``$AMD_CACHE``), ``False`` no cache.
    progress : ProgressBar, optional
        Updated as tasks finish.

    Notes
    -----
    Use as a context manager (``with Engine() as engine: ...``) so the cluster is shut down.
    ``hits`` and ``computed`` count the cached tasks read and the tasks run; ``computed_keys`` lists
    the keys run, in the order they finished.
    """

    def __init__(self, scheduler: str | None = None, workers: int | None = None,
                 cache: str | os.PathLike[str] | None | bool = None,
                 progress: ProgressBar | None = None) -> None:
        if scheduler is not None and not isinstance(scheduler, str):
            raise TypeError(f"scheduler must be None, 'inprocess' or an address, got {type(scheduler).__name__}")
        self.workers = (os.cpu_count() or 1) if workers is None else check_int("workers", workers, low=1)
        self.scheduler = scheduler
        if cache is False:
            root = None
        elif cache is None or cache is True:
            root = Path(os.environ.get("AMD_CACHE", DEFAULT_CACHE))
        else:
            root = Path(cache)
        self.cache = DiskCache(root)
        self.progress = progress
        self.hits = 0
        self.computed = 0
        self.computed_keys: list[str] = []
        self._client: Any = None
        self._cluster: Any = None

    # -- the cluster --------------------------------------------------------------------------
    @property
    def client(self) -> Any:
        """The ``dask.distributed.Client`` (started on first use); ``None`` in-process."""
        if self.scheduler == "inprocess":
            return None
        if self._client is None:
            import dask
            from dask.distributed import Client, LocalCluster

            if self.scheduler is None:
                # Quiet workers (WORKER_CONFIG): their event loops wake rarely, so a task keeps the GIL.
                with dask.config.set(WORKER_CONFIG):
                    self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                                 processes=True, dashboard_address=":0")
                self._client = Client(self._cluster)
            else:
                self._client = Client(self.scheduler)
        return self._client

    def close(self) -> None:
        """Shut the client (and a LocalCluster this engine started) down."""
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def __enter__(self) -> "Engine":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # -- running tasks ------------------------------------------------------------------------
    def map(self, func: Callable[..., Any], calls: Iterable[Mapping[str, Any]]) -> list[Any]:
        """``[func(**kwargs) for kwargs in calls]``, on the cluster, uncached, in the order given.

        Task ``i`` carries the Dask priority ``task_priority() − i · PRIORITY_TURN``: the calls of
        chapters that share the build's cluster take turns, a task of each per turn, and within a turn
        the chapter with the higher ``$AMD_PRIORITY`` (``make book``: its last time in seconds) goes
        first. (With one priority for all of a call's tasks, the longer chapter took the whole cluster
        and the other's kernel waited: Chapter 10 took 6:20 beside Chapter 13's cube.) Priority orders
        the tasks only; no number depends on it.
        """
        calls = [dict(c) for c in calls]
        client = self.client
        if client is None:
            return [func(**c) for c in calls]
        priority = task_priority()
        futures = [client.submit(_call, func, c, pure=False, priority=priority - i * PRIORITY_TURN)
                   for i, c in enumerate(calls)]
        return client.gather(futures)

    def evaluate(self, payloads: Sequence[Mapping[str, Any]],
                 func: Callable[[Mapping[str, Any]], dict[str, Any]] = evaluate_spec) -> list[dict[str, Any]]:
        """Results of ``func(payload)`` for every payload, from the cache where possible.

        Missing results are computed (on the cluster, all at once), stored as each finishes, and
        returned in the order of ``payloads``. Duplicate payloads are computed once.
        """
        payloads = [dict(p) for p in payloads]
        keys = [self.cache.key(p) for p in payloads]
        results: dict[str, dict[str, Any]] = {}
        missing: dict[str, dict[str, Any]] = {}
        for k, p in zip(keys, payloads):
            if k in results or k in missing:
                continue
            cached = self.cache.get(k)
            if cached is None:
                missing[k] = p
            else:
                results[k] = cached
                self.hits += 1
                if self.progress:
                    self.progress.update()
        client = self.client if missing else None
        if missing and client is None:
            for k, p in missing.items():
                results[k] = self._store(k, p, func(p))
        elif missing:
            from dask.distributed import as_completed

            futures = {client.submit(func, p, key=f"amd-{k}", pure=False): k for k, p in missing.items()}
            for fut in as_completed(futures):
                k = futures[fut]
                results[k] = self._store(k, missing[k], fut.result())
        return [results[k] for k in keys]

    def _store(self, key: str, payload: Mapping[str, Any], result: dict[str, Any]) -> dict[str, Any]:
        result = json.loads(json.dumps(result))  # exactly what a cache hit would return
        self.cache.put(key, payload, result)
        self.computed += 1
        self.computed_keys.append(key)
        if self.progress:
            self.progress.update()
        return result


def _call(func: Callable[..., Any], kwargs: Mapping[str, Any]) -> Any:
    return func(**kwargs)
