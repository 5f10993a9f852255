"""`mars bench api --quick` runs end to end and reports every figure beside its baseline."""

from __future__ import annotations

import argparse
import math

import pytest

from bench import api as bench_api
from bench.report import validate_result

pytestmark = pytest.mark.integration


def test_quick_api_benchmark_reports_latency_throughput_and_memory() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    bench_api.add_arguments(parser)
    args = parser.parse_args(["--quick", "--clients", "40"])
    result = bench_api.run(args)
    validate_result(result)
    assert result["name"] == "api" and len(result["rows"]) == 4
    for row in result["rows"]:
        assert math.isfinite(row["value"]) and row["value"] > 0, row
        assert row["baseline"] and row["baseline_value"] > 0, row
    assert result["extra"]["detections_missed"] == 0 and result["extra"]["clients"] == 40, result
    p50, p99 = result["rows"][0]["value"], result["rows"][1]["value"]
    assert p50 <= p99
