"""The numbers a chapter's prose types: what ``tests/book/test_prose_numbers.py`` checks.

A number in a markdown cell is *typed* unless it is glued (``{glue:text}`key```, a value of the
run), part of a reference (``Sec. 3.2``, ``Table 1``, ``Eq. 2–5``, ``Chapter 9``, ``Exercise 2``, a
citation), a list item's number, inside code (`` `make test` ``, a fenced block) or a link's
address, or part of a name (``f1``, ``x2``, ``L2``: digits joined to letters). :func:`typed_numbers`
finds the others — digits (``3.2``, ``10,000``, ``80 %``) and the spelled-out multipliers (``twice``,
``three times``, ``half``) that a ratio of runs hides in — with the sentence around each.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

#: MyST roles whose content is no typed number: glue (the run's value), citations, references.
_ROLE = re.compile(r"\{[A-Za-z][\w:.-]*\}`[^`]*`")
#: Display equations define; they report nothing. Powers and indices ($x^2$, $I_{50}$) neither.
_DISPLAY_MATH = re.compile(r"\$\$.*?\$\$", re.S)
_POWER = re.compile(r"[\^_]\{?-?\d+(?:\.\d+)?\}?")
_FENCE = re.compile(r"^[ \t]*(```|~~~|:::).*?^[ \t]*\1", re.S | re.M)  # a fence may be indented (in a list item)
_CODE = re.compile(r"`[^`\n]*`")
_COMMENT = re.compile(r"<!--.*?-->", re.S)
_LINK_TARGET = re.compile(r"\]\([^)]*\)|<https?://[^>]*>|https?://\S+")
_DIRECTIVE_OPTION = re.compile(r"^\s*:[\w-]+:.*$", re.M)
_LIST_MARKER = re.compile(r"^(\s*(?:#+\s*)?)\d+[.)](?=\s)", re.M)
_NUM = r"\d+(?:[, \u2009\u202f]\d{3}(?!\d))*(?:\.\d+)?"
#: "Sec. 3.2", "Table 1", "Eqs. 2–5", "Chapters 9 and 10", "Fig. 9 a" ...
_REFERENCE = re.compile(
    r"\b(?:Secs?|[Ss]ections?|Figs?|Figures?|Tables?|Eqs?|Equations?|Chapters?|chapters?|Exercises?|exercises?|"
    r"Appendix|pp?|Steps?|Algorithm|Issue|issue|Part|part|NOTES\s*§|§)\.?(?:\s|~|\u00a0)*"
    + _NUM + r"(?:(?:\s*(?:,|–|-|and|or|&)\s*)" + _NUM + r")*")
#: Three or more dotted digit groups are an address or a version (127.0.0.1, 3.2.2), no number.
_DOTTED = re.compile(r"\b\d+(?:\.\d+){2,}\b")
#: A digit run joined to a letter on either side is a name (f1, x2, L2, D10, 3D, 1e-3 aside).
_NAME = re.compile(r"[A-Za-z_]\d[\w]*|\d+[A-Za-z_][A-Za-z_]*\d*")
_NUMBER = re.compile(r"(?<![\w.])[-−]?" + _NUM + r"(?![\w])")
_WORDS = re.compile(r"\b(?:twice|thrice|half|halves|halved|doubles?|doubled|triples?|tripled|"
                    r"(?:two|three|four|five|six|seven|eight|nine|ten|a hundred|hundred|a thousand)"
                    r"(?:\s|-)(?:times|fold))\b", re.I)


@dataclass(frozen=True)
class Typed:
    """A typed number: its chapter, its text (normalised), the words around it, and the text just
    before and after it in its cell, its spaces and line ends as single spaces (for the
    allow-list's ``in`` patterns)."""

    chapter: str
    number: str
    context: str
    before: str = ""
    after: str = ""

    def fits(self, pattern: str) -> bool:
        """``pattern`` (``"D = {}"``: ``{}`` stands for the number) is the text around it."""
        head, _, tail = pattern.partition("{}")
        return self.before.endswith(head) and self.after.startswith(tail)


def normalise(text: str) -> str:
    """``10,000`` and ``10 000`` → ``10000``; ``−3`` → ``-3``; words in lower case."""
    text = text.replace("\u2212", "-")
    if re.fullmatch(r"[-]?" + _NUM, text):
        return re.sub(r"[, \u2009\u202f]", "", text)
    return re.sub(r"\s+|-", " ", text.lower())


def _source(cell: dict) -> str:
    src = cell["source"]
    return "".join(src) if isinstance(src, list) else src


def markdown(path: Path) -> list[str]:
    """The markdown cells of a notebook."""
    cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
    return [_source(c) for c in cells if c["cell_type"] == "markdown"]


def strip(text: str) -> str:
    """``text`` with everything blanked that holds no typed number (same length, so that the
    context of a hit is the original's)."""
    def blank(m: re.Match) -> str:
        return re.sub(r"[^\n]", " ", m.group(0))

    for pattern in (_COMMENT, _FENCE, _DISPLAY_MATH, _ROLE, _CODE, _LINK_TARGET, _DIRECTIVE_OPTION, _REFERENCE,
                    _DOTTED, _POWER, _NAME):
        text = pattern.sub(blank, text)
    return _LIST_MARKER.sub(lambda m: m.group(1) + " " * (len(m.group(0)) - len(m.group(1))), text)


def typed_numbers(chapter: str, texts: list[str], width: int = 60) -> list[Typed]:
    """Every typed number of ``texts`` (a chapter's markdown cells)."""
    found = []
    for text in texts:
        clean = strip(text)
        for pattern in (_NUMBER, _WORDS):
            for m in pattern.finditer(clean):
                a, b = max(0, m.start() - width), min(len(text), m.end() + width)
                context = " ".join(text[a:b].split())
                before = text[max(0, m.start() - 40):m.start()].replace("\n", " ")
                after = text[m.end():m.end() + 40].replace("\n", " ")
                found.append(Typed(chapter, normalise(m.group(0)), context, re.sub(" +", " ", before),
                                   re.sub(" +", " ", after)))
    return found
