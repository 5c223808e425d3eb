"""``python -m amd reproduce NAME`` at its defaults computes the table its chapter shows.

Each chapter's sizes are read as the book runs them: its code cells up to the one that derives the
sizes from ``FAST`` are executed with ``FAST`` false (imports and constants only, no experiment). Then
every call in the chapter's later cells to the function that a result computes (``Result.func``, or
for a result that wraps another function, that one: :data:`WRAPS`) is bound to its signature, and
each command-line option of the result must have, at its default, the value the chapter passes (or
the function's own default where the chapter passes none). A chapter may call a function more than
once; one of its calls must agree on every option. Stop 34 found ``reproduce voices`` at 120 rewards
per lesson while Chapter 12 ran 100; this test found ``hcgs-vs-dudc`` at a cap of 10 000 (the chapter:
5 000) and ``ihdr-growth`` sampling every 250 samples (the chapter: 100).
"""

from __future__ import annotations

import ast
import functools
import inspect
import json
import os
import sys
from pathlib import Path
from typing import Any

import pytest

from amd.results import RESULTS, Result

ROOT = Path(__file__).resolve().parents[2]

#: Results whose function wraps the one the chapter calls (the rows are made from that call's), by
#: the name of the wrapped function in the result's module.
WRAPS = {
    "emmp-angles": "angle_samples",
    "table1": "table1",
    "fig10-stagnation": "fig10",
    "fig9": "fig9_points",
    "fig9-summary": "fig9_points",
    "context": "context_trace",
    "context-summary": "context_trace",
    "peers": "compare_learners",
    "bisect-checks": "compare_learners",
    "sensitivity-effects": "sensitivity",
    "robot-confusion": "raise_robots",
    "voices": "speak_to_it",
    "voices-adaptation": "speak_to_it",
    "voices-confusion": "speak_to_it",
}
#: Results no chapter computes with options, and why.
NOT_COMPARED = {
    "fit-table1": "Chapter 9 reads the stored fit (data/fit_table1.json); the fit's budget is the fit's own",
    "formants": "no options",
    "cma-sort-cost": "no options",
}
_ABSENT = object()


def _code_cells(chapter: str) -> list[str]:
    cells = json.loads((ROOT / "notebooks" / f"{chapter}.ipynb").read_text(encoding="utf-8"))["cells"]
    return ["".join(c["source"]) for c in cells if c["cell_type"] == "code"]


@functools.lru_cache(maxsize=None)
def _chapter(chapter: str) -> tuple[dict[str, Any], tuple[str, ...]]:
    """The chapter's namespace at full size (its cells up to the sizes cell, ``FAST`` false) and its
    later code cells."""
    cells = _code_cells(chapter)
    sizes = next((i for i, c in enumerate(cells) if "if FAST else" in c), None)
    assert sizes is not None, f"{chapter}: no cell derives its sizes from FAST"
    namespace: dict[str, Any] = {}
    saved = os.environ.pop("AMD_FAST", None)
    try:
        for i, source in enumerate(cells[:sizes + 1]):
            exec(compile(source, f"{chapter} code cell {i}", "exec"), namespace)  # noqa: S102
    finally:
        if saved is not None:
            os.environ["AMD_FAST"] = saved
    assert namespace.get("FAST") is False, f"{chapter}: FAST must be false here"
    return namespace, tuple(cells[sizes + 1:])


def _value(node: ast.expr, namespace: dict[str, Any]) -> Any:
    try:
        return eval(compile(ast.Expression(node), "argument", "eval"), namespace)  # noqa: S307
    except Exception:  # a value of the chapter's run (engine.map, a row): not a size
        return _ABSENT


def _dotted(node: ast.expr) -> bool:
    """Whether ``node`` is a name or a dotted name (``listening.fig8``): only those are looked up, so
    that no experiment of the chapter runs here (``pd.DataFrame(sweep(...)).pivot`` is not)."""
    while isinstance(node, ast.Attribute):
        node = node.value
    return isinstance(node, ast.Name)


def _calls(chapter: str, func: Any) -> list[dict[str, Any]]:
    """The arguments, bound to ``func``'s signature with its defaults applied, of each call to ``func``
    in the chapter's cells after its sizes."""
    namespace, cells = _chapter(chapter)
    signature = inspect.signature(func)
    found = []
    for source in cells:
        for node in ast.walk(ast.parse(source)):
            if not isinstance(node, ast.Call) or any(isinstance(a, ast.Starred) for a in node.args):
                continue
            if not _dotted(node.func) or _value(node.func, namespace) is not func:
                continue
            args = [_value(a, namespace) for a in node.args]
            kwargs = {k.arg: _value(k.value, namespace) for k in node.keywords if k.arg is not None}
            bound = signature.bind(*args, **kwargs)
            bound.apply_defaults()
            found.append(dict(bound.arguments))
    return found


def _computed(result: Result) -> Any:
    if result.name in WRAPS:
        return getattr(sys.modules[result.func.__module__], WRAPS[result.name])
    return result.func


def _cli_default(result: Result, name: str) -> Any:
    option = next(o for o in result.options if o.name == name)
    if option.default is not None:
        return option.default
    parameter = inspect.signature(result.func).parameters[name]
    return parameter.default


@pytest.mark.parametrize("result", [r for r in RESULTS if r.name not in NOT_COMPARED], ids=lambda r: r.name)
def test_a_results_defaults_are_its_chapters_full_size(result: Result) -> None:
    computed = _computed(result)
    calls = _calls(result.chapter, computed)
    assert calls, (f"{result.chapter} never calls {computed.__name__}: name the function it calls for "
                   f"'{result.name}' in WRAPS, or why it is not compared in NOT_COMPARED")
    wanted = {o.name: _cli_default(result, o.name) for o in result.options}
    differences = []
    for call in calls:
        differ = {n: (v, call.get(n)) for n, v in wanted.items() if n in call and call[n] != v}
        if not differ:
            return
        differences.append(differ)
    raise AssertionError(f"python -m amd reproduce {result.target} at its defaults is not {result.chapter}'s "
                         f"run; option: (default, the chapter's value) for each of its calls to "
                         f"{computed.__name__}: {differences}")


def test_every_result_is_compared_or_says_why_not() -> None:
    names = {r.name for r in RESULTS}
    assert set(WRAPS) <= names and set(NOT_COMPARED) <= names
    assert not set(WRAPS) & set(NOT_COMPARED)
