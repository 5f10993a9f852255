"""`mars bench xr`'s rows: a p99 only from >= 1000 frames of both kinds; fewer show the worst frame, labelled."""

from __future__ import annotations

from bench.report import MIN_P99_SAMPLES
from bench.xr import _rows


def test_a_p99_is_shown_only_from_enough_frames_and_the_worst_frame_otherwise() -> None:
    many = [float(i % 100) for i in range(MIN_P99_SAMPLES)]  # 0..99 ten times over: p99 99, median 49.5
    few = [1.0, 2.0, 30.0]
    full = {r["figure"]: r for r in _rows("XR frame", many, [x / 2 for x in many])}
    assert list(full) == ["XR frame, p50", f"XR frame, p99 ({MIN_P99_SAMPLES} frames)"]
    p99 = full[f"XR frame, p99 ({MIN_P99_SAMPLES} frames)"]
    assert (p99["value"], p99["baseline_value"], p99["ratio"], p99["met"]) == (99.0, 49.5, 2.0, False)
    assert full["XR frame, p50"]["goal"] is None and full["XR frame, p50"]["value"] == 49.5
    short = {r["figure"]: r for r in _rows("XR frame", few, many)}  # one side short: no p99 on either
    worst = short["XR frame, max (3 frames)"]
    assert (worst["value"], worst["baseline_value"], worst["met"]) == (30.0, 99.0, False)
    assert worst["baseline"] == f"2D viewer frame (full canvas redraw), same grid, max ({MIN_P99_SAMPLES} frames)"
    assert {r["figure"] for r in _rows("XR frame", [1.0], [1.0])} == {"XR frame, p50", "XR frame, max (1 frame)"}
