"""``make bytecode``'s pytest half (``scripts/rewrite_tests.py``): the rewritten test modules it writes are
the ones pytest writes itself, pytest uses them, and a stale one is written again."""

from __future__ import annotations

import importlib.util
import marshal
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from script_modules import load_script

#: Asserts of every kind the rewrite treats on its own (comparisons, chains, messages, bool ops,
#: calls, attributes, a walrus, a starred call), in a test module and a conftest.
MODULE = '''
import math

def helper(x):
    return x + 1

def test_many_asserts():
    a, b = [1, 2], {"k": 3}
    assert a == [1, 2]
    assert 0 < len(a) <= 2 < 5, "a chain"
    assert a and b or not a
    assert helper(1) == 2, f"message {a!r}"
    assert math.isclose(0.1 + 0.2, 0.3)
    assert (n := len(b)) == 1
    assert max(*a) == 2
    assert not isinstance(a, dict)
'''
CONFTEST = '''
import pytest

@pytest.fixture
def value():
    assert True, "in a conftest"
    return 1
'''


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    (tmp_path / "pytest.ini").write_text("[pytest]\n")
    tests = tmp_path / "tests"
    (tests / "inner").mkdir(parents=True)
    (tests / "test_one.py").write_text(textwrap.dedent(MODULE))
    (tests / "inner" / "test_two.py").write_text(textwrap.dedent(MODULE).replace("many", "more"))
    (tests / "conftest.py").write_text(textwrap.dedent(CONFTEST))
    (tests / "helpers.py").write_text("X = 1\n")  # not a test module: pytest leaves it alone
    return tmp_path


def _pycs(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*-pytest-*.pyc"))}


def _collect(root: Path, write: bool) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    if not write:
        env["PYTHONDONTWRITEBYTECODE"] = "1"
    env["PYTEST_DEBUG"] = "1"  # pytest's trace: says which rewritten module it found or wrote
    return subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
                           "-p", "no:xdist", "-p", "no:hypothesispytest", "tests"],
                          cwd=root, env=env, capture_output=True, text=True, timeout=120)


def _code(pyc: bytes) -> tuple[bytes, object]:
    """A pytest pyc's header (magic, flags, source hash) and its code object (marshal's bytes of the
    same code may differ between processes, in its reference flags: the code is compared)."""
    return pyc[:16], marshal.loads(pyc[16:])


def test_the_files_are_pytests_own(folder: Path) -> None:
    rewrite = load_script("rewrite_tests")
    assert rewrite.main([str(folder / "tests")]) == 0
    ours = _pycs(folder)
    assert sorted(ours) == sorted(
        f"tests/{sub}__pycache__/{name}.{sys.implementation.cache_tag}-pytest-{pytest.__version__}.pyc"
        for sub, name in (("", "conftest"), ("", "test_one"), ("inner/", "test_two")))
    for pyc in folder.rglob("*-pytest-*.pyc"):
        pyc.unlink()
    done = _collect(folder, write=True)
    assert done.returncode == 0, done.stdout + done.stderr
    theirs = _pycs(folder)
    assert sorted(theirs) == sorted(ours)
    for name in ours:
        header, code = _code(ours[name])
        assert header[:4] == importlib.util.MAGIC_NUMBER
        assert (header, code) == _code(theirs[name]), name


def test_pytest_uses_them_where_it_writes_nothing(folder: Path) -> None:
    load_script("rewrite_tests").main([str(folder / "tests")])
    before = _pycs(folder)
    done = _collect(folder, write=False)
    assert done.returncode == 0, done.stdout + done.stderr
    trace = [line for line in (done.stdout + done.stderr).splitlines() if str(folder) in line]
    found = [line for line in trace if "found cached rewritten pyc" in line]
    rewritten = [line for line in trace if re.search(r"rewriting ['\"]", line)]  # not "rewriting conftest file"
    assert len(found) == 3 and not rewritten, "\n".join(trace)
    assert _pycs(folder) == before


def test_a_stale_file_is_written_again_and_a_fresh_one_skipped(folder: Path) -> None:
    rewrite = load_script("rewrite_tests")
    one = folder / "tests" / "test_one.py"
    assert rewrite.write(one) is True
    assert rewrite.write(one) is False
    first = _code(_pycs(folder)[next(k for k in _pycs(folder) if "test_one" in k)])
    one.write_text(one.read_text() + "\n\ndef test_added():\n    assert 1 + 1 == 2\n")
    assert rewrite.write(one) is True
    again = _code(_pycs(folder)[next(k for k in _pycs(folder) if "test_one" in k)])
    assert again[0] != first[0] and "test_added" in again[1].co_names
    assert not list(folder.rglob("*.pyc.*")), "a partial file left behind"


def test_a_missing_folder_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert load_script("rewrite_tests").main([str(tmp_path / "nowhere")]) == 2
    assert "no such folder" in capsys.readouterr().err


def test_a_folder_it_cannot_write_is_left_to_pytest(folder: Path) -> None:
    """Where the cache folder cannot be made (here a file is in its place; a read-only folder is alike,
    except for root), the module is skipped and the others are written."""
    tests = folder / "tests"
    (tests / "__pycache__").write_text("not a folder")
    assert load_script("rewrite_tests").main([str(tests)]) == 0
    assert (tests / "__pycache__").read_text() == "not a folder"
    assert [p.name.split(".")[0] for p in (tests / "inner" / "__pycache__").glob("*-pytest-*.pyc")] == ["test_two"]
    assert not list(folder.rglob("*.pyc.*")), "a partial file left behind"
