"""Shared test set-up: a private sessions folder, hypothesis profiles and the ``slow`` run, the
order and grouping of the tests on several processes, and a progress line per executed chapter (with
its time, even under ``-q``).

Hypothesis profiles: ``quick`` (default, 50 examples per property), ``test`` (200: ``make test``) and
``slow`` (1 000: ``make test-slow``), all derandomised (the same examples every run), and ``explore``
(1 000 new examples each run): ``pytest --hypothesis-profile=slow -m slow tests`` or
``AMD_HYPOTHESIS_PROFILE=slow``. The profile sets the example count only of the properties that do
not fix their own (``@settings``): the invariants of ``tests/teaching/test_invariants.py``, the
``slow`` tests. So ``make test`` runs the unit tests, the notebooks and the slow properties in one run
(``--hypothesis-profile=test -n auto``); ``make test-slow`` runs the slow properties alone at 1 000.

On several processes (pytest-xdist, ``--dist loadgroup --no-loadscope-reorder``) the longest tests
go first (:data:`LONG`, :data:`CHAPTERS`: a group by its tests' sum) and the short ones fill the gaps;
only the tests that use a module fixture of :data:`GROUPED` share a process (so that the fixture is
made once), the rest of those modules go wherever a process is free. ``-n auto`` starts one process
more than there are cores (:func:`pytest_xdist_auto_num_workers`): the browser and server tests
spend most of their time waiting for a page or a kernel (the built book's tests alone, ``-m built_book``,
get a process per core). The order is the same without xdist.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

from amd.app.lean_imports import skip_iri_parser

skip_iri_parser()  # before papermill, nbformat and the app import jsonschema (amd.app.lean_imports)

# Panels autosave; tests (and the notebooks they execute) must never write to the user's data dir.
# The process that makes the folder removes it when its run ends (:func:`pytest_unconfigure`);
# pytest-xdist's workers inherit it from the controller (which ends last), so make none of their own.
_OWN_SESSIONS_DIR: str | None = None
if "AMD_SESSIONS_DIR" not in os.environ:
    _OWN_SESSIONS_DIR = os.environ["AMD_SESSIONS_DIR"] = tempfile.mkdtemp(prefix="amd-test-sessions-")

# ``quick``, ``test`` and ``slow`` are derandomised: every run (CI's included) meets the same examples, so a
# test that passes passes again. ``explore`` draws new examples each run, to look for new failures.
settings.register_profile("quick", max_examples=50, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("test", max_examples=200, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("slow", max_examples=1000, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("explore", max_examples=1000, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("AMD_HYPOTHESIS_PROFILE", "quick"))


#: The longest tests, by the start of their node id, and about how long each takes in ``make test``
#: (seconds, measured in one ``make test`` on 2 cores, 2026-12-25; a group's is its tests' sum): under
#: xdist the longest go first, so that no long test starts last while the other process idles. Any
#: other test counts as :func:`_default_seconds`. The numbers only order the run; a stale one costs
#: time, never a test.
LONG = {
    "tests/results/test_voices_results.py": 135,  # one module fixture: Chapter 12's experiment, small
    "tests/results/test_fit.py::test_the_fit_is_a_declared_result": 7,
    "tests/app/test_robot_app.py::test_a_person_raises_the_robot": 87,
    "tests/app/test_browser_trust.py::test_a_third_tab": 68,  # its 20 s release, then the retry
    "tests/results/test_fit.py::test_killed_fit_resumes": 18,
    "tests/app/test_server.py::test_a_full_app": 51,
    "tests/teaching/test_invariants.py::test_save_load_gives_the_same_next_100_attempts[hcgs]": 19,
    "tests/teaching/test_invariants.py::test_save_load_gives_the_same_next_100_attempts[bisect]": 16,
    "tests/teaching/test_invariants.py::test_save_load_gives_the_same_next_100_attempts[cma]": 9,
    "tests/teaching/test_invariants.py::test_save_load_gives_the_same_next_100_attempts[es-confirm]": 7,
    "tests/teaching/test_invariants.py::test_save_load_gives_the_same_next_100_attempts[dudc]": 7,
    "tests/teaching/test_invariants.py::test_save_load_gives_the_same_next_100_attempts[es]": 6,
    "tests/app/test_browser_trust.py::test_a_session_in_a_read_only_folder": 25,
    "tests/app/test_browser.py::test_reload_continues": 39,
    "tests/teaching/test_fuzz_files.py::test_every_mutant_is_loaded_or_refused_with_the_file_error[robot]": 10,
    "tests/results/test_fit.py::test_reproduce_table1": 13,
    "tests/app/test_robot_app.py::test_the_same_person_through_the_panel": 14,
    "tests/app/test_robot_voice.py": 31,
    "tests/app/test_browser.py::test_two_tabs": 26,
    "tests/teaching/test_fuzz_files.py::test_every_mutant_is_loaded_or_refused_with_the_file_error[session]": 5,
    "tests/book/test_readme.py::test_write_takes_only": 3,
    "tests/book/test_build_book.py::test_static_inputs": 7,
    "tests/app/test_server.py::test_shutdown_beacon": 11,
    "tests/app/test_browser.py::test_click_good": 14,
    "tests/results/test_fit.py::test_tiny_fit": 14,
}
#: A chapter executed by papermill (FAST), by name: its time in ``make test``.
CHAPTERS = {"11": 24, "10": 15, "04": 13, "12": 12, "05": 12, "06": 11, "02": 11, "07": 10, "09": 9,
            "13": 9, "08": 9, "03": 8, "01": 4}


@pytest.hookimpl(optionalhook=True)  # a hook of pytest-xdist, which may be absent
def pytest_xdist_auto_num_workers(config: pytest.Config) -> int:
    """``-n auto``: a process per core and one more, which runs while the others wait (the trust
    test of ``tests/app/test_browser_trust.py`` takes about 75 s for 20 s of processor time); for the
    tests of the built book alone (``-m built_book``), which never wait, a process per core (one
    more made them 3-4 s slower on 2 cores)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if config.getoption("markexpr", "") == "built_book":
        return cores  # the second run (the Makefile's BOOK_TESTS): Chromium's work on each page, no waits
    return cores + 1


def _default_seconds(item: pytest.Item) -> float:
    if "test_notebook_executes_fast[" in item.nodeid:
        return CHAPTERS.get(item.nodeid.split("[", 1)[1][:2], 30)
    return 20 if item.get_closest_marker("slow") else 1


def _seconds(item: pytest.Item) -> float:
    hits = [s for key, s in LONG.items() if item.nodeid.startswith(key)]
    return max(hits) if hits else _default_seconds(item)


def _shared_fixtures(item: pytest.Item) -> set[str]:
    """The module-scoped (or broader) fixtures of the item's own module that it uses."""
    info = getattr(item, "_fixtureinfo", None)
    if info is None:
        return set()
    module = item.nodeid.split("::", 1)[0]
    return {name for name, defs in info.name2fixturedefs.items()
            if defs and defs[-1].scope in ("module", "package", "session") and defs[-1].baseid == module}


#: Modules whose module-scoped fixture is a running service (a LocalCluster, the Voila server, the
#: teaching app in Chromium) or a costly one-off (a fresh interpreter loading every learner's
#: session): under xdist the tests that use it stay on one process, so that it is made once.
GROUPED = ("test_fit.py", "test_server.py", "test_browser.py", "test_registry.py")


#: Tests that spend most of their time waiting (a release timeout, sleeps of the server's page-gone
#: time), by the start of their node id: they share one process (with the tests of their fixtures'
#: groups), one after the other, so that two of them never wait at the same time while a core idles
#: (in one ``make test`` on 2 cores these two overlapped for about 20 s, with one core idle).
WAITING = ("tests/app/test_server.py::test_a_full_app", "tests/app/test_browser_trust.py::test_a_third_tab")
_WAITS = ("", "waiting")


def _groups(items: list[pytest.Item]) -> dict[pytest.Item, str]:
    """The ``xdist_group`` of the tests of :data:`GROUPED` that use one of its module's fixtures
    (tests whose fixtures overlap share a group: the fixtures' connected components) and of the tests
    of :data:`WAITING` (one group, joined with their fixtures' groups); a module's other tests go
    wherever a process is free (``test_fit.py``'s in-process fit need not wait for the tests of its
    LocalCluster)."""
    parent: dict[tuple[str, str], tuple[str, str]] = {}

    def find(x: tuple[str, str]) -> tuple[str, str]:
        while parent.setdefault(x, x) != x:
            x = parent[x]
        return x

    used = {}
    for item in items:
        grouped, waits = item.path.name in GROUPED, item.nodeid.startswith(WAITING)
        if not (grouped or waits):
            continue
        module = item.nodeid.split("::", 1)[0]
        names = sorted(_shared_fixtures(item)) if grouped else []
        used[item] = [(module, n) for n in names] + ([_WAITS] if waits else [])
        for other in used[item][1:]:
            parent[find(other)] = find(used[item][0])
    groups = {}
    for item, nodes in used.items():
        if nodes:
            module, name = find(nodes[0])
            groups[item] = f"{Path(module).stem}-{name}" if module else name
    return groups


def _group_of(item: pytest.Item) -> str | None:
    marker = item.get_closest_marker("xdist_group")
    if marker is None:
        return None
    return marker.args[0] if marker.args else marker.kwargs.get("name")


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item, group in _groups(items).items():
        if _group_of(item) is None:
            item.add_marker(pytest.mark.xdist_group(group))
    # Longest first (a group by its tests' sum, its tests together); otherwise the collection order.
    unit = {item: _group_of(item) or item.nodeid for item in items}
    total: dict[str, float] = {}
    for item in items:
        total[unit[item]] = total.get(unit[item], 0.0) + _seconds(item)
    first = {}
    for i, item in enumerate(items):
        first.setdefault(unit[item], i)
    items.sort(key=lambda it: (-total[unit[it]], first[unit[it]]))


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    if report.when != "call" or "test_notebook_executes_fast[" not in report.nodeid:
        return
    chapter = report.nodeid.split("[", 1)[1].rstrip("]")
    outcome = "executed" if report.passed else report.outcome.upper()
    line = f"  chapter {chapter}: {outcome} (FAST) in {report.duration:.0f} s"
    reporter = getattr(pytest_runtest_logreport, "reporter", None)
    if reporter is not None:
        reporter.ensure_newline()
        reporter.write_line(line)


@pytest.hookimpl(trylast=True)
def pytest_configure(config: pytest.Config) -> None:
    # Only the process that prints: an xdist worker's reports reach it too.
    if not hasattr(config, "workerinput"):
        pytest_runtest_logreport.reporter = config.pluginmanager.get_plugin("terminalreporter")  # type: ignore[attr-defined]
        # the Numba loops (the hearing's, the preferential learner's) compiled once, before the workers, kernels and servers start
        # (each would compile them at the same moment in a fresh clone)
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))  # as build_book.py does
        import book_execute

        book_execute.compile_kernels()


def pytest_unconfigure(config: pytest.Config) -> None:
    """Remove the sessions folder this process made (a folder given in ``AMD_SESSIONS_DIR`` stays)."""
    if _OWN_SESSIONS_DIR is not None:
        shutil.rmtree(_OWN_SESSIONS_DIR, ignore_errors=True)
