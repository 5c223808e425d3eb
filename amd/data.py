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
DATA_DIR = Path(__file__).resolve().parent.parent / "data"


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


# -- vowel reference data [JW03, Sec. 5.3, Fig. 8] ------------------------------------------------
#: The vowel tables in ``data/``: ``source name -> CSV file``.
VOWEL_TABLES = {"hillenbrand_men": "vowels_hillenbrand_men.csv",
                "hillenbrand_women": "vowels_hillenbrand_women.csv",
                "peterson_barney_men": "vowels_peterson_barney_men.csv"}
#: The teacher's voices and the table each one speaks from.
VOICE_TABLES = {"male": "hillenbrand_men", "female": "hillenbrand_women"}
#: ASCII names of the paper's five vowels /a e i o u/ [JW03, Sec. 5.2, Fig. 9] and the IPA vowel of
#: the tables each one stands for ("a" is the open back vowel /ɑ/ of "hod"; e, i, o, u are the IPA
#: letters themselves: /e/ "hayed", /i/ "heed", /o/ "boat", /u/ "who'd").
VOWEL_ALIASES = {"a": "ɑ", "e": "e", "i": "i", "o": "o", "u": "u"}
#: The non-formant HL values of every vowel: modal glottis (ag = 4 mm²), lips and tongue blade fully
#: open (al = ab = 100 mm²; any area ≥ 30 mm² sounds the same), velum closed (an = 0), no active
#: volume change (ue = 0), as the project notes give for a vowel (al, ab ≥ 30, an = 0, ue = 0).
VOWEL_POSTURE = {"ag": 4.0, "al": 100.0, "ab": 100.0, "an": 0.0, "ue": 0.0}
_VOWEL_FIELDS = ("f0", "f1", "f2", "f3", "f4")


def vowel_table(source: str = "hillenbrand_men") -> dict[str, dict[str, Any]]:
    """One vowel table of ``data/`` as ``IPA vowel -> row`` (``word``, ``f0``, ``f1`` …, and the
    ``*_sd`` columns where the source has them; Hz).

    Sources (:data:`VOWEL_TABLES`): ``"hillenbrand_men"`` (12 vowels, mean and SD of f0, F1–F4),
    ``"hillenbrand_women"`` (5 vowels, means of f0, F1–F4), ``"peterson_barney_men"`` (10 vowels,
    means of f0, F1–F3).
    """
    if source not in VOWEL_TABLES:
        raise ValueError(f"source must be one of {tuple(VOWEL_TABLES)}, got {source!r}")
    return {str(row.pop("vowel")): row for row in read_csv(VOWEL_TABLES[source])}


def _voice_table(voice: str) -> dict[str, dict[str, Any]]:
    if voice not in VOICE_TABLES:
        raise ValueError(f"voice must be one of {tuple(VOICE_TABLES)}, got {voice!r}")
    return vowel_table(VOICE_TABLES[voice])


def _with_aliases(per_vowel: dict[str, Any]) -> dict[str, Any]:
    out = dict(per_vowel)
    out.update({alias: per_vowel[ipa] for alias, ipa in VOWEL_ALIASES.items() if ipa in per_vowel})
    return out


def vowel_targets(voice: str = "male", f0: float | None = None) -> dict[str, dict[str, float]]:
    """The full 10 HL parameters of each vowel of a voice (the teacher's targets) [JW03, Sec. 5.5].

    Formants f1–f4 and f0 are the table means (``"male"``: Hillenbrand et al. 1995 men;
    ``"female"``: Hillenbrand et al. 1995 women); the other five parameters are
    :data:`VOWEL_POSTURE`. Keys are the IPA vowels of the table plus the ASCII names of
    :data:`VOWEL_ALIASES` (``"a"`` is ``"ɑ"``; ``"e i o u"`` are IPA already).

    Every value is clipped into ``amd.speech.mouth.HL_BOUNDS`` so the mouth can speak it. Only the women's
    table needs this: its f0 (215–236 Hz) exceeds the 200 Hz top of the f0 range and becomes 200,
    /ɑ/'s F1 936 → 900 Hz and /i/'s F2 2761 → 2600 Hz (:func:`vowel_table` keeps the measured values).

    Parameters
    ----------
    voice : {"male", "female"}
    f0 : float, optional
        Use this f0 (Hz, within the f0 bounds) for every vowel instead of the table's.

    Returns
    -------
    dict
        ``vowel -> {HL name -> value}`` in ``amd.speech.mouth.HL_NAMES`` order (physical units).
    """
    from amd.speech.mouth import HL_BOUNDS, HL_NAMES, check_hl

    table = _voice_table(voice)
    if f0 is not None:
        from amd.core.validation import check_real

        f0 = check_real("f0", f0, low=HL_BOUNDS["f0"][0], high=HL_BOUNDS["f0"][1])
    targets = {}
    for vowel, row in table.items():
        values = {name: float(row[name]) for name in _VOWEL_FIELDS}
        if f0 is not None:
            values["f0"] = f0
        values.update(VOWEL_POSTURE)
        hl = {name: min(max(values[name], HL_BOUNDS[name][0]), HL_BOUNDS[name][1]) for name in HL_NAMES}
        check_hl(hl, name=f"vowel_targets[{vowel!r}]")
        targets[vowel] = hl
    return _with_aliases(targets)


def vowel_sds(voice: str = "male") -> dict[str, dict[str, float]]:
    """Reference standard deviations (Hz) of f0 and f1–f4 per vowel, keyed like
    :func:`vowel_targets` (for drawing tokens, [JW03, Sec. 5.3, Fig. 8]).

    Only the men's table (Hillenbrand et al. 1995, 45 talkers) has SDs; ``voice="female"`` raises.
    """
    table = _voice_table(voice)
    first = next(iter(table.values()))
    if not all(f"{name}_sd" in first for name in _VOWEL_FIELDS):
        raise ValueError(f"voice {voice!r}: its table ({VOICE_TABLES[voice]}) has no standard deviations; "
                         "only voice='male' has them")
    return _with_aliases({vowel: {name: float(row[f"{name}_sd"]) for name in _VOWEL_FIELDS}
                          for vowel, row in table.items()})

__all__ += ["VOWEL_TABLES", "VOICE_TABLES", "VOWEL_ALIASES", "VOWEL_POSTURE", "vowel_table",
            "vowel_targets", "vowel_sds"]
