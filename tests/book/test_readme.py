"""The README's numbers are the book's numbers, and say when the code has moved on.

The README's results table states the numbers of each chapter's last full-size execution
(``make book``), from which it is generated (``scripts/readme_results.py``): the values it uses are
committed beside it in ``book/results.json``, each chapter with the digest of the code its numbers
came from. Here, with no build needed (so in CI too):

* the table and the build times are exactly what ``book/results.json`` and the current code render —
  a chapter whose code changed since its numbers were built must say so on the page;
* every row's keys are glued by that row's chapter, and ``--write`` takes a chapter's numbers only
  from an execution at the current code;
* the latest FAST build (``make test``) glues every key the table uses, so a renamed or dropped glue
  key fails the tests although the FAST numbers themselves differ from the full size's.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from script_modules import load_script

ROOT = Path(__file__).resolve().parents[2]


rr = load_script("readme_results")


def test_the_readme_is_the_rendering_of_the_committed_results_at_this_code() -> None:
    names = rr.chapter_names()
    results = rr.load_results()
    table, times = rr._rendered(results, names, rr.current_digests(names))
    assert rr.readme_block() == table, (
        "README.md's results table is not what book/results.json renders at this code (a chapter's code "
        "changed and its row does not say so, or the numbers differ): run scripts/readme_results.py --write")
    assert rr.readme_block(begin=rr.TIMES_BEGIN, end=rr.TIMES_END) == times


def test_committed_results_hold_exactly_the_template_keys_and_a_digest_per_chapter() -> None:
    results = rr.load_results()
    assert sorted(results["values"]) == sorted(rr.template_keys())
    names = rr.chapter_names()
    assert set(rr.row_keys()) <= set(names), "every row of the template names a chapter by its number"
    assert all(len(results["chapters"][names[n]]["code"]) == 16 for n in rr.row_keys())


def test_render_fails_on_a_missing_key_fills_formats_and_labels_stale_rows() -> None:
    template = "| chapter | result |\n|---|---|\n| 1 a | {x:.1f} and {y:.0%} |\n| 2 b | {x:.0f} |\n"
    assert rr.render({"x": 1.25, "y": 0.5}, template).splitlines()[2] == "| 1 a | 1.2 and 50% |"
    stale = rr.render({"x": 1.25, "y": 0.5}, template, stale={2: "02_b"}).splitlines()
    assert stale[2] == "| 1 a | 1.2 and 50% |" and stale[3] == "| 2 b | 1" + rr.STALE + " |"
    with pytest.raises(KeyError, match="y"):
        rr.render({"x": 1.0}, template)


def test_a_chapter_is_stale_when_its_code_digest_changed() -> None:
    names = {1: "01_a", 2: "02_b"}
    results = {"chapters": {"01_a": {"code": "aaaa"}, "02_b": {"code": "bbbb"}}}
    rows = rr.row_keys
    try:
        rr.row_keys = lambda template=None: {1: [], 2: []}
        assert rr.stale_chapters(results, {1: "aaaa", 2: "bbbb"}, names) == {}
        assert rr.stale_chapters(results, {1: "aaaa", 2: "cccc"}, names) == {2: "02_b"}
        assert rr.stale_chapters({"chapters": {}}, {1: "aaaa", 2: "bbbb"}, names) == names
    finally:
        rr.row_keys = rows


def test_write_takes_only_chapters_executed_at_the_current_code(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A chapter executed at other code than the tree's keeps its committed numbers; one executed at
    this code replaces them, and its digest and time go into book/results.json."""
    bb = rr._build_book()
    names = rr.chapter_names()
    digests = rr.current_digests(names, bb)
    first, second = names[1], names[2]
    executed = tmp_path / "executed"
    executed.mkdir()
    keys = rr.row_keys()
    committed = rr.load_results()
    for name, n in ((first, 1), (second, 2)):
        glued = {k: committed["values"][k] for k in keys[n]}
        if name == first:
            glued = {k: (v + 1 if isinstance(v, (int, float)) and not isinstance(v, bool) else v)
                     for k, v in glued.items()}
        (executed / f"{name}.ipynb").write_text(json.dumps({"cells": [{"cell_type": "code", "source": "", "metadata": {},
            "outputs": [{"output_type": "display_data", "data": {"text/plain": repr(v)},
                         "metadata": {"scrapbook": {"name": k, "mime_prefix": ""}}} for k, v in glued.items()]}]}))
    manifest = {"chapters": {first: {"code": digests[1], "seconds": 5.0, "executed_at": "2030-01-01T00:00:00",
                                     "job": 1, "beside": [second]},
                             second: {"code": "0" * 16, "seconds": 7.0}}}
    (executed / "manifest.json").write_text(json.dumps(manifest))
    for name in ("README", "RESULTS"):
        target = tmp_path / Path(getattr(rr, name)).name
        target.write_text(Path(getattr(rr, name)).read_text())
        monkeypatch.setattr(rr, name, target)
    monkeypatch.setattr(rr, "FULL_EXECUTED", executed)
    assert rr.write() == 0
    results = json.loads(rr.RESULTS.read_text())
    changed = [k for k in keys[1] if results["values"][k] != committed["values"][k]]
    assert changed and all(results["values"][k] == committed["values"][k] for k in keys[2])
    assert results["chapters"][first]["code"] == digests[1] and results["chapters"][first]["seconds"] == 5.0
    assert results["chapters"][second] == committed["chapters"][second]
    assert rr.STALE not in rr.readme_block(rr.README.read_text()).splitlines()[2]   # chapter 1: current


@pytest.mark.built_book
def test_the_fast_build_glues_every_key_the_readme_uses_in_its_rows_chapter() -> None:
    if not rr.FAST_GLUE.is_file():
        message = f"no FAST build ({rr.FAST_GLUE.relative_to(ROOT)}): run make test"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    glue = rr.load_glue(rr.FAST_GLUE)
    assert glue["build"] == "fast"
    names = rr.chapter_names()
    wrong = [(n, k) for n, keys in rr.row_keys().items() for k in keys if k not in glue["notebooks"].get(names[n], {})]
    assert not wrong, f"the README uses glue keys its rows' chapters do not glue: {wrong}"
    # The FAST values fill the same table (types and formats fit), although the numbers differ.
    rr.render(glue["values"])


def test_the_build_times_say_which_chapters_were_executed_again_since_the_build() -> None:
    names = {1: "01_a", 2: "02_b"}
    chapters = {"01_a": {"seconds": 60.0, "executed_at": "2026-01-01T10:00:00+0000", "beside": ["02_b"]},
                "02_b": {"seconds": 30.0, "executed_at": "2026-01-01T10:01:00+0000", "beside": ["01_a"]}}
    build = {"jobs": 2, "scheduler": None, "wall_seconds": 75.0, "executed": ["01_a", "02_b"],
             "finished_at": "2026-01-01T10:02:00+0000"}
    text = rr.render_timings({"chapters": chapters, "build_times": build}, names)
    assert "in 1:15" in text and "their times add up to 1:30." in text and "again" not in text
    chapters["02_b"] = {"seconds": 20.0, "executed_at": "2026-01-01T11:00:00+0000"}
    text = rr.render_timings({"chapters": chapters, "build_times": build}, names)
    assert "the 1 chapter not executed since adds up to 1:00" in text and "alone: chapter 2 " in text
    assert "| 2 | 0:20 | 2026-01-01 | — |" in text
    # a build that recorded its own total keeps it, whatever was executed since
    text = rr.render_timings({"chapters": chapters, "build_times": {**build, "seconds_total": 90.0}}, names)
    assert "their times added up to 1:30." in text
