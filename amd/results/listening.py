"""Teaching by ear (Chapter 10) and Table 1 with noisy comparisons (Chapter 13): learners taught by a
listener that only hears, and the paper's cube answered with a listener's noise [JW03, Sec. 3.4, 5.2, 5.5].

* :func:`listening`, the sweep of the chapter: every learner of
  :data:`amd.algorithms.registry.LISTENING_LEARNERS` taught each of /a e i o u/ by a
  :class:`amd.teaching.listener.Listener` under both protocols (fixed tolerance, shaping), three lapse
  rates and two noise levels. All runs of one learner — every cell — advance together as one batch
  through the run loop (:func:`amd.core.loop.converge`); a run is done at the first step after which
  the learner's point is *taught* (:meth:`~amd.teaching.listener.Listener.taught`: recognised as the
  vowel and within the listener's tolerance), and the rewards it took are counted (a run still going
  at the cap counts at the cap and is *capped*).
* :func:`robustness`: the same with Good given early (at 3× the tolerance) and with the margin rule.
* :func:`fig9_by_ear`: Fig. 9 [JW03, Sec. 5.5] with the listener as the brain's teacher, beside the
  paper's synthetic teacher, measured by ear (limens) and in the HL cube.
* :func:`noisy_cube`, :func:`noisy_cube_checks`, :func:`noisy_cube_seeds`: Table 1 [JW03, Sec. 5.5] with
  noisy comparisons, beside the paper, its goal, and its cells from seed to seed (Chapter 13).
* :func:`fig8`: Fig. 8 [JW03, Sec. 5.3] as the paper draws it: four vowels' contexts on their first two
  principal components, with the two ends of the search space.
"""

from __future__ import annotations

import itertools
from typing import Any, Iterable, Sequence

import numpy as np

from amd.algorithms.registry import LISTENING_LEARNERS, SESSION_LEARNER
from amd.core.loop import converge, step
from amd.core.streams import stream
from amd.core.tables import paper_table1
from amd.core.task import TARGETS, Task
from amd.core.validation import check_choice, check_int
from amd.core.vectors import principal_axes
from amd.results.base import Mapper, Option, Result, RUNS, SEED, serial_map
from amd.results.table1 import run_cells
from amd.results.vowels import fig9_points, vowel_contexts
from amd.speech.audible import NEUTRAL_VOWEL
from amd.speech.context import Context, load_context_stats
from amd.speech.ear import LISTENING_EAR, Ear
from amd.speech.mouth import Mouth
from amd.speech.vowels import VOWELS
from amd.teaching.classroom import AFTER_KEPT, KEPT_WINDOW, kept_at
from amd.teaching.listener import PROTOCOLS, RECOGNISED, Listener, template_points
from amd.teaching.person import make_learner
from amd.teaching.vowel_teacher import REST_POSTURE

__all__ = ["KEPT_COLUMNS", "kept_by_ear", "LISTENING_COLUMNS", "SPACES", "LAPSES", "NOISES", "LISTENING_CAP", "listening", "taught_rewards",
           "ROBUSTNESS_COLUMNS", "RULES", "robustness", "FIG9_EAR_COLUMNS", "FIG9_TEACHERS", "fig9_by_ear",
           "FIG9_EAR_SUMMARY_COLUMNS", "fig9_by_ear_summary", "NOISY_CUBE_COLUMNS", "CUBE_NOISE", "CUBE_CAP", "noisy_cube",
           "noisy_cube_checks", "noisy_cube_seeds", "FIG8_COLUMNS", "FIG8_VOWELS", "fig8", "fig8_overlap", "OVERLAP_COLUMNS",
           "RESULTS"]

LISTENING_COLUMNS = ("learner", "vowel", "protocol", "lapse", "noise", "runs", "median_rewards", "p90_rewards",
                     "capped")
#: Where the learners search: the audible subspace f1–f3 (a choice, :mod:`amd.speech.audible`) or
#: all ten HL parameters.
SPACES = ("audible", "full")
#: The lapse rates and the noise levels (× the limens) of the sweep.
LAPSES = (0.0, 0.1, 0.25)
NOISES = (1.0, 2.0)
#: Rewards after which a run is capped.
LISTENING_CAP = 1500


def _learner_name(learner: str, space: str) -> str:
    return f"{learner}-audible" if space == "audible" else learner


def _start(space: str) -> np.ndarray:
    return np.array(NEUTRAL_VOWEL) if space == "audible" else REST_POSTURE.copy()


def taught_rewards(learner: str, cells: Sequence[dict[str, Any]], runs: int, cap: int = LISTENING_CAP,
                   seed: int = 0, space: str = "audible", config: Any = None,
                   **listener_options: Any) -> list[np.ndarray]:
    """Rewards until taught of every run of every cell, one batch through the run loop.

    Parameters
    ----------
    learner : str
        A name of :data:`~amd.algorithms.registry.LISTENING_LEARNERS`.
    cells : sequence of dict
        Each with ``vowel``, ``protocol``, ``lapse`` and ``noise``.
    runs, cap, seed, space :
        Runs per cell, the reward cap, the seed, where the learner searches (:data:`SPACES`).
    config : optional
        The learner's configuration (default: a session's, :func:`amd.teaching.person.default_config`).
    **listener_options
        Further :class:`~amd.teaching.listener.Listener` keywords (``early``, ``comparison``, ...).

    Returns
    -------
    list of numpy.ndarray
        Per cell, the rewards of its runs (``cap`` for capped runs) and, as a second array, which
        runs were capped: ``[steps_0, capped_0, steps_1, capped_1, ...]``.
    """
    check_choice("space", space, SPACES)
    runs = check_int("runs", runs, low=1)
    name = _learner_name(learner, space)
    per_run = {k: [c[k] for c in cells for _ in range(runs)] for k in ("vowel", "protocol", "lapse", "noise")}
    rng = stream(seed, 9, 11)
    total = len(per_run["vowel"])
    listener = Listener(template_points(per_run["vowel"]), labels=per_run["vowel"],
                        protocol=per_run["protocol"], lapse=np.array(per_run["lapse"]),
                        noise=np.array(per_run["noise"]), rng=rng, **listener_options)
    lrn = make_learner(name, 10, total, rng, _start(space), config, use="session")
    res = converge(lrn, listener, np.zeros(total), cap,
                   reached=lambda learner_, teacher, step: teacher.taught(learner_.point))
    out = []
    for i in range(len(cells)):
        out.extend([res.steps[i * runs:(i + 1) * runs], res.capped[i * runs:(i + 1) * runs]])
    return out


def listening(learners: Iterable[str] | None = None, runs: int = 20, cap: int = LISTENING_CAP, seed: int = 0,
              vowels: Sequence[str] = VOWELS, protocols: Sequence[str] = PROTOCOLS,
              lapses: Sequence[float] = LAPSES, noises: Sequence[float] = NOISES, space: str = "audible",
              mapper: Mapper | None = None, **listener_options: Any) -> list[dict[str, Any]]:
    """Rewards until each vowel is taught by ear, per learner and listener (Chapter 10).

    ``mapper`` runs the learners' batches (one call of :func:`taught_rewards` each, independent of the
    others) on a Dask cluster (:meth:`amd.results.engine.Engine.map`); the rows are the same.

    Returns
    -------
    list of dict
        One row per learner and cell, keys :data:`LISTENING_COLUMNS`: the median and 90th percentile
        of the rewards (capped runs at the cap) and the capped runs.
    """
    names = list(LISTENING_LEARNERS) if learners is None else list(learners)
    cells = [dict(vowel=v, protocol=p, lapse=float(l), noise=float(n))
             for v, p, l, n in itertools.product(vowels, protocols, lapses, noises)]
    calls = [dict(learner=name, cells=cells, runs=runs, cap=cap, seed=seed, space=space, **listener_options)
             for name in names]
    rows = []
    for name, res in zip(names, (mapper or serial_map)(taught_rewards, calls)):
        for cell, steps, capped in zip(cells, res[0::2], res[1::2]):
            rows.append({"learner": name, **cell, "runs": runs, "median_rewards": float(np.median(steps)),
                         "p90_rewards": float(np.percentile(steps, 90)), "capped": int(capped.sum())})
    return rows


# -- robustness: Good given early, the margin rule ------------------------------------------------
ROBUSTNESS_COLUMNS = ("learner", "rule", "runs", "median_rewards", "p90_rewards", "capped", "median_ratio",
                      "worst_cell_ratio", "reseed_cell_ratio")
#: The listener's rules compared (name → :class:`~amd.teaching.listener.Listener` keywords).
RULES: dict[str, dict[str, Any]] = {"adopted": {}, "Good early (3x tolerance)": {"early": 3.0},
                                    "margin (closer by 10 %)": {"comparison": "margin", "margin": 0.1}}


def robustness(learners: Iterable[str] | None = None, runs: int = 20, cap: int = LISTENING_CAP, seed: int = 0,
               vowels: Sequence[str] = VOWELS, protocols: Sequence[str] = PROTOCOLS, lapse: float = 0.1,
               noise: float = 1.0, space: str = "audible", mapper: Mapper | None = None) -> list[dict[str, Any]]:
    """Rewards until taught under each rule of :data:`RULES` (Chapter 10).

    Every learner meets the cells vowel × protocol (at ``lapse`` and ``noise``) with each rule.
    ``mapper``: as in :func:`listening` (each learner × rule, and the reseeded adopted rule, is a call).

    Returns
    -------
    list of dict
        Rows :data:`ROBUSTNESS_COLUMNS`: over all the rule's runs the median and 90th percentile of
        the rewards and the capped runs; ``median_ratio`` is the median over the adopted rule's median,
        ``worst_cell_ratio`` the largest ratio of a cell's median to its median under the adopted rule.
        ``reseed_cell_ratio`` (the same in each row of a learner) is what chance alone does to that
        ratio: the largest ratio of a cell's median under the adopted rule at ``seed + 1`` to its
        median at ``seed``.
    """
    names = list(LISTENING_LEARNERS) if learners is None else list(learners)
    cells = [dict(vowel=v, protocol=p, lapse=float(lapse), noise=float(noise))
             for v, p in itertools.product(vowels, protocols)]
    common = dict(cells=cells, runs=runs, cap=cap, space=space)
    calls = [dict(learner=name, seed=seed + 1, **common) for name in names]
    calls += [dict(learner=name, seed=seed, **common, **options) for name in names for options in RULES.values()]
    done = iter((mapper or serial_map)(taught_rewards, calls))
    reseeds = [next(done) for _ in names]
    rows = []
    for name, reseed in zip(names, reseeds):
        base_cells: list[float] = []
        base_median = 1.0
        reseeded = [float(np.median(c)) for c in reseed[0::2]]
        for rule in RULES:
            res = next(done)
            steps = np.concatenate(res[0::2])
            medians = [float(np.median(c)) for c in res[0::2]]
            if rule == "adopted":
                base_cells, base_median = medians, float(np.median(steps))
            rows.append({"learner": name, "rule": rule, "runs": len(steps),
                         "median_rewards": float(np.median(steps)),
                         "p90_rewards": float(np.percentile(steps, 90)),
                         "capped": int(np.concatenate(res[1::2]).sum()),
                         "median_ratio": float(np.median(steps)) / base_median,
                         "worst_cell_ratio": max(m / b for m, b in zip(medians, base_cells)),
                         "reseed_cell_ratio": max(m / b for m, b in zip(reseeded, base_cells))})
    return rows


# -- Fig. 9 by ear -----------------------------------------------------------------------------------
FIG9_EAR_COLUMNS = ("teacher", "learner", "vowel", "iteration", "perceptual_distance", "hl_distance",
                    "recognised", "runs")
#: The brains of Fig. 9 by ear: teacher name → (judge of :class:`~amd.teaching.vowel_teacher.VowelTeacher`,
#: the learner of every state). The paper's synthetic teacher teaches the paper's DUDC in all ten HL
#: parameters (as in Chapter 6); the listener teaches the session's learner (its brain configuration).
FIG9_TEACHERS: dict[str, tuple[str, str]] = {"synthetic": ("hl", "dudc"), "acoustic": ("acoustic", "dudc"),
                                             "listener": ("listener", SESSION_LEARNER)}


def fig9_by_ear(iterations: int = 600, runs: int = 4, seed: int = 0, vowels: Sequence[str] = VOWELS,
                every: int = 10, teachers: Sequence[str] = ("synthetic", "listener"),
                protocol: str = "shaping", listener: str = "untrained",
                mapper: Mapper | None = None) -> list[dict[str, Any]]:
    """Fig. 9 [JW03, Sec. 5.5] with the listener as the brain's teacher, beside the paper's teacher.

    Each brain (:func:`amd.results.vowels.fig9_points`, ear context) is taught one vowel for
    ``iterations`` ticks. Every ``every`` ticks its answer is heard by a noise-free listener of the
    same kind (``listener``'s limens): its distance in limens, whether the recogniser recognises it
    (posterior ≥ 0.8), and its distance in the HL cube. ``mapper``: as in :func:`listening` (each
    teacher's brains are a call).

    Returns
    -------
    list of dict
        Rows :data:`FIG9_EAR_COLUMNS`: means over ``runs`` brains (``recognised``: the fraction).
    """
    iterations = check_int("iterations", iterations, low=1)
    every = check_int("every", every, low=1)
    checkpoints = sorted(set(range(0, iterations + 1, every)) | {iterations})
    brains = [FIG9_TEACHERS[check_choice("teacher", name, tuple(FIG9_TEACHERS))] for name in teachers]
    calls = [dict(iterations=iterations, runs=runs, seed=seed, vowels=tuple(vowels), learner=learner, judge=judge,
                  listener=dict(protocol=protocol, listener=listener) if judge == "listener" else None)
             for judge, learner in brains]
    rows = []
    for name, (judge, learner), pts in zip(teachers, brains, (mapper or serial_map)(fig9_points, calls)):
        for vowel in vowels:
            answers = pts[vowel][:, checkpoints]
            ear = Listener(template_points([vowel]), listener=listener, noise=0.0)
            heard = ear.heard(answers.reshape(-1, answers.shape[-1]))
            distance = ear.distance_of(heard).reshape(answers.shape[:2])
            known = ear.recogniser.posterior(heard.formants)[:, ear.recogniser.index(vowel)] >= RECOGNISED
            hl = np.linalg.norm(answers - pts[f"{vowel}/target"], axis=-1)
            rows.extend({"teacher": name, "learner": learner, "vowel": vowel, "iteration": n,
                         "perceptual_distance": float(distance[:, k].mean()), "hl_distance": float(hl[:, k].mean()),
                         "recognised": float(known.reshape(answers.shape[:2])[:, k].mean()), "runs": int(runs)}
                        for k, n in enumerate(checkpoints))
    return rows


FIG9_EAR_SUMMARY_COLUMNS = ("teacher", "vowel", "start", "end", "end_over_start", "recognised", "done")


def fig9_by_ear_summary(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per teacher and vowel of :func:`fig9_by_ear` rows: the perceptual distance at the start and the
    end, their ratio, the fraction recognised at the end, and ``done`` (≤ 10 % and all recognised)."""
    out = []
    for teacher, vowel in dict.fromkeys((r["teacher"], r["vowel"]) for r in rows):
        sel = [r for r in rows if r["teacher"] == teacher and r["vowel"] == vowel]
        first, last = sel[0], sel[-1]
        ratio = last["perceptual_distance"] / first["perceptual_distance"]
        out.append({"teacher": teacher, "vowel": vowel, "start": first["perceptual_distance"],
                    "end": last["perceptual_distance"], "end_over_start": ratio,
                    "recognised": last["recognised"], "done": bool(ratio <= 0.1 and last["recognised"] == 1.0)})
    return out


# -- Table 1 with noisy comparisons ----------------------------------------------------------------------
NOISY_CUBE_COLUMNS = ("learner", "dim", "error_rate", "target", "noise", "runs", "mean_steps", "median_steps",
                      "capped", "paper_mean_steps", "paper_over_mean")
#: Thurstonian noise of the noisy cube: 15 % of the distance (log-normal).
CUBE_NOISE = 0.15
#: Steps after which a run of the noisy cube stops: more than twice the paper's slowest cell
#: (2 279.45 steps, D = 10, random target, 25 % errors), so a run still going has missed the goal
#: of every cell (at most half the paper's steps). Table 1's 10 000 would spend half the cube's
#: time on the runs of learners that diverge, to say only that they did.
CUBE_CAP = 5_000


def noisy_cube(learners: Iterable[str] | None = None, runs: int = 50, seed: int = 0,
               dims: Sequence[int] = (2, 5, 10), error_rates: Sequence[float] = (0.0, 0.25),
               targets: Sequence[str] = TARGETS, noise: float = CUBE_NOISE,
               cap: int = CUBE_CAP, mapper: Mapper | None = None) -> list[dict[str, Any]]:
    """Table 1 [JW03, Sec. 5.5] when the synthetic teacher's comparisons are noisy (Chapter 13).

    The cells, targets, starts and convergence rule of :func:`amd.results.table1.table1`; the
    teacher hears each distance with log-normal noise of ``noise`` (a fraction of the distance) and
    lapses at the cell's error rate. Every learner of :data:`~amd.algorithms.registry.LISTENING_LEARNERS`
    in all D dimensions, beside the paper's mean steps (which had exact comparisons). 50 runs per
    cell by default; a run stops at ``cap`` steps (:data:`CUBE_CAP`) and counts there, so a cell with
    capped runs has a mean that is only a lower bound. ``mapper``: as in
    :func:`listening` (each learner × dimension, one batch of :func:`amd.results.table1.run_cells`, is a call).
    """
    names = list(LISTENING_LEARNERS) if learners is None else list(learners)
    paper = paper_table1()
    work = [(name, dim, [Task(dim=dim, target=t, error_rate=float(p), cap=cap) for p in error_rates for t in targets])
            for name in names for dim in dims]
    # The highest dimensions first: on a cluster the longest calls then start at once (the rows keep
    # their order).
    order = sorted(range(len(work)), key=lambda i: -work[i][1])
    calls = [dict(learner=work[i][0], tasks=work[i][2], runs=runs, seed=seed, noise=noise) for i in order]
    done = dict(zip(order, (mapper or serial_map)(run_cells, calls)))
    rows = []
    for (name, dim, tasks), results in zip(work, (done[i] for i in range(len(work)))):
        for task, res in zip(tasks, results):
            mean = float(res.steps.mean())
            ref = paper.get((dim, task.error_rate, task.target), float("nan"))
            rows.append({"learner": name, "dim": dim, "error_rate": task.error_rate, "target": task.target,
                         "noise": noise, "runs": runs, "mean_steps": mean,
                         "median_steps": float(np.median(res.steps)), "capped": int(res.capped.sum()),
                         "paper_mean_steps": ref, "paper_over_mean": ref / mean})
    return rows


def noisy_cube_checks(rows: Iterable[dict[str, Any]], learner: str = "bisect-robust") -> list[dict[str, Any]]:
    """The goal of Chapter 13 for ``learner`` in the noisy cube: at most half the paper's steps in the
    centre and random cells at D = 5 and 10, with and without lapses (``met`` per cell). A cell with a
    capped run is not met: its mean is only a lower bound."""
    return [{**r, "goal": "<= paper / 2",
             "met": bool(r["mean_steps"] <= r["paper_mean_steps"] / 2 and r.get("capped", 0) == 0)}
            for r in rows if r["learner"] == learner and r["dim"] in (5, 10) and r["target"] != "boundary"]


def noisy_cube_seeds(seeds: Iterable[int], learner: str = "bisect-robust", runs: int = 50, dim: int = 5,
                     cap: int = CUBE_CAP, mapper: Mapper | None = None) -> list[dict[str, Any]]:
    """:func:`noisy_cube` for ``learner`` at one ``dim``, once per seed (each seed's cells are those
    :func:`noisy_cube` runs with that seed), with a ``seed`` column: how much a 50-run cell mean moves
    from seed to seed beside the goal of :func:`noisy_cube_checks` (Chapter 13)."""
    seeds = [int(s) for s in seeds]
    calls = [dict(learners=[learner], runs=runs, seed=seed, dims=(dim,), cap=cap) for seed in seeds]
    return [{"seed": seed, **row} for seed, rows in zip(seeds, (mapper or serial_map)(noisy_cube, calls))
            for row in rows]


# -- taught means kept ----------------------------------------------------------------------------------
KEPT_COLUMNS = ("learner", "vowel", "lapse", "runs", "median_rewards_first", "median_rewards_kept", "not_kept",
                "kept_fraction", "point_taught_after_first", "answer_limens")


def _kept_cells(learner: str, cells: Sequence[dict[str, Any]], runs: int, rewards: int, seed: int,
                protocol: str) -> list[dict[str, Any]]:
    per = {k: [c[k] for c in cells for _ in range(runs)] for k in ("vowel", "lapse")}
    rng = stream(seed, 9, 13)
    total = len(per["vowel"])
    listener = Listener(template_points(per["vowel"]), labels=per["vowel"], protocol=protocol,
                        lapse=np.array(per["lapse"]), rng=rng)
    lrn = make_learner(_learner_name(learner, "audible"), 10, total, rng, _start("audible"), use="session")
    right = np.zeros((total, rewards), dtype=bool)   # practice attempts that sound right
    point = np.zeros((total, rewards), dtype=bool)   # the learner's point taught after each reward
    for n in range(rewards):
        s = step(lrn, listener)
        right[:, n] = listener.taught(s.attempt)
        point[:, n] = listener.taught(lrn.point)
    answer = listener.distance_of(listener.heard(lrn.point))
    first = np.where(point.any(axis=1), np.argmax(point, axis=1) + 1, rewards)
    kept = kept_at(right)
    rows = []
    for i, cell in enumerate(cells):
        sel = slice(i * runs, (i + 1) * runs)
        k = kept[sel]
        frac = [right[sel][r, j:j + AFTER_KEPT].mean() for r, j in enumerate(k) if 0 <= j < rewards - KEPT_WINDOW]
        after = [point[sel][r, f:].mean() for r, f in enumerate(first[sel]) if f < rewards]
        rows.append({"learner": learner, **cell, "runs": runs, "median_rewards_first": float(np.median(first[sel])),
                     "median_rewards_kept": float(np.median(np.where(k >= 0, k, rewards))),
                     "not_kept": int(np.sum(k < 0)), "kept_fraction": float(np.median(frac)) if frac else float("nan"),
                     "point_taught_after_first": float(np.median(after)) if after else float("nan"),
                     "answer_limens": float(np.median(answer[sel]))})
    return rows


def kept_by_ear(learners: Iterable[str] | None = None, runs: int = 10, rewards: int = 300, seed: int = 0,
                vowels: Sequence[str] = VOWELS, lapses: Sequence[float] = LAPSES, protocol: str = "fixed",
                mapper: Mapper | None = None) -> list[dict[str, Any]]:
    """Taught means kept (Chapter 11) for the learners of this chapter, taught by the listener
    (``protocol``, each lapse rate, noise 1) for ``rewards`` rewards without stopping at the first
    hit: per cell, the median rewards until the learner's point is first taught (:func:`listening`'s
    count), until the vowel is *kept* (at least 16 of the next 20 practice attempts sound right,
    :func:`amd.teaching.classroom.kept_at`), the fraction of practice attempts that sound right over
    the 100 rewards after that, the fraction of rewards after the first hit at which the point is still
    taught, and the point's distance in limens after ``rewards``. One call of ``mapper`` per learner.
    """
    names = list(LISTENING_LEARNERS) if learners is None else list(learners)
    cells = [dict(vowel=v, lapse=float(l)) for v, l in itertools.product(vowels, lapses)]
    calls = [dict(learner=n, cells=cells, runs=check_int("runs", runs, low=1),
                  rewards=check_int("rewards", rewards, low=KEPT_WINDOW + 1), seed=seed, protocol=protocol)
             for n in names]
    return [row for rows in (mapper or serial_map)(_kept_cells, calls) for row in rows]


# -- Fig. 8 ---------------------------------------------------------------------------------------------
FIG8_COLUMNS = ("kind", "label", "pc1", "pc2")
#: The four vowels of Fig. 8 (the paper does not say which; those the context task imitates).
FIG8_VOWELS = ("a", "e", "i", "u")
#: The two ends of the search space: the corners 0 and 1 of the cube.
_ENDS = {"end of the search space (0)": np.zeros(10), "end of the search space (1)": np.ones(10)}


def fig8(tokens: int = 40, seed: int = 0, vowels: Sequence[str] = FIG8_VOWELS,
         sd_scale: float = 1.0) -> list[dict[str, Any]]:
    """Fig. 8 [JW03, Sec. 5.3] as the paper draws it: the vowels' contexts in two principal components.

    ``tokens`` tokens per vowel with ``sd_scale`` × the Hillenbrand SDs, heard as the brain hears them
    (:func:`amd.results.vowels.vowel_contexts`, the mouth at rest), and the two ends of the search space —
    the robot hearing itself say the cube's corners 0 and 1 (its somatic sense there) — projected
    on the principal axes of the tokens. Rows :data:`FIG8_COLUMNS`; ``kind`` is ``"token"`` or ``"end"``.
    """
    tok = vowel_contexts(tuple(vowels), tokens, sd_scale, seed)
    pca = principal_axes(tok["contexts"], 2)
    ear = Ear(LISTENING_EAR)
    ctx = Context(load_context_stats(ear.config))
    mouth = Mouth(fs=ear.config.fs)
    ends = np.stack([ctx.vector(ear.features(mouth.speak_normalized(p, duration=0.3))[-ctx.frames:], p)
                     for p in _ENDS.values()])
    rows = [{"kind": "token", "label": str(v), "pc1": float(a), "pc2": float(b)}
            for v, (a, b) in zip(tok["labels"], pca.project(tok["contexts"]))]
    rows += [{"kind": "end", "label": name, "pc1": float(a), "pc2": float(b)}
             for name, (a, b) in zip(_ENDS, pca.project(ends))]
    return rows


OVERLAP_COLUMNS = ("vowel", "other", "in_plane", "in_context")


def fig8_overlap(tokens: int = 40, seed: int = 0, vowels: Sequence[str] = FIG8_VOWELS,
                 sd_scale: float = 1.0) -> list[dict[str, Any]]:
    """How much the vowels of Fig. 8 overlap: per pair, the fraction of ``vowel``'s tokens nearer the
    mean of ``other`` than their own, on the two principal components (``in_plane``) and in the full
    context (``in_context``)."""
    tok = vowel_contexts(tuple(vowels), tokens, sd_scale, seed)
    labels = np.asarray(tok["labels"])
    plane = principal_axes(tok["contexts"], 2).project(tok["contexts"])
    rows = []
    for v, w in itertools.permutations(vowels, 2):
        frac = []
        for x in (plane, tok["contexts"]):
            mine, theirs = x[labels == v], (x[labels == v].mean(axis=0), x[labels == w].mean(axis=0))
            frac.append(float(np.mean(np.linalg.norm(mine - theirs[1], axis=1)
                                      < np.linalg.norm(mine - theirs[0], axis=1))))
        rows.append({"vowel": v, "other": w, "in_plane": frac[0], "in_context": frac[1]})
    return rows


_CHAPTER = "10_teaching_by_ear"
_CUBE_CHAPTER = "13_table1_noisy_comparisons"
_CAP = Option("cap", help="reward (step) cap")
RESULTS: tuple[Result, ...] = (
    Result("listening", _CHAPTER, listening, LISTENING_COLUMNS,
           "Rewards until each vowel is taught by ear: every learner, protocol, lapse rate and noise",
           (Option("runs", default=20, help="runs per cell"), SEED, Option("cap", default=LISTENING_CAP,
                                                                            help="reward cap"))),
    Result("listening-kept", _CHAPTER, kept_by_ear, KEPT_COLUMNS,
           "Taught means kept: rewards to the first hit and until kept, the fraction right after, per learner",
           (Option("runs", default=10, help="runs per cell"), SEED,
            Option("rewards", default=300, low=21, help="rewards per run")), distributed=True),
    Result("listening-robustness", _CHAPTER, robustness, ROBUSTNESS_COLUMNS,
           "Rewards until taught when Good comes early (3x tolerance) or only 'closer by 10 %' counts",
           (RUNS, SEED, _CAP)),
    Result("fig9-by-ear", _CHAPTER, fig9_by_ear, FIG9_EAR_COLUMNS,
           "Fig. 9 with the listener as the brain's teacher, beside the synthetic teacher (Sec. 5.5)",
           (Option("iterations", default=600, help="ticks per brain (paper: 600)"), RUNS, SEED)),
    Result("noisy-cube", _CUBE_CHAPTER, noisy_cube, NOISY_CUBE_COLUMNS,
           "Table 1 with noisy comparisons (15 % of the distance), every learner, beside the paper",
           (RUNS, SEED, _CAP)),
    Result("fig8", _CHAPTER, fig8, FIG8_COLUMNS,
           "Fig. 8: four vowels' contexts on two principal components with the ends of the search space",
           (Option("tokens", help="tokens per vowel"), SEED)),
    Result("fig8-overlap", _CHAPTER, fig8_overlap, OVERLAP_COLUMNS,
           "Fig. 8: how often a vowel's token lies nearer another vowel's mean", (Option("tokens"), SEED)),
)
