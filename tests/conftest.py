"""Shared test set-up: a private sessions folder, hypothesis profiles and the ``slow`` run, and a
progress line per executed chapter (with its time, even under ``-q``).

Hypothesis profiles: ``quick`` (default, 50 examples per property) and ``slow`` (1 000 examples):
``pytest --hypothesis-profile=slow -m slow tests`` (``make test`` runs it) or
``AMD_HYPOTHESIS_PROFILE=slow``.
"""

from __future__ import annotations

import os
import tempfile

import pytest
from hypothesis import HealthCheck, settings

# Panels autosave; tests (and the notebooks they execute) must never write to the user's data dir.
os.environ.setdefault("AMD_SESSIONS_DIR", tempfile.mkdtemp(prefix="amd-test-sessions-"))

settings.register_profile("quick", max_examples=50, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("slow", max_examples=1000, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("AMD_HYPOTHESIS_PROFILE", "quick"))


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
    pytest_runtest_logreport.reporter = config.pluginmanager.get_plugin("terminalreporter")  # type: ignore[attr-defined]
