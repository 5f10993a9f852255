"""No silent skips: under CI (``CI=true``) a skipped test fails the run unless ``ALLOWED_SKIPS`` names it.

A skip hides untested work behind a green run (a missing browser, a missing tool). Locally a skip is only
listed (``-ra``); in CI every skip must be in the allow-list below, each entry with the reason it is fine.
Entries are node-id prefixes (``tests/pkg/test_x.py::test_y``). The policy is described in docs/hardening.md.
"""

from __future__ import annotations

import os

import pytest

# node-id prefix -> why skipping it in CI is acceptable. Empty: everything the suite needs is installed by
# `make test` (the Python packages from pyproject.toml, MAVProxy by the Makefile, chromium by `make browser`).
ALLOWED_SKIPS: dict[str, str] = {
    "tests/tak/test_real_server.py": "OpenTAKServer is a ~540 MB install with RabbitMQ and PostgreSQL; it runs by "
                                     "`make test-tak-server` (docs/tak.md), not by `make test`",
}


def in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() in ("1", "true", "yes")


def allowed(nodeid: str) -> bool:
    return any(nodeid == p or nodeid.startswith((p + "::", p + "[")) for p in ALLOWED_SKIPS)


class SkipPolicy:
    """Collects the skips outside the allow-list; in CI, prints them and turns a passing run into a failure."""

    def __init__(self) -> None:
        self.unexplained: list[tuple[str, str]] = []

    def _record(self, report: pytest.TestReport | pytest.CollectReport) -> None:
        if not report.skipped or hasattr(report, "wasxfail") or allowed(report.nodeid):
            return
        reason = str(report.longrepr[2]) if isinstance(report.longrepr, tuple) else str(report.longrepr)
        reason = reason.removeprefix("Skipped: ")
        self.unexplained.append((report.nodeid, reason))

    def pytest_runtest_logreport(self, report: pytest.TestReport) -> None:
        self._record(report)

    def pytest_collectreport(self, report: pytest.CollectReport) -> None:
        self._record(report)

    def pytest_terminal_summary(self, terminalreporter: pytest.TerminalReporter) -> None:
        if self.unexplained and in_ci():
            terminalreporter.section("skipped but not in ALLOWED_SKIPS (tests/skip_policy.py): fails under CI",
                                     red=True)
            for nodeid, reason in self.unexplained:
                terminalreporter.line(f"{nodeid}: {reason}")

    def pytest_sessionfinish(self, session: pytest.Session) -> None:
        if self.unexplained and in_ci() and session.exitstatus == pytest.ExitCode.OK:
            session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_configure(config: pytest.Config) -> None:
    if not hasattr(config, "workerinput"):  # under xdist the controller sees every worker's reports
        config.pluginmanager.register(SkipPolicy(), "mars-skip-policy")
