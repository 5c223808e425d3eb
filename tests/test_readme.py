"""The README's numbers are the book's numbers.

The README's results table states the numbers of the full build (``make book``), from which it is
generated (``scripts/readme_results.py``): the values it uses are committed beside it in
``book/results.json``. Here:

* the table is exactly the rendering of ``book/results.json`` (always checked);
* the latest FAST build (``make test``) glues every key the table uses, so a renamed or dropped glue
  key fails the tests although the FAST numbers themselves differ from the full size's;
* where a full build exists on this machine (``_build/glue.json``), its values are those of
  ``book/results.json``: otherwise the README is stale (run ``make book`` and commit).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from script_modules import load_script

ROOT = Path(__file__).resolve().parent.parent


rr = load_script("readme_results")


def test_readme_table_is_the_rendering_of_the_committed_results() -> None:
    results = rr.load_results()
    assert results["build"] == "full"
    assert rr.readme_block() == rr.render(results["values"]), (
        "README.md's results table differs from book/results.json: run scripts/readme_results.py --write")


def test_committed_results_hold_exactly_the_template_keys() -> None:
    assert sorted(rr.load_results()["values"]) == sorted(rr.template_keys())


def test_render_fails_on_a_missing_key_and_fills_formats() -> None:
    template = "| a | {x:.1f} and {y:.0%} |\n"
    assert rr.render({"x": 1.25, "y": 0.5}, template) == "| a | 1.2 and 50% |\n"
    with pytest.raises(KeyError, match="y"):
        rr.render({"x": 1.0}, template)


@pytest.mark.built_book
def test_the_fast_build_glues_every_key_the_readme_uses() -> None:
    if not rr.FAST_GLUE.is_file():
        message = f"no FAST build ({rr.FAST_GLUE.relative_to(ROOT)}): run make test"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    glue = rr.load_glue(rr.FAST_GLUE)
    assert glue["build"] == "fast"
    missing = [k for k in rr.template_keys() if k not in glue["values"]]
    assert not missing, f"the README uses glue keys no chapter glues any more: {missing}"
    # The FAST values fill the same table (types and formats fit), although the numbers differ.
    rr.render(glue["values"])


def test_the_readme_states_the_latest_full_build() -> None:
    if not rr.FULL_GLUE.is_file():
        pytest.skip("no full build on this machine (_build/glue.json): make book builds one")
    glue = rr.load_glue(rr.FULL_GLUE)
    assert glue["build"] == "full"
    committed = rr.load_results()["values"]
    differ = {k: (committed[k], glue["values"].get(k)) for k in committed if glue["values"].get(k) != committed[k]}
    assert not differ, ("README.md/book/results.json state other numbers than the latest full build "
                        f"(committed, built): {differ}; run make book and commit README.md and book/results.json")
