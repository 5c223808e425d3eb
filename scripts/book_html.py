"""The HTML of the book: the staged sources and the strict Sphinx build (``scripts/build_book.py``).

:func:`stage_sources` mirrors the book's sources into a staging folder, copying only what changed
(Sphinx re-reads a document whose file is newer than its last build); :func:`jupyter_book` builds
it with warnings as errors, its output in a log shown only on failure; :func:`up_to_date` says
whether the HTML was built from exactly these staged sources (then an unchanged rebuild skips
Sphinx, which alone takes seconds to find that nothing changed).
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

from amd.core.atomic import atomic_write

#: Beside the HTML: the digest of the staged sources it was built from.
BUILT_FROM = ".built-from"


def _say(message: str) -> None:
    print(message, flush=True)


def sync_file(source: Path, target: Path) -> None:
    """Copy ``source`` to ``target`` only when their contents differ (Sphinx re-reads a document
    whose file is newer than its last build, so an unchanged file keeps its time)."""
    if target.is_file() and target.read_bytes() == source.read_bytes():
        return
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy2(source, target)


def sync_tree(source: Path, target: Path) -> None:
    """Mirror folder ``source`` into ``target`` (see :func:`sync_file`); drop files gone from it."""
    wanted = {p.relative_to(source) for p in source.rglob("*") if p.is_file()}
    for path in wanted:
        sync_file(source / path, target / path)
    if target.is_dir():
        for path in sorted(target.rglob("*"), reverse=True):
            if path.is_file() and path.relative_to(target) not in wanted:
                path.unlink()
            elif path.is_dir() and not any(path.iterdir()):
                path.rmdir()


def stage_sources(root: Path, stage: Path, executed: Path, names: list[str]) -> int:
    """The book's sources of the repository ``root`` in ``stage``: book/, _toc.yml, the executed
    notebooks, and _config.yml with execution switched off."""
    sync_tree(root / "book", stage / "book")
    for name in names:
        sync_file(executed / f"{name}.ipynb", stage / "notebooks" / f"{name}.ipynb")
    stale = {p for p in (stage / "notebooks").glob("*.ipynb")} - {
        stage / "notebooks" / f"{n}.ipynb" for n in names}
    for path in stale:
        path.unlink()
    sync_file(root / "_toc.yml", stage / "_toc.yml")
    config = (root / "_config.yml").read_text(encoding="utf-8")
    config, n = re.subn(r"execute_notebooks:\s*\w+", 'execute_notebooks: "off"', config)
    if n != 1:
        _say("error: _config.yml has no execute_notebooks setting to switch off")
        return 1
    target = stage / "_config.yml"
    if not target.is_file() or target.read_text(encoding="utf-8") != config:
        with atomic_write(target, "w") as fh:
            fh.write(config)
    return 0


def sources_digest(stage: Path) -> str:
    """SHA-256 of every staged source file (path and content), the build's outputs aside."""
    h = hashlib.sha256()
    for path in sorted(p for p in stage.rglob("*") if p.is_file() and "_build" not in p.relative_to(stage).parts):
        h.update(path.relative_to(stage).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def up_to_date(stage: Path, html: Path) -> bool:
    """The HTML in ``html`` was built from exactly the sources now in ``stage``."""
    marker = html / BUILT_FROM
    return (html / "index.html").is_file() and marker.is_file() and marker.read_text().strip() == sources_digest(stage)


def mark_built(stage: Path, html: Path) -> None:
    (html / BUILT_FROM).write_text(sources_digest(stage) + "\n")


def jupyter_book(source: Path, output: Path, rel: Callable[[Path], str] = str) -> int:
    """``jupyter-book build -W`` of ``source`` into ``output/_build/html``, its output in a log."""
    from amd.app.lean_imports import JUPYTER_BOOK

    logs = output / "_build" / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    log = logs / "jupyter-book.log"
    # the jupyter-book command, in this interpreter, without jsonschema's slow optional import
    cmd = [sys.executable, "-c", JUPYTER_BOOK, "build", str(source), "--path-output", str(output), "-W", "--keep-going"]
    _say("html: building the pages (Sphinx, warnings are errors) ...")
    start = time.perf_counter()
    with open(log, "w", encoding="utf-8") as f:
        f.write("+ " + " ".join(cmd) + "\n")
        f.flush()
        code = subprocess.call(cmd, cwd=source, stdout=f, stderr=subprocess.STDOUT,
                               env={**os.environ, "NO_COLOR": "1"})
    seconds = time.perf_counter() - start
    if code != 0:
        text = log.read_text(encoding="utf-8", errors="replace")
        warnings = [line for line in text.splitlines() if re.search(r"WARNING|ERROR|Error|error:", line)]
        _say(f"html: FAILED after {seconds:.0f} s; the Sphinx log is {rel(log)}")
        _say("\n".join(warnings[-40:]) if warnings else text[-4000:])
        return code
    _say(f"html: done in {seconds:.0f} s")
    return 0
