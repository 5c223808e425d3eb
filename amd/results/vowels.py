"""Vowel learning: the mouth, Fig. 8, Fig. 9 and context learning (Chapter 6) [JW03, Sec. 5].

Fig. 9 [JW03, Sec. 5.5]: for every vowel and run a fresh brain (:class:`amd.teaching.brain.Brain`)
hears the teacher say the vowel each tick and answers; the teacher rewards by the distance of the
answer to the vowel in the normalised HL cube. Context learning [JW03, Sec. 5.2]: one brain is
taught several situations interleaved (imitate /a e i u/, answer /e/ to /o/). Fig. 8 [JW03, Sec.
5.3]: the contexts of vowel tokens as the brain senses them.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from amd.core.dudc import DUDCConfig
from amd.core.streams import stream
from amd.core.validation import check_array, check_int
from amd.speech.context import SOMATIC_DIM, Context, load_context_stats
from amd.speech.ear import LISTENING_EAR, Ear, EarConfig
from amd.speech.hl import FORMANT_NAMES, HL_NAMES
from amd.speech.lpc import lpc_formants
from amd.speech.mouth import Mouth
from amd.speech.vowels import VOWELS, vowel_targets, vowel_tokens
from amd.teaching.acoustic import AcousticTeacher
from amd.teaching.brain import Brain, tick_together
from amd.teaching.vowel_teacher import REST_POSTURE, VowelTeacher
from amd.results.base import ITERATIONS, Option, Result, RUNS, SEED

__all__ = ["FIG9_COLUMNS", "CONTEXT_COLUMNS", "DEFAULT_MAPPING", "TEACHER_COLUMNS", "FORMANT_DIMS",
           "FORMANT_VALIDATION_COLUMNS", "FIG9_SUMMARY_COLUMNS", "VARIANT_COLUMNS", "FIG9_VARIANTS",
           "CONTEXT_SUMMARY_COLUMNS", "MEMORY_COLUMNS", "SEPARATION_COLUMNS", "EARS",
           "fig9", "fig9_rows", "fig9_points", "fig9_summary", "fig9_variants", "context_learning",
           "context_rows", "context_trace", "context_summary", "memory_comparison", "vowel_contexts",
           "separation", "ear_separation", "compare_teachers", "formant_validation", "RESULTS"]

FIG9_COLUMNS = ("vowel", "iteration", "distance", "runs")
CONTEXT_COLUMNS = ("task", "context", "iteration", "distance")
#: The context task of Sec. 5.2: imitate /a e i u/, answer /e/ to /o/.
DEFAULT_MAPPING = {"a": "a", "e": "e", "i": "i", "o": "e", "u": "u"}
#: Coordinates of f1…f4 in the 10 HL parameters (:data:`amd.speech.hl.HL_NAMES`).
FORMANT_DIMS = tuple(HL_NAMES.index(n) for n in FORMANT_NAMES)
TEACHER_COLUMNS = ("teacher", "vowel", "iteration", "distance", "formant_distance",
                   "acoustic_distance", "runs")



def fig9(iterations: int = 600, runs: int = 10, seed: int = 0, context: str = "ear",
         vowels: tuple[str, ...] = VOWELS, learner: str = "dudc", learner_config: Any = None,
         token_sd: float = 0.25, voice: str = "male", memory: str | None = None) -> list[dict[str, Any]]:
    """Fig. 9: learning each vowel with the synthetic teacher [JW03, Sec. 5.5, Fig. 9].

    For every vowel and run a fresh brain hears the teacher say the vowel each tick and answers;
    the teacher rewards by the distance of the answer to the vowel in normalised HL space.

    Parameters
    ----------
    iterations : int
        Ticks per run (paper: 600).
    runs : int
        Independent brains per vowel (10).
    seed : int
        Seed; run ``r`` of vowel ``v`` uses the stream ``(seed, 9, v, r)``.
    context : {"ear", "hl"}
        The brain's context (``"hl"`` is what the paper used for Fig. 9).
    vowels, learner, learner_config, token_sd, voice, memory :
        The vowels, the learner of each state, the teacher's token spread and voice, the memory.

    Returns
    -------
    list of dict
        Rows ``vowel, iteration, distance, runs`` (:data:`FIG9_COLUMNS`) for iterations ``0 …
        iterations``: the mean over runs of the distance from the learner's point (the brain's
        current answer to the vowel) to the target; iteration 0 is the rest posture.
    """
    runs = check_int("runs", runs, low=1)
    return fig9_rows(fig9_points(iterations, runs, seed, context, vowels, learner, learner_config,
                                 token_sd, voice, memory=memory))


def fig9_rows(points: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The rows of :func:`fig9` from the result of :func:`fig9_points`."""
    rows = []
    for vowel in points["vowels"]:
        dist = np.linalg.norm(points[vowel] - points[f"{vowel}/target"], axis=-1)
        rows.extend({"vowel": vowel, "iteration": n, "distance": float(d), "runs": dist.shape[0]}
                    for n, d in enumerate(dist.mean(axis=0)))
    return rows


def fig9_points(iterations: int = 600, runs: int = 10, seed: int = 0, context: str = "ear",
                vowels: tuple[str, ...] = VOWELS, learner: str = "dudc", learner_config: Any = None,
                token_sd: float = 0.25, voice: str = "male", judge: str = "hl",
                record: tuple[int, ...] = (), memory: str | None = None,
                listener: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The runs behind :func:`fig9`: the brain's answer to each vowel at every iteration.

    Returns ``{vowel: (runs, iterations + 1, 10)}`` points (iteration 0 = the rest posture),
    ``"vowels"``, ``"<vowel>/target"`` (the target point) and ``"<vowel>/states"`` (``(runs,)``
    states created).
    ``judge="acoustic"`` lets :class:`amd.teaching.acoustic.AcousticTeacher` reward instead of the
    synthetic teacher, ``judge="listener"`` the :class:`amd.teaching.listener.Listener` (with the
    keywords ``listener``; Chapter 10). ``record`` lists iterations at which run 0's attempt is spoken and kept, in
    ``"<vowel>/sounds"`` (``(len(record), samples)``), for listening to the robot learn.

    All brains (every run of every vowel) are ticked in lockstep
    (:func:`amd.teaching.brain.tick_together`: their listeners hear all attempts in one batch), each
    drawing from its own stream as if it ran alone: the numbers are those of ticking each brain to
    the end in turn (``tests/teaching/test_lockstep.py``).
    """
    iterations = check_int("iterations", iterations, low=1)
    runs = check_int("runs", runs, low=1)
    seed = check_int("seed", seed, low=0)
    record = tuple(record)
    brains, teachers = [], []
    for vi, vowel in enumerate(vowels):
        for r in range(runs):
            rng = stream(seed, 9, vi, r)
            teachers.append(VowelTeacher({vowel: vowel}, voice=voice, token_sd=token_sd, judge=judge, rng=rng,
                                         listener=listener))
            brains.append(Brain(context=context, learner=learner, learner_config=learner_config,
                                memory=memory, rng=rng))
    heard = [v for v in vowels for _ in range(runs)]
    first = np.arange(len(brains)) % runs == 0  # run 0 of each vowel: its attempts are recorded
    points = np.empty((len(brains), iterations + 1, SOMATIC_DIM))
    points[:, 0] = [b.rest_posture for b in brains]
    sounds: list[list[np.ndarray]] = [[] for _ in vowels]
    for n in range(1, iterations + 1):
        speak = first & (n in record)
        ticks = tick_together(brains, teachers, heard, speak)
        for k, (brain, tick) in enumerate(zip(brains, ticks)):
            points[k, n] = brain.learner(tick.state).point[0]
            if speak[k]:
                sounds[k // runs].append(tick.sound)
    out: dict[str, Any] = {"vowels": tuple(vowels)}
    for vi, vowel in enumerate(vowels):
        out[vowel] = points[vi * runs:(vi + 1) * runs]
        out[f"{vowel}/target"] = teachers[vi * runs].target(vowel)
        out[f"{vowel}/states"] = np.array([b.n_states for b in brains[vi * runs:(vi + 1) * runs]], dtype=np.int64)
        if record:
            out[f"{vowel}/sounds"] = np.array(sounds[vi])
    return out


def context_learning(iterations: int = 600, seed: int = 0,
                     mapping: Mapping[str, str] | None = None, context: str = "ear",
                     learner: str = "dudc", learner_config: Any = None, token_sd: float = 0.25,
                     voice: str = "male", memory: str | None = None) -> list[dict[str, Any]]:
    """Context-based learning: one brain, several tasks taught interleaved [JW03, Sec. 5.2].

    The teacher says the vowels of ``mapping`` in a random order each round and rewards the answer
    by its distance to ``mapping[heard]`` (default :data:`DEFAULT_MAPPING`: imitate /a e i u/ and
    answer /e/ to /o/). The brain is the same as in :func:`fig9`: it has to find out from the
    rewards alone that the contexts need different answers.

    Parameters
    ----------
    iterations : int
        Presentations of each context (600).
    seed : int
        Seed.
    mapping, context, learner, learner_config, token_sd, voice, memory :
        The task, and as in :func:`fig9`.

    Returns
    -------
    list of dict
        Rows ``task, context, iteration, distance`` (:data:`CONTEXT_COLUMNS`): ``task`` is
        ``"imitate"`` or ``"<heard>-><wanted>"``; ``iteration`` counts the presentations of that
        context (0 = before the first); ``distance`` is from the brain's answer to the context (the
        point of the state it retrieved) to the wanted vowel.
    """
    return context_rows(context_trace(iterations, seed, mapping, context, learner, learner_config,
                                      token_sd, voice, memory))


def context_rows(trace: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The rows of :func:`context_learning` from the result of :func:`context_trace`."""
    rows = []
    for heard, dist in trace["distance"].items():
        wanted = trace["mapping"][heard]
        task = "imitate" if heard == wanted else f"{heard}->{wanted}"
        rows.extend({"task": task, "context": heard, "iteration": n, "distance": float(d)}
                    for n, d in enumerate(dist))
    return rows


def context_trace(iterations: int = 600, seed: int = 0,
                  mapping: Mapping[str, str] | None = None, context: str = "ear",
                  learner: str = "dudc", learner_config: Any = None, token_sd: float = 0.25,
                  voice: str = "male", memory: str | None = None) -> dict[str, Any]:
    """The run behind :func:`context_learning`: per-context distances, states and the brain.

    Returns a dict with ``distance`` (``{heard: (iterations + 1,)}``), ``states`` (``{heard: state ids
    retrieved at each presentation}``), ``mapping``, ``brain`` and ``teacher``.
    """
    iterations = check_int("iterations", iterations, low=1)
    seed = check_int("seed", seed, low=0)
    mapping = dict(DEFAULT_MAPPING if mapping is None else mapping)
    rng = stream(seed, 52)
    teacher = VowelTeacher(mapping, voice=voice, token_sd=token_sd, rng=rng)
    brain = Brain(context=context, learner=learner, learner_config=learner_config, memory=memory,
                  rng=rng)
    heard_order = list(mapping)
    dist = {v: [teacher.distance(v, brain.rest_posture)] for v in heard_order}
    states: dict[str, list[int]] = {v: [] for v in heard_order}
    for _ in range(iterations):
        for i in rng.permutation(len(heard_order)):
            heard = heard_order[i]
            tick = brain.tick(teacher, heard)
            states[heard].append(tick.state)
            dist[heard].append(teacher.distance(heard, brain.learner(tick.state).point))
    return {"distance": {v: np.asarray(d) for v, d in dist.items()},
            "states": {v: np.asarray(s) for v, s in states.items()},
            "mapping": mapping, "brain": brain, "teacher": teacher}


def vowel_contexts(vowels: tuple[str, ...] = VOWELS, tokens: int = 30, sd_scale: float = 1.0,
                   seed: int = 0, ear_config: Any = None, duration: float = 0.3,
                   voice: str = "male") -> dict[str, np.ndarray]:
    """Contexts of vowel tokens as the brain senses them [JW03, Sec. 5.3, Fig. 8].

    ``tokens`` tokens per vowel are drawn with ``sd_scale ×`` the reference SDs
    (:func:`vowel_tokens`), spoken by the mouth, heard by an ear (default
    :data:`amd.speech.ear.LISTENING_EAR`) and turned into context vectors with the stored babbling
    statistics and the rest posture.

    Returns
    -------
    dict
        ``contexts`` ``(n, dim)``, ``labels`` ``(n,)`` (vowel names), ``points`` ``(n, 10)`` (the
        tokens' HL parameters, normalised).
    """
    tokens = check_int("tokens", tokens, low=1)
    ear = Ear(LISTENING_EAR if ear_config is None else ear_config)
    ctx = Context(load_context_stats(ear.config))
    mouth = Mouth(fs=ear.config.fs)
    rng = stream(check_int("seed", seed, low=0), 8)
    points = np.concatenate([vowel_tokens(v, tokens, rng, voice, sd_scale) for v in vowels])
    frames = np.stack([ear.features(mouth.speak_normalized(p, duration=duration))[-ctx.frames:]
                       for p in points])
    contexts = ctx.vector(frames, np.tile(REST_POSTURE, (len(points), 1)))
    return {"contexts": contexts, "labels": np.repeat(np.array(vowels), tokens), "points": points}


def separation(contexts: np.ndarray, labels: np.ndarray) -> dict[str, float]:
    """How far apart the contexts of different vowels are (what the memory's radius must do).

    Token to token: the largest distance between two tokens of one vowel (``within_max``), the
    smallest between tokens of two vowels (``between_min``). Token to vowel mean — what a radius
    around a prototype (an amnesic mean of its tokens) sees: the largest distance from a token to
    its own vowel's mean (``own_mean_max``) and the smallest to another vowel's mean
    (``other_mean_min``). Also the leave-one-out nearest-neighbour accuracy (``nn_accuracy``).
    A radius between ``own_mean_max`` and ``other_mean_min`` keeps every token with its vowel.
    """
    x = check_array("contexts", contexts, shape=(None, None))
    labels = np.asarray(labels)
    if labels.shape != (len(x),):
        raise ValueError(f"labels must have shape ({len(x)},), got {labels.shape}")
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=-1)
    same = labels[:, None] == labels[None, :]
    off = ~np.eye(len(x), dtype=bool)
    names = list(dict.fromkeys(labels.tolist()))
    means = np.stack([x[labels == v].mean(axis=0) for v in names])
    to_mean = np.linalg.norm(x[:, None, :] - means[None, :, :], axis=-1)
    own = np.array([names.index(v) for v in labels.tolist()])
    is_own = np.arange(len(names))[None, :] == own[:, None]
    return {"within_max": float(d[same & off].max()), "between_min": float(d[~same].min()),
            "own_mean_max": float(to_mean[is_own].max()),
            "other_mean_min": float(to_mean[~is_own].min()),
            "nn_accuracy": float(np.mean(labels[np.argmin(np.where(off, d, np.inf), axis=1)] == labels))}


def compare_teachers(iterations: int = 600, runs: int = 3, seed: int = 0,
                     vowels: tuple[str, ...] | None = None, every: int = 50) -> list[dict[str, Any]]:
    """Vowel learning with the synthetic (HL) teacher and with the acoustic teacher, side by side.

    Both run the brain of :func:`amd.teaching.brain.fig9` (``context="ear"``) with the same seeds; only the
    judge differs. Every ``every`` iterations the brain's answers are measured three ways: distance
    in normalised HL space over all 10 parameters (``distance``), over f1–f4 only
    (``formant_distance``), and the acoustic distance δ of their sound to the vowel
    (``acoustic_distance``, as the acoustic teacher hears it).

    Returns
    -------
    list of dict
        Rows with the keys of :data:`TEACHER_COLUMNS` (means over ``runs``, default 3).
    """
    iterations = check_int("iterations", iterations, low=1)
    runs = check_int("runs", runs, low=1)
    every = check_int("every", every, low=1)
    vowels = VOWELS if vowels is None else tuple(vowels)
    checkpoints = list(range(0, iterations + 1, every))
    rows = []
    listeners: dict[str, AcousticTeacher] = {}
    for judge in ("hl", "acoustic"):
        res = fig9_points(iterations, runs, seed, vowels=vowels, judge=judge)
        for vowel in res["vowels"]:
            pts, target = res[vowel][:, checkpoints], res[f"{vowel}/target"]
            if vowel not in listeners:
                mouth = Mouth()
                listeners[vowel] = AcousticTeacher(mouth.speak_normalized(target, duration=0.3),
                                                   mouth=mouth)
            diff = pts - target
            full = np.linalg.norm(diff, axis=-1).mean(axis=0)
            formant = np.linalg.norm(diff[..., list(FORMANT_DIMS)], axis=-1).mean(axis=0)
            heard = np.array([listeners[vowel].distance(pts[:, k]).mean() for k in range(len(checkpoints))])
            rows.extend({"teacher": judge, "vowel": vowel, "iteration": n, "distance": float(full[k]),
                         "formant_distance": float(formant[k]), "acoustic_distance": float(heard[k]),
                         "runs": runs}
                        for k, n in enumerate(checkpoints))
    return rows


#: Columns of :func:`formant_validation`.
FORMANT_VALIDATION_COLUMNS = ("vowel", "formant", "requested", "measured", "error")


def formant_validation(vowels: Mapping[str, Any], mouth: Mouth | None = None, duration: float = 0.5,
                       n_formants: int = 3) -> list[dict[str, Any]]:
    """Speak each vowel and measure its formants independently (:func:`amd.speech.lpc.lpc_formants`,
    LPC roots over the middle half, default analysis settings).

    Parameters
    ----------
    vowels : mapping
        ``name -> HL values`` (e.g. :func:`amd.speech.vowels.vowel_targets`).
    mouth : Mouth, optional
        Default ``Mouth()``.
    duration : float
        Seconds per vowel.
    n_formants : int
        Compare F1 … F_n (1–4).

    Returns
    -------
    list of dict
        One row per vowel and formant with the columns :data:`FORMANT_VALIDATION_COLUMNS`
        (Hz; ``error = measured - requested``).
    """
    mouth = Mouth() if mouth is None else mouth
    n_formants = check_int("n_formants", n_formants, low=1, high=4)
    rows = []
    for name, hl in vowels.items():
        values = mouth.check(hl)
        measured = lpc_formants(mouth.speak(values, duration=duration), mouth.fs,
                                n_formants=n_formants).frequencies
        for k in range(n_formants):
            requested = float(values[1 + k])
            rows.append({"vowel": name, "formant": f"F{k + 1}", "requested": requested,
                         "measured": float(measured[k]), "error": float(measured[k] - requested)})
    return rows


def _formants(duration: float = 0.5, n_formants: int = 3) -> list[dict[str, Any]]:
    targets = vowel_targets()
    return formant_validation({v: hl for v, hl in targets.items() if v not in ("a",)}, duration=duration,
                              n_formants=n_formants)


FIG9_SUMMARY_COLUMNS = ("vowel", "start", "end", "end_over_start", "states_per_brain")


def fig9_summary(points: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Per vowel of a :func:`fig9_points` result: mean distance at the start and the end, their
    ratio and the states each brain created."""
    rows = fig9_rows(points)
    last = max(r["iteration"] for r in rows)
    out = []
    for v in points["vowels"]:
        start = next(r["distance"] for r in rows if r["vowel"] == v and r["iteration"] == 0)
        end = next(r["distance"] for r in rows if r["vowel"] == v and r["iteration"] == last)
        out.append({"vowel": v, "start": start, "end": end, "end_over_start": end / start,
                    "states_per_brain": float(np.mean(points[f"{v}/states"]))})
    return out


#: The brains Chapter 6 compares on Fig. 9 (name → :func:`fig9` keywords).
FIG9_VARIANTS: dict[str, dict[str, Any]] = {
    "ear context, d0 = 0.2 (adopted)": dict(context="ear"),
    "ear context, d0 = 0.5": dict(context="ear", learner_config=DUDCConfig(d0=0.5)),
    "ear context, d0 = 4 (Table 1)": dict(context="ear", learner_config=DUDCConfig(d0=4.0)),
    "HL context (paper's Fig. 9), d0 = 0.2": dict(context="hl"),
    "ear context, HCGS learner (Sec. 5.6)": dict(context="ear", learner="hcgs"),
}
VARIANT_COLUMNS = ("variant", "vowel", "end_over_start", "runs")


def fig9_variants(iterations: int = 600, runs: int = 4, seed: int = 0,
                  vowels: tuple[str, ...] = VOWELS) -> list[dict[str, Any]]:
    """Fig. 9's end / start distance per vowel for each brain of :data:`FIG9_VARIANTS`."""
    out = []
    for name, kw in FIG9_VARIANTS.items():
        rows = fig9(iterations, runs, seed, vowels=tuple(vowels), **kw)
        for v in vowels:
            start = next(r["distance"] for r in rows if r["vowel"] == v and r["iteration"] == 0)
            end = next(r["distance"] for r in rows if r["vowel"] == v and r["iteration"] == iterations)
            out.append({"variant": name, "vowel": v, "end_over_start": end / start, "runs": runs})
    return out


CONTEXT_SUMMARY_COLUMNS = ("heard", "wanted", "start", "end", "end_over_start", "states_used")


def context_summary(trace: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Per context of a :func:`context_trace` result: start and end distance, their ratio and the
    states the brain retrieved for it."""
    return [{"heard": v, "wanted": trace["mapping"][v], "start": float(d[0]), "end": float(d[-1]),
             "end_over_start": float(d[-1] / d[0]), "states_used": len(set(trace["states"][v].tolist()))}
            for v, d in trace["distance"].items()]


MEMORY_COLUMNS = ("memory", "seed", "states", "worst_end_over_start", "contexts_converged")


def memory_comparison(iterations: int = 600, seeds: int = 4, seed: int = 0,
                      memories: tuple[str, ...] = ("ihdr", "ihdr_plastic", "brute")) -> list[dict[str, Any]]:
    """Context learning with each memory of the brain, over ``seeds`` seeds starting at ``seed``.

    ``contexts_converged`` counts the contexts whose end distance is at most 10 % of the start.
    """
    rows = []
    for memory in memories:
        for s in range(seed, seed + check_int("seeds", seeds, low=1)):
            tr = context_trace(iterations, s, memory=memory)
            ratios = [d[-1] / d[0] for d in tr["distance"].values()]
            rows.append({"memory": memory, "seed": s, "states": tr["brain"].n_states,
                         "worst_end_over_start": float(max(ratios)),
                         "contexts_converged": int(sum(r <= 0.1 for r in ratios))})
    return rows


#: The ears Chapter 6 compares for separating vowels' contexts.
EARS: dict[str, EarConfig] = {"LPC, Hamming (Ear() default)": EarConfig(), "MFCC, Hamming": EarConfig(kind="mfcc"),
                              "MFCC, Hann (listening ear)": LISTENING_EAR}
SEPARATION_COLUMNS = ("ear", "token_sd", "within_max", "between_min", "own_mean_max", "other_mean_min",
                      "nn_accuracy")


def ear_separation(tokens: int = 40, seed: int = 0, spreads: tuple[float, ...] = (0.25, 1.0)) -> list[dict[str, Any]]:
    """:func:`separation` of the vowels' contexts for each ear of :data:`EARS` and token spread."""
    rows = []
    for name, cfg in EARS.items():
        for sd in spreads:
            tok = vowel_contexts(tokens=tokens, sd_scale=sd, seed=seed, ear_config=cfg)
            rows.append({"ear": name, "token_sd": sd, **separation(tok["contexts"], tok["labels"])})
    return rows


def _fig9_summary(iterations: int = 600, runs: int = 10, seed: int = 0) -> list[dict[str, Any]]:
    return fig9_summary(fig9_points(iterations, runs, seed))


def _context_summary(iterations: int = 600, seed: int = 0) -> list[dict[str, Any]]:
    return context_summary(context_trace(iterations, seed))


_CHAPTER = "06_vowel_learning"
RESULTS: tuple[Result, ...] = (
    Result("formants", _CHAPTER, _formants, FORMANT_VALIDATION_COLUMNS,
           "The mouth's formants measured by LPC against the request, every vowel of the table", ()),
    Result("fig9", _CHAPTER, fig9, FIG9_COLUMNS,
           "Fig. 9: vowel learning with the synthetic teacher (Sec. 5.5)",
           (Option("iterations", default=600, help="ticks per run (paper: 600)"), RUNS, SEED)),
    Result("fig9-summary", _CHAPTER, _fig9_summary, FIG9_SUMMARY_COLUMNS,
           "Fig. 9 per vowel: start and end distance, states per brain", (ITERATIONS, RUNS, SEED)),
    Result("fig9-variants", _CHAPTER, fig9_variants, VARIANT_COLUMNS,
           "Fig. 9 with other step sizes, the HL context and the HCGS learner", (ITERATIONS, RUNS, SEED)),
    Result("context", _CHAPTER, context_learning, CONTEXT_COLUMNS,
           "context-based learning (Sec. 5.2)", (ITERATIONS, SEED)),
    Result("context-summary", _CHAPTER, _context_summary, CONTEXT_SUMMARY_COLUMNS,
           "context learning per situation: start and end distance, states used", (ITERATIONS, SEED)),
    Result("context-memories", _CHAPTER, memory_comparison, MEMORY_COLUMNS,
           "context learning with IHDR (frozen, plastic) and the exact memory",
           (ITERATIONS, Option("seeds", help="seeds per memory"), SEED)),
    Result("ear-separation", _CHAPTER, ear_separation, SEPARATION_COLUMNS,
           "how far apart the vowels' contexts lie for three ears (Fig. 8)",
           (Option("tokens", help="tokens per vowel"), SEED)),
    Result("teachers", _CHAPTER, compare_teachers, TEACHER_COLUMNS,
           "vowel learning with the synthetic and the acoustic teacher", (ITERATIONS, RUNS, SEED)),
)
