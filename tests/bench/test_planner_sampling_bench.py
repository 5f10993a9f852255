"""The belief-sampling rows of ``mars bench planner``: timed beside the MDP step on the same states."""

from __future__ import annotations

import json
from pathlib import Path

from bench.report import validate_result
from mars.cli import main


def test_sampling_rows_time_both_planners_on_the_same_cases(tmp_path: Path) -> None:
    out = tmp_path / "planner.json"
    assert main(["bench", "planner", "--quick", "--sampling-only", "--sampling-repeats", "3",
                 "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    validate_result(result)
    cases = result["extra"]["sampling_cases"]
    assert [c["grid"] for c in cases] == ["9x5"]  # --quick: the study grid only
    for case in cases:
        assert 0 < case["median_ms"] <= case["max_ms"] and case["mdp_median_ms"] > 0
        assert case["p99_ms"] is None  # 3 steps: a p99 would be the slowest one, so none is reported
    assert not any("p99" in r["figure"] for r in result["rows"])
    medians = [r for r in result["rows"] if r["figure"].endswith("median")]
    assert len(medians) == 1 and medians[0]["goal"] == "<= 10 ms" and medians[0]["met"] in (True, False)
