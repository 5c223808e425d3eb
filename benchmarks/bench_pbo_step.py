"""Benchmark: a PBO step before and after the Cholesky posterior in the duels' coordinates, side by side.

:class:`FrozenStepPBO` is :class:`amd.algorithms.pbo.PreferenceBO` with the step of commit 1af7634
frozen in it (the general solves of ``I + WK`` padded to the batch's longest run, ``W`` summed by
``bincount``, the candidates' solve with ``W K_*``; its kernel as it computed it): everything else
(proposal draws, answers, memory, state) is today's. Both start from one warmed-up state (a batch of
``--runs`` runs at D = ``--dim`` after 40 steps of a noisy synthetic teacher, 15 % comparisons, 25 %
lapses: Chapter 13's noisy cube, whose PBO batch is 50 runs × 6 cells) and then alternate, ``--repeats``
times, ``--steps`` steps each (16: one cycle of the memory, a compaction included), each on its own
copy of the teacher, so that load on the machine hits both alike. The table gives CPU seconds
(``time.process_time``) per step, median and least over the repeats, the ratio of the totals, and
whether the target (≥ 2×) is met. The attempts are no longer the same bit for bit (the last bits
of the posterior moved); how many of the steps proposed the same attempts is shown, for information.

Run it as ``make book`` runs the chapters: ``OPENBLAS_NUM_THREADS=1 MALLOC_TOP_PAD_=67108864``.

Usage: ``python benchmarks/bench_pbo_step.py [--runs 300] [--dim 10] [--steps 16] [--repeats 5]``
"""

from __future__ import annotations

import argparse
import copy
import os
import sys
import time
from typing import Any

import numpy as np
from scipy.special import ndtr

from amd.algorithms.pbo import _BLOCK, _INV_SQRT_2PI, _JITTER, PreferenceBO, expected_improvement
from amd.core.loop import step
from amd.core.teacher import NoisySyntheticTeacher

TARGET = 2.0


# -- the step of commit 1af7634, frozen (its kernel included) --------------------------------------
def _old_from_products(norms: np.ndarray, dot: np.ndarray, length_scale: float, amplitude: float) -> np.ndarray:
    dot *= 2.0
    norms -= dot
    np.maximum(norms, 0.0, out=norms)
    norms *= -0.5
    norms /= length_scale**2
    np.exp(norms, out=norms)
    norms *= amplitude**2
    return norms


def _old_rbf_kernel(a: np.ndarray, b: np.ndarray, length_scale: float, amplitude: float) -> np.ndarray:
    return _old_from_products(np.sum(a**2, axis=-1)[:, :, None] + np.sum(b**2, axis=-1)[:, None, :],
                              a @ np.swapaxes(b, 1, 2), length_scale, amplitude)


def _old_column(points: np.ndarray, new: np.ndarray, length_scale: float, amplitude: float) -> np.ndarray:
    twice = np.repeat(new[:, :, None], 2, axis=2)
    dot = (points @ twice)[:, :, 0]
    norms = np.sum(points**2, axis=-1) + np.sum(new**2, axis=-1)[:, None]
    return _old_from_products(norms, dot, length_scale, amplitude)


class FrozenStepPBO(PreferenceBO):
    """:class:`PreferenceBO` with the posterior, proposal and kernel of commit 1af7634 (module docstring)."""

    def _prior_of(self, n: int) -> np.ndarray:
        cfg = self.config
        valid = np.arange(n)[None, :] < self.count[:, None]
        x = self.points[:, :n]
        k = _old_rbf_kernel(x, x, cfg.length_scale, cfg.amplitude)
        both = valid[:, :, None] & valid[:, None, :]
        eye = np.eye(n)[None]
        return np.where(both, k + _JITTER * eye, eye)

    def _prior(self, n: int, rows: slice = slice(None)) -> tuple[np.ndarray, np.ndarray]:
        valid = np.arange(n)[None, :] < self.count[rows, None]
        if n == 1:
            return self._prior_of(1)[rows], valid
        return np.ascontiguousarray(self._kept_table()[rows, :n, :n]), valid

    def _extend_table(self, new: np.ndarray) -> None:
        if self._table is None:
            return
        cfg = self.config
        n = max(int(self.count.max()), 2)
        rows = np.arange(self.runs)
        column = _old_column(self.points[:, :n], self.points[rows, new], cfg.length_scale, cfg.amplitude)
        column = np.where(np.arange(n)[None, :] < self.count[:, None], column, 0.0)
        column[rows, new] += _JITTER
        self._table[rows, :n, new] = column
        self._table[rows, new, :n] = column

    def _old_duel_index(self, n: int, rows: slice) -> tuple[np.ndarray, ...] | None:
        kmax = int(self.duel_count.max()) if self.runs else 0
        if kmax == 0:
            return None
        duels = self.duels[rows, :kmax]
        used = np.arange(kmax)[None, :] < self.duel_count[rows, None]
        win, lose = np.where(used, duels[..., 0], 0), np.where(used, duels[..., 1], 0)
        base = np.arange(len(used))[:, None] * n
        at_win, at_lose = base + win, base + lose
        grad_bins = np.concatenate([at_win.ravel(), at_lose.ravel()])
        w_bins = np.concatenate([(at_win * n + win).ravel(), (at_lose * n + lose).ravel(),
                                 (at_win * n + lose).ravel(), (at_lose * n + win).ravel()])
        return used, at_win, at_lose, grad_bins, w_bins

    def _likelihood(self, f: np.ndarray, n: int, index: tuple[np.ndarray, ...] | None
                    ) -> tuple[np.ndarray, np.ndarray]:
        cfg = self.config
        runs = len(f)
        if index is None:
            return np.zeros((runs, n)), np.zeros((runs, n, n))
        used, at_win, at_lose, grad_bins, w_bins = index
        scale = np.sqrt(2.0) * cfg.noise
        z = (np.take(f, at_win) - np.take(f, at_lose)) / scale
        pdf = (1.0 - 2.0 * cfg.lapse) * np.exp(-0.5 * z**2) * _INV_SQRT_2PI
        prob = cfg.lapse + (1.0 - 2.0 * cfg.lapse) * ndtr(z)
        dz = np.where(used, pdf / prob, 0.0) / scale
        info = np.where(used, pdf**2 / np.maximum(prob * (1.0 - prob), 1e-300), 0.0) / scale**2
        grad = np.bincount(grad_bins, np.concatenate([dz.ravel(), (-dz).ravel()]), runs * n).reshape(runs, n)
        w = np.bincount(w_bins, np.concatenate([info.ravel(), info.ravel(), (-info).ravel(), (-info).ravel()]),
                        runs * n * n).reshape(runs, n, n)
        return grad, w

    def _blocks(self) -> list[slice]:
        return [slice(i, min(i + 48, self.runs)) for i in range(0, self.runs, 48)]

    def _block_posterior(self, iterations: int, rows: slice, cand: Any = None) -> Any:
        n = int(self.count.max())
        k, valid = self._prior(n, rows)
        f = np.where(valid, self.utility[rows, :n], 0.0)
        index = self._old_duel_index(n, rows)
        for _ in range(iterations):
            grad, w = self._likelihood(f, n, index)
            b_mat = w @ k
            b_mat.reshape(len(f), n * n)[:, ::n + 1] += 1.0
            b = np.linalg.solve(b_mat, (np.einsum("rij,rj->ri", w, f) + grad)[..., None])[..., 0]
            f = np.where(valid, np.einsum("rij,rj->ri", k, b), 0.0)
        self.utility[rows, :n] = f
        return k, b_mat, w, b

    def _propose(self) -> np.ndarray:
        cfg = self.config
        spread_count = int(round(cfg.global_fraction * cfg.candidates))
        x_inc = self.point
        local = x_inc[:, None, :] + cfg.local_scale * cfg.length_scale * self.rng.standard_normal(
            (self.runs, cfg.candidates - spread_count, self.dim))
        spread = self.rng.random((self.runs, spread_count, self.dim))
        cand = np.clip(np.concatenate([local, spread], axis=1), 0.0, 1.0)
        best = np.zeros(self.runs, dtype=np.int64)
        for block in self._blocks():
            best[block] = self._best_candidate(block, cand[block], x_inc[block])
        return cand[np.arange(self.runs), best]

    def _best_candidate(self, rows: slice, cand: np.ndarray, x_inc: np.ndarray) -> np.ndarray:
        cfg = self.config
        n = int(self.count.max())
        k, b_mat, w, b = self._block_posterior(1, rows)
        valid = np.arange(n)[None, :] < self.count[rows, None]
        x = self.points[rows, :n]
        r = np.arange(len(x))
        incumbent = self.incumbent[rows]
        k_inc = k[r, :, incumbent]
        rhs = np.concatenate([_old_rbf_kernel(x, cand, cfg.length_scale, cfg.amplitude) * valid[:, :, None],
                              k_inc[:, :, None]], axis=2)
        k_star = rhs[:, :, :-1]
        v = np.linalg.solve(b_mat, w @ rhs)
        mean = np.einsum("rnc,rn->rc", k_star, b)
        var = cfg.amplitude**2 - np.einsum("rnc,rnc->rc", k_star, v[:, :, :-1])
        var_inc = k[r, incumbent, incumbent] - np.einsum("rn,rn->r", k_inc, v[:, :, -1])
        cross = _old_rbf_kernel(x_inc[:, None, :], cand, cfg.length_scale, cfg.amplitude)[:, 0]
        cov = cross - np.einsum("rnc,rn->rc", k_star, v[:, :, -1])
        sd = np.sqrt(np.maximum(var + var_inc[:, None] - 2.0 * cov, 0.0))
        gain = mean - self.utility[rows][r, incumbent][:, None]
        return np.argmax(expected_improvement(gain, sd), axis=1)


# -- the measurement ---------------------------------------------------------------------------------
def _warm(runs: int, dim: int) -> tuple[dict[str, Any], NoisySyntheticTeacher]:
    """The state of a learner and its teacher after 40 steps (as ``benchmarks/side_by_side.py`` warms)."""
    rng = np.random.default_rng(1)
    lrn = PreferenceBO(dim, runs, rng=2, start=np.full(dim, 0.5))
    teacher = NoisySyntheticTeacher(rng.random((runs, dim)), 0.15, error_rate=np.full(runs, 0.25),
                                    fallback_radius=np.zeros(runs), rng=3)
    for _ in range(40):
        step(lrn, teacher)
    return lrn.state(), teacher


def measure(runs: int, dim: int, steps: int, repeats: int) -> dict[str, Any]:
    """CPU ms per step of both steps (lists over the repeats) and how many steps proposed the same attempts."""
    state, teacher = _warm(runs, dim)
    paths = {name: (cls.from_state(state), copy.deepcopy(teacher))
             for name, cls in (("before", FrozenStepPBO), ("after", PreferenceBO))}
    times: dict[str, list[float]] = {name: [] for name in paths}
    attempts: dict[str, list[np.ndarray]] = {name: [] for name in paths}
    for _ in range(repeats):
        for name, (lrn, tch) in paths.items():
            start = time.process_time()
            for _ in range(steps):
                attempts[name].append(step(lrn, tch).attempt)
            times[name].append((time.process_time() - start) / steps * 1e3)
    same = sum(np.array_equal(a, b) for a, b in zip(attempts["before"], attempts["after"]))
    return {"times": times, "same": same, "steps": steps * repeats}


def step_parser(description: str) -> argparse.ArgumentParser:
    """The options of a PBO step benchmark: ``--runs``, ``--dim``, ``--steps``, ``--repeats``."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--runs", type=int, default=300)
    parser.add_argument("--dim", type=int, default=10)
    parser.add_argument("--steps", type=int, default=16)
    parser.add_argument("--repeats", type=int, default=5)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = step_parser(__doc__.splitlines()[0]).parse_args(argv)
    env = {k: os.environ.get(k, "unset") for k in ("OPENBLAS_NUM_THREADS", "MALLOC_TOP_PAD_")}
    print(f"PBO step, D = {args.dim}, {args.runs} runs, {args.repeats} x {args.steps} steps each, alternating; "
          f"CPU time; {env}; posterior blocks of {_BLOCK} runs (before: 48)")
    res = measure(args.runs, args.dim, args.steps, args.repeats)
    before, after = res["times"]["before"], res["times"]["after"]
    ratio = sum(before) / sum(after)
    print(f"{'ms per step':<22}{'before':>10}{'after':>10}{'ratio':>8}")
    for label, stat in (("median", np.median), ("least", np.min)):
        print(f"{label:<22}{stat(before):>10.2f}{stat(after):>10.2f}{stat(before) / stat(after):>7.2f}x")
    print(f"{'total (ratio)':<22}{sum(before) * args.steps / 1e3:>9.2f}s{sum(after) * args.steps / 1e3:>9.2f}s"
          f"{ratio:>7.2f}x")
    print(f"target >= {TARGET:.0f}x: {'met' if ratio >= TARGET else 'NOT met'}; "
          f"same attempts in {res['same']} of {res['steps']} steps (the last bits moved)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
