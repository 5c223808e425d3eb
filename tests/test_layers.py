"""The import contract of book/architecture.md holds, and it can fail (lint-imports, import-linter).

Layers app → plots → results → teaching → memory → speech → algorithms → core: a lower layer never
imports a higher one; nothing inside ``amd`` imports the public facades; no import cycle among
sibling modules at any depth.
"""

from __future__ import annotations

import importlib
import pkgutil
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import amd

ROOT = Path(__file__).resolve().parent.parent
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
