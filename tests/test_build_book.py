"""``scripts/build_book.py``: a chapter's inputs, the re-execution of exactly the changed chapters,
and the glue collected from executed notebooks."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from script_modules import load_script

ROOT = Path(__file__).resolve().parent.parent


bb = load_script("build_book")


def _notebook(cells: list[str]) -> str:
    return json.dumps({"cells": [{"cell_type": "code", "metadata": {}, "source": c, "outputs": []}
                                 for c in cells], "metadata": {}, "nbformat": 4, "nbformat_minor": 5})


@pytest.fixture
def tree(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A small repository: a package ``amd`` with relative and function-level imports, data files,
    two chapters."""
    files = {
        "amd/__init__.py": "",
        "amd/a.py": "from .b import helper\n\ndef g():\n    import amd.sub.c\n    return helper()\n",
        "amd/b.py": "def helper():\n    return 1\n",
        "amd/sub/__init__.py": "",
        "amd/sub/c.py": "NAME = 'x.csv'\n",
        "amd/unused.py": "import amd.b\n",
        "amd/other.py": "TABLE = 'y.csv'\n",
        "data/x.csv": "1\n",
        "data/y.csv": "2\n",
        "data/z.csv": "3\n",
        "requirements.txt": "numpy==1\n",
        "notebooks/one.ipynb": _notebook(["%matplotlib inline\nimport os\nfrom amd.a import g", "g()"]),
        "notebooks/two.ipynb": _notebook(["from amd import other\n"]),
    }
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    monkeypatch.setattr(bb, "ROOT", tmp_path)
    monkeypatch.setattr(bb, "DATA", tmp_path / "data")
    monkeypatch.setattr(bb, "FULL_BUILD", tmp_path / "_build")
    monkeypatch.setattr(bb, "FULL_EXECUTED", tmp_path / "_build" / "executed")
    monkeypatch.setattr(bb, "MANIFEST", tmp_path / "_build" / "executed" / "manifest.json")
    return tmp_path


def test_inputs_follow_imports_transitively_and_name_the_data_read(tree: Path) -> None:
    assert sorted(bb.chapter_inputs("one")) == ["amd/__init__.py", "amd/a.py", "amd/b.py", "amd/sub/__init__.py",
                                                "amd/sub/c.py", "data/x.csv", "notebooks/one.ipynb",
                                                "requirements.txt"]
    assert sorted(bb.chapter_inputs("two")) == ["amd/__init__.py", "amd/other.py", "data/y.csv",
                                                "notebooks/two.ipynb", "requirements.txt"]


def test_stale_reasons_name_what_changed() -> None:
    assert bb.stale_reasons(None, {"a": "1"}) == ["never executed"]
    assert bb.stale_reasons({"a": "1", "b": "2"}, {"a": "1", "b": "2"}) == []
    assert bb.stale_reasons({"a": "1", "b": "2"}, {"a": "9", "c": "3"}) == [
        "a changed", "c is a new input", "b is no longer an input"]


def test_exactly_the_changed_chapters_execute_again(tree: Path, monkeypatch: pytest.MonkeyPatch,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    executed: list[str] = []

    def fake_execute(source: Path, output: Path, **options) -> float:
        executed.append(source.stem)
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text(source.read_text())
        return 0.1

    monkeypatch.setattr(bb, "execute_notebook", fake_execute)
    assert bb.execute_changed(["one", "two"]) == 0
    assert executed == ["one", "two"]
    assert bb.execute_changed(["one", "two"]) == 0
    assert executed == ["one", "two"]                       # nothing changed: nothing runs
    assert "all 2 up to date" in capsys.readouterr().out
    (tree / "amd/unused.py").write_text("# edited\n")       # imported by no chapter
    (tree / "data/z.csv").write_text("4\n")                 # read by no chapter
    assert bb.execute_changed(["one", "two"]) == 0
    assert executed == ["one", "two"]
    (tree / "amd/sub/c.py").write_text("NAME = 'x.csv'  # edited\n")   # one's, through a function
    assert bb.execute_changed(["one", "two"]) == 0
    assert executed == ["one", "two", "one"]
    assert "amd/sub/c.py changed" in capsys.readouterr().out
    (tree / "data/y.csv").write_text("5\n")
    (bb.FULL_EXECUTED / "one.ipynb").unlink()
    assert bb.execute_changed(["one", "two"]) == 0
    assert sorted(executed[3:]) == ["one", "two"]


def test_a_failed_execution_leaves_the_chapter_stale(tree: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def failing(source: Path, output: Path, **options) -> float:
        raise RuntimeError("cell 3 raised")

    monkeypatch.setattr(bb, "execute_notebook", failing)
    assert bb.execute_changed(["one"]) == 1
    assert "one" not in json.loads(bb.MANIFEST.read_text())["chapters"]


def _import_cell(path: Path) -> str:
    cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
    for i, cell in enumerate(cells):
        if cell["cell_type"] == "markdown" and "## Imports" in "".join(cell["source"]):
            return "".join(next(c for c in cells[i + 1:] if c["cell_type"] == "code")["source"])
    raise AssertionError(f"{path.name} has no Imports cell")


#: One fresh interpreter imports the third-party modules of every Imports cell (none imports amd),
#: then forks a child per chapter that runs that chapter's Imports cell and reports the package's
#: modules it loaded: each child starts with no module of amd, like a fresh interpreter per chapter,
#: without paying numpy, pandas, matplotlib and IPython's start-up once per chapter.
_PROBE = r"""
import ast, importlib, json, os, sys, traceback
cells = json.loads(sys.stdin.read())
for source in cells.values():
    for node in ast.walk(ast.parse(source)):
        names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                 else [node.module] if isinstance(node, ast.ImportFrom) and node.module and not node.level else [])
        for name in names:
            if name.split(".")[0] != "amd":
                importlib.import_module(name)
assert not any(n == "amd" or n.startswith("amd.") for n in sys.modules), "a third-party module imported amd"
report = {}
for name, source in cells.items():
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(read)
        try:
            exec(compile(source, name, "exec"), {"__name__": "__main__"})
            out = {"loaded": sorted(getattr(m, "__file__", None) or "" for n, m in list(sys.modules.items())
                                    if n == "amd" or n.startswith("amd."))}
        except BaseException:
            out = {"error": traceback.format_exc()}
        with os.fdopen(write, "w") as fh:
            json.dump(out, fh)
        os._exit(0)
    os.close(write)
    with os.fdopen(read) as fh:
        text = fh.read()
    os.waitpid(pid, 0)
    report[name] = json.loads(text) if text else {"error": "the probe died"}
print(json.dumps(report))
"""


def test_static_inputs_cover_the_modules_each_chapter_loads() -> None:
    """Every module of the package that a chapter's imports load (sys.modules after running its
    Imports cell in an interpreter that has loaded no module of amd, see :data:`_PROBE`) is among
    the inputs the build hashes for that chapter."""
    notebooks = sorted((ROOT / "notebooks").glob("*.ipynb"))
    env = {"MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    cells = {path.stem: _import_cell(path) for path in notebooks}
    probe = subprocess.run([sys.executable, "-c", _PROBE], input=json.dumps(cells), cwd=ROOT / "notebooks",
                           env=env, text=True, capture_output=True, timeout=300)
    assert probe.returncode == 0, probe.stderr[-3000:]
    report = json.loads(probe.stdout.splitlines()[-1])
    problems = []
    for path in notebooks:
        result = report[path.stem]
        if "error" in result:
            problems.append(f"{path.stem}: the Imports cell failed:\n{result['error'][-1500:]}")
            continue
        loaded = {Path(f).resolve().relative_to(ROOT).as_posix() for f in result["loaded"] if f}
        missing = sorted(loaded - set(bb.chapter_inputs(path.stem)))
        if not loaded:
            problems.append(f"{path.stem}: the probe loaded no module of the package")
        elif missing:
            problems.append(f"{path.stem}: loaded but not hashed: {missing}")
    assert len(notebooks) >= 8 and not problems, "\n".join(problems)


def test_glue_values_are_read_back_as_python_values(tmp_path: Path) -> None:
    def glue_output(name: str, text: str) -> dict:
        prefix = "application/papermill.record/"
        return {"output_type": "display_data", "data": {prefix + "text/plain": text},
                "metadata": {"scrapbook": {"name": name, "mime_prefix": prefix}}}

    nb = {"cells": [{"cell_type": "code", "source": "", "metadata": {},
                     "outputs": [glue_output("n", "361"), glue_output("x", "np.float64(0.25)"),
                                 glue_output("s", "'yes'"), glue_output("t", "D = 5, 25 %"),
                                 {"output_type": "stream", "name": "stdout", "text": "hi"}]}]}
    (tmp_path / "a.ipynb").write_text(json.dumps(nb))
    glue = bb.collect_glue(tmp_path, ["a"], "fast")
    assert glue["values"] == {"n": 361, "x": 0.25, "s": "yes", "t": "D = 5, 25 %"}
    (tmp_path / "b.ipynb").write_text(json.dumps(nb))
    with pytest.raises(ValueError, match="glued by both"):
        bb.collect_glue(tmp_path, ["a", "b"], "fast")


def test_the_second_pytest_run_collects_every_module_that_reads_the_built_book() -> None:
    """``make test`` runs the tests marked ``built_book`` after the FAST build, collecting only the
    modules the Makefile's ``BOOK_TESTS`` names: a module with such tests left out would never run."""
    root = Path(__file__).resolve().parents[1]
    line = next(l for l in (root / "Makefile").read_text(encoding="utf-8").splitlines()
                if l.startswith("BOOK_TESTS"))
    listed = set(line.split("=", 1)[1].split())
    marked = {f"tests/{p.name}" for p in (root / "tests").glob("test_*.py")
              if p.name != Path(__file__).name and "mark.built_book" in p.read_text(encoding="utf-8")}
    assert marked and listed == marked
