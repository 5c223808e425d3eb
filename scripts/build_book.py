"""Build the Jupyter Book strictly (warnings are errors), quietly, and never stale.

``--full``  (``make book``) executes the chapters at the paper's size with papermill into
            ``_build/executed/NAME.ipynb`` — only those whose inputs changed since their last
            execution (see below), several at once — then builds the HTML book into ``_build/html``
            from those executed notebooks, without executing again.
``--fast``  (``make test``) builds from the notebooks that ``tests/book/test_notebooks.py`` already
            executed with ``FAST = True`` (``artifacts/executed/``) into
            ``artifacts/book-fast/_build/html``.

*Inputs of a chapter* (``scripts/book_inputs.py``; recorded with their SHA-256 in
``_build/executed/manifest.json``; a module's of its syntax tree without docstrings, comments and
layout, which change no number): the
notebook's code cells; every module of the ``amd`` package it imports, followed transitively
through the package's own imports (static analysis of the notebook's code cells and of the modules,
see :func:`amd_dependencies`; imports inside functions count too, so the set errs on the large
side); every file of ``data/`` whose name appears in the notebook or in one of those modules; and
``requirements.txt`` (the pinned environment). What the analysis finds in a module's text is kept
by the text's SHA-256 in ``_build/source-analysis.json``, so that an unchanged rebuild (and
``scripts/readme_results.py`` after it) parses no module again. A chapter is executed again when one of these
changed, appeared or disappeared, or when its executed copy is missing; the build says which
chapters it executed and why. A chapter whose only change is its prose (markdown cells) is not
executed: its new markdown is put into the executed copy (:func:`refresh_prose`).

*Several at once* (``scripts/book_execute.py``): the chapters read nothing another writes, so the
changed ones run ``--jobs N`` at a time (default one per core), the longest first (by their last
time), each in a fresh interpreter and kernel; ``--scheduler tcp://HOST:PORT`` runs them as tasks on
that Dask cluster instead (its workers need this repository at the same path). The chapters' big
sweeps go to one cluster too — that one, or a LocalCluster with a worker per core that the build
starts and closes — whose address their kernels see as ``AMD_SCHEDULER``. Each chapter's line gives
its time, its job and when it ran; the build ends with the schedule (which chapters ran together),
kept in the manifest (``seconds``, ``job``, ``started``, ``beside`` per chapter, ``last_build``) for
``scripts/readme_results.py``.

Either way the build collects every glued value (``myst_nb.glue``) of every executed notebook
into ``glue.json`` beside the HTML folder (``_build/glue.json``,
``artifacts/book-fast/_build/glue.json``): the numbers of that build, which
``scripts/readme_results.py`` turns into the README's results table.

The Sphinx output goes to ``_build/logs/`` (``artifacts/book-fast/_build/logs/``) and is shown
only when the build fails.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import hashlib
import json
import os
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Iterator

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the scripts are no package

from amd.app.lean_imports import skip_iri_parser  # noqa: E402

skip_iri_parser()  # before papermill and nbformat import jsonschema (amd.app.lean_imports)

import book_execute as bx  # noqa: E402
import book_html as bh  # noqa: E402
import book_inputs as bi  # noqa: E402
# the names of a chapter's inputs, used here and by the scripts and tests that load this one
from book_inputs import (_source, chapter_inputs, code_cells, code_digest, rel, stale_reasons,  # noqa: E402
                         write_atomic)

from amd.teaching.store import SESSIONS_DIR_ENV  # noqa: E402

#: glibc gives the top of the heap back after each large temporary is freed and faults it in again at
#: the next (a fifth of PBO's CPU in Chapter 13's noisy cube); a 64 MiB pad keeps it. The chapters'
#: kernels and the build's Dask workers inherit it; it changes no number (benchmarks/bench_allocator.py).
os.environ.setdefault("MALLOC_TOP_PAD_", str(64 * 2**20))
#: The chapters run a process per core already (and the cluster's workers, which Dask starts with one BLAS
#: thread): a kernel's own BLAS threads would only wait for a core, spinning. One thread each; the
#: numbers are the same (the book's matrices are small enough for OpenBLAS's one-thread path).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def _has_avx512() -> bool:
    """Whether the processor has NumPy's ``X86_V4`` group (AVX-512 F, CD, BW, DQ and VL)."""
    try:
        flags = set(Path("/proc/cpuinfo").read_text(encoding="ascii", errors="replace").split())
    except OSError:
        return False
    return {"avx512f", "avx512cd", "avx512bw", "avx512dq", "avx512vl"} <= flags


#: The same numbers on every x86-64 machine (the Makefile says why): the chapters' kernels and the
#: build's Dask workers use NumPy's AVX2 loops, not its AVX-512 ones, where the processor has both.
os.environ.setdefault("NPY_DISABLE_CPU_FEATURES", "X86_V4" if _has_avx512() else "")

#: Matplotlib keeps its font list in the user's cache, shared by every installation of one version; a
#: list written by another installation lacks this one's own fonts (STIX, DejaVu Sans Display), and each
#: chapter's first figure with mathematics then printed 21 "findfont: … not found" lines under it. The
#: chapters' kernels keep theirs in the environment that draws: the virtualenv's ``matplotlib`` folder.
os.environ.setdefault("MPLCONFIGDIR", str(Path(sys.prefix) / "matplotlib"))

GLUE_FILE = "glue.json"


def set_root(root: Path) -> None:
    """Build the repository at ``root``: ``ROOT``, its ``DATA``; for the FAST build the notebooks
    that tests/book/test_notebooks.py executed (``EXECUTED``) and where their book goes (``FAST_ROOT``);
    for the full build the executed notebooks, their manifest, the staged sources and the HTML
    (``FULL_BUILD``, ``FULL_EXECUTED``, ``MANIFEST``, ``FULL_SOURCE``)."""
    global ROOT, DATA, EXECUTED, FAST_ROOT, FULL_BUILD, FULL_EXECUTED, FULL_SOURCE, MANIFEST
    bi.set_root(root)  # what a chapter reads (scripts/book_inputs.py)
    ROOT = Path(root).resolve()
    DATA = ROOT / "data"
    EXECUTED = ROOT / "artifacts" / "executed"
    FAST_ROOT = ROOT / "artifacts" / "book-fast"
    FULL_BUILD = ROOT / "_build"
    FULL_EXECUTED = FULL_BUILD / "executed"
    FULL_SOURCE = FULL_BUILD / "source"
    MANIFEST = FULL_EXECUTED / "manifest.json"


set_root(Path(__file__).resolve().parent.parent)


# ---------------------------------------------------------------------------------------------
# Small helpers


def say(message: str) -> None:
    print(message, flush=True)


def toc_notebooks() -> list[str]:
    """Notebook stems listed in _toc.yml (``notebooks/NAME``)."""
    return re.findall(r"file:\s*notebooks/(\S+)", (ROOT / "_toc.yml").read_text())


def read_manifest() -> dict[str, Any]:
    if MANIFEST.is_file():
        try:
            return json.loads(MANIFEST.read_text(encoding="utf-8"))
        except json.JSONDecodeError:
            say(f"  {rel(MANIFEST)} is unreadable: every chapter runs again")
    return {"chapters": {}}


# ---------------------------------------------------------------------------------------------
# Executing chapters (several at once: scripts/book_execute.py)

kernel_config = bx.kernel_config
execute_notebook = bx.execute_notebook


def refresh_prose(source: Path, executed: Path) -> bool:
    """Put the markdown cells of ``source`` into its executed copy, whose code cells (the same, in
    the same order: the chapter's inputs are unchanged) keep their outputs. True when it changed."""
    new = json.loads(source.read_text(encoding="utf-8"))
    old = json.loads(executed.read_text(encoding="utf-8"))
    outputs = iter([c for c in old["cells"] if c["cell_type"] == "code"])
    cells = [c if c["cell_type"] != "code" else next(outputs) for c in new["cells"]]
    if next(outputs, None) is not None or [_source(c) for c in cells] != [_source(c) for c in new["cells"]]:
        raise ValueError(f"{rel(executed)}: its code cells are not those of {rel(source)}")
    if [(c["cell_type"], _source(c)) for c in old["cells"]] == [(c["cell_type"], _source(c)) for c in cells]:
        return False
    write_atomic(executed, json.dumps({**old, "cells": cells}, indent=1, ensure_ascii=False) + "\n")
    return True


def inputs_digest(inputs: dict[str, str]) -> str:
    return hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()


def _jobs_default() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def plan_chapters(names: list[str], chapters: dict[str, Any]) -> list[tuple[str, dict[str, str], list[str]]]:
    """``(name, inputs, why it must run)`` per chapter; an empty reason list: up to date."""
    plan = []
    for name in names:
        current = chapter_inputs(name)
        entry = chapters.get(name)
        reasons = stale_reasons(entry["inputs"] if entry else None, current)
        copy = FULL_EXECUTED / f"{name}.ipynb"
        if not reasons and not copy.is_file():
            reasons = ["its executed copy is missing"]
        elif not reasons and code_cells(copy) != code_cells(ROOT / "notebooks" / f"{name}.ipynb"):
            reasons = ["its executed copy holds other code cells"]
        plan.append((name, current, reasons))
    return plan


def execute_changed(names: list[str], jobs: int | None = None, scheduler: str | None = None,
                    sweeps_cluster: bool = False) -> int:
    """Execute (full size) exactly the chapters whose inputs changed, ``jobs`` at a time (default one
    per core; on the Dask cluster at ``scheduler`` if given); update the manifest; refresh the prose
    of the chapters whose code is unchanged. ``sweeps_cluster``: without ``scheduler``, start one
    LocalCluster of ``jobs`` workers for the chapters' sweeps (their kernels see ``AMD_SCHEDULER``)."""
    jobs = _jobs_default() if jobs is None else jobs
    manifest = read_manifest()
    chapters: dict[str, Any] = manifest.setdefault("chapters", {})
    plan = plan_chapters(names, chapters)
    for name, _, reasons in plan:
        if not reasons and refresh_prose(ROOT / "notebooks" / f"{name}.ipynb", FULL_EXECUTED / f"{name}.ipynb"):
            say(f"  {name}: prose updated (its code and inputs are unchanged: not executed)")
    todo = [p for p in plan if p[2]]
    if not todo:
        say(f"chapters: all {len(names)} up to date (inputs unchanged since their last execution)")
        return 0
    jobs = min(jobs, len(todo))
    where = f"on the Dask cluster at {scheduler}" if scheduler else "on this machine"
    say(f"chapters: executing {len(todo)} of {len(names)} at full size, {jobs} at a time {where} "
        f"({len(names) - len(todo)} up to date)")
    last = {**committed_seconds(), **manifest.get("seconds", {})}
    work = []
    for i, (name, current, reasons) in enumerate(todo):
        chapters.pop(name, None)  # a failed run leaves no claim to be up to date
        # Longest first: by the last time here, else the committed one; unknown ones later chapters
        # first (the book's heavy chapters come late), after every known one.
        estimate = float(last[name]) if name in last else -1.0 / (i + 1)
        work.append(bx.Chapter(name, inputs_digest(current), estimate))
    write_atomic(MANIFEST, json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    inputs = {name: current for name, current, _ in todo}
    reasons = {name: r for name, _, r in todo}
    t0 = time.time()

    def started(c: bx.Chapter) -> None:
        r = reasons[c.name]
        shown = "; ".join(r[:3]) + (f"; and {len(r) - 3} more" if len(r) > 3 else "")
        say(f"  {c.name}: executing (job {c.job}, at {bx.clock(time.time() - t0)}), because {shown} ...")

    def ended(c: bx.Chapter) -> bool:
        res = c.result
        if not res["ok"]:
            log = FULL_BUILD / "logs" / f"{c.name}.log"
            write_atomic(log, res["log"])
            say(f"  {c.name}: FAILED (job {c.job}); its log is {rel(log)}:\n{res['log'][-3000:]}")
            return False
        write_atomic(FULL_EXECUTED / f"{c.name}.ipynb", res["notebook"])
        seconds = res["end"] - res["start"]
        say(f"  {c.name}: executed in {seconds:.0f} s (job {c.job}, "
            f"{bx.clock(res['start'] - t0)}–{bx.clock(res['end'] - t0)})")
        chapters[c.name] = {"inputs": inputs[c.name], "code": code_digest(inputs[c.name]),
                            "seconds": round(seconds, 1), "job": c.job, "host": res["host"],
                            "started": round(res["start"] - t0, 1),
                            "executed_at": time.strftime("%Y-%m-%dT%H:%M:%S%z", time.localtime(res["end"]))}
        manifest.setdefault("seconds", {})[c.name] = round(seconds, 1)
        write_atomic(MANIFEST, json.dumps(manifest, indent=1, sort_keys=True) + "\n")
        return True

    wants = [n for n in inputs if any("AMD_SCHEDULER" in c for c in code_cells(ROOT / "notebooks" / f"{n}.ipynb"))]
    compiling = bx.start_compiling()  # once here, while the cluster starts, before the kernels that load it
    cluster = bx.local_cluster(_jobs_default()) if sweeps_cluster and scheduler is None and wants else None
    bx.finish_compiling(compiling)
    if cluster is not None:
        say(f"  sweeps: those of {', '.join(wants)} go to one Dask LocalCluster of {len(cluster.workers)} workers")
    try:
        done = bx.run_all(work, str(Path(__file__).resolve()), str(ROOT), jobs, scheduler, started, ended,
                          sweeps=None if cluster is None else cluster.scheduler_address)
    finally:
        if cluster is not None:
            cluster.close()
    ok = [c for c in done if c.result["ok"]]
    together = bx.beside(ok)
    for c in ok:
        chapters[c.name]["beside"] = together[c.name]
    wall = time.time() - t0
    manifest["last_build"] = {"jobs": jobs, "scheduler": scheduler, "wall_seconds": round(wall, 1),
                              "executed": sorted(c.name for c in ok), "chapters": len(names),
                              "seconds_total": round(sum(c.result["end"] - c.result["start"] for c in ok), 1),
                              "finished_at": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    write_atomic(MANIFEST, json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    total = sum(c.result["end"] - c.result["start"] for c in ok)
    say(f"chapters: {len(ok)} executed in {bx.clock(wall)} on {jobs} job{'s' * (jobs != 1)} "
        f"(their times add up to {bx.clock(total)}); which ran together:")
    for line in bx.schedule_lines(ok, t0):
        say(line)
    return 0 if len(ok) == len(work) else 1


def committed_seconds() -> dict[str, float]:
    """Each chapter's time in the last full build whose results were committed (``book/results.json``)."""
    path = ROOT / "book" / "results.json"
    try:
        chapters = json.loads(path.read_text(encoding="utf-8")).get("chapters", {})
    except (OSError, ValueError):
        return {}
    return {n: float(c["seconds"]) for n, c in chapters.items() if isinstance(c, dict) and "seconds" in c}


@contextlib.contextmanager
def reader_home(home: str) -> Iterator[None]:
    """A chapter's kernel in a new reader's home: ``HOME`` is ``home``, and neither the sessions folder
    (``$AMD_SESSIONS_DIR``) nor ``$XDG_DATA_HOME`` is set. Its teaching panels (Chapter 7) autosave
    into that home's sessions folder, never the reader's own, whose *Recent* list the build would
    otherwise fill, and the page shows the folder as a reader's panel would
    (``~/.local/share/amd/sessions``), not a folder of the build's; nor does the kernel read the
    reader's own Jupyter or IPython settings."""
    saved = {k: os.environ.get(k) for k in ("HOME", SESSIONS_DIR_ENV, "XDG_DATA_HOME")}
    os.environ["HOME"] = home
    os.environ.pop(SESSIONS_DIR_ENV, None)
    os.environ.pop("XDG_DATA_HOME", None)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def execute_one(name: str, output: Path, expect: str) -> int:
    """The child of :func:`book_execute.run_chapter`: check the inputs, execute, write ``output``."""
    current = chapter_inputs(name)
    if inputs_digest(current) != expect:
        say(f"error: the inputs of {name} here are not those the build planned with (a file changed "
            "during the build, or this worker's checkout differs from the build's)")
        return 3
    with tempfile.TemporaryDirectory(prefix="amd-chapter-home-") as home, reader_home(home):
        execute_notebook(ROOT / "notebooks" / f"{name}.ipynb", output)
    if inputs_digest(chapter_inputs(name)) != expect:
        say(f"error: an input of {name} changed while it was executing")
        return 3
    return 0


# ---------------------------------------------------------------------------------------------
# Glue


def glue_value(text: str) -> Any:
    """A glued value from its ``text/plain`` repr: a Python literal where it is one (numpy
    scalars' ``np.float64(x)`` included), else the text itself."""
    text = text.strip()
    match = re.fullmatch(r"np\.(?:float|int|uint|bool_)\w*\((.*)\)", text)
    if match:
        text = match.group(1)
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def notebook_glue(notebook: Path) -> dict[str, Any]:
    """Every value glued in an executed notebook, by name."""
    values: dict[str, Any] = {}
    for cell in json.loads(notebook.read_text(encoding="utf-8"))["cells"]:
        for out in cell.get("outputs", []):
            meta = out.get("metadata", {}).get("scrapbook")
            if not meta or "name" not in meta:
                continue
            prefix = meta.get("mime_prefix", "")
            text = out.get("data", {}).get(prefix + "text/plain")
            if text is not None:
                values[meta["name"]] = glue_value("".join(text) if isinstance(text, list) else text)
    return values


def collect_glue(executed: Path, names: list[str], build: str) -> dict[str, Any]:
    """``{"build", "notebooks": {name: {key: value}}, "values": {key: value}}``; a key glued by two
    chapters is an error."""
    notebooks = {name: notebook_glue(executed / f"{name}.ipynb") for name in names}
    values: dict[str, Any] = {}
    owner: dict[str, str] = {}
    for name, glued in notebooks.items():
        for key, value in glued.items():
            if key in owner:
                raise ValueError(f"glue key {key!r} is glued by both {owner[key]} and {name}")
            owner[key] = name
            values[key] = value
    return {"build": build, "notebooks": notebooks, "values": values}


def finish(html: Path, glue: dict[str, Any], build_root: Path) -> None:
    write_atomic(build_root / GLUE_FILE, json.dumps(glue, indent=1, sort_keys=True) + "\n")
    say(f"glue: {len(glue['values'])} glued values of this build in {rel(build_root / GLUE_FILE)}")
    say(f"The book's pages are in {rel(html)}/ — open file://{(html / 'index.html').resolve()}")


def build_full(jobs: int | None = None, scheduler: str | None = None, only: list[str] | None = None) -> int:
    names = toc_notebooks()
    if only:
        unknown = sorted(set(only) - set(names))
        if unknown:
            say(f"error: no chapters {unknown} in _toc.yml")
            return 1
        if execute_changed([n for n in names if n in only], jobs, scheduler, sweeps_cluster=True):
            return 1
        missing = [n for n in names if not (FULL_EXECUTED / f"{n}.ipynb").is_file()]
        if missing:
            say(f"html: not built ({len(missing)} chapters never executed at full size: {', '.join(missing)})")
            return 0
    elif execute_changed(names, jobs, scheduler, sweeps_cluster=True):
        return 1
    if bh.stage_sources(ROOT, FULL_SOURCE, FULL_EXECUTED, names):
        return 1
    html = FULL_BUILD / "html"
    if bh.up_to_date(FULL_SOURCE, html):
        say("html: up to date (built from exactly these sources)")
    elif bh.jupyter_book(FULL_SOURCE, ROOT, rel):
        return 1
    else:
        bh.mark_built(FULL_SOURCE, html)
    finish(FULL_BUILD / "html", collect_glue(FULL_EXECUTED, names, "full"), FULL_BUILD)
    return 0


def build_fast() -> int:
    names = toc_notebooks()
    missing = [n for n in names if not (EXECUTED / f"{n}.ipynb").is_file()]
    if missing:
        say(f"error: not executed yet (run the notebook tests first): {missing}")
        return 1
    if FAST_ROOT.exists():  # always from scratch: every chapter was executed anew
        shutil.rmtree(FAST_ROOT)
    if bh.stage_sources(ROOT, FAST_ROOT, EXECUTED, names):
        return 1
    if bh.jupyter_book(FAST_ROOT, FAST_ROOT, rel):
        return 1
    finish(FAST_ROOT / "_build" / "html", collect_glue(EXECUTED, names, "fast"), FAST_ROOT / "_build")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--full", action="store_true", help="execute changed chapters at full size, build _build/html")
    mode.add_argument("--fast", action="store_true", help="build artifacts/book-fast from artifacts/executed")
    mode.add_argument("--execute-chapter", metavar="NAME", help=argparse.SUPPRESS)  # book_execute's child
    parser.add_argument("--jobs", type=int, default=None, metavar="N",
                        help="chapters executed at the same time (default: one per core)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="execute the chapters on the Dask cluster at ADDRESS (tcp://host:port); its "
                             "workers need this repository at the same path")
    parser.add_argument("--chapters", default=None, metavar="NAMES",
                        help="with --full: execute only these chapters (comma-separated notebook names)")
    parser.add_argument("--root", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--output", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--expect", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.jobs is not None and args.jobs < 1:
        parser.error(f"--jobs must be at least 1, got {args.jobs}")
    if args.root:
        set_root(Path(args.root))
    if args.execute_chapter:
        return execute_one(args.execute_chapter, Path(args.output), args.expect)
    only = [n.strip() for n in args.chapters.split(",") if n.strip()] if args.chapters else None
    return build_full(args.jobs, args.scheduler, only) if args.full else build_fast()


if __name__ == "__main__":
    sys.exit(main())
