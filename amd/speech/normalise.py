r"""Hearing across voices: a voice's vowels mapped onto the book's, from what that voice has said so far.

A woman's /ɑ/ lies 11–24 % higher in each of F1–F3 than a man's (Hillenbrand et al. 1995, ``data/``),
a child's higher still; the robot's memory holds only the contexts of the book's one male voice
(Chapter 11). The robot's ear for another voice (Chapter 12, *Speak to it*) does three things:

1. **Measures** the vowel (:func:`voice_features`): f0 and F1–F3 of its steady part
   (:func:`amd.speech.recording.steady_part`), the median over its middle half of the project's LPC
   formants of 40 ms frames every 10 ms (:func:`amd.speech.lpc.frame_formants`, order 12 at 12 kHz),
   as natural logarithms ``y = (ln f0, ln F1, ln F2, ln F3)``.
2. **Normalises** it by the voice's offset ``δ`` from the book's voice, ``y − δ``: Nearey's (1978)
   log-mean normalisation with a mean per formant (his *individual* log-mean, called CLIH\ :sub:`i`
   by Adank, Smits & van Hout 2004, who found it and Lobanov's (1971) z-scores the two best of
   twelve methods at removing the speaker while keeping the vowel), expressed in the book's voice:
   the voice's log-mean minus the book voice's log-mean. Uniform scaling by one factor ``e^c`` for all
   formants is vocal tract length normalisation (Lee & Rose 1998; Nordström & Lindblom 1975).
3. **Hears it in its own voice** (:func:`own_posture`): the robot's mouth says the normalised f0 and
   formants, and its ear makes the context of that sound (analysis by synthesis, Halle & Stevens
   1962): contexts of every voice are then contexts of one voice, and the robot's memory retrieves a
   state for them as for the book's voice.

**The offset, online** (:func:`estimate_offset`). A log-mean needs every vowel of the voice: after one
or two vowels the voice's mean is that of those vowels, not of the voice. So the offset is estimated
against the book voice's *same* vowels — the references ``r_s``, what the robot heard in each of its
states from the book's voice — whichever vowels the voice has said. Which reference a token ``y_t``
belongs to is not told; the offset is the maximum a posteriori one under

.. math::

    y_t - \delta \sim \mathcal N(r_{a(t)}, W^{-1}), \qquad
    \delta_{1..3} \sim \mathcal N\big(\tfrac{1}{3}\delta_0 \mathbf 1,\;
        \sigma_u^2 \mathbf 1 \mathbf 1^\top + \sigma_e^2 I\big),

each token at its nearest reference. Its mean is Miller's (1989) sensory reference, which scales
with the cube root of the voice's f0 (``δ₀``, estimated first as f0's own log-mean with a prior).
The optimum is sought from two starts — the best uniform scale ``δ = c 1`` on a grid (Lee & Rose's
1998 search for the warp factor that best fits the model) and the best of every combination of
per-formant offsets on a coarser grid (:data:`OFFSET_GRID`) — each refined by hard
expectation–maximisation over the assignments ``a(t)`` and ``δ`` (a weighted least-squares step with
the prior); the one of least cost is kept. With all five vowels heard and assigned right, ``δ`` is
Nearey's log-mean difference, shrunk by the prior. The scales come from ``data/`` (:func:`prior`):
``W^{-1/2}`` the men's between-talker SDs of each formant (Hillenbrand et al. 1995), ``σ_u`` their
mean, ``σ_e`` the least of them (F3's); f0's prior SD is the children's mean log ratio to the men.

**The vowel space's size** (:func:`estimate_map`). An offset shifts a voice's vowels; it does not
make its vowel space larger or smaller. A voice whose vowels spread further apart than the book
voice's — VocalTractLab's JD3 says /i/ with an F1 of about 220 Hz and /ɑ/ with 770 Hz, the book's
voice 340 and 770 — keeps, after any one offset, a part of its vowels beyond the book voice's. So
each formant also has a log-scale ``β`` about the book voice's centre ``c`` (the mean of the
references): the voice says state ``s`` as ``δ + c + (1 + β) ⊙ (r_s − c)``, and a token is heard
as ``c + (y − δ − c) / (1 + β)`` — Lobanov's (1971) z-scores, whose divisor is the speaker's own
spread, read on the log scale and estimated against the book voice's vowels, as the offset is.
``β ∼ N(0, σ_β² I)`` with ``σ_β`` how much the five vowels' log vowel space of the Hillenbrand women and
children differs in size from the men's (the root mean square over their formants of the slope
of their means on the men's, less one); with one vowel heard the offset and the scale cannot be
told apart and the prior, tighter on the scale, keeps it near 0. From :func:`estimate_offset`'s
offset, hard expectation–maximisation over the assignments and ``(δ, β)`` (a weighted least-squares
step with both priors).
"""

from __future__ import annotations

import functools
from collections import OrderedDict
from typing import Any, NamedTuple

import numpy as np

from amd.core.tables import read_csv
from amd.core.validation import check_array, check_int
from amd.speech.lpc import frame_formants
from amd.speech.mouth import HL_BOUNDS, HL_NAMES, MIN_FORMANT_GAP, to_normalized
from amd.speech.recording import FRAME_SECONDS, HOP_SECONDS, RecordingError, resample, steady_part, voicing
from amd.speech.vowels import VOWEL_ALIASES, VOWELS, vowel_table

__all__ = ["FEATURES", "ANALYSIS_RATE", "ANALYSIS_ORDER", "OFFSET_GRID", "MILLER_EXPONENT", "Prior", "prior", "voice_features", "estimate_offset", "own_posture", "UNIFORM_GRID",
           "EM_ITERATIONS", "MAX_VOICE_TOKENS", "MAPS_REMEMBERED", "VoiceMap", "estimate_map", "VoiceNormaliser"]

#: The features of a heard vowel: the natural logarithms of these (Hz).
FEATURES = ("f0", "F1", "F2", "F3")
#: The rate and LPC order at which a heard vowel's formants are measured: Praat's rule of five
#: formants below a ceiling of half the rate (its manual's *Formant analysis*; 6 kHz lies between a
#: man's 5 and a child's 6.2 kHz ceilings, ``amd.speech.voices.FORMANT_CEILING``) plus one pole pair
#: for the source and radiation. On the stored voices it errs by more than 10 % on 1 of their 315
#: formants (eSpeak's f4 voice, whose echo adds peaks; order 18 at 16 kHz: 11 of them).
ANALYSIS_RATE = 12000
ANALYSIS_ORDER = 12
#: The uniform log-scales searched first (Lee & Rose 1998 search warp factors 0.88–1.12; the
#: voices here reach a child's, ``e^0.28``).
UNIFORM_GRID = np.round(np.arange(-0.5, 0.5001, 0.01), 2)
#: The offsets of F1–F3 searched jointly (every combination, 0.08 apart): the second start.
OFFSET_GRID = np.array(np.meshgrid(*[np.round(np.arange(-0.48, 0.4801, 0.08), 2)] * 3, indexing="ij")).reshape(3, -1).T
#: A voice's formants scale with the cube root of its f0 (Miller 1989's sensory reference,
#: ``168 (f0 / 168)^(1/3)`` Hz): the prior's mean uniform log-scale is a third of f0's log offset.
MILLER_EXPONENT = 1.0 / 3.0
#: Rounds of hard expectation–maximisation after the grid search (it stops when no token changes).
EM_ITERATIONS = 10
#: The most tokens of one voice kept (the newest).
MAX_VOICE_TOKENS = 64


class Prior(NamedTuple):
    """The scales of :func:`estimate_offset` and :func:`estimate_map` (log units): the within-vowel SD
    of f0 and F1–F3, the prior SD of a uniform formant scale about Miller's prediction, of each
    formant's own deviation from it, of f0's offset, and of each formant's vowel-space log-scale
    ``β`` (0: the offset alone)."""

    within: np.ndarray
    uniform: float
    each: float
    f0: float
    size: float = 0.0


@functools.lru_cache(maxsize=1)
def prior() -> Prior:
    """The scales from ``data/`` (the module docstring): the men's between-talker SDs (Hillenbrand
    et al. 1995) for the within-vowel spread; a voice's uniform scale spreads about Miller's
    prediction as much as the men's formants do (their mean SD), each formant's own deviation as
    little as the least spread formant (F3's); f0's offset as far as the children's f0 lies."""
    men = vowel_table("hillenbrand_men")
    children = {str(r["vowel"]): r for r in _children()}
    rows = [men[VOWEL_ALIASES[v]] for v in VOWELS]
    within = np.array([np.mean([r[f"{k}_sd"] / r[k] for r in rows]) for k in ("f0", "f1", "f2", "f3")])
    f0_ratio = np.mean([np.log(children[VOWEL_ALIASES[v]]["f0"] / men[VOWEL_ALIASES[v]]["f0"]) for v in VOWELS])
    return Prior(within, float(within[1:].mean()), float(within[1:].min()), float(f0_ratio),
                 _size_spread(men, (vowel_table("hillenbrand_women"), children)))


def _size_spread(men: dict[str, Any], others: tuple[dict[str, Any], ...]) -> float:
    """``σ_β`` (the module docstring): the root mean square over the groups ``others`` and F1–F3 of
    the least-squares slope of their five vowels' centred log means on the men's, less one."""
    def logs(table: dict[str, Any]) -> np.ndarray:
        a = np.log(np.array([[table[VOWEL_ALIASES[v]][k] for k in ("f1", "f2", "f3")] for v in VOWELS], dtype=float))
        return a - a.mean(axis=0)
    m = logs(men)
    slopes = [np.sum(m * g, axis=0) / np.sum(m * m, axis=0) for g in map(logs, others)]
    return float(np.sqrt(np.mean((np.array(slopes) - 1.0) ** 2)))


def _children() -> list[dict[str, Any]]:
    return list(read_csv("vowels_hillenbrand_children.csv"))


def voice_features(samples: Any, fs: int, steady: bool = True) -> np.ndarray:
    """``(ln f0, ln F1, ln F2, ln F3)`` of a heard vowel (the module docstring, step 1); NaN where a
    formant is not found.

    The steady part is found as in :func:`amd.speech.recording.steady_part` (``steady=False``, or a
    sound without one: the whole sound); its middle half is resampled to :data:`ANALYSIS_RATE` and
    cut into 40 ms frames every 10 ms, each fitted by LPC of order :data:`ANALYSIS_ORDER`; each
    formant is the median over the frames.
    """
    x = check_array("samples", samples, shape=(None,))
    fs = check_int("fs", fs, low=8000)
    try:
        if not steady:
            raise RecordingError("measured whole")
        start, end, f0 = steady_part(x, fs)
        part = x[start + (end - start) // 4:end - (end - start) // 4]
    except RecordingError:
        part = x
        _, strength, pitch = voicing(x, fs)
        f0 = float(np.median(pitch[strength >= np.median(strength)])) if len(pitch) else float("nan")
    part = resample(part, fs, ANALYSIS_RATE)
    n, hop = int(round(FRAME_SECONDS * ANALYSIS_RATE)), int(round(HOP_SECONDS * ANALYSIS_RATE))
    if len(part) < n:
        return np.full(4, np.nan)
    frames = np.lib.stride_tricks.sliding_window_view(part, n)[::hop]
    frames = frames[np.any(frames != 0, axis=1)]
    if not len(frames):
        return np.full(4, np.nan)
    formants, _ = frame_formants(frames, ANALYSIS_RATE, order=ANALYSIS_ORDER, n_formants=3)
    with np.errstate(all="ignore"):
        med = np.array([np.nanmedian(f) if np.isfinite(f).any() else np.nan for f in formants.T])
        return np.log(np.concatenate([[f0], med]))


def _assign(y: np.ndarray, delta: np.ndarray, refs: np.ndarray, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The nearest reference of each token after removing ``delta`` (F1–F3), and its squared distance."""
    d = (((y[:, None, 1:] - delta[None, None, 1:] - refs[None, :, 1:]) / scale[1:]) ** 2).sum(axis=-1)
    return np.argmin(d, axis=1), d.min(axis=1)


def _grid_best(residual: np.ndarray, deltas: np.ndarray, mean: np.ndarray, precision: np.ndarray,
               scale: np.ndarray) -> np.ndarray:
    """The candidate offset (row of ``deltas``, F1–F3) of least posterior cost, each token at its
    nearest reference (``residual``: tokens − references, ``(n, m, 3)``)."""
    best, best_cost = deltas[0], np.inf
    r = residual / scale
    for start in range(0, len(deltas), 512):
        d = deltas[start:start + 512]
        cost = ((r[None] - (d / scale)[:, None, None, :]) ** 2).sum(-1).min(-1).sum(-1)
        dev = d - mean
        cost = cost + np.einsum("gi,ij,gj->g", dev, precision, dev)
        k = int(np.argmin(cost))
        if cost[k] < best_cost:
            best, best_cost = d[k], float(cost[k])
    return best


def _offset_prior(p: Prior, f0_offset: float) -> tuple[np.ndarray, np.ndarray]:
    """The prior of ``δ₁..₃`` (the module docstring): Miller's mean for a voice whose f0 lies
    ``f0_offset`` from the book voice's, and the precision of ``σ_u² 11ᵀ + σ_e² I``."""
    return (np.full(3, MILLER_EXPONENT * f0_offset),
            np.linalg.inv(p.uniform ** 2 * np.ones((3, 3)) + p.each ** 2 * np.eye(3)))


def estimate_offset(tokens: Any, references: Any, scales: Prior | None = None) -> np.ndarray:
    """The voice's offset ``δ`` (4 log units: f0, F1–F3) from its tokens and the book voice's
    references (the module docstring).

    Parameters
    ----------
    tokens : array_like, shape (n, 4)
        :func:`voice_features` of what the voice has said (rows with a NaN are ignored).
    references : array_like, shape (m, 4)
        The book voice's features in each of the robot's states (rows with a NaN are ignored).
    scales : Prior, optional
        Default :func:`prior`.

    Returns
    -------
    numpy.ndarray, shape (4,)
        Zero without tokens or references (the prior's mean).
    """
    p = prior() if scales is None else scales
    y = np.asarray(tokens, dtype=float).reshape(-1, 4)
    refs = np.asarray(references, dtype=float).reshape(-1, 4)
    y, refs = y[np.all(np.isfinite(y), axis=1)], refs[np.all(np.isfinite(refs), axis=1)]
    delta = np.zeros(4)
    if not len(y) or not len(refs):
        return delta
    n = len(y)
    w0 = 1.0 / p.within[0] ** 2
    delta[0] = w0 * np.sum(y[:, 0] - refs[:, 0].mean()) / (n * w0 + 1.0 / p.f0 ** 2)
    mean, precision = _offset_prior(p, delta[0])
    residual = y[:, None, 1:] - refs[None, :, 1:]
    starts = [_grid_best(residual, np.repeat(UNIFORM_GRID[:, None], 3, axis=1), mean, precision, p.within[1:]),
              _grid_best(residual, OFFSET_GRID, mean, precision, p.within[1:])]
    w = np.diag(1.0 / p.within[1:] ** 2)
    best, best_cost = None, np.inf
    for start in starts:
        d = np.concatenate([[delta[0]], start])
        assigned = None
        for _ in range(EM_ITERATIONS):
            a, _ = _assign(y, d, refs, p.within)
            if assigned is not None and np.array_equal(a, assigned):
                break
            assigned = a
            d[1:] = np.linalg.solve(n * w + precision, w @ (y[:, 1:] - refs[a, 1:]).sum(axis=0) + precision @ mean)
        cost = float(_assign(y, d, refs, p.within)[1].sum() + (d[1:] - mean) @ precision @ (d[1:] - mean))
        if cost < best_cost:
            best, best_cost = d, cost
    return best


class VoiceMap(NamedTuple):
    """A voice's map onto the book's (:func:`estimate_map`): its offset ``δ`` (f0, F1–F3), each
    formant's vowel-space log-scale ``β`` and the book voice's centre ``c`` (F1–F3), log units."""

    offset: np.ndarray
    size: np.ndarray
    centre: np.ndarray

    def apply(self, features: Any) -> np.ndarray:
        """Features ``(..., 4)`` heard in the book's voice: ``f0 − δ₀`` and ``c + (y − δ − c) / (1 + β)``."""
        y = np.asarray(features, dtype=float)
        out = np.empty(np.broadcast_shapes(y.shape, (4,)))
        out[..., 0] = y[..., 0] - self.offset[0]
        out[..., 1:] = self.centre + (y[..., 1:] - self.offset[1:] - self.centre) / (1.0 + self.size)
        return out


def estimate_map(tokens: Any, references: Any, scales: Prior | None = None) -> VoiceMap:
    """The voice's :class:`VoiceMap` from its tokens and the book voice's references (the module
    docstring: the offset of :func:`estimate_offset`, then the offset and the vowel space's log-scale
    together).

    Parameters are those of :func:`estimate_offset`. With a prior ``size`` of 0, or tokens of fewer
    than two references, the scale is 0 and the offset :func:`estimate_offset`'s.
    """
    p = prior() if scales is None else scales
    y = np.asarray(tokens, dtype=float).reshape(-1, 4)
    refs = np.asarray(references, dtype=float).reshape(-1, 4)
    y, refs = y[np.all(np.isfinite(y), axis=1)], refs[np.all(np.isfinite(refs), axis=1)]
    delta = estimate_offset(y, refs, p)
    centre = refs[:, 1:].mean(axis=0) if len(refs) else np.zeros(3)
    size = np.zeros(3)
    if p.size <= 0 or not len(y) or len(refs) < 2:
        return VoiceMap(delta, size, centre)
    w = 1.0 / p.within[1:] ** 2
    offset_mean, offset_precision = _offset_prior(p, delta[0])
    mean = np.concatenate([offset_mean, np.zeros(3)])
    precision = np.zeros((6, 6))
    precision[:3, :3] = offset_precision
    precision[3:, 3:] = np.eye(3) / p.size ** 2
    theta = np.concatenate([delta[1:], size])
    assigned = None
    for _ in range(EM_ITERATIONS):
        said = theta[:3] + centre + (1.0 + theta[3:]) * (refs[:, 1:] - centre)
        a = np.argmin((((y[:, None, 1:] - said[None]) ** 2) * w).sum(axis=-1), axis=1)
        if assigned is not None and np.array_equal(a, assigned):
            break
        assigned = a
        x = refs[a, 1:] - centre  # the assigned vowels about the centre
        r = y[:, 1:] - centre - x  # what the offset and the scale must explain
        lhs, rhs = precision.copy(), precision @ mean
        idx = np.arange(3)
        lhs[idx, idx] += w * len(y)
        lhs[idx, idx + 3] += w * x.sum(axis=0)
        lhs[idx + 3, idx] += w * x.sum(axis=0)
        lhs[idx + 3, idx + 3] += w * (x ** 2).sum(axis=0)
        rhs[:3] += w * r.sum(axis=0)
        rhs[3:] += w * (x * r).sum(axis=0)
        theta = np.linalg.solve(lhs, rhs)
    return VoiceMap(np.concatenate([[delta[0]], theta[:3]]), theta[3:], centre)


def own_posture(features: Any, rest: Any) -> np.ndarray:
    """The point of ``[0, 1]^10`` at which the robot's mouth says normalised features
    ``(ln f0, ln F1, ln F2, ln F3)``: ``rest`` with f0–f3 replaced, clipped into the mouth's bounds and
    kept :data:`~amd.speech.mouth.MIN_FORMANT_GAP` apart (NaN features keep the rest's values)."""
    y = check_array("features", features, shape=(4,))
    point = check_array("rest", rest, shape=(10,), low=0.0, high=1.0).copy()
    names = ("f0", "f1", "f2", "f3")
    hz = {}
    for name, v in zip(names, y):
        lo, hi = HL_BOUNDS[name]
        k = HL_NAMES.index(name)
        hz[name] = float(np.clip(np.exp(v), lo, hi)) if np.isfinite(v) else lo + point[k] * (hi - lo)
    for lower, upper in (("f1", "f2"), ("f2", "f3")):
        hz[upper] = max(hz[upper], hz[lower] + MIN_FORMANT_GAP)
    f4 = HL_BOUNDS["f4"][0] + point[HL_NAMES.index("f4")] * (HL_BOUNDS["f4"][1] - HL_BOUNDS["f4"][0])
    hz["f3"] = min(hz["f3"], f4 - MIN_FORMANT_GAP)
    hl = {n: HL_BOUNDS[n][0] + point[HL_NAMES.index(n)] * (HL_BOUNDS[n][1] - HL_BOUNDS[n][0]) for n in HL_NAMES}
    hl.update(hz)
    return np.asarray(to_normalized(hl), dtype=float).clip(0.0, 1.0)


#: How many maps (:meth:`VoiceNormaliser.map`) are remembered across normalisers.
MAPS_REMEMBERED = 256
_MAPS: OrderedDict[bytes, VoiceMap] = OrderedDict()


class VoiceNormaliser:
    """One voice's tokens so far and its offset from the book's voice (Chapter 12).

    Parameters
    ----------
    tokens : array_like, shape (n, 4), optional
        Features heard from the voice before (a saved normaliser); the newest
        :data:`MAX_VOICE_TOKENS` are kept.
    """

    def __init__(self, tokens: Any = None) -> None:
        t = np.zeros((0, 4)) if tokens is None else np.asarray(tokens, dtype=float).reshape(-1, 4)
        if not np.all(np.isfinite(t) | np.isnan(t)) or np.any(np.abs(t[np.isfinite(t)]) > 20):
            raise ValueError("a voice's tokens must be log-frequencies")
        self.tokens = t[-MAX_VOICE_TOKENS:].copy()
        self._map: tuple[bytes, VoiceMap] | None = None

    def add(self, features: Any) -> None:
        """Remember one token's features (the voice said it); the same recording heard again (equal
        features) adds nothing."""
        f = np.asarray(features, dtype=float).reshape(1, 4)
        if len(self.tokens) and np.any(np.all((self.tokens == f) | (np.isnan(self.tokens) & np.isnan(f)), axis=1)):
            return
        self.tokens = np.concatenate([self.tokens, f])[-MAX_VOICE_TOKENS:]
        self._map = None

    def map(self, references: Any) -> VoiceMap:
        """:func:`estimate_map` of the tokens so far against ``references`` (remembered until either
        changes; and, read-only, for the last :data:`MAPS_REMEMBERED` pairs of tokens and references
        of any normaliser: copies of one robot hearing one voice make the same maps)."""
        refs = np.asarray(references, dtype=float).reshape(-1, 4)
        key = bytes(str((refs.shape, self.tokens.shape)), "ascii") + refs.tobytes() + self.tokens.tobytes()
        if self._map is None or self._map[0] != key:
            known = _MAPS.get(key)
            if known is None:
                known = estimate_map(self.tokens, refs)
                for a in known:
                    a.flags.writeable = False
                _MAPS[key] = known
                if len(_MAPS) > MAPS_REMEMBERED:
                    _MAPS.popitem(last=False)
            else:
                _MAPS.move_to_end(key)
            self._map = (key, known)
        return self._map[1]

    def offset(self, references: Any) -> np.ndarray:
        """The offset ``δ`` of :meth:`map` (the shift of the book voice's centre)."""
        return self.map(references).offset.copy()

    def normalise(self, features: Any, references: Any) -> np.ndarray:
        """Features ``(..., 4)`` of this voice heard in the book's voice (:meth:`VoiceMap.apply`)."""
        return self.map(references).apply(features)
