"""``scripts/build_book.py``: a chapter's inputs, the re-execution of exactly the changed chapters,
and the glue collected from executed notebooks."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from script_modules import load_script

ROOT = Path(__file__).resolve().parents[2]


bb = load_script("build_book")
bi = bb.bi  # what a chapter reads (scripts/book_inputs.py), as the build imported it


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
    for module in (bb, bi):
        monkeypatch.setattr(module, "ROOT", tmp_path)
        monkeypatch.setattr(module, "DATA", tmp_path / "data")
        monkeypatch.setattr(module, "FULL_BUILD", tmp_path / "_build")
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


def _fake_task(log: list[str], seconds: float = 0.0):
    """A stand-in for :func:`book_execute.run_chapter`: copies the notebook, as if executed."""

    def task(script: str, root: str, name: str, expect: str, env: dict) -> dict:
        log.append(name)
        start = time.time()
        time.sleep(seconds)
        text = (Path(root) / "notebooks" / f"{name}.ipynb").read_text()
        return {"ok": True, "notebook": text, "log": "", "code": 0, "start": start, "end": time.time(),
                "host": "here"}

    return task


def test_exactly_the_changed_chapters_execute_again(tree: Path, monkeypatch: pytest.MonkeyPatch,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    executed: list[str] = []
    monkeypatch.setattr(bb.bx, "run_chapter", _fake_task(executed))
    assert bb.execute_changed(["one", "two"], jobs=1) == 0
    assert executed == ["two", "one"]                       # no times known: later chapters first
    executed.sort()
    assert bb.execute_changed(["one", "two"]) == 0
    assert executed == ["one", "two"]                       # nothing changed: nothing runs
    assert "all 2 up to date" in capsys.readouterr().out
    (tree / "amd/unused.py").write_text("# edited\n")       # imported by no chapter
    (tree / "data/z.csv").write_text("4\n")                 # read by no chapter
    assert bb.execute_changed(["one", "two"]) == 0
    assert executed == ["one", "two"]
    (tree / "amd/sub/c.py").write_text("NAME = 'x.csv'  # edited\n")   # a comment: nothing runs
    assert bb.execute_changed(["one", "two"]) == 0
    assert executed == ["one", "two"]
    (tree / "amd/sub/c.py").write_text("NAME = 'x.csv'\nSIZE = 2\n")   # one's code, through a function
    assert bb.execute_changed(["one", "two"]) == 0
    assert executed == ["one", "two", "one"]
    assert "amd/sub/c.py changed" in capsys.readouterr().out
    (tree / "data/y.csv").write_text("5\n")
    (bb.FULL_EXECUTED / "one.ipynb").unlink()
    assert bb.execute_changed(["one", "two"]) == 0
    assert sorted(executed[3:]) == ["one", "two"]


def test_a_prose_change_refreshes_the_executed_copy_without_executing(tree: Path, monkeypatch: pytest.MonkeyPatch,
                                                                      capsys: pytest.CaptureFixture[str]) -> None:
    executed: list[str] = []
    monkeypatch.setattr(bb.bx, "run_chapter", _fake_task(executed))
    path = tree / "notebooks" / "one.ipynb"
    nb = json.loads(path.read_text())
    nb["cells"].insert(1, {"cell_type": "markdown", "metadata": {}, "source": "Old prose."})
    path.write_text(json.dumps(nb))
    assert bb.execute_changed(["one"]) == 0
    copy = bb.FULL_EXECUTED / "one.ipynb"
    done = json.loads(copy.read_text())
    done["cells"][0]["outputs"] = [{"output_type": "stream", "name": "stdout", "text": "ran"}]
    copy.write_text(json.dumps(done))
    nb["cells"][1]["source"] = "New prose."
    nb["cells"].append({"cell_type": "markdown", "metadata": {}, "source": "More."})
    path.write_text(json.dumps(nb))
    assert bb.execute_changed(["one"]) == 0
    assert executed == ["one"] and "prose updated" in capsys.readouterr().out
    cells = json.loads(copy.read_text())["cells"]
    assert [bb._source(c) for c in cells if c["cell_type"] == "markdown"] == ["New prose.", "More."]
    assert cells[0]["outputs"][0]["text"] == "ran"                   # the outputs stay
    assert bb.execute_changed(["one"]) == 0 and "prose updated" not in capsys.readouterr().out
    nb["cells"][0]["source"] += "\nx = 1"                           # a code change executes
    path.write_text(json.dumps(nb))
    assert bb.execute_changed(["one"]) == 0
    assert executed == ["one", "one"]


def test_chapters_run_jobs_at_a_time_longest_first_and_the_schedule_is_kept(
        tree: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    for name in ("three", "four"):
        (tree / "notebooks" / f"{name}.ipynb").write_text(_notebook(["import os\n"]))
    names = ["one", "two", "three", "four"]
    bb.MANIFEST.parent.mkdir(parents=True)
    bb.MANIFEST.write_text(json.dumps({"chapters": {}, "seconds": {"three": 50.0}}))
    (tree / "book").mkdir()
    (tree / "book" / "results.json").write_text(json.dumps({"chapters": {"two": {"seconds": 9.0}}}))
    executed: list[str] = []
    monkeypatch.setattr(bb.bx, "run_chapter", _fake_task(executed, seconds=0.3))
    assert bb.execute_changed(names, jobs=2) == 0
    assert executed[:2] == ["three", "two"]  # the longest first: by the last time here, else the committed one
    manifest = json.loads(bb.MANIFEST.read_text())
    chapters = manifest["chapters"]
    assert chapters["three"]["beside"] and chapters["three"]["job"] != chapters["two"]["job"]
    assert {c["job"] for c in chapters.values()} == {1, 2}
    assert all(name in chapters[b]["beside"] for name in names for b in chapters[name]["beside"])
    assert manifest["last_build"]["jobs"] == 2 and sorted(manifest["last_build"]["executed"]) == sorted(names)
    out = capsys.readouterr().out
    assert "2 at a time" in out and "job 1:" in out and "job 2:" in out and "which ran together" in out


def test_a_failed_execution_leaves_the_chapter_stale_and_starts_no_other(
        tree: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    started: list[str] = []

    def failing(script: str, root: str, name: str, expect: str, env: dict) -> dict:
        started.append(name)
        return {"ok": False, "notebook": None, "log": "cell 3 raised", "code": 1, "start": 0.0, "end": 1.0,
                "host": "here"}

    monkeypatch.setattr(bb.bx, "run_chapter", failing)
    assert bb.execute_changed(["one", "two"], jobs=1) == 1
    assert started == ["two"]                               # the first to start failed: no other starts
    assert "two" not in json.loads(bb.MANIFEST.read_text())["chapters"]
    assert "cell 3 raised" in (bb.FULL_BUILD / "logs" / "two.log").read_text()


def _plain_tree(root: Path) -> list[str]:
    """Two chapters that import nothing of the package, each sleeping a little."""
    (root / "data").mkdir(parents=True)
    for name in ("alpha", "beta"):
        # a chapter that autosaves a session where Chapter 7's panel does (amd.teaching.store.sessions_dir)
        nb = json.loads(_notebook(["import os, pathlib, time, platformdirs\ntime.sleep(1)\nvalue = 6 * 7\n"
                                   "folder = pathlib.Path(os.environ.get('AMD_SESSIONS_DIR')\n"
                                   "                      or platformdirs.user_data_path('amd') / 'sessions')\n"
                                   "folder.mkdir(parents=True, exist_ok=True)\n"
                                   "(folder / 'session-of-the-chapter.npz').write_bytes(b'')", "print(value)"]))
        nb["metadata"] = {"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}}
        (root / "notebooks").mkdir(exist_ok=True)
        (root / "notebooks" / f"{name}.ipynb").write_text(json.dumps(nb))
    return ["alpha", "beta"]


def _executed_output(path: Path) -> str:
    cells = json.loads(path.read_text())["cells"]
    return "".join("".join(o.get("text", "")) for o in cells[1]["outputs"])


@pytest.mark.notebook
def test_chapters_execute_in_child_interpreters_at_the_same_time(tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """The real path: each chapter in a fresh interpreter and kernel, two at once; a session a
    chapter saves goes to a folder of the build's, neither the sessions folder the environment names
    nor the reader's own."""
    names = _plain_tree(tmp_path)
    readers = tmp_path / "readers-sessions"
    monkeypatch.setenv("AMD_SESSIONS_DIR", str(readers))
    home = tmp_path / "readers-home"
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.delenv("XDG_DATA_HOME", raising=False)
    root = bb.ROOT
    try:
        bb.set_root(tmp_path)
        assert bb.execute_changed(names, jobs=2) == 0
    finally:
        bb.set_root(root)
    manifest = json.loads((tmp_path / "_build" / "executed" / "manifest.json").read_text())
    assert manifest["chapters"]["alpha"]["beside"] == ["beta"]
    assert all(_executed_output(tmp_path / "_build" / "executed" / f"{n}.ipynb") == "42\n" for n in names)
    assert not readers.exists() or not any(readers.iterdir())
    assert not home.exists()


@pytest.mark.notebook
def test_the_build_runs_its_chapters_on_a_dask_cluster(tmp_path: Path) -> None:
    """``--scheduler``: the chapters are tasks of a cluster started separately (here a LocalCluster)."""
    distributed = pytest.importorskip("distributed")
    names = _plain_tree(tmp_path)
    root = bb.ROOT
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        try:
            bb.set_root(tmp_path)
            assert bb.execute_changed(names, jobs=2, scheduler=cluster.scheduler_address) == 0
        finally:
            bb.set_root(root)
    manifest = json.loads((tmp_path / "_build" / "executed" / "manifest.json").read_text())
    assert manifest["last_build"]["scheduler"] == cluster.scheduler_address
    assert all(_executed_output(tmp_path / "_build" / "executed" / f"{n}.ipynb") == "42\n" for n in names)


def test_a_child_refuses_inputs_other_than_planned(tree: Path) -> None:
    assert bb.execute_one("two", tree / "out.ipynb", "not-the-digest") == 3
    assert not (tree / "out.ipynb").exists()


def test_the_code_digest_ignores_comments_and_docstrings_not_code(tree: Path) -> None:
    inputs = list(bb.chapter_inputs("one"))
    before = bb.code_digest(inputs)
    (tree / "amd/b.py").write_text('"""Helpers."""\n\ndef helper():\n    """One."""\n    return 1  # one\n')
    assert bb.code_digest(inputs) == before
    (tree / "amd/b.py").write_text("def helper():\n    return 2\n")
    assert bb.code_digest(inputs) != before


def test_a_docstring_a_comment_or_the_layout_executes_no_chapter_code_and_data_do(tree: Path) -> None:
    before = bb.chapter_inputs("one")
    (tree / "amd/b.py").write_text('"""Helpers."""\n\n\ndef helper():\n    """One."""\n    return 1  # one\n')
    assert bb.stale_reasons(before, bb.chapter_inputs("one")) == []
    (tree / "amd/b.py").write_text("def helper():\n    return 2\n")
    assert bb.stale_reasons(before, bb.chapter_inputs("one")) == ["amd/b.py changed"]
    (tree / "amd/b.py").write_text("def helper():\n    return 1\n")
    (tree / "data/x.csv").write_text("1 \n")  # a data file is read as it is: any byte counts
    assert bb.stale_reasons(before, bb.chapter_inputs("one")) == ["data/x.csv changed"]


def _forget_analyses() -> None:
    """This process's memory of the static analysis (what a new build process starts without)."""
    bi._module_imports.cache_clear()
    bi._syntax_digest.cache_clear()
    bi._ANALYSES.clear()


def test_the_stored_source_analysis_is_a_shortcut_that_changes_no_answer(tree: Path, monkeypatch: pytest.MonkeyPatch
                                                                         ) -> None:
    """A build keeps what the static analysis found per module text (imports, syntax digest) in
    ``_build/source-analysis.json`` by the text's SHA-256: the next build process analyses no
    unchanged module again and gets the same inputs and digests; an edited module is analysed anew;
    a cache of another version of the script or an unreadable one is ignored."""
    (tree / "_build").mkdir()
    _forget_analyses()
    fresh = {n: bb.chapter_inputs(n) for n in ("one", "two")}
    digests = {n: bb.code_digest(list(i)) for n, i in fresh.items()}
    assert json.loads((tree / "_build" / "source-analysis.json").read_text())["entries"]
    _forget_analyses()
    parsed: list[str] = []
    parse = bi._parse
    with monkeypatch.context() as m:
        m.setattr(bi, "_syntax_tree_digest", lambda text: pytest.fail("an unchanged module was analysed again"))
        m.setattr(bi, "_parse", lambda source: parsed.append(source) or parse(source))
        assert {n: bb.chapter_inputs(n) for n in fresh} == fresh
        assert {n: bb.code_digest(list(i)) for n, i in fresh.items()} == digests
    modules = {p.read_text() for p in (tree / "amd").rglob("*.py")}
    assert parsed and not modules & set(parsed)  # only the notebooks' cells were parsed
    (tree / "amd/b.py").write_text("import amd.other\n\ndef helper():\n    return 2\n")
    assert "amd/other.py" in bb.chapter_inputs("one") and bb.code_digest(list(fresh["one"])) != digests["one"]
    (tree / "amd/b.py").write_text("def helper():\n    return 1\n")
    for stored in ("{truncated", json.dumps({"version": "another", "entries": {k: "x" for k in json.loads(
            (tree / "_build" / "source-analysis.json").read_text())["entries"]}})):
        (tree / "_build" / "source-analysis.json").write_text(stored)
        _forget_analyses()
        assert {n: bb.chapter_inputs(n) for n in fresh} == fresh
        assert {n: bb.code_digest(list(i)) for n, i in fresh.items()} == digests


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
    root = Path(__file__).resolve().parents[2]
    line = next(l for l in (root / "Makefile").read_text(encoding="utf-8").splitlines()
                if l.startswith("BOOK_TESTS"))
    listed = set(line.split("=", 1)[1].split())
    marked = {p.relative_to(root).as_posix() for p in (root / "tests").rglob("test_*.py")
              if p.name != Path(__file__).name and "mark.built_book" in p.read_text(encoding="utf-8")}
    assert marked and listed == marked


def test_the_html_is_up_to_date_only_for_the_sources_it_was_built_from(tmp_path: Path) -> None:
    stage, html = tmp_path / "source", tmp_path / "html"
    (stage / "book").mkdir(parents=True)
    (stage / "book" / "intro.md").write_text("# Intro\n")
    (stage / "_build").mkdir()
    html.mkdir()
    assert not bb.bh.up_to_date(stage, html)                  # never built
    (html / "index.html").write_text("<html></html>")
    bb.bh.mark_built(stage, html)
    assert bb.bh.up_to_date(stage, html)
    (stage / "_build" / "anything").write_text("outputs of the build do not count")
    assert bb.bh.up_to_date(stage, html)
    (stage / "book" / "intro.md").write_text("# Intro, edited\n")
    assert not bb.bh.up_to_date(stage, html)


@pytest.mark.notebook
def test_the_chapters_sweeps_go_to_one_cluster_that_the_build_starts(tmp_path: Path) -> None:
    """Without ``--scheduler`` the build starts one LocalCluster; every chapter's kernel sees its
    address as ``AMD_SCHEDULER`` and maps its sweeps there (here: two chapters, one address)."""
    names = ["alpha", "beta"]
    (tmp_path / "data").mkdir()
    (tmp_path / "notebooks").mkdir()
    probe = ("import os\nfrom amd.results.engine import Engine\n"
             "engine = Engine(os.environ['AMD_SCHEDULER'], cache=False)\n"
             "print(os.environ['AMD_SCHEDULER'], engine.map(dict, [dict(x=1), dict(x=2)]))\nengine.close()")
    for name in names:
        nb = json.loads(_notebook([probe]))
        nb["metadata"] = {"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}}
        (tmp_path / "notebooks" / f"{name}.ipynb").write_text(json.dumps(nb))
    root = bb.ROOT
    try:
        bb.set_root(tmp_path)
        assert bb.execute_changed(names, jobs=2, sweeps_cluster=True) == 0
    finally:
        bb.set_root(root)
    printed = [json.loads((tmp_path / "_build" / "executed" / f"{n}.ipynb").read_text())["cells"][0]["outputs"]
               for n in names]
    lines = ["".join("".join(o.get("text", "")) for o in outs).strip() for outs in printed]
    assert all(line.endswith("[{'x': 1}, {'x': 2}]") and line.startswith("tcp://") for line in lines)
    assert len({line.split()[0] for line in lines}) == 1


def test_each_chapter_gives_its_sweeps_its_last_time_as_their_priority() -> None:
    """The longest chapters' sweeps first on the shared cluster: a chapter's kernel sees its last
    time in seconds as ``AMD_PRIORITY`` (amd.results.engine.task_priority)."""
    seen: dict[str, str] = {}

    def task(script: str, root: str, name: str, expect: str, env: dict) -> dict:
        seen[name] = env["AMD_PRIORITY"]
        now = time.time()
        return {"ok": True, "notebook": "{}", "log": "", "code": 0, "start": now, "end": now, "host": "here"}

    chapters = [bb.bx.Chapter("short", "x", 12.4), bb.bx.Chapter("long", "y", 700.6), bb.bx.Chapter("new", "z")]
    bb.bx.run_all(chapters, "script", "root", 2, task=task)
    assert seen == {"long": "701", "short": "12", "new": "0"}


def test_the_loops_compile_again_only_when_a_cache_index_is_missing_or_older_than_its_module(tmp_path: Path) -> None:
    bx = bb.bx
    kernels = tmp_path / "amd" / "sub" / "_kernels.py"
    kernels.parent.mkdir(parents=True)
    kernels.write_text("from amd.core.compiled import compiled\n\n\n@compiled\ndef _one(x):\n    pass\n\n\n"
                       "@compiled(inlined=('_h',))\ndef _two(x):\n    pass\n")
    (tmp_path / "amd" / "plain.py").write_text("X = 1  # no @compiled loop here\n")
    cache = kernels.parent / "__pycache__"
    cache.mkdir()
    tag = f"py{sys.version_info.major}{sys.version_info.minor}.nbi"
    assert not bx.kernels_cached(tmp_path / "amd")  # nothing compiled yet
    (cache / f"_kernels._one-4.{tag}").write_bytes(b"")
    assert not bx.kernels_cached(tmp_path / "amd")  # _two (decorated at line 9) not yet
    (cache / f"_kernels._two-9.{tag}").write_bytes(b"")
    assert bx.kernels_cached(tmp_path / "amd")
    later = time.time() + 10
    os.utime(kernels, (later, later))  # the module edited after its loops were compiled
    assert not bx.kernels_cached(tmp_path / "amd")
    for index in cache.iterdir():
        os.utime(index, (later + 1, later + 1))
    assert bx.kernels_cached(tmp_path / "amd")
    if bx.kernels_cached():  # this checkout's loops: no child starts
        assert bx.start_compiling() == []


_POWERS = """
import math, numpy as np
x = np.random.default_rng(0).random(20_000) * 10
exact = np.array([math.pow(v, 0.5) for v in x])
print(int(np.sum(np.power(x, np.full(x.shape, 0.5)) != exact)))
"""


def test_the_chapters_interpreters_compute_numpys_powers_as_the_c_library_does() -> None:
    """A chapter's kernel, started by the build with the environment the build sets, runs NumPy's AVX2
    loops, whose ``power`` is the C library's ``pow`` of each element, also on a processor with AVX-512,
    where NumPy's own AVX-512 loops differ in about one element in twenty (``book/architecture.md``:
    the same numbers on every x86-64 machine)."""
    env = {k: v for k, v in os.environ.items() if k != "NPY_DISABLE_CPU_FEATURES"}
    child = ("import subprocess, sys; sys.path.insert(0, 'scripts'); import build_book; "
             f"sys.exit(subprocess.run([sys.executable, '-c', {_POWERS!r}]).returncode)")
    out = subprocess.run([sys.executable, "-c", child], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-1] == "0", out.stdout


def test_the_virtualenvs_kernel_computes_numpys_powers_as_the_c_library_does_when_started_by_hand(
        tmp_path: Path) -> None:
    """A kernel started from the virtualenv's kernel spec, as a JupyterLab or Voila started by hand starts
    it (an environment without the build's setting), runs NumPy's AVX2 loops too: the Makefile writes the
    setting into the spec on a processor with AVX-512 (``KERNEL_ENV``)."""
    from jupyter_client.kernelspec import KernelSpecManager
    from jupyter_client.manager import KernelManager

    specs = KernelSpecManager(kernel_dirs=[os.path.join(sys.prefix, "share", "jupyter", "kernels")])
    if "python3" not in specs.find_kernel_specs():
        pytest.skip(f"no python3 kernel spec in {sys.prefix} (the Makefile installs it)")
    env = {k: v for k, v in os.environ.items() if k != "NPY_DISABLE_CPU_FEATURES"}
    manager = KernelManager(kernel_name="python3", kernel_spec_manager=specs, transport="ipc",
                            ip=str(tmp_path / "kernel"))  # sockets in a folder of the test's: nothing on TCP
    manager.start_kernel(env=env)
    try:
        client = manager.client()
        client.start_channels()
        client.wait_for_ready(timeout=60)
        printed: list[str] = []
        reply = client.execute_interactive(
            _POWERS, timeout=60,
            output_hook=lambda m: printed.append(m["content"].get("text", "")) if m["msg_type"] == "stream" else None)
        client.stop_channels()
    finally:
        manager.shutdown_kernel(now=True)
    assert reply["content"]["status"] == "ok", reply["content"]
    assert "".join(printed).split()[-1] == "0", (
        f"{printed}: the kernel spec lacks NPY_DISABLE_CPU_FEATURES (a virtualenv made before the Makefile wrote "
        "it: rm .venv/.installed; make test installs the spec again)")


def test_a_chapter_runs_in_a_new_readers_home(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``reader_home``: a chapter's panels save in the new home's sessions folder and show it as a
    reader's panel would, never the reader's own folder nor one named by the environment; afterwards
    the environment is as it was."""
    from amd.teaching.store import SESSIONS_DIR_ENV, sessions_dir, shown_path

    monkeypatch.setenv(SESSIONS_DIR_ENV, str(tmp_path / "elsewhere"))
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    before = dict(os.environ)
    home = tmp_path / "home"
    home.mkdir()
    with bb.reader_home(str(home)):
        folder = sessions_dir()
        assert folder.is_relative_to(home) and folder.is_dir()
        if sys.platform.startswith("linux"):
            assert shown_path(folder) == "~/.local/share/amd/sessions"
    assert dict(os.environ) == before
    assert not (tmp_path / "elsewhere").exists() and not (tmp_path / "data").exists()
