"""The belief-sampling rows of ``mars bench planner``: timed beside the MDP step on the same states."""

from __future__ import annotations

from bench.planner import sampling_rows
from bench.report import validate_result


def test_sampling_rows_time_both_planners_on_the_same_cases() -> None:
    rows, cases = sampling_rows(3, quick=True)
    validate_result({"name": "planner", "rows": rows})
    assert [c["grid"] for c in cases] == ["9x5", "32x32, 8 targets"]
    for case in cases:
        assert 0 < case["median_ms"] <= case["p99_ms"] and case["mdp_median_ms"] > 0
    medians = [r for r in rows if r["figure"].endswith("median")]
    assert len(medians) == 2 and medians[0]["goal"] == "<= 10 ms" and medians[0]["met"] in (True, False)
