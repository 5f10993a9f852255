"""`mars bench xr --quick`: its table has every row the report needs, each XR figure beside the 2D viewer's."""

from __future__ import annotations

from pathlib import Path

import pytest

from bench._xrpage import missing
from tests.bench.checks import run_bench

REASON = missing()
pytestmark = [pytest.mark.browser, pytest.mark.integration, pytest.mark.skipif(REASON is not None, reason=REASON or ""),
              pytest.mark.timeout(300)]  # a hang guard: two grids, a server and a browser (43 s on a loaded machine)


def test_bench_xr_quick_reports_frame_times_beside_the_2d_viewer(tmp_path: Path) -> None:
    result = run_bench("xr", ["--quick"], tmp_path)
    figures = [row["figure"] for row in result["rows"]]
    for grid in ("9x5 study grid", "128x128 grid"):
        for what in ("XR frame", "XR frame with a PMF update"):
            # 60 frames and 4 updates: the worst frame is shown, never a "p99" of so few (>= 1000 frames)
            assert f"{what}, JS time, {grid}, p50" in figures
            n = 60 if what == "XR frame" else 4
            assert f"{what}, JS time, {grid}, max ({n} frames)" in figures
            assert not any(f.startswith(f"{what}, JS time, {grid}, p99") for f in figures)
        extra = result["extra"][grid]
        assert extra["xr_frames"] == 60 and extra["update_frames"] == 4
        assert extra["cells_written_per_update_max"] < 128 * 128  # only changed cells' texels are written
