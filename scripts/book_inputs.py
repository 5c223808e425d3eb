"""What a chapter of the book reads — its *inputs* — and the digest of its code (``scripts/build_book.py``).

Used by ``scripts/build_book.py`` (which re-exports these names) and, through it,
``scripts/readme_results.py``; it is not a command of its own.

A chapter's inputs are the notebook's code cells; every module of the ``amd`` package it imports,
followed transitively through the package's own imports (:func:`amd_dependencies`, a static analysis
of the code cells and the modules: imports inside functions count too, so the set errs on the large
side); every file of ``data/`` whose name appears in the notebook or one of those modules; and
``requirements.txt``. :func:`chapter_inputs` gives them with the SHA-256 of what decides a result
in each (:func:`_code_text`: a module's syntax tree without docstrings, comments and layout).
What the analysis finds in a module's text is kept by the text's SHA-256 in
``_build/source-analysis.json`` (:func:`_analysis`), so that an unchanged rebuild parses no module
again.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import json
import warnings
from pathlib import Path
from typing import Any, Iterable

from amd.core.atomic import atomic_write

PACKAGE = "amd"
ENVIRONMENT_FILES = ("requirements.txt",)


def set_root(root: Path) -> None:
    """Read the repository at ``root`` (``ROOT``; its ``DATA``; the analysis cache in ``FULL_BUILD``)."""
    global ROOT, DATA, FULL_BUILD
    ROOT = Path(root).resolve()
    DATA = ROOT / "data"
    FULL_BUILD = ROOT / "_build"


set_root(Path(__file__).resolve().parent.parent)


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (:func:`amd.core.atomic.atomic_write`)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path, "w") as f:
        f.write(text)


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def rel(path: Path) -> str:
    return path.resolve().relative_to(ROOT).as_posix()


def _source(cell: dict[str, Any]) -> str:
    return "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]


def code_cells(notebook: Path) -> list[str]:
    cells = json.loads(notebook.read_text(encoding="utf-8"))["cells"]
    return [_source(c) for c in cells if c["cell_type"] == "code"]


def notebook_code_sha(notebook: Path) -> str:
    """SHA-256 of what executing the notebook depends on: its code cells and their tags (its
    markdown cells only need copying into the executed copy, :func:`refresh_prose`)."""
    cells = json.loads(notebook.read_text(encoding="utf-8"))["cells"]
    code = [[_source(c), sorted(c.get("metadata", {}).get("tags", []))] for c in cells if c["cell_type"] == "code"]
    return hashlib.sha256(json.dumps(code).encode()).hexdigest()


def _parse(source: str) -> ast.AST | None:
    # IPython magics and shell escapes are not Python: blank them out before parsing.
    lines = ["" if line.lstrip().startswith(("%", "!")) else line for line in source.splitlines()]
    try:
        return _quiet_parse("\n".join(lines))
    except SyntaxError:
        return None


def _quiet_parse(text: str) -> ast.AST:
    """``ast.parse`` without the warnings of the compiler (an invalid escape in a module is the
    module's to fix; the build only reads its imports, and prints no warning lines)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", (SyntaxWarning, DeprecationWarning))
        return ast.parse(text)


def _statements(tree: ast.AST) -> Iterable[ast.AST]:
    """Every statement of ``tree``, at any depth (an import is a statement: the walk need not enter
    expressions, which are most of a module's nodes)."""
    todo = [tree]
    while todo:
        node = todo.pop()
        yield node
        for name in ("body", "orelse", "finalbody", "handlers", "cases"):
            todo.extend(getattr(node, name, None) or ())


def _imported_names(tree: ast.AST, module: str | None = None, is_package: bool = False) -> set[str]:
    """Dotted names an AST imports: ``import a.b`` gives ``a.b``; ``from a import b`` gives ``a`` and
    ``a.b`` (``b`` may be a submodule). Relative imports are resolved against ``module``."""
    names: set[str] = set()
    for node in _statements(tree):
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


def _package_modules() -> dict[str, Path]:
    """:func:`module_file` of every module of the package, by name (one listing of its folder
    instead of a few file checks per name imported)."""
    found: dict[str, Path] = {}
    for path in sorted((ROOT / PACKAGE).rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        if all(p.isidentifier() for p in name.split(".")) and module_file(name) == path:
            found[name] = path
    return found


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
    modules = _package_modules()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        parts = name.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]  # parent packages
        path = modules.get(name)
        if path is None or path in files:
            continue
        files.add(path)
        todo += _module_imports(path.read_text(encoding="utf-8"), name, path.name == "__init__.py")
    return files


@functools.lru_cache(maxsize=4096)
def _module_imports(text: str, name: str, is_package: bool) -> list[str]:
    """:func:`_imported_names` of a module's source, parsed once per text (every chapter imports
    most of the same modules) and kept in the :func:`_analysis` cache (an unchanged rebuild parses
    none)."""
    key = f"imports\0{name}\0{is_package}\0{hashlib.sha256(text.encode()).hexdigest()}"
    cache = _analysis()
    if key not in cache:
        tree = _parse(text)
        _remember(key, [] if tree is None else sorted(_imported_names(tree, name, is_package)))
    return list(cache[key])


#: Of :func:`_analysis`: where the cache of this root is, and its entries (per root: tests build
#: other trees).
_ANALYSES: dict[Path, dict[str, Any]] = {}
_DIRTY: set[Path] = set()


def _analysis_file() -> Path:
    return FULL_BUILD / "source-analysis.json"


@functools.cache
def _analysis_version() -> str:
    """The analysis cache belongs to this script: any change to it starts the cache afresh."""
    return hashlib.sha256(Path(__file__).read_bytes()).hexdigest()


def _analysis() -> dict[str, Any]:
    """What the static analysis found per module text (its imports, its syntax digest), by the
    text's SHA-256, in ``_build/source-analysis.json``: the same text gives the same answer, so the
    cache is never stale, only incomplete. (Parsing the package's modules is most of an unchanged
    rebuild's time, and ``scripts/readme_results.py`` needs them again.)"""
    path = _analysis_file()
    if path not in _ANALYSES:
        entries: dict[str, Any] = {}
        try:
            stored = json.loads(path.read_text(encoding="utf-8"))
            if stored.get("version") == _analysis_version():
                entries = dict(stored["entries"])
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            pass
        _ANALYSES[path] = entries
    return _ANALYSES[path]


def _remember(key: str, value: Any) -> None:
    _analysis()[key] = value
    _DIRTY.add(_analysis_file())


def save_analysis() -> None:
    """Write the analysis cache of this root if it grew (atomically: several builds' children may
    write it at once; each writes a correct cache)."""
    path = _analysis_file()
    if path in _DIRTY and path.parent.is_dir():
        write_atomic(path, json.dumps({"version": _analysis_version(), "entries": _ANALYSES[path]},
                                      sort_keys=True) + "\n")
    _DIRTY.discard(path)


def data_dependencies(texts: Iterable[str]) -> set[Path]:
    """The files of ``data/`` whose name appears in one of ``texts``."""
    texts = list(texts)
    return {p for p in sorted(DATA.glob("*")) if p.is_file() and any(p.name in t for t in texts)}


def chapter_inputs(name: str) -> dict[str, str]:
    """``{path relative to the repository: SHA-256}`` of every input of chapter ``name``: of a module's
    syntax tree without docstrings (:func:`_code_text`: a docstring, a comment or the layout changes
    no number, so editing one executes no chapter), of the notebook's code cells, of any other file."""
    notebook = ROOT / "notebooks" / f"{name}.ipynb"
    cells = code_cells(notebook)
    modules = amd_dependencies(cells)
    texts = [notebook.read_text(encoding="utf-8")] + [m.read_text(encoding="utf-8") for m in modules]
    files = {notebook, *modules, *data_dependencies(texts)}
    files |= {ROOT / f for f in ENVIRONMENT_FILES if (ROOT / f).is_file()}
    save_analysis()
    return {rel(f): _code_text(f) for f in sorted(files)}


def _code_text(path: Path) -> str:
    """What decides a result in ``path``: a module's syntax tree without docstrings (comments,
    layout and docstrings change no number), a notebook's code cells, any other file itself."""
    if path.suffix == ".ipynb":
        return notebook_code_sha(path)
    if path.suffix != ".py":
        return sha256(path)
    return _syntax_digest(path.read_text(encoding="utf-8"))


@functools.lru_cache(maxsize=4096)
def _syntax_digest(text: str) -> str:
    """SHA-256 of a module's syntax tree without docstrings (once per text; kept in the
    :func:`_analysis` cache)."""
    key = f"syntax\0{hashlib.sha256(text.encode()).hexdigest()}"
    cache = _analysis()
    if key not in cache:
        _remember(key, _syntax_tree_digest(text))
    return cache[key]


def _syntax_tree_digest(text: str) -> str:
    tree = _quiet_parse(text)
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and body
                and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            node.body = body[1:] or [ast.Pass()]
    return hashlib.sha256(ast.dump(tree).encode()).hexdigest()


def code_digest(inputs: Iterable[str]) -> str:
    """The digest of the code a chapter's results come from (the files ``inputs``, relative to the
    repository, read now; see :func:`_code_text`): ``book/results.json`` keeps it per chapter, and
    ``scripts/readme_results.py`` marks a chapter whose digest changed since as stale."""
    h = hashlib.sha256()
    for name in sorted(inputs):
        path = ROOT / name
        h.update(f"{name}\0{_code_text(path) if path.is_file() else 'missing'}\0".encode())
    save_analysis()
    return h.hexdigest()[:16]


def stale_reasons(recorded: dict[str, str] | None, current: dict[str, str]) -> list[str]:
    """Why a chapter must be executed again (empty: it is up to date)."""
    if recorded is None:
        return ["never executed"]
    changed = sorted(k for k in current if k in recorded and recorded[k] != current[k])
    added = sorted(k for k in current if k not in recorded)
    removed = sorted(k for k in recorded if k not in current)
    return ([f"{k} changed" for k in changed] + [f"{k} is a new input" for k in added]
            + [f"{k} is no longer an input" for k in removed])
