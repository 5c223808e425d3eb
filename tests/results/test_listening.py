"""Chapter 9's results and figures (amd.results.listening, amd.plots.listening) at tiny sizes."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from amd.plots import listening as plots  # noqa: E402
from amd.results import listening  # noqa: E402
from amd.core.tables import paper_table1  # noqa: E402


def test_the_sweep_counts_rewards_until_the_point_is_taught():
    cells = [dict(vowel="a", protocol="fixed", lapse=0.0, noise=1.0),
             dict(vowel="u", protocol="shaping", lapse=0.25, noise=2.0)]
    res = listening.taught_rewards("dudc", cells, 3, cap=40, seed=2)
    steps, capped = res[0::2], res[1::2]
    assert [s.shape for s in steps] == [(3,), (3,)]
    for s, c in zip(steps, capped):
        assert np.all((s >= 1) & (s <= 40)) and np.all(s[c] == 40)
    again = listening.taught_rewards("dudc", cells, 3, cap=40, seed=2)
    assert all(np.array_equal(a, b) for a, b in zip(res, again))
    rows = listening.listening(["dudc"], runs=3, cap=40, seed=2, vowels=("a",), protocols=("fixed",),
                               lapses=(0.0,), noises=(1.0,))
    alone = listening.taught_rewards("dudc", cells[:1], 3, cap=40, seed=2)[0]
    assert rows[0]["median_rewards"] == float(np.median(alone))
    assert rows[0]["p90_rewards"] == float(np.percentile(alone, 90))
    with pytest.raises(ValueError, match="space"):
        listening.taught_rewards("dudc", cells, 1, space="ten")


def test_robustness_ratios_are_against_the_adopted_rule():
    rows = listening.robustness(["bisect-robust"], runs=2, cap=40, vowels=("a", "i"), protocols=("fixed",))
    assert [r["rule"] for r in rows] == list(listening.RULES)
    base = rows[0]
    assert base["median_ratio"] == 1.0 and base["worst_cell_ratio"] == 1.0
    for r in rows[1:]:
        assert r["median_ratio"] == pytest.approx(r["median_rewards"] / base["median_rewards"])
    # the reseeded ratio: the adopted rule's cell medians at seed + 1 over those at seed, worst cell
    cells = [dict(vowel=v, protocol="fixed", lapse=0.1, noise=1.0) for v in ("a", "i")]
    at = {s: [float(np.median(c)) for c in listening.taught_rewards("bisect-robust", cells, 2, 40, s, "audible")[0::2]]
          for s in (0, 1)}
    expected = max(b / a for a, b in zip(at[0], at[1]))
    assert all(r["reseed_cell_ratio"] == pytest.approx(expected) for r in rows)


def test_fig9_summary_and_cube_checks_follow_their_definitions():
    rows = [{"teacher": "listener", "vowel": "a", "iteration": n, "perceptual_distance": d, "recognised": rec}
            for n, d, rec in ((0, 10.0, 0.0), (10, 2.0, 0.5), (20, 0.9, 1.0))]
    summary = listening.fig9_by_ear_summary(rows)[0]
    assert summary["end_over_start"] == pytest.approx(0.09) and summary["done"]
    cube = [{"learner": "bisect-robust", "dim": d, "target": t, "mean_steps": m, "paper_mean_steps": p}
            for d, t, m, p in ((5, "center", 100.0, 257.37), (10, "random", 600.0, 1089.82),
                               (5, "boundary", 1.0, 55.66), (2, "center", 1.0, 29.91))]
    checks = listening.noisy_cube_checks(cube)
    assert [c["met"] for c in checks] == [True, False]
    # a capped run makes a cell's mean a lower bound: that cell is not met, however small its mean
    capped = listening.noisy_cube_checks([{**cube[0], "capped": 1}])
    assert [c["met"] for c in capped] == [False]


def test_the_cubes_cap_is_beyond_the_goal_of_every_cell():
    # CUBE_CAP's reason: more than twice the paper's slowest cell (four times its goal)
    assert listening.CUBE_CAP > 2 * max(paper_table1().values())


def test_fig8_projects_the_ends_of_the_search_space_and_overlap_is_a_fraction():
    rows = listening.fig8(tokens=4, seed=1)
    assert sum(r["kind"] == "end" for r in rows) == 2
    assert sum(r["kind"] == "token" for r in rows) == 4 * len(listening.FIG8_VOWELS)
    tokens = np.array([[r["pc1"], r["pc2"]] for r in rows if r["kind"] == "token"])
    np.testing.assert_allclose(tokens.mean(axis=0), 0.0, atol=1e-9)  # the tokens' own principal axes
    overlap = listening.fig8_overlap(tokens=4, seed=1)
    assert all(0.0 <= r["in_plane"] <= 1.0 and 0.0 <= r["in_context"] <= 1.0 for r in overlap)


def test_the_figures_draw_and_return_their_artists():
    sweep = [{"learner": n, "vowel": v, "protocol": "fixed", "lapse": p, "noise": 1.0, "median_rewards": 10.0 + p,
              "p90_rewards": 30.0} for n in ("dudc", "bisect-robust") for v in "ai" for p in (0.0, 0.25)]
    assert set(plots.plot_rewards_by_lapse(sweep, cap=1500, ax=plt.figure().gca())) == {"dudc", "bisect-robust", "cap"}
    fig9 = [{"teacher": t, "vowel": "a", "iteration": n, "perceptual_distance": 5.0 - n, "hl_distance": 1.0}
            for t in ("synthetic", "listener") for n in range(3)]
    drawn = plots.plot_fig9_by_ear(fig9, ax=plt.figure().gca())
    assert len(drawn["lines"]) == 2 and set(drawn["goals"]) == {"a"}
    assert drawn["lines"][("listener", "a")].get_label() == "/a/, listener"
    ax = plt.figure().gca()
    drawn = plots.plot_fig9_by_ear([r for r in fig9 if r["teacher"] == "listener"], ax=ax, relative=True)
    np.testing.assert_allclose(drawn["lines"][("listener", "a")].get_ydata(), [1.0, 0.8, 0.6])
    assert drawn["goals"]["all"].get_ydata()[0] == 0.1 and ax.get_yscale() == "log"
    assert drawn["lines"][("listener", "a")].get_label() == "/a/"
    rob = [{"learner": "dudc", "rule": r, "median_rewards": 5.0, "p90_rewards": 9.0} for r in listening.RULES]
    assert set(plots.plot_robustness(rob, ax=plt.figure().gca())) == set(listening.RULES)
    cube = [{"learner": "dudc", "dim": d, "target": "center", "error_rate": 0.0, "mean_steps": 10.0 * d,
             "paper_mean_steps": 20.0 * d} for d in (2, 5)]
    assert set(plots.plot_noisy_cube(cube, "center", 0.0, ax=plt.figure().gca())) == {"dudc", "paper"}
    ax = plt.figure().gca()
    drawn = plots.plot_noisy_cube(cube, "center", 0.0, ax=ax, cap=60, legend=False)
    assert set(drawn) == {"dudc", "paper", "cap"} and ax.get_legend() is None
    assert list(drawn["cap"].get_ydata()) == [60, 60]
    ends = [{"kind": "token", "label": "a", "pc1": 0.0, "pc2": 1.0}, {"kind": "end", "label": "e0", "pc1": 1, "pc2": 0}]
    assert set(plots.plot_fig8(ends, ax=plt.figure().gca())["ends"]) == {"e0"}
    plt.close("all")


def test_a_brain_taught_by_ear_gets_closer_to_every_vowel():
    """Small Fig. 9 by ear: the listener's brain (the app's learner in the heard metric) hears every
    vowel closer after 60 ticks than at rest, by the noise-free listener's measure."""
    rows = listening.fig9_by_ear(60, 1, 0, teachers=("listener",), every=30)
    assert [r["iteration"] for r in rows if r["vowel"] == "a"] == [0, 30, 60]
    summary = listening.fig9_by_ear_summary(rows)
    assert [s["vowel"] for s in summary] == list(listening.VOWELS)
    for s in summary:
        assert 0.0 < s["end"] < s["start"], s


def test_the_seed_spread_repeats_the_cube_at_each_seed():
    spread = listening.noisy_cube_seeds([0, 1], runs=2, dim=2, cap=60)
    for seed in (0, 1):
        alone = listening.noisy_cube(["bisect-robust"], 2, seed, dims=(2,), cap=60)
        assert [{k: v for k, v in r.items() if k != "seed"} for r in spread if r["seed"] == seed] == alone
