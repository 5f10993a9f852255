"""`mars bench sim` and `mars bench upload` at a tiny size: they run, their figures are sane, the report can use
their JSON. (Their speed is what they measure; nothing here asserts a speed.)"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from tests.bench.checks import rows_by_figure, run_bench

pytestmark = [pytest.mark.integration, pytest.mark.timeout(120)]


def test_sim_bench_three_vehicles(tmp_path: Path) -> None:
    result = run_bench("sim", ["--steps", "3", "--window", "2.5"], tmp_path)  # >= 2 heartbeats each
    (step,) = result["extra"]["steps"]
    assert step["vehicles"] == 3 and step["silent_vehicles"] == 0  # every vehicle's heartbeats arrived
    assert math.isfinite(step["jitter_ms"]) and 0 <= step["jitter_ms"] < 1000
    assert 0 < step["position_hz"] <= 12  # 10 Hz telemetry: a rate above is a counting error
    assert 0 <= step["cpu_core_pct"] <= 100 * (result["extra"]["cpu_count"] or 1)
    assert result["rows"][0]["value"] in (0.0, 3.0)  # the largest passing fleet size is 3 or none


def test_upload_bench_against_mavsdk_with_and_without_loss(tmp_path: Path) -> None:
    """Two runs at 10% loss go at once: MAVSDK connects to two vehicles (``MavsdkClient.connect_many``); then
    both clients against MAVSDK's own vehicle side (MissionRawServer)."""
    result = run_bench("upload", ["--items", "6", "--runs", "2", "--losses", "0,10", "--run-timeout", "60"],
                       tmp_path)
    rows = rows_by_figure(result)
    assert result["extra"]["items"] == 6 and result["extra"]["runs"] == 2
    for loss, label in (("0%", "6-item upload+verify, 0% loss"), ("10%", "6-item upload+verify, 10% loss"),
                        ("MissionRawServer", "6-item upload+verify to MAVSDK MissionRawServer, 0% loss")):
        times = result["extra"]["raw_s"][loss]
        assert len(times["ours"]) == len(times["mavsdk"]) == 2
        ok = rows[f"{label}: success rate"]
        assert ok["value"] == 100.0 and ok["baseline_value"] == 100.0, times  # every run of both clients verified
        med = rows[f"{label}: median time"]
        assert 0 < med["value"] < 60 and 0 < med["baseline_value"] < 60
        assert med["ratio"] == pytest.approx(med["value"] / med["baseline_value"])
