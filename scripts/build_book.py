"""Build the Jupyter Book strictly (warnings are errors), quietly, and never stale.

``--full``  (``make book``) executes the chapters at the paper's size with papermill into
            ``_build/executed/NAME.ipynb`` — only those whose inputs changed since their last
            execution (see below) — then builds the HTML book into ``_build/html`` from those
            executed notebooks, without executing again.
``--fast``  (``make test``) builds from the notebooks that ``tests/test_notebooks.py`` already
            executed with ``FAST = True`` (``artifacts/executed/``) into
            ``artifacts/book-fast/_build/html``.

*Inputs of a chapter* (recorded with their SHA-256 in ``_build/executed/manifest.json``): the
notebook itself; every module of the ``amd`` package it imports, followed transitively through the
package's own imports (static analysis of the notebook's code cells and of the modules, see
:func:`amd_dependencies`; imports inside functions count too, so the set errs on the large side);
every file of ``data/`` whose name appears in the notebook or in one of those modules; and
``requirements.txt`` (the pinned environment). A chapter is executed again when one of these
changed, appeared or disappeared, or when its executed copy is missing; the build says which
chapters it executed and why.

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
import atexit
import functools
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Iterable

from amd.core.atomic import atomic_write

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = "amd"
DATA = ROOT / "data"
ENVIRONMENT_FILES = ("requirements.txt",)

#: FAST build: notebooks executed by tests/test_notebooks.py, and where their book goes.
EXECUTED = ROOT / "artifacts" / "executed"
FAST_ROOT = ROOT / "artifacts" / "book-fast"
#: Full build: executed notebooks, their manifest, the staged sources and the HTML.
FULL_BUILD = ROOT / "_build"
FULL_EXECUTED = FULL_BUILD / "executed"
FULL_SOURCE = FULL_BUILD / "source"
MANIFEST = FULL_EXECUTED / "manifest.json"
GLUE_FILE = "glue.json"

EXECUTION_TIMEOUT = 3600  # seconds per cell, full size


# ---------------------------------------------------------------------------------------------
# Small helpers


def say(message: str) -> None:
    print(message, flush=True)


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (:func:`amd.core.atomic.atomic_write`)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path, "w") as f:
        f.write(text)


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def rel(path: Path) -> str:
    return path.resolve().relative_to(ROOT).as_posix()


def toc_notebooks() -> list[str]:
    """Notebook stems listed in _toc.yml (``notebooks/NAME``)."""
    return re.findall(r"file:\s*notebooks/(\S+)", (ROOT / "_toc.yml").read_text())


def code_cells(notebook: Path) -> list[str]:
    cells = json.loads(notebook.read_text(encoding="utf-8"))["cells"]
    return ["".join(c["source"]) if isinstance(c["source"], list) else c["source"]
            for c in cells if c["cell_type"] == "code"]


# ---------------------------------------------------------------------------------------------
# Inputs of a chapter


def _parse(source: str) -> ast.AST | None:
    # IPython magics and shell escapes are not Python: blank them out before parsing.
    lines = ["" if line.lstrip().startswith(("%", "!")) else line for line in source.splitlines()]
    try:
        return ast.parse("\n".join(lines))
    except SyntaxError:
        return None


def _imported_names(tree: ast.AST, module: str | None = None, is_package: bool = False) -> set[str]:
    """Dotted names an AST imports: ``import a.b`` gives ``a.b``; ``from a import b`` gives ``a`` and
    ``a.b`` (``b`` may be a submodule). Relative imports are resolved against ``module``."""
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level and module:
                parts = module.split(".")
                if not is_package:
                    parts = parts[:-1]
                parts = parts[:len(parts) - (node.level - 1)] if node.level > 1 else parts
                base = ".".join(parts + ([node.module] if node.module else []))
            if not base:
                continue
            names.add(base)
            names.update(f"{base}.{alias.name}" for alias in node.names if alias.name != "*")
    return names


def module_file(name: str) -> Path | None:
    """The source file of module ``name`` of the package, or None (not ours, or not a module)."""
    if name != PACKAGE and not name.startswith(PACKAGE + "."):
        return None
    path = ROOT.joinpath(*name.split("."))
    if (path / "__init__.py").is_file():
        return path / "__init__.py"
    if path.with_suffix(".py").is_file():
        return path.with_suffix(".py")
    return None


def amd_dependencies(sources: Iterable[str]) -> set[Path]:
    """The package's source files that code ``sources`` imports, transitively (with the
    ``__init__.py`` of every package on the way, which Python runs on import)."""
    todo: list[str] = []
    for source in sources:
        tree = _parse(source)
        if tree is not None:
            todo += sorted(_imported_names(tree))
    files: set[Path] = set()
    seen: set[str] = set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        parts = name.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]  # parent packages
        path = module_file(name)
        if path is None or path in files:
            continue
        files.add(path)
        tree = _parse(path.read_text(encoding="utf-8"))
        if tree is not None:
            todo += sorted(_imported_names(tree, name, path.name == "__init__.py"))
    return files


def data_dependencies(texts: Iterable[str]) -> set[Path]:
    """The files of ``data/`` whose name appears in one of ``texts``."""
    texts = list(texts)
    return {p for p in sorted(DATA.glob("*")) if p.is_file() and any(p.name in t for t in texts)}


def chapter_inputs(name: str) -> dict[str, str]:
    """``{path relative to the repository: SHA-256}`` of every input of chapter ``name``."""
    notebook = ROOT / "notebooks" / f"{name}.ipynb"
    cells = code_cells(notebook)
    modules = amd_dependencies(cells)
    texts = [notebook.read_text(encoding="utf-8")] + [m.read_text(encoding="utf-8") for m in modules]
    files = {notebook, *modules, *data_dependencies(texts)}
    files |= {ROOT / f for f in ENVIRONMENT_FILES if (ROOT / f).is_file()}
    return {rel(f): sha256(f) for f in sorted(files)}


def stale_reasons(recorded: dict[str, str] | None, current: dict[str, str]) -> list[str]:
    """Why a chapter must be executed again (empty: it is up to date)."""
    if recorded is None:
        return ["never executed"]
    changed = sorted(k for k in current if k in recorded and recorded[k] != current[k])
    added = sorted(k for k in current if k not in recorded)
    removed = sorted(k for k in recorded if k not in current)
    return ([f"{k} changed" for k in changed] + [f"{k} is a new input" for k in added]
            + [f"{k} is no longer an input" for k in removed])


def read_manifest() -> dict[str, Any]:
    if MANIFEST.is_file():
        try:
            return json.loads(MANIFEST.read_text(encoding="utf-8"))
        except json.JSONDecodeError:
            say(f"  {rel(MANIFEST)} is unreadable: every chapter runs again")
    return {"chapters": {}}


# ---------------------------------------------------------------------------------------------
# Executing notebooks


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
    stays away)."""
    from traitlets.config import Config

    config = Config()
    config.KernelManager.transport = "ipc"
    config.KernelManager.ip = os.path.join(_ipc_folder(), "kernel")
    return config


def execute_notebook(source: Path, output: Path, parameters: dict[str, Any] | None = None,
                     timeout: int = EXECUTION_TIMEOUT, log: Path | None = None) -> float:
    """Execute ``source`` with papermill into ``output`` (written only when the run succeeds);
    returns the seconds it took. ``parameters=None`` injects nothing (the chapter's own values).

    ``log``: where the kernel's own messages go (it writes to the inherited standard error, e.g.
    when it is stopped at the end); shown by the caller only when the run fails."""
    import papermill

    output.parent.mkdir(parents=True, exist_ok=True)
    partial = output.with_name(output.stem + ".partial.ipynb")
    env_fast = os.environ.pop("AMD_FAST", None)  # the kernel inherits the environment
    saved_stderr = None
    if log is not None:
        log.parent.mkdir(parents=True, exist_ok=True)
        sys.stderr.flush()
        saved_stderr = os.dup(2)
        log_fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(log_fd, 2)
        os.close(log_fd)
    start = time.perf_counter()
    try:
        papermill.execute_notebook(str(source), str(partial), parameters=parameters or {},
                                   kernel_name="python3", cwd=str(source.parent), progress_bar=False,
                                   execution_timeout=timeout, config=kernel_config())
    finally:
        if saved_stderr is not None:
            sys.stderr.flush()
            os.dup2(saved_stderr, 2)
            os.close(saved_stderr)
        if env_fast is not None:
            os.environ["AMD_FAST"] = env_fast
    os.replace(partial, output)
    return time.perf_counter() - start


def execute_changed(names: list[str]) -> int:
    """Execute (full size) exactly the chapters whose inputs changed; update the manifest."""
    manifest = read_manifest()
    chapters: dict[str, Any] = manifest.setdefault("chapters", {})
    plan = []
    for name in names:
        current = chapter_inputs(name)
        entry = chapters.get(name)
        reasons = stale_reasons(entry["inputs"] if entry else None, current)
        if not reasons and not (FULL_EXECUTED / f"{name}.ipynb").is_file():
            reasons = ["its executed copy is missing"]
        plan.append((name, current, reasons))
    todo = [p for p in plan if p[2]]
    if not todo:
        say(f"chapters: all {len(names)} up to date (inputs unchanged since their last execution)")
        return 0
    say(f"chapters: executing {len(todo)} of {len(names)} at full size "
        f"({len(names) - len(todo)} up to date)")
    for name, current, reasons in todo:
        shown = "; ".join(reasons[:3]) + (f"; and {len(reasons) - 3} more" if len(reasons) > 3 else "")
        say(f"  {name}: executing, because {shown} ...")
        chapters.pop(name, None)  # a failed run leaves no claim to be up to date
        write_atomic(MANIFEST, json.dumps(manifest, indent=1, sort_keys=True) + "\n")
        log = FULL_BUILD / "logs" / f"{name}.kernel.log"
        try:
            seconds = execute_notebook(ROOT / "notebooks" / f"{name}.ipynb",
                                       FULL_EXECUTED / f"{name}.ipynb", log=log)
        except Exception as exc:  # papermill's error names the cell and the traceback
            say(f"  {name}: FAILED\n{exc}")
            if log.is_file() and log.read_text(errors="replace").strip():
                say(f"  the kernel's messages ({rel(log)}):\n" + log.read_text(errors="replace")[-3000:])
            say(f"  (the partial notebook: {rel(FULL_EXECUTED / (name + '.partial.ipynb'))})")
            return 1
        say(f"  {name}: executed in {seconds:.0f} s")
        chapters[name] = {"inputs": current, "seconds": round(seconds, 1),
                          "executed_at": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        write_atomic(MANIFEST, json.dumps(manifest, indent=1, sort_keys=True) + "\n")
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


# ---------------------------------------------------------------------------------------------
# Sphinx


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


def stage_sources(stage: Path, executed: Path, names: list[str]) -> int:
    """The book's sources in ``stage``: book/, _toc.yml, executed notebooks, and _config.yml with
    execution switched off."""
    sync_tree(ROOT / "book", stage / "book")
    for name in names:
        sync_file(executed / f"{name}.ipynb", stage / "notebooks" / f"{name}.ipynb")
    stale = {p for p in (stage / "notebooks").glob("*.ipynb")} - {
        stage / "notebooks" / f"{n}.ipynb" for n in names}
    for path in stale:
        path.unlink()
    sync_file(ROOT / "_toc.yml", stage / "_toc.yml")
    config = (ROOT / "_config.yml").read_text(encoding="utf-8")
    config, n = re.subn(r"execute_notebooks:\s*\w+", 'execute_notebooks: "off"', config)
    if n != 1:
        say("error: _config.yml has no execute_notebooks setting to switch off")
        return 1
    target = stage / "_config.yml"
    if not target.is_file() or target.read_text(encoding="utf-8") != config:
        write_atomic(target, config)
    return 0


def jupyter_book(source: Path, output: Path) -> int:
    """``jupyter-book build -W`` of ``source`` into ``output/_build/html``, its output in a log."""
    exe = Path(sys.executable).with_name("jupyter-book")
    logs = output / "_build" / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    log = logs / "jupyter-book.log"
    cmd = [str(exe), "build", str(source), "--path-output", str(output), "-W", "--keep-going"]
    say("html: building the pages (Sphinx, warnings are errors) ...")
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
        say(f"html: FAILED after {seconds:.0f} s; the Sphinx log is {rel(log)}")
        say("\n".join(warnings[-40:]) if warnings else text[-4000:])
        return code
    say(f"html: done in {seconds:.0f} s")
    return 0


def finish(html: Path, glue: dict[str, Any], build_root: Path) -> None:
    write_atomic(build_root / GLUE_FILE, json.dumps(glue, indent=1, sort_keys=True) + "\n")
    say(f"glue: {len(glue['values'])} glued values of this build in {rel(build_root / GLUE_FILE)}")
    say(f"The book's pages are in {rel(html)}/ — open file://{(html / 'index.html').resolve()}")


def build_full() -> int:
    names = toc_notebooks()
    if execute_changed(names):
        return 1
    if stage_sources(FULL_SOURCE, FULL_EXECUTED, names):
        return 1
    if jupyter_book(FULL_SOURCE, ROOT):
        return 1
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
    if stage_sources(FAST_ROOT, EXECUTED, names):
        return 1
    if jupyter_book(FAST_ROOT, FAST_ROOT):
        return 1
    finish(FAST_ROOT / "_build" / "html", collect_glue(EXECUTED, names, "fast"), FAST_ROOT / "_build")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--full", action="store_true", help="execute changed chapters at full size, build _build/html")
    mode.add_argument("--fast", action="store_true", help="build artifacts/book-fast from artifacts/executed")
    args = parser.parse_args(argv)
    return build_full() if args.full else build_fast()


if __name__ == "__main__":
    sys.exit(main())
