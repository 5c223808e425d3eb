"""Every notebook follows the book's skeleton and executes with FAST parameters (papermill).

The executed copies land in ``artifacts/executed/``; ``make test`` then builds the book from them
strictly (``scripts/build_book.py --fast``).
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pytest

from script_modules import load_script

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
EXECUTED = ROOT / "artifacts" / "executed"
SKELETON = ("## Overview", "## Prerequisites", "## Imports", "## Parameters", "## Summary", "## Exercises")


def _build_book():
    """``scripts/build_book.py`` as a module (the kernel configuration is shared with the book)."""
    return load_script("build_book")


def _cells(path: Path) -> list[dict]:
    return json.loads(path.read_text(encoding="utf-8"))["cells"]


def _source(cell: dict) -> str:
    src = cell["source"]
    return "".join(src) if isinstance(src, list) else src


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_skeleton_and_no_outputs(path: Path) -> None:
    cells = _cells(path)
    markdown = "\n".join(_source(c) for c in cells if c["cell_type"] == "markdown")
    assert markdown.lstrip().startswith("# "), "the first cell must hold the single '# Title'"
    positions = [markdown.find(h) for h in SKELETON]
    assert all(p >= 0 for p in positions), f"missing skeleton headings: {[h for h, p in zip(SKELETON, positions) if p < 0]}"
    assert positions == sorted(positions), "skeleton headings out of order"
    tagged = [c for c in cells if "parameters" in c.get("metadata", {}).get("tags", [])]
    assert len(tagged) == 1, "exactly one cell must be tagged 'parameters'"
    assert "FAST" in _source(tagged[0])
    dirty = [i for i, c in enumerate(cells) if c["cell_type"] == "code" and (c.get("outputs") or c.get("execution_count"))]
    assert not dirty, f"committed outputs in cells {dirty}"


@pytest.mark.notebook
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes_fast(path: Path) -> None:
    pytest.importorskip("papermill")
    EXECUTED.mkdir(parents=True, exist_ok=True)
    out = EXECUTED / path.name
    # as the book executes a chapter, whose kernel runs without AMD_FAST: only papermill's injected
    # FAST = True makes the run small (sizes must derive from FAST after the parameters cell); and in a
    # new reader's home, so that the FAST book's panels show the folder a reader's would
    bb = _build_book()
    with tempfile.TemporaryDirectory(prefix="amd-chapter-home-") as home, bb.reader_home(home):
        bb.execute_notebook(path, out, parameters={"FAST": True}, timeout=600)
    errors = [o for c in _cells(out) if c["cell_type"] == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors
    # anything a cell prints to stderr (a warning, a library's log line) shows on the page, under the
    # cell, and in no log anyone reads
    printed = [(i, "".join(o.get("text", ""))[:300]) for i, c in enumerate(_cells(out)) if c["cell_type"] == "code"
               for o in c.get("outputs", []) if o.get("output_type") == "stream" and o.get("name") == "stderr"]
    assert not printed, f"printed to stderr, on the page: {printed}"
