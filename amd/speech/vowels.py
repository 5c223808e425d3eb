"""The teacher's vowels: reference formants as HL parameters, points of the cube, tokens [JW03, Sec. 5.2–5.5, Fig. 8–9].

The reference tables of ``data/`` (Hillenbrand et al. 1995 men and women, Peterson & Barney 1952
men) give f0 and F1–F4; the other five HL parameters of a vowel are :data:`VOWEL_POSTURE`. A vowel's
target in the learners' unit cube is :math:`(h - h_{low}) / (h_{high} - h_{low})` per parameter
(:func:`amd.speech.mouth.to_normalized`). Chapter 6, *Vowel learning*.
"""

from __future__ import annotations

import functools

from typing import Any

import numpy as np

from amd.core.tables import read_csv
from amd.core.validation import check_choice, check_int, check_real
from amd.speech.mouth import HL_BOUNDS, HL_NAMES, check_hl, to_normalized

__all__ = ["VOWELS", "VOICES", "VOWEL_TABLES", "VOICE_TABLES", "VOWEL_ALIASES", "VOWEL_POSTURE",
           "vowel_table", "vowel_targets", "vowel_sds", "vowel_point", "vowel_tokens"]

#: The vowels of Fig. 9 [JW03, Sec. 5.2], the ones a session or the brain is taught.
VOWELS = ("a", "e", "i", "o", "u")
#: The teacher's voices.
VOICES = ("male", "female")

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
    return {str(row["vowel"]): {k: v for k, v in row.items() if k != "vowel"} for row in _rows(source)}


@functools.lru_cache(maxsize=None)
def _rows(source: str) -> tuple[dict[str, Any], ...]:
    """The rows of a table as read once per process (every session and listener reads the targets;
    :func:`vowel_table` hands out copies)."""
    return tuple(read_csv(VOWEL_TABLES[source]))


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
    table = _voice_table(voice)
    if f0 is not None:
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


def vowel_point(vowel: str, voice: str = "male") -> np.ndarray:
    """A vowel's HL parameters as a point of ``[0, 1]^10`` (the synthetic teacher's target)."""
    check_choice("voice", voice, VOICES)
    points = _vowel_points(voice)
    if vowel not in points:
        raise ValueError(f"vowel must be one of {tuple(points)}, got {vowel!r}")
    return points[vowel].copy()


@functools.lru_cache(maxsize=None)
def _vowel_points(voice: str) -> dict[str, np.ndarray]:
    """Every vowel of a voice as a point of the cube, computed once per process (read-only arrays)."""
    points = {}
    for vowel, hl in vowel_targets(voice=voice).items():
        point = np.asarray(to_normalized(hl), dtype=float)
        point.flags.writeable = False
        points[vowel] = point
    return points


def vowel_tokens(vowel: str, n: int, rng: np.random.Generator, voice: str = "male",
                 sd_scale: float = 1.0) -> np.ndarray:
    """``n`` tokens of ``vowel`` as points of ``[0, 1]^10``, shape ``(n, 10)`` [JW03, Sec. 5.3, Fig. 8].

    Each HL parameter with a reference SD (f0, f1–f4) is drawn ``N(mean, (sd_scale · SD)²)``
    (:func:`vowel_sds`) and clipped into its bounds; the others keep the vowel's values. The
    mouth keeps ``f1 < f2 < f3 < f4`` when it speaks the point (:func:`amd.speech.mouth.from_normalized`).
    """
    n = check_int("n", n, low=1)
    sd_scale = check_real("sd_scale", sd_scale, low=0.0)
    mean = vowel_targets(voice=voice)[vowel]
    sds = vowel_sds(voice=voice)[vowel] if sd_scale > 0 else {}
    names = [k for k in HL_NAMES if k in sds]
    draws = rng.standard_normal((n, len(names)))
    out = np.tile(to_normalized(mean), (n, 1))
    for j, name in enumerate(names):
        i = HL_NAMES.index(name)
        low, high = HL_BOUNDS[name]
        value = mean[name] + sd_scale * sds[name] * draws[:, j]
        out[:, i] = (np.clip(value, low, high) - low) / (high - low)
    return out
