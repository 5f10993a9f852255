from __future__ import annotations

import json
from pathlib import Path

import pytest

from bench.report import render_report, render_table, validate_result
from mars.cli import main


def test_core_benchmark_quick_run_writes_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "core.json"
    assert main(["bench", "core", "--quick", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    validate_result(result)
    assert result["name"] == "core"
    for row in result["rows"]:
        assert row["value"] > 0 and row["baseline_value"] > 0
        assert row["ratio"] == pytest.approx(row["value"] / row["baseline_value"])
    assert "Bayes reading updates/s" in capsys.readouterr().out


def test_report_has_one_table_with_ratios_and_the_machine() -> None:
    results = [{"name": "x", "rows": [{"figure": "f", "value": 2.0, "unit": "ms", "baseline": "b",
                                       "baseline_value": 4.0, "ratio": 0.5, "goal": "<= 1", "met": True}]}]
    text = render_report(results, command="make bench", failures=["y: broke"])
    assert "| x | f | 2 | ms | b | 4 | 0.5 | <= 1 | yes |" in text
    assert "cores" in text and "make bench" in text and "y: broke" in text
    assert render_table([]).count("\n") == 1


def test_invalid_results_are_rejected() -> None:
    with pytest.raises(ValueError, match="lacks"):
        validate_result({"name": "x", "rows": [{"figure": "f"}]})


def test_unknown_benchmark_is_a_clear_error() -> None:
    with pytest.raises(SystemExit) as info:
        main(["bench", "warp-drive"])
    assert info.value.code == 2


def test_restart_benchmark_compares_the_snapshot_restart_with_a_full_replay(tmp_path: Path) -> None:
    out = tmp_path / "restart.json"
    assert main(["bench", "restart", "--quick", "--every", "100", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert [row["baseline"] for row in result["rows"]] == ["full replay, same store"] * 2
    for n, row in zip((300, 1500), result["rows"]):
        assert result["extra"][f"events_at_{n}"] >= n
        assert 0 <= result["extra"][f"replayed_after_snapshot_{n}"] < 100 + 20  # one interval and one turn at most


@pytest.mark.timeout(900)  # a hang bound: five mars eval commands and a PostgreSQL cluster on a shared machine
def test_scale_benchmark_compares_workers_and_stores_in_one_run(tmp_path: Path) -> None:
    out = tmp_path / "scale.json"
    assert main(["bench", "scale", "--quick", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    figures = [row["figure"] for row in result["rows"]]
    assert sum("PostgreSQL" in f for f in figures) == 2 and sum("SQLite" in f for f in figures) == 2
    assert sum("guidance on a headset of server B" in f for f in figures) == 2  # the command post's rows
    assert any("3 local worker processes" in f for f in figures) and any("LocalCluster" in f for f in figures)
    assert all(row["value"] > 0 for row in result["rows"])
    assert all(row["baseline"] == "1 worker, same run" for row in result["rows"] if "local worker" in row["figure"])
