"""`mars bench area` and `mars bench tak` at their quick size: they run, every figure is a positive number beside
its baseline, and the report can use their JSON (no speed asserted)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from tests.bench.checks import run_bench

pytestmark = [pytest.mark.integration, pytest.mark.timeout(300)]


@pytest.mark.parametrize("name", ["area", "tak"])
def test_quick_run_reports_sane_figures(name: str, tmp_path: Path) -> None:
    result = run_bench(name, ["--quick"], tmp_path)
    assert len(result["rows"]) >= 3
    for row in result["rows"]:
        assert math.isfinite(row["value"]) and row["value"] > 0, row
        assert row["baseline"] and row["baseline_value"] is not None and row["baseline_value"] > 0, row
