"""The no-silent-skip policy: under CI a skip outside the allow-list fails the run; allow-listed skips do not."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests import skip_policy

ROOT = Path(__file__).resolve().parents[1]

pytest_plugins = ["pytester"]

SKIPPING = """
import pytest

def test_runs():
    assert True

@pytest.mark.skipif(True, reason="needs a thing that is missing")
def test_skipped():
    pass

@pytest.mark.xfail(reason="known")
def test_xfail():
    assert False
"""


def _run(pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch, *args: str, **files: str) -> pytest.RunResult:
    """A pytest run in a child process over ``test_mod.py`` (and ``files``) with the policy plugin loaded."""
    pytester.makepyfile(test_mod=SKIPPING, **files)
    monkeypatch.setenv("PYTHONPATH", str(ROOT))
    return pytester.runpytest_subprocess("-p", "tests.skip_policy", *args)


@pytest.mark.parametrize("ci", ["true", "1"])
def test_under_ci_an_unexplained_skip_fails_the_run_and_is_named(pytester: pytest.Pytester,
                                                                  monkeypatch: pytest.MonkeyPatch, ci: str) -> None:
    monkeypatch.setenv("CI", ci)
    result = _run(pytester, monkeypatch)
    assert result.ret == pytest.ExitCode.TESTS_FAILED
    result.stdout.fnmatch_lines(["*not in ALLOWED_SKIPS*", "test_mod.py::test_skipped: needs a thing that is missing"])
    assert "test_xfail" not in result.stdout.str().split("ALLOWED_SKIPS")[1]


def test_under_ci_the_rule_also_holds_with_xdist_workers(pytester: pytest.Pytester,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CI", "true")
    gone = "import pytest\npytest.skip('module gone', allow_module_level=True)\n"
    result = _run(pytester, monkeypatch, "-n", "2", test_gone=gone)
    assert result.ret == pytest.ExitCode.TESTS_FAILED
    result.stdout.fnmatch_lines(["*test_mod.py::test_skipped: needs a thing*"])
    result.stdout.fnmatch_lines(["*test_gone.py*module gone*"])


def test_outside_ci_a_skip_is_only_listed(pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("CI", raising=False)
    result = _run(pytester, monkeypatch, "-ra")
    assert result.ret == pytest.ExitCode.OK
    result.stdout.fnmatch_lines(["SKIPPED*needs a thing that is missing"])


def test_an_allow_listed_skip_passes_under_ci(pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CI", "true")
    pytester.makeconftest("from tests import skip_policy\n"
                          "skip_policy.ALLOWED_SKIPS['test_mod.py::test_skipped'] = 'a reason'\n")
    assert _run(pytester, monkeypatch).ret == pytest.ExitCode.OK


def test_the_allow_list_gives_a_reason_for_every_entry_and_matches_node_ids() -> None:
    assert all(reason.strip() for reason in skip_policy.ALLOWED_SKIPS.values())
    assert not skip_policy.allowed("tests/x.py::test_a")
