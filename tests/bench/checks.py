"""What every benchmark's JSON must hold for the report: checked on the tiny runs of tests/bench."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from bench.report import ROW_KEYS, render_report, validate_result
from mars.cli import main


def run_bench(name: str, args: list[str], tmp_path: Path) -> dict[str, Any]:
    """``mars bench NAME ARGS --json``: exit 0, and the JSON written holds every key the report uses."""
    out = tmp_path / f"{name}.json"
    assert main(["bench", name, *args, "--json", str(out)]) == 0
    result: dict[str, Any] = json.loads(out.read_text())
    validate_result(result)
    assert result["name"] == name
    report = render_report([result], command="test")
    for row in result["rows"]:
        assert set(ROW_KEYS) <= set(row), row
        assert f"| {name} | {row['figure']} |" in report
        baseline = str(row["baseline"] or "").lower()
        assert not baseline.startswith(("goal", "limit")), f"a goal shown as a baseline: {row}"
        if row["ratio"] is not None and row["baseline_value"]:
            assert math.isclose(row["ratio"], row["value"] / row["baseline_value"], rel_tol=0.01), row  # 3 digits
    return result


def rows_by_figure(result: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {row["figure"]: row for row in result["rows"]}
