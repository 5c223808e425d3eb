"""Loaders for the small reference tables in ``data/`` (each CSV names its source in a ``#`` line).

The product never reads ``shared/``: every fact from a paper used at run or test time is copied into
``data/`` with its source.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

__all__ = ["DATA_DIR", "read_csv", "csv_source", "paper_table1"]

#: The repository's ``data/`` folder.
DATA_DIR = Path(__file__).resolve().parents[2] / "data"


def _lines(name: str) -> list[str]:
    path = DATA_DIR / name
    if not path.is_file():
        raise FileNotFoundError(f"reference table {name!r} not found in {DATA_DIR}")
    return path.read_text(encoding="utf-8").splitlines()


def csv_source(name: str) -> str:
    """The source note (``#`` lines) of a CSV in ``data/``."""
    return " ".join(l.lstrip("# ").strip() for l in _lines(name) if l.startswith("#"))


def read_csv(name: str) -> list[dict[str, Any]]:
    """Rows of a CSV in ``data/`` (comment lines skipped); numeric fields become floats."""
    rows = []
    for row in csv.DictReader(l for l in _lines(name) if l and not l.startswith("#")):
        rows.append({k: _number(v) for k, v in row.items()})
    return rows


def _number(text: str) -> Any:
    try:
        return float(text)
    except ValueError:
        return text


def paper_table1() -> dict[tuple[int, float, str], float]:
    """The paper's Table 1: mean steps by ``(dim, error_rate, target)`` [JW03, Sec. 5.5, Table 1]."""
    return {(int(r["dim"]), float(r["error_rate"]), str(r["target"])): float(r["paper_mean_steps"])
            for r in read_csv("paper_table1.csv")}
