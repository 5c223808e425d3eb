"""The README's results table, generated from the numbers the book glued.

The table lives in ``README.md`` between ``<!-- results:begin -->`` and ``<!-- results:end -->``; it
is rendered from ``scripts/readme_results.template.md``, whose ``{key:format}`` fields name
``myst_nb.glue`` keys of the chapters, filled with the values of ``book/results.json``.

``--write`` (``make book``, after the full build) copies the values the template uses from the full
build's ``_build/glue.json`` into ``book/results.json`` and rewrites the README's table from them: the
README then states the numbers of the same run as the book (commit both files).
``--check`` exits 1 when the README's table is not the rendering of ``book/results.json``.
``tests/test_readme.py`` checks this, and that the latest builds glue every key the table uses and,
for the full build, the same values.
"""

from __future__ import annotations

import argparse
import json
import string
import sys
from pathlib import Path
from typing import Any, Mapping

from amd.core.atomic import atomic_write

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
TEMPLATE = ROOT / "scripts" / "readme_results.template.md"
RESULTS = ROOT / "book" / "results.json"
FULL_GLUE = ROOT / "_build" / "glue.json"
FAST_GLUE = ROOT / "artifacts" / "book-fast" / "_build" / "glue.json"
BEGIN = "<!-- results:begin -->"
END = "<!-- results:end -->"


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (:func:`amd.core.atomic.atomic_write`)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path, "w") as f:
        f.write(text)


def template_text() -> str:
    return TEMPLATE.read_text(encoding="utf-8")


def template_keys(template: str | None = None) -> list[str]:
    """The glue keys the template uses, in order of first use."""
    keys: dict[str, None] = {}
    for _, field, _, _ in string.Formatter().parse(template_text() if template is None else template):
        if field is not None:
            if not field.isidentifier():
                raise ValueError(f"template field {field!r} is not a plain glue key")
            keys[field] = None
    return list(keys)


def render(values: Mapping[str, Any], template: str | None = None) -> str:
    """The table with every field filled from ``values``; a missing key is an error."""
    template = template_text() if template is None else template
    missing = [k for k in template_keys(template) if k not in values]
    if missing:
        raise KeyError(f"no value for glue keys {missing}")
    return template.format_map(dict(values)).rstrip("\n") + "\n"


def readme_block(text: str | None = None) -> str:
    """The README's text between the markers (without them)."""
    text = README.read_text(encoding="utf-8") if text is None else text
    if text.count(BEGIN) != 1 or text.count(END) != 1 or text.index(BEGIN) > text.index(END):
        raise ValueError(f"README.md must hold one {BEGIN} ... {END} block")
    return text[text.index(BEGIN) + len(BEGIN):text.index(END)].strip("\n") + "\n"


def with_block(text: str, block: str) -> str:
    readme_block(text)  # the markers are there
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n{block.rstrip()}\n{END}{tail}"


def load_results(path: Path = RESULTS) -> dict[str, Any]:
    return json.loads(path.read_text(encoding="utf-8"))


def load_glue(path: Path) -> dict[str, Any]:
    return json.loads(path.read_text(encoding="utf-8"))


def write(glue_path: Path = FULL_GLUE) -> int:
    if not glue_path.is_file():
        print(f"readme_results: {glue_path} is missing: run the full build first (make book)", file=sys.stderr)
        return 1
    glue = load_glue(glue_path)
    if glue.get("build") != "full":
        print(f"readme_results: {glue_path} is from a {glue.get('build')!r} build; the README states "
              "the full build's numbers", file=sys.stderr)
        return 1
    keys = template_keys()
    missing = [k for k in keys if k not in glue["values"]]
    if missing:
        print(f"readme_results: the book glues no {missing} (used by {TEMPLATE.name})", file=sys.stderr)
        return 1
    results = {"build": "full", "source": "make book: _build/glue.json",
               "values": {k: glue["values"][k] for k in keys}}
    write_atomic(RESULTS, json.dumps(results, indent=1, ensure_ascii=False, sort_keys=True) + "\n")
    text = README.read_text(encoding="utf-8")
    new = with_block(text, render(results["values"]))
    if new != text:
        write_atomic(README, new)
        print(f"README: results table rewritten from this build ({len(keys)} numbers; commit README.md "
              f"and {RESULTS.relative_to(ROOT)})")
    else:
        print(f"README: results table already states this build's {len(keys)} numbers")
    return 0


def check() -> int:
    expected = render(load_results()["values"])
    if readme_block() != expected:
        print("README.md's results table is not the rendering of book/results.json: "
              "run scripts/readme_results.py --write after make book", file=sys.stderr)
        return 1
    print("README: results table matches book/results.json")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--write", action="store_true", help="from _build/glue.json into book/results.json and README.md")
    mode.add_argument("--check", action="store_true", help="README.md's table is the rendering of book/results.json")
    args = parser.parse_args(argv)
    return write() if args.write else check()


if __name__ == "__main__":
    sys.exit(main())
