"""Progress for the long tests: one line per executed chapter, with its time, even under ``-q``."""

from __future__ import annotations

import pytest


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
