"""The import contract of book/architecture.md holds, and it can fail (lint-imports, import-linter).

Layers app → plots → results → teaching → memory → speech → algorithms → core: a lower layer never
imports a higher one; nothing inside ``amd`` imports the public facades; no import cycle among
sibling modules at any depth.
"""

from __future__ import annotations

import ast
import importlib
import pkgutil
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import amd

ROOT = Path(__file__).resolve().parents[2]
LINT = Path(sys.executable).with_name("lint-imports")


def _lint(root: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(LINT), "--config", str(root / "pyproject.toml"), "--no-cache"], cwd=root,
                          env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"}, capture_output=True,
                          text=True, timeout=120)


def test_the_package_keeps_its_contracts() -> None:
    out = _lint(ROOT)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "3 kept, 0 broken" in out.stdout


@pytest.mark.parametrize("module, line, broken", [
    ("amd/speech/mouth.py", "import amd.speech.vowels", "No import cycles"),          # a cycle in a layer
    ("amd/core/task.py", "import amd.results.table1", "Layers"),                      # core imports a result
    ("amd/speech/mouth.py", "import amd.teaching.session", "Layers"),                 # the mouth imports teaching
    ("amd/results/hcgs.py", "import amd.data", "facades"),                            # a facade inside amd
])
def test_a_deliberate_violation_breaks_the_contract(tmp_path: Path, module: str, line: str, broken: str) -> None:
    shutil.copytree(ROOT / "amd", tmp_path / "amd", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    target = tmp_path / module
    target.write_text(target.read_text() + f"\n{line}  # deliberate violation\n")
    out = _lint(tmp_path)
    assert out.returncode != 0
    broken_lines = [l for l in out.stdout.splitlines() if l.rstrip().endswith("BROKEN")]
    assert any(broken in l for l in broken_lines), out.stdout


def test_every_module_imports() -> None:
    """Each module of the package imports on its own (a broken import in a module no test uses
    would otherwise surface only when a chapter runs)."""
    names = [m.name for m in pkgutil.walk_packages(amd.__path__, "amd.") if m.name != "amd.__main__"]
    assert len(names) > 50
    for name in names:
        importlib.import_module(name)


LAYERS = ("core", "algorithms", "speech", "memory", "teaching", "results", "plots", "app")


@pytest.mark.parametrize("layer", LAYERS)
def test_every_layer_says_what_it_is_what_it_may_import_and_its_chapters(layer: str) -> None:
    doc = importlib.import_module(f"amd.{layer}").__doc__ or ""
    assert "placeholder" not in doc.lower()
    assert "What it is" in doc and "What it may import" in doc, layer
    assert "chapter" in doc.lower(), layer
    below = LAYERS[:LAYERS.index(layer)]
    above = LAYERS[LAYERS.index(layer) + 1:]
    may = doc[doc.index("What it may import"):].split("\n\n")[0]
    assert not any(f"amd.{a}`" in may for a in above), f"{layer} may not import a layer above it"
    assert layer == "core" or any(f"amd.{b}`" in may for b in below) or "every layer below" in may


#: Where the team's Python lives: the package, the build's and the data's scripts, the book's Sphinx
#: extensions, the benchmarks and the tests. Each module at most 600 lines, each with a docstring.
CODE = ("amd", "scripts", "book/_ext", "benchmarks", "tests")


def test_every_module_has_a_docstring_and_at_most_600_lines() -> None:
    long, bare = [], []
    for path in sorted(p for folder in CODE for p in (ROOT / folder).rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        if len(text.splitlines()) > 600:
            long.append(f"{path.relative_to(ROOT)}: {len(text.splitlines())}")
        doc = ast.get_docstring(ast.parse(text))
        if not doc or doc.strip().lower() == "placeholder":
            bare.append(str(path.relative_to(ROOT)))
    assert not long, f"over 600 lines: {long}"
    assert not bare, f"no docstring: {bare}"
