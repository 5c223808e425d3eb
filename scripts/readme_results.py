"""The README's results table and build times, generated from the numbers the book glued.

The table lives in ``README.md`` between ``<!-- results:begin -->`` and ``<!-- results:end -->``; it
is rendered from ``scripts/readme_results.template.md``, whose ``{key:format}`` fields name
``myst_nb.glue`` keys, filled with the values of ``book/results.json``. Each row of the template
states the numbers of one chapter (its leading number): every key of the row is glued by that chapter.

``book/results.json`` keeps, per chapter, the *code digest* its numbers were built from
(``scripts/build_book.py``: :func:`code_digest` of the chapter's inputs — its code cells, the
modules of ``amd`` it imports, the data it reads, ``requirements.txt`` — comments and docstrings
aside), when it was executed, how long it took and which chapters ran beside it. A chapter whose
code changed since is *stale*: its row says so on the page (``--check`` fails when the README does
not), until a full build at the new code replaces its numbers. The build times go between
``<!-- timings:begin -->`` and ``<!-- timings:end -->``.

``--write`` (``make book``, after the full build) takes, for every chapter executed at full size in
``_build/executed/`` at the current code, the values of its rows and its times into
``book/results.json`` (chapters not executed there keep theirs), and rewrites both blocks of the
README (commit both files). Without a build it only relabels the rows whose chapter's code changed
(run it after such a change, so that the README says so). ``--check`` exits 1 when the README is not what ``book/results.json``
and the current code render. ``tests/book/test_readme.py`` checks this (in CI too, no build needed).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import re
import string
import sys
from pathlib import Path
from typing import Any, Mapping

from amd.core.atomic import atomic_write

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
TEMPLATE = ROOT / "scripts" / "readme_results.template.md"
RESULTS = ROOT / "book" / "results.json"
FULL_EXECUTED = ROOT / "_build" / "executed"
FULL_GLUE = ROOT / "_build" / "glue.json"
FAST_GLUE = ROOT / "artifacts" / "book-fast" / "_build" / "glue.json"
BEGIN, END = "<!-- results:begin -->", "<!-- results:end -->"
TIMES_BEGIN, TIMES_END = "<!-- timings:begin -->", "<!-- timings:end -->"
ROW = re.compile(r"^\| (\d+) ")
STALE = " *(stale: the chapter's code changed since these numbers were built; `make book` renews them)*"


def _build_book() -> Any:
    """``scripts/build_book.py`` as a module (a chapter's inputs and code digest)."""
    spec = importlib.util.spec_from_file_location("build_book", ROOT / "scripts" / "build_book.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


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


def chapter_names() -> dict[int, str]:
    """Chapter number → notebook name (``notebooks/NN_topic.ipynb``)."""
    return {int(p.name[:2]): p.stem for p in sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))}


def row_keys(template: str | None = None) -> dict[int, list[str]]:
    """Chapter number → the keys of its row(s) of the template."""
    out: dict[int, list[str]] = {}
    for line in (template_text() if template is None else template).splitlines():
        m = ROW.match(line)
        if m:
            out.setdefault(int(m.group(1)), []).extend(template_keys(line))
    return out


def render(values: Mapping[str, Any], template: str | None = None, stale: Mapping[int, str] | None = None) -> str:
    """The table with every field filled from ``values`` (a missing key is an error); the rows of
    the chapters in ``stale`` (number → name) say that they are stale."""
    template = template_text() if template is None else template
    missing = [k for k in template_keys(template) if k not in values]
    if missing:
        raise KeyError(f"no value for glue keys {missing}")
    lines = []
    for line in template.rstrip("\n").splitlines():
        text = line.format_map(dict(values))
        m = ROW.match(line)
        if m and stale and int(m.group(1)) in stale:
            text = text.rstrip().removesuffix("|").rstrip() + STALE + " |"
        lines.append(text)
    return "\n".join(lines) + "\n"


def _block(text: str, begin: str, end: str) -> str:
    if text.count(begin) != 1 or text.count(end) != 1 or text.index(begin) > text.index(end):
        raise ValueError(f"README.md must hold one {begin} ... {end} block")
    return text[text.index(begin) + len(begin):text.index(end)].strip("\n") + "\n"


def readme_block(text: str | None = None, begin: str = BEGIN, end: str = END) -> str:
    """The README's text between the markers (without them)."""
    return _block(README.read_text(encoding="utf-8") if text is None else text, begin, end)


def with_block(text: str, block: str, begin: str = BEGIN, end: str = END) -> str:
    _block(text, begin, end)  # the markers are there
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    return f"{head}{begin}\n{block.rstrip()}\n{end}{tail}"


def load_results(path: Path = RESULTS) -> dict[str, Any]:
    return json.loads(path.read_text(encoding="utf-8"))


def load_glue(path: Path) -> dict[str, Any]:
    return json.loads(path.read_text(encoding="utf-8"))


def current_digests(names: Mapping[int, str], bb: Any = None) -> dict[int, str]:
    """Chapter number → the code digest of its inputs now."""
    bb = _build_book() if bb is None else bb
    return {n: bb.code_digest(bb.chapter_inputs(name)) for n, name in names.items()}


def stale_chapters(results: Mapping[str, Any], digests: Mapping[int, str],
                   names: Mapping[int, str]) -> dict[int, str]:
    """The chapters (of the table) whose numbers were built from other code than ``digests``."""
    chapters = results.get("chapters", {})
    return {n: names[n] for n in row_keys() if n in names
            and chapters.get(names[n], {}).get("code") != digests.get(n)}


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 60}:{seconds % 60:02d}"


def render_timings(results: Mapping[str, Any], names: Mapping[int, str]) -> str:
    """The build times: the last full build's wall time and jobs, each chapter's time and companions."""
    chapters = results.get("chapters", {})
    build = results.get("build_times")
    timed = [(n, chapters[name]) for n, name in sorted(names.items()) if "seconds" in chapters.get(name, {})]
    if not timed or not build:
        return ("No full build has recorded its chapter times here yet: `make book` writes them (each "
                "chapter's time and which chapters ran at the same time).\n")
    where = f"on the Dask cluster at `{build['scheduler']}`" if build.get("scheduler") else "on this machine"
    # A chapter executed again since that build (alone, after a change) shows its own later time.
    finished = build.get("finished_at", "")
    again = [n for n, c in timed if names[n] in build["executed"] and c.get("executed_at", "") > finished]
    if "seconds_total" in build:
        total = f"their times added up to {_clock(build['seconds_total'])}"
    elif again:
        kept = [c for n, c in timed if names[n] in build["executed"] and n not in again]
        one = len(kept) == 1
        total = (f"the {len(kept)} chapter{'' if one else 's'} not executed since add{'s' if one else ''} up to "
                 f"{_clock(sum(c['seconds'] for c in kept))}")
    else:
        total = f"their times add up to {_clock(sum(c['seconds'] for n, c in timed if names[n] in build['executed']))}"
    since = (f" Executed again since, alone: chapter{'s' if len(again) > 1 else ''} "
             f"{', '.join(str(n) for n in again)} (the table gives the later time)." if again else "")
    lines = [f"The last build from scratch (`make book`) executed its {len(build['executed'])} chapters in "
             f"{_clock(build['wall_seconds'])} (minutes:seconds), {build['jobs']} at a time {where}; "
             f"{total}.{since}",
             "", "| chapter | time | executed | at the same time as |", "|---|---|---|---|"]
    for n, c in timed:
        beside = ", ".join(str(int(b[:2])) for b in c.get("beside", [])) or "—"
        lines.append(f"| {n} | {_clock(c['seconds'])} | {c.get('executed_at', '?')[:10]} | {beside} |")
    return "\n".join(lines) + "\n"


def _rendered(results: Mapping[str, Any], names: Mapping[int, str], digests: Mapping[int, str]) -> tuple[str, str]:
    return (render(results["values"], stale=stale_chapters(results, digests, names)),
            render_timings(results, names))


def write() -> int:
    bb = _build_book()
    names = chapter_names()
    manifest_path = FULL_EXECUTED / "manifest.json"
    manifest = json.loads(manifest_path.read_text(encoding="utf-8")) if manifest_path.is_file() else {}
    results = load_results() if RESULTS.is_file() else {"values": {}, "chapters": {}}
    results.setdefault("chapters", {})
    digests = current_digests(names, bb)
    keys_of = row_keys()
    updated = []
    for n, name in sorted(names.items()):
        entry = manifest.get("chapters", {}).get(name)
        copy = FULL_EXECUTED / f"{name}.ipynb"
        if entry is None or not copy.is_file() or entry.get("code") != digests[n]:
            continue
        glued = bb.notebook_glue(copy)
        missing = [k for k in keys_of.get(n, []) if k not in glued]
        if missing:
            print(f"readme_results: chapter {name} glues no {missing} (used by its row of {TEMPLATE.name})",
                  file=sys.stderr)
            return 1
        results["values"].update({k: glued[k] for k in keys_of.get(n, [])})
        results["chapters"][name] = {k: entry[k] for k in ("code", "seconds", "executed_at", "job", "beside", "host")
                                     if k in entry}
        updated.append(name)
    last = manifest.get("last_build")
    if last and set(last["executed"]) == set(names.values()) and set(last["executed"]) <= set(updated):
        results["build_times"] = last  # a build that executed every chapter
    results["values"] = {k: results["values"][k] for k in template_keys()}
    results["source"] = "make book: each chapter's glued values, executed at full size at the code digest it keeps"
    write_atomic(RESULTS, json.dumps(results, indent=1, ensure_ascii=False, sort_keys=True) + "\n")
    table, times = _rendered(results, names, digests)
    text = README.read_text(encoding="utf-8")
    new = with_block(with_block(text, table), times, TIMES_BEGIN, TIMES_END)
    if new != text:
        write_atomic(README, new)
    stale = stale_chapters(results, digests, names)
    print((f"README: results of {len(updated)} chapters from this build ({', '.join(updated)}); " if updated else
           "README: no chapter executed at full size at the current code; the stale rows relabelled; ")
          + (f"still stale: {', '.join(stale.values())}; " if stale else "")
          + f"commit README.md and {RESULTS.name}")
    return 0


def check() -> int:
    names = chapter_names()
    results = load_results()
    table, times = _rendered(results, names, current_digests(names))
    if readme_block() != table or readme_block(begin=TIMES_BEGIN, end=TIMES_END) != times:
        print("README.md's results or build times are not what book/results.json and the current code render: "
              "run scripts/readme_results.py --write (after make book)", file=sys.stderr)
        return 1
    print("README: results table and build times match book/results.json and the current code")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--write", action="store_true", help="from _build/executed into book/results.json and README.md")
    mode.add_argument("--check", action="store_true", help="README.md is the rendering of book/results.json")
    args = parser.parse_args(argv)
    return write() if args.write else check()


if __name__ == "__main__":
    sys.exit(main())
