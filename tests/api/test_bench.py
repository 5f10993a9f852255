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
    assert result["name"] == "api"
    # 10 timed detections: too few for a p99, so none is reported (the full run times 1000 per phase)
    assert [r["figure"].split(",")[-1].strip() for r in result["rows"]][:1] == ["p50"] and len(result["rows"]) == 3
    assert not any("p99" in r["figure"] for r in result["rows"])
    for row in result["rows"]:
        assert math.isfinite(row["value"]) and row["value"] > 0, row
        assert row["baseline"] and row["baseline_value"] > 0, row
    extra = result["extra"]
    assert extra["detections_missed"] == 0 and extra["clients"] == 40, result
    assert extra["detections_timed"] == extra["baseline_detections_timed"] == 10  # the same POSTs, both phases
    assert extra["per_client_latency_ms_p99"] is None  # 10 x 40 = 400 samples
    assert extra["per_client_latency_ms_p50"] <= extra["all_clients_latency_ms_max"]
