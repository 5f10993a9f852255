"""``mars bench NAME --report PATH``: one benchmark measured again updates its own rows and note in the report
``mars bench all --report`` wrote, in place, and says when; every other benchmark's figures stay as they were."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from bench.report import ReportError, render_report, update_report
from mars.cli import main


def _row(figure: str, value: float) -> dict[str, object]:
    return {"figure": figure, "value": value, "unit": "ms", "baseline": "b", "baseline_value": 2.0,
            "ratio": value / 2.0, "goal": None, "met": None}


OLD = [
    {"name": "a", "rows": [_row("a1", 1.0)], "notes": "a's note"},
    {"name": "x", "rows": [_row("x1", 8.0), _row("x2", 9.0)], "notes": "x's old note"},
    {"name": "z", "rows": [_row("z1", 3.0)]},
]


def _table(text: str) -> list[str]:
    return [line for line in text.split("\n") if line.startswith("| ") and not line.startswith("| benchmark")]


def test_the_rows_are_replaced_where_they_stood_and_the_rest_is_kept() -> None:
    old = render_report(OLD, command="make bench")
    new = update_report(old, {"name": "x", "rows": [_row("x1", 4.0), _row("x3", 6.0)], "notes": "x's new note"},
                        command="mars bench x")
    assert _table(new) == ["| a | a1 | 1 | ms | b | 2 | 0.5 | - | - |", "| x | x1 | 4 | ms | b | 2 | 2 | - | - |",
                           "| x | x3 | 6 | ms | b | 2 | 3 | - | - |", "| z | z1 | 3 | ms | b | 2 | 1.5 | - | - |"]
    assert "**x**: x's new note" in new and "x's old note" not in new and "**a**: a's note" in new
    stamps = re.findall(r"^Re-measured alone: \*\*x\*\* at \d{4}-\d\d-\d\d \d\d:\d\d UTC \(`mars bench x`\)\.$", new,
                        flags=re.MULTILINE)
    assert len(stamps) == 1
    lines = new.split("\n")
    assert lines[lines.index(stamps[0]) - 1].startswith("Measured ")  # under the whole run's line
    # again: one line per benchmark, the latest; another benchmark's line kept beside it
    again = update_report(update_report(new, {"name": "x", "rows": [_row("x1", 5.0)]}, command="mars bench x"),
                          {"name": "z", "rows": [_row("z1", 1.0)], "notes": "z measured"}, command="mars bench z")
    assert again.count("Re-measured alone: **x**") == 1 and again.count("Re-measured alone: **z**") == 1
    assert _table(again) == ["| a | a1 | 1 | ms | b | 2 | 0.5 | - | - |", "| x | x1 | 5 | ms | b | 2 | 2.5 | - | - |",
                             "| z | z1 | 1 | ms | b | 2 | 0.5 | - | - |"]
    assert "x's new note" not in again  # the re-run had no note: the old one is gone, not left stale
    assert again.index("**a**: a's note") < again.index("**z**: z measured")


def test_a_benchmark_new_to_the_report_is_appended() -> None:
    new = update_report(render_report(OLD, command="make bench"), {"name": "n", "rows": [_row("n1", 2.0)],
                                                                   "notes": "new one"}, command="mars bench n")
    assert _table(new)[-1] == "| n | n1 | 2 | ms | b | 2 | 1 | - | - |" and len(_table(new)) == 5
    assert "**n**: new one" in new


def test_a_file_that_is_not_a_report_is_refused() -> None:
    with pytest.raises(ReportError, match="no benchmark table"):
        update_report("# notes\n\nsome text\n", {"name": "x", "rows": []}, command="c")


def test_the_cli_refuses_a_bad_report_before_running(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    notes = tmp_path / "notes.md"
    notes.write_text("# not a report\n", encoding="utf-8")
    assert main(["bench", "core", "--quick", "--report", str(notes)]) == 2
    err = capsys.readouterr().err
    assert f"--report: {notes}: no benchmark table in it" in err and "bench core: running" not in err
    assert notes.read_text(encoding="utf-8") == "# not a report\n"
    assert main(["bench", "core", "--quick", "--report", str(tmp_path / "missing.md")]) == 2
    assert "--report: cannot read" in capsys.readouterr().err


def test_the_cli_updates_the_benchmark_it_ran(tmp_path: Path) -> None:
    report = tmp_path / "benchmarks.md"
    report.write_text(render_report(OLD, command="make bench"), encoding="utf-8")
    copy = tmp_path / "core.json"
    assert main(["bench", "core", "--quick", "--json", str(copy), f"--report={report}"]) == 0
    text = report.read_text(encoding="utf-8")
    core = [line for line in _table(text) if line.startswith("| core |")]
    assert len(core) == 2 and "Bayes reading updates/s" in core[0] and copy.exists()
    # the command that measured it, without where the copy went or this machine's paths
    assert "Re-measured alone: **core** at" in text and "(`mars bench core --quick --report benchmarks.md`)" in text
    assert str(tmp_path) not in text
    assert [line for line in _table(text) if not line.startswith("| core |")] == _table(
        render_report(OLD, command="make bench"))
