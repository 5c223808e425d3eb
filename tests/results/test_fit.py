"""The joint fit of Table 1 (amd.results.family, .evaluation, .engine, .search, .fit) and the new
choices it fits (DUDCConfig.t_count / c_init, Task.good_bound / convergence_reading)."""

import io
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from contextlib import redirect_stdout
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from amd.cli import main, write_csv
from amd.core.dudc import DUDC, DUDCConfig
from amd.core.emmp import perturb
from amd.core.teacher import SyntheticTeacher
from amd.data import paper_table1
from amd.results import evaluation
from amd.results.engine import WORKER_CONFIG, DiskCache, Engine, ProgressBar
from amd.results.evaluation import evaluate_spec, task_payload
from amd.results.family import (ADOPTED, CONTINUOUS, DISCRETE, PARAMETERS, make_spec, named_spec, spec_key,
                                spec_run)
from amd.results.fit import (CELLS, FIT_COLUMNS, FOLDS, POPSIZE, FitSettings, Objective, fit_result, fit_rows,
                             fit_table1, loss, scores, search, write_fit)
from amd.results.sensitivity import sensitivity
from amd.core.task import Task, goal_radii
from amd.results.table1 import TABLE1_COLUMNS, table1, trace_run

REPO = Path(__file__).resolve().parents[2]
PY = sys.executable
ENV = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}

# A tiny grid: two discrete choices open, two runs per cell, short caps (fast, still the real code).
TINY_CHOICES = {"convergence_reading": ["initial", "diagonal"], "c_init": ["random", "keep"],
                **{d.name: [d.adopted] for d in DISCRETE
                   if d.name not in ("convergence_reading", "c_init")}}

#: The parts of a fit's result that two fits of the same settings must agree on.
FIT_PARTS = ("search", "fresh", "cv", "profiles")


#: The tiny fit's settings besides its choices (also those of the fit that is killed and resumed).
TINY_FIT = dict(budget=20, runs=2, cap=120, seeds=(3,), fresh_seeds=(4,), top=1)


def tiny_settings(**kw):
    return FitSettings(**{**TINY_FIT, "choices": TINY_CHOICES, **kw})


# -- the new choices, derived from their definitions ------------------------------------------------
def test_new_fields_default_to_todays_behaviour():
    assert DUDCConfig().t_count == "restart" and DUDCConfig().c_init == "random"
    assert Task(dim=2).good_bound == "step" and Task(dim=2).convergence_reading == "initial"
    a = table1(runs=5, seed=2, dims=(2,))
    b = table1(runs=5, seed=2, dims=(2,), config=DUDCConfig(t_count="restart", c_init="random"),
               good_bound="step", convergence_reading="initial")
    assert a == b


@pytest.mark.parametrize("field,value", [("t_count", "never"), ("c_init", "zero")])
def test_new_dudc_fields_reject_bad_values(field, value):
    with pytest.raises(ValueError, match=field):
        DUDCConfig(**{field: value})


def _one_step(config, reward, start_t=0.0):
    lrn = DUDC(3, 1, config, rng=5)
    lrn.t[:] = start_t
    c_before = lrn.c.copy()
    lrn.propose()
    c_prime = lrn._c_prime.copy()
    lrn.learn([reward])
    return lrn, c_before, c_prime


def test_t_count_run_never_resets_and_moves_counts_kept_attempts():
    lrn, _, _ = _one_step(DUDCConfig(t_count="run"), 1, start_t=7.0)   # Good restarts EMMP
    assert lrn.t[0] == 8.0
    lrn, _, _ = _one_step(DUDCConfig(), 1, start_t=7.0)
    assert lrn.t[0] == 0.0
    lrn, _, _ = _one_step(DUDCConfig(t_count="moves"), -1, start_t=7.0)  # Bad: the attempt is undone
    assert lrn.t[0] == 7.0
    lrn, _, _ = _one_step(DUDCConfig(t_count="moves"), 0, start_t=7.0)
    assert lrn.t[0] == 8.0


def test_c_init_diagonal_and_keep():
    lrn = DUDC(4, 2, DUDCConfig(c_init="diagonal"), rng=1)
    assert np.allclose(lrn.c, 0.5)
    lrn, c, cp = _one_step(DUDCConfig(c_init="keep"), 1)
    expected = c + 0.1 * (cp - c)  # Eq. 1 with r = +1, then renormalised; the restart keeps it
    assert np.allclose(lrn.c, expected / np.linalg.norm(expected))
    lrn, c, cp = _one_step(DUDCConfig(), 1)
    expected = c + 0.1 * (cp - c)
    assert not np.allclose(lrn.c, expected / np.linalg.norm(expected))  # a new random C


def test_teacher_fixed_good_radius_ignores_the_step():
    t = SyntheticTeacher(np.zeros((3, 2)), good_radius=[0.5, 0.5, 0.1])
    point = np.full((3, 2), 0.9)
    attempt = np.array([[0.3, 0.0], [0.6, 0.0], [0.3, 0.0]])
    # distances 0.3, 0.6, 0.3 against radii 0.5, 0.5, 0.1; all closer than the point
    assert t.true_reward(point, attempt, np.full(3, 100.0)).tolist() == [1, 0, 0]
    t.keep(np.array([True, False, True]))
    assert t.fixed_good_radius.tolist() == [0.5, 0.1]


def test_convergence_readings():
    tgt, st = np.full((2, 5), 0.5), np.zeros((2, 5))
    assert np.allclose(goal_radii(Task(dim=5), tgt, st), math.sqrt(5 * 0.25) / 20)
    assert np.allclose(goal_radii(Task(dim=5, convergence_reading="side"), tgt, st), 1 / 20)
    assert np.allclose(goal_radii(Task(dim=5, convergence_reading="diagonal"), tgt, st), math.sqrt(5) / 20)
    with pytest.raises(ValueError, match="convergence_reading"):
        Task(dim=2, convergence_reading="half")
    with pytest.raises(ValueError, match="good_bound"):
        Task(dim=2, good_bound="loose")


def test_fixed_good_bound_reaches_the_teacher():
    # A fixed bound of 10 x the initial distance holds the whole cube: every attempt is Good and d
    # shrinks by the factor each step, although the step (d0 = 0.001) is far smaller than the distance.
    task = Task(dim=2, good_bound="fixed", beta=10.0)
    tr = trace_run(task, seed=0, config=DUDCConfig(d0=0.001), steps=5)
    assert tr["true_reward"].tolist() == [1] * 5
    assert np.allclose(tr["step_length"], 0.001 * 0.95 ** np.arange(5))
    step = trace_run(Task(dim=2), seed=0, config=DUDCConfig(d0=0.001), steps=5)
    assert 1 not in step["true_reward"].tolist()


# -- the family -----------------------------------------------------------------------------------
def test_adopted_spec_is_the_default_specification():
    config, task = spec_run(ADOPTED)
    base = DUDCConfig()
    for f in fields(DUDCConfig):
        if f.name != "grow":
            assert getattr(config, f.name) == getattr(base, f.name), f.name
    assert config.grow_factor == base.grow_factor
    t = Task(dim=2, **task)
    assert t == Task(dim=2)
    assert spec_run(named_spec("literal"))[0] == DUDCConfig.literal(grow=1 / 0.95)


def test_make_spec_checks_names_and_ranges():
    with pytest.raises(ValueError, match="colour"):
        make_spec(colour=1)
    with pytest.raises(ValueError, match=r"shrink must be in \[0.3, 0.99\]"):
        make_spec(shrink=0.995)
    with pytest.raises(ValueError, match="start"):
        make_spec(start="center")
    with pytest.raises(TypeError, match="return_after_bad"):
        make_spec(return_after_bad="yes")
    assert make_spec(bad_threshold=20.4)["bad_threshold"] == 20.0
    assert spec_key(make_spec(bad_threshold=20.4)) == spec_key(ADOPTED)
    # the inactive Good parameter does not change the key
    assert spec_key(make_spec(good_fraction=0.5)) == spec_key(ADOPTED)
    assert spec_key(make_spec(good_bound="fixed", beta=2.0)) == spec_key(make_spec(good_bound="fixed"))
    assert set(PARAMETERS) == set(ADOPTED)


@pytest.mark.parametrize("param", CONTINUOUS, ids=lambda p: p.name)
def test_unit_coordinates_round_trip(param):
    for x in (0.0, 2.5, 7.0, 10.0):
        v = param.from_unit(x)
        assert param.low <= v <= param.high
        if not param.integer:
            assert param.to_unit(v) == pytest.approx(x)
    assert param.from_unit(-3) == pytest.approx(param.low) and param.from_unit(13) == pytest.approx(param.high)
    if param.log:  # the midpoint of a log-scaled range is the geometric mean
        assert param.from_unit(5.0) == pytest.approx(math.sqrt(param.low * param.high), rel=0.02 if param.integer else 1e-9)


def test_code_version_ignores_docstrings_not_code():
    a = evaluation._code_only('"""doc"""\ndef f():\n    """x"""\n    return 1\n')
    b = evaluation._code_only('"""other"""\ndef f():\n    return 1  # comment\n')
    c = evaluation._code_only('def f():\n    return 2\n')
    assert a == b != c


# -- the loss and the folds -----------------------------------------------------------------------
def test_loss_and_scores_from_their_definitions():
    paper = paper_table1()
    assert loss(paper) == 0.0
    doubled = {c: 2 * v for c, v in paper.items()}
    assert loss(doubled) == pytest.approx(math.log(2) ** 2)
    mixed = {c: v * (3.0 if c[2] == "center" else 1.0) for c, v in paper.items()}
    sc = scores(mixed)
    assert sc["within2"] == 12 and sc["median_ratio"] == 1.0
    assert sc["loss"] == pytest.approx(6 * math.log(3) ** 2 / 18)
    assert loss(mixed, [c for c in CELLS if c[2] != "center"]) == 0.0


def test_folds_partition_the_cells_in_a_latin_square():
    assert sorted(c for f in FOLDS for c in f) == sorted(CELLS) and len(CELLS) == 18
    for f in FOLDS:
        assert len(f) == 6
        assert sorted({c[0] for c in f}) == [2, 5, 10]
        assert sorted({c[2] for c in f}) == ["boundary", "center", "random"]
        assert {(c[0], c[2]) for c in f if c[1] == 0.0} == {(c[0], c[2]) for c in f if c[1] == 0.25}


def test_fit_settings_reject_bad_input():
    with pytest.raises(ValueError, match="budget"):
        FitSettings(budget=5)
    with pytest.raises(ValueError, match="disjoint"):
        FitSettings(seeds=(1,), fresh_seeds=(1, 2))
    with pytest.raises(ValueError, match="choices"):
        FitSettings(choices={"start": ["center"]})
    with pytest.raises(ValueError, match="unknown discrete choice"):
        FitSettings(choices={"colour": ["red"]})


# -- evaluation and the cache ---------------------------------------------------------------------
def test_evaluate_spec_is_table1_and_abort_skips_only_later_dims():
    spec = make_spec(d0=1.0)
    res = evaluate_spec(task_payload(spec, seed=1, runs=3, caps=150))
    config, task = spec_run(spec)
    rows = table1(runs=3, seed=1, config=config, cap=150, **task)
    assert [c["mean_steps"] for c in res["cells"]] == [r["mean_steps"] for r in rows]
    assert not res["aborted"]
    ab = evaluate_spec(task_payload(spec, seed=1, runs=3, caps={2: 150, 5: 150, 10: 150}, abort_loss=0.0))
    assert ab["aborted"]
    assert [c["mean_steps"] for c in ab["cells"][:6]] == [r["mean_steps"] for r in rows[:6]]
    assert all(c["skipped"] and c["mean_steps"] == 150 and c["capped"] == 3 for c in ab["cells"][6:])


def test_cache_key_covers_payload_and_code(tmp_path):
    p = task_payload(ADOPTED, seed=0, runs=3, caps=100)
    c1, c2 = DiskCache(tmp_path, version="a"), DiskCache(tmp_path, version="b")
    assert c1.key(p) != c2.key(p)
    assert c1.key(p) != c1.key(task_payload(ADOPTED, seed=1, runs=3, caps=100))
    assert c1.key(p) != c1.key(task_payload(make_spec(d0=1.0), seed=0, runs=3, caps=100))
    assert c1.get(c1.key(p)) is None
    c1.put(c1.key(p), p, {"x": 1.5})
    assert c1.get(c1.key(p)) == {"x": 1.5} and c2.get(c2.key(p)) is None
    assert not list(tmp_path.rglob("*.tmp")) and len(c1) == 1
    path = next(tmp_path.rglob("*.json"))
    path.write_text("{truncated", encoding="utf-8")  # an unreadable file is recomputed, not trusted
    assert c1.get(c1.key(p)) is None


def test_engine_in_process_caches_and_keeps_order(tmp_path):
    payloads = [task_payload(make_spec(d0=d), seed=0, runs=2, caps=80) for d in (0.5, 1.0, 0.5)]
    with Engine("inprocess", cache=tmp_path) as eng:
        first = eng.evaluate(payloads)
        assert eng.computed == 2 and eng.hits == 0  # the duplicate is computed once
    assert first[0] == first[2] and first[0] != first[1]
    assert first[0]["cells"] == evaluate_spec(payloads[0])["cells"]
    with Engine("inprocess", cache=tmp_path) as eng:
        again = eng.evaluate(payloads[::-1])
        assert eng.computed == 0 and eng.hits == 2
    assert again == first[::-1]


def test_progress_bar_is_quiet_without_a_terminal(capsys):
    bar = ProgressBar(total=3, enabled=None)  # pytest's stderr is not a TTY
    bar.update()
    bar.best_loss(0.5)
    bar.close()
    assert bar.bar is None and bar.best == 0.5 and capsys.readouterr().err == ""


# -- the fit on a 2-worker LocalCluster -------------------------------------------------------------
@pytest.fixture(scope="module")
def cluster():
    """The address of the LocalCluster an Engine starts (2 workers): the tests below connect to it."""
    with Engine(None, workers=2, cache=False) as eng:
        yield eng.client.scheduler.address


def _callback_ms(dask_worker):
    return {name: pc.callback_time for name, pc in dask_worker.periodic_callbacks.items()}


def _worker_settings():
    import dask

    return {key: dask.config.get(key) for key in WORKER_CONFIG}


def test_the_engines_workers_wake_rarely(cluster):
    """The worker's periodic callbacks took the GIL from the task 65 times a second (Dask's
    defaults; a third slower than a direct call, benchmarks/bench_fit.py): at most once a second."""
    from dask.distributed import Client

    with Client(cluster) as client:
        per_worker = client.run(_callback_ms)
        configs = client.run(_worker_settings)
    assert len(per_worker) == 2
    for times in per_worker.values():
        assert times["tick"] >= 1000 and times["memory_monitor"] >= 1000 and times["monitor"] >= 1000
        assert "profile" not in times and "profile-cycle" not in times
    for cfg in configs.values():
        assert cfg == WORKER_CONFIG


@pytest.fixture(scope="module")
def cluster_fit(cluster, tmp_path_factory):
    """The tiny fit, computed once on the module's cluster: its result, its cache folder and the
    tasks it computed (the two-worker and the killed-fit tests compare with it)."""
    cache = tmp_path_factory.mktemp("cluster-fit")
    with Engine(cluster, cache=cache) as eng:
        fit = fit_table1(eng, tiny_settings())
    return {"fit": fit, "cache": cache, "computed": eng.computed_keys}


def test_tiny_fit_on_two_workers_equals_in_process(cluster_fit):
    st = tiny_settings()
    on_cluster = cluster_fit["fit"]
    with Engine("inprocess", cache=False) as eng:
        here = fit_table1(eng, st)
    for key in FIT_PARTS:
        assert json.dumps(on_cluster[key], sort_keys=True) == json.dumps(here[key], sort_keys=True), key
    # every combination tried lies in the tiny grid; the best is first and its loss is recomputable
    combos = on_cluster["search"]["combos"]
    assert all(c["combo"][k] in v for c in combos for k, v in TINY_CHOICES.items())
    assert [c["loss"] for c in combos] == sorted(c["loss"] for c in combos)
    with Engine("inprocess", cache=cluster_fit["cache"]) as eng:
        obj = Objective(eng, st)
        assert obj.losses([combos[0]["spec"]])[0] == combos[0]["loss"]
        assert eng.computed == 0  # already cached by the cluster run
    # cross-validation: each fold predicts the 6 cells it did not fit
    cv = on_cluster["cv"]
    assert [sorted(map(tuple, f["test_cells"])) for f in cv["folds"]] == [sorted(f) for f in FOLDS]
    rows = fit_rows(on_cluster)
    assert list(rows[0]) == list(FIT_COLUMNS) and rows[0]["rank"] == 1


def test_search_never_leaves_the_allowed_values_and_improves_on_its_start(tmp_path):
    st = tiny_settings()
    with Engine("inprocess", cache=tmp_path) as eng:
        obj = Objective(eng, st)
        start = make_spec({k: v[0] for k, v in TINY_CHOICES.items()})
        start_loss = obj.losses([start])[0]
        res = search(obj, 60, seed=0, choices=TINY_CHOICES)
    assert res["best"][0] <= start_loss
    assert res["evaluations"] == obj.evaluations - 1
    assert 60 - POPSIZE <= res["evaluations"] <= 60 + POPSIZE
    sweep = res["sweeps"][0]
    # the screen tries exactly the one-choice changes inside the grid
    changed = sorted(tuple(k for k in s["combo"] if s["combo"][k] != sweep["from"][k]) for s in sweep["screen"])
    assert changed == [("c_init",), ("convergence_reading",)]
    assert all(c["combo"][k] in v for c in res["combos"] for k, v in TINY_CHOICES.items())


def test_write_fit_and_fitted_spec_round_trip(cluster, tmp_path, monkeypatch):
    with Engine(cluster, cache=tmp_path / "c") as eng:
        fit = fit_table1(eng, tiny_settings(), cross_validate=False)
    csv_path, json_path = write_fit(fit, tmp_path, command="python -m amd fit table1 (test)")
    text = csv_path.read_text(encoding="utf-8")
    assert text.startswith("# Source: python -m amd fit table1 (test)")
    assert text.splitlines()[1] == ",".join(FIT_COLUMNS)
    assert json.loads(json_path.read_text(encoding="utf-8"))["search"]["best"][0] == fit["search"]["best"][0]
    monkeypatch.setattr("amd.core.tables.DATA_DIR", tmp_path)
    assert spec_key(named_spec("fitted")) == spec_key(fit["search"]["best"][1])


# -- killed midway, resumed -------------------------------------------------------------------------
# The fit that is killed and resumed is the tiny fit (small: 8 of its tasks are done within seconds).
_FIT_SCRIPT = textwrap.dedent("""
    import json, sys
    sys.path.insert(0, {repo!r})
    from amd.results.engine import Engine
    from amd.results.fit import FitSettings, fit_table1
    choices = json.loads({choices!r})
    TINY_FIT = {tiny_fit!r}
    FIT_PARTS = {fit_parts!r}
    if __name__ == "__main__":
        st = FitSettings(**TINY_FIT, choices=choices)
        # argv[3]: "cluster" (a LocalCluster of 2 worker processes) or "inprocess"
        with Engine(None if sys.argv[3] == "cluster" else "inprocess", workers=2, cache=sys.argv[1]) as eng:
            fit = fit_table1(eng, st)
        out = {{"fit": {{k: fit[k] for k in FIT_PARTS}},
               "computed": eng.computed_keys, "hits": eng.hits}}
        with open(sys.argv[2], "w") as fh:
            json.dump(out, fh, sort_keys=True)
""")


def _cached_keys(folder):
    return {p.stem for p in Path(folder).rglob("*.json")}


def _parts(fit):
    """The parts of a fit two fits must agree on, as the killed-fit script writes them (JSON)."""
    return json.loads(json.dumps({k: fit[k] for k in FIT_PARTS}, sort_keys=True))


def _fit_on(cluster, cache):
    """The tiny fit, run whole in this process on ``cluster`` with the cache folder ``cache``."""
    with Engine(cluster, cache=cache) as eng:
        fit = fit_table1(eng, tiny_settings())
    return {"fit": _parts(fit), "computed": eng.computed_keys, "hits": eng.hits}


def test_killed_fit_resumes_and_reuses_every_finished_task(tmp_path, cluster, cluster_fit):
    """A fit killed with its workers (a process group) resumes in a new process from its cache
    without computing a finished task again, and ends where a fit never killed ends (the module's
    fit on its cluster); a repeated fit computes nothing."""
    script = tmp_path / "fit.py"
    script.write_text(_FIT_SCRIPT.format(repo=str(REPO), choices=json.dumps(TINY_CHOICES), tiny_fit=TINY_FIT,
                                          fit_parts=FIT_PARTS),
                      encoding="utf-8")
    cache = tmp_path / "cache"
    proc = subprocess.Popen([PY, str(script), str(cache), str(tmp_path / "killed.json"), "cluster"], env=ENV,
                            start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 240
    while len(_cached_keys(cache)) < 8 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the driver and its LocalCluster workers
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the fit finished before it could be killed"
    assert not (tmp_path / "killed.json").exists()
    before = _cached_keys(cache)
    assert len(before) >= 8
    # the new process needs no cluster of its own to show what it reuses
    subprocess.run([PY, str(script), str(cache), str(tmp_path / "resumed.json"), "inprocess"], env=ENV, check=True,
                   timeout=600, capture_output=True)
    resumed = json.loads((tmp_path / "resumed.json").read_text())
    assert not set(resumed["computed"]) & before, "a finished task was computed again"
    assert resumed["hits"] >= len(before)
    whole = _parts(cluster_fit["fit"])
    assert resumed["fit"] == whole
    assert len(resumed["computed"]) + len(before) == len(cluster_fit["computed"])
    # and a repeated fit is free
    again = _fit_on(cluster, cache)
    assert again["computed"] == [] and again["fit"] == whole


# -- the CLI and the existing studies on the engine -------------------------------------------------
def _cli(*argv):
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert main(list(argv)) == 0
    return buf.getvalue()


def test_reproduce_table1_without_spec_is_unchanged_and_adopted_spec_equals_it():
    plain = _cli("reproduce", "table1", "--runs", "3", "--seed", "2")
    expected = io.StringIO()
    write_csv(table1(runs=3, seed=2), TABLE1_COLUMNS, expected)
    assert plain == expected.getvalue()
    assert _cli("reproduce", "table1", "--runs", "3", "--seed", "2", "--spec", "adopted") == plain
    literal = _cli("reproduce", "table1", "--runs", "3", "--seed", "2", "--spec", "literal")
    lit = io.StringIO()
    write_csv(table1(runs=3, seed=2, config=DUDCConfig.literal()), TABLE1_COLUMNS, lit)
    assert literal == lit.getvalue()


def test_reproduce_table1_on_a_scheduler_is_byte_identical(cluster):
    args = ("reproduce", "table1", "--runs", "2", "--seed", "1", "--learner", "all")
    assert _cli(*args, "--scheduler", cluster) == _cli(*args)


def test_sensitivity_on_the_engine_equals_in_process(cluster):
    kwargs = {"runs": 2, "seed": 1, "choices": ["shrink", "renormalize"], "cap": 200}
    with Engine(cluster, cache=False) as eng:
        distributed = sensitivity(**kwargs, mapper=eng.map)
    assert distributed == sensitivity(**kwargs)


def test_the_fit_is_a_declared_result_whose_rows_and_files_are_the_fits(tmp_path, monkeypatch):
    """``fit-table1`` of amd.results.RESULTS (``python -m amd fit table1``): its rows are the ranking of
    :func:`fit_table1` at the same settings, and ``data`` writes the files with the command that
    reproduces them. The result runs the fit once, into a cache of its own; :func:`fit_table1` then
    finds every task it asks for in that cache (none computed: the result ran exactly these tasks)
    and ranks them the same. (Each fit alone takes minutes; that a fit recomputed gives the same
    numbers is :func:`test_tiny_fit_on_two_workers_equals_in_process`'s and the cache's keys are
    :func:`test_cache_key_covers_payload_and_code`'s.) The settings the command does not take (the cap,
    the seeds, the reruns) are the tiny fit's (:data:`TINY_FIT`), in the result and here alike."""
    from amd.results import fit as fit_module
    from amd.results import result

    res = result("fit-table1")
    assert (res.command, res.target, res.func) == ("fit", "table1", fit_result)
    small = {k: v for k, v in TINY_FIT.items() if k not in ("budget", "runs")}
    monkeypatch.setattr(fit_module, "FitSettings", lambda **kw: FitSettings(**{**small, **kw}))
    choices = {d.name: [d.adopted] for d in DISCRETE}
    cache = tmp_path / "cache"
    rows = res(budget=20, runs=1, scheduler="inprocess", cache=str(cache), no_cv=True, data=str(tmp_path),
               choices=choices)
    with Engine("inprocess", cache=cache) as eng:
        fit = fit_table1(eng, FitSettings(budget=20, runs=1, choices=choices, **small), cross_validate=False)
    assert eng.computed == 0 and eng.hits > 0
    assert rows == fit_rows(fit) and set(FIT_COLUMNS) <= set(rows[0])
    text = (tmp_path / "fit_table1.csv").read_text(encoding="utf-8")
    assert text.startswith(f"# Source: python -m amd fit table1 --budget 20 --seed 0 --runs 1 --no-cv "
                           f"--data {tmp_path} (amd code version ")


def test_fit_cli_rejects_a_small_budget(capsys):
    with pytest.raises(SystemExit):
        main(["fit", "table1", "--budget", "3"])
    assert "--budget: expected an integer in [20, " in capsys.readouterr().err


def _fresh(spec: dict, loss: float, within2: int, seed_losses: list[float]) -> dict:
    return {"spec": spec, "scores": {"loss": loss, "within2": within2}, "seed_losses": seed_losses}


def test_contradictions_name_only_choices_the_paper_states() -> None:
    from amd.results.family import ADOPTED, contradictions, make_spec

    assert contradictions(ADOPTED) == []
    found = contradictions(make_spec(renormalize=False))
    assert [c for c, _ in found] == ["renormalize = False"]
    assert "unit vector" in found[0][1]


def test_default_decision_applies_the_rule() -> None:
    from amd.results.family import ADOPTED, make_spec
    from amd.results.fit import default_decision

    adopted = _fresh(dict(ADOPTED), 0.54, 11, [0.55, 0.55, 0.52])
    plausible = make_spec(d0=2.0)
    # clearly better (0.40 + 2 * 0.01 < 0.54) and nothing contradicts the paper: replace
    d = default_decision({"fresh": {"adopted": adopted, "rank1": _fresh(plausible, 0.40, 12, [0.39, 0.40, 0.41])}})
    assert d.clearly_better and d.replace and "d0 = 2 (adopted 4)" in d.changes
    # as good, but with renormalize = False: a better fit, not a plausible reading
    d = default_decision({"fresh": {"adopted": adopted,
                                    "rank1": _fresh(make_spec(renormalize=False), 0.40, 12, [0.39, 0.40, 0.41])}})
    assert d.clearly_better and not d.replace and "contradicts the paper" in d.text
    # within the seed noise (0.50 + 2 * 0.05 > 0.54): not clearly better
    d = default_decision({"fresh": {"adopted": adopted, "rank1": _fresh(plausible, 0.50, 12, [0.45, 0.50, 0.55])}})
    assert not d.clearly_better and not d.replace
    # lower loss but fewer cells within x2: not clearly better
    d = default_decision({"fresh": {"adopted": adopted, "rank1": _fresh(plausible, 0.40, 10, [0.39, 0.40, 0.41])}})
    assert not d.replace


def test_a_chapters_priority_orders_its_tasks_and_changes_no_result(cluster, monkeypatch):
    from amd.results.engine import task_priority

    monkeypatch.delenv("AMD_PRIORITY", raising=False)
    assert task_priority() == 0
    monkeypatch.setenv("AMD_PRIORITY", "701")
    assert task_priority() == 701
    with Engine(cluster, cache=False) as eng:
        assert eng.map(dict, [dict(x=1), dict(x=2)]) == [{"x": 1}, {"x": 2}]
    monkeypatch.setenv("AMD_PRIORITY", "soon")
    with pytest.raises(ValueError, match="AMD_PRIORITY must be an integer"):
        task_priority()


def test_chapters_sharing_the_cluster_take_turns_the_longer_first_in_each_turn(monkeypatch):
    """Two chapters' sweeps at once: task i of each call is of turn i, and within a turn the higher
    AMD_PRIORITY goes first; a lone call keeps its order (the priorities fall with i)."""
    from amd.results import engine as eng_module

    submitted = []

    class Recorder:  # stands in for the Dask client: runs each task, records its priority
        def submit(self, fn, func, kwargs, pure, priority):
            submitted.append((chapter, kwargs["x"], priority))
            return fn(func, kwargs)

        def gather(self, futures):
            return list(futures)

    monkeypatch.setattr(eng_module.Engine, "client", property(lambda self: Recorder()))
    for chapter, seconds in (("short", 221), ("long", 380)):
        monkeypatch.setenv("AMD_PRIORITY", str(seconds))
        with Engine("inprocess", cache=False) as eng:
            assert eng.map(dict, [dict(x=k) for k in range(3)]) == [{"x": k} for k in range(3)]
    turn = eng_module.PRIORITY_TURN
    want = {("short", k): 221 - k * turn for k in range(3)} | {("long", k): 380 - k * turn for k in range(3)}
    assert {(c, x): p for c, x, p in submitted} == want
    order = [(c, x) for c, x, _ in sorted(submitted, key=lambda t: -t[2])]  # the order Dask runs them in
    assert order == [("long", 0), ("short", 0), ("long", 1), ("short", 1), ("long", 2), ("short", 2)]
    monkeypatch.setenv("AMD_PRIORITY", str(turn))
    with pytest.raises(ValueError, match="AMD_PRIORITY must lie between"):
        eng_module.task_priority()
