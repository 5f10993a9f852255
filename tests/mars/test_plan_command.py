"""``mars plan`` writes every format, prints a summary a person can check, and rejects bad options in one line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from mars.cli import main
from mavlink_io.files import read_mission
from mavlink_io.items import Cmd
from mavlink_io.waypoints import summarize

BASE = ["plan", "--grid", "9x5", "--cell-size", "4", "--origin", "47.3977,8.5456", "--alt", "12"]


@pytest.mark.parametrize("name", ["m.plan", "m.waypoints", "m.txt", "m.geojson", "m.kml"])
def test_plan_writes_each_format(tmp_path: Path, name: str, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / name
    assert main([*BASE, "--planner", "lawnmower", "-o", str(out)]) == 0
    assert out.exists() and out.stat().st_size > 0
    text = capsys.readouterr().out
    # the parts add up to the total
    assert "mission           48 items (takeoff + speed + 45 waypoints + RTL); fence 4 vertices; rally 1 point" in text
    assert "path length       211.8 m" in text  # 44 legs of 4 m + the way home from cell (4, 8)
    if name.endswith(".geojson"):
        assert json.loads(out.read_text())["type"] == "FeatureCollection"


def test_summary_matches_the_file_read_back(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "m.plan"
    assert main([*BASE, "--planner", "mars", "--speed", "4", "--flavour", "ardupilot", "--end", "land",
                 "--start", "2,4", "-o", str(out)]) == 0
    plan = read_mission(out)
    s = summarize(plan)
    text = capsys.readouterr().out
    assert f"mission           {s.items} items (home + takeoff + speed + {s.items - 4} waypoints + land)" in text
    assert f"path length       {s.path_length_m:.1f} m" in text
    assert f"est. flight time  {s.flight_time_s:.0f} s" in text
    assert plan.mission[0].frame == 0 and plan.mission[-1].command == Cmd.NAV_LAND
    first_wp = next(it for it in plan.mission if it.command == Cmd.NAV_WAYPOINT and it.frame != 0)
    from mission.grid import Grid, GridSpec

    grid = Grid(GridSpec(rows=5, cols=9, cell_size_m=4, origin_lat_deg=47.3977, origin_lon_deg=8.5456))
    assert grid.cell_of(first_wp.lat_deg, first_wp.lon_deg) == (2, 4)
    cells = {grid.cell_of(it.lat_deg, it.lon_deg) for it in plan.mission if it.command == Cmd.NAV_WAYPOINT
             and it.frame != 0}
    assert len(cells) == 45  # the MARS planner covers the whole grid on a uniform prior


def test_cells_limits_the_path(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*BASE, "--cells", "3", "-o", str(tmp_path / "m.plan")]) == 0
    assert "6 items (takeoff + speed + 3 waypoints + RTL)" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--grid", "9by5"], "--grid must be COLSxROWS"),
        (["--grid", "0x5"], "--grid needs at least one column"),
        (["--origin", "47.3"], "--origin must be LAT,LON"),
        (["--origin", "95,8"], "--origin must be in [-90, 90]"),
        (["--cell-size", "-1"], "--cell-size must be positive"),
        (["--alt", "nan"], "--alt must be a positive number"),
        (["--speed", "0"], "--speed must be a positive number"),
        (["--start", "5,0"], "--start 5,0 is outside the grid"),
        (["--start", "a"], "--start must be ROW,COL"),
        (["--acceptance", "2"], "--acceptance must be in (0, 2) m"),
        (["--home", "48,8"], "--home (48.0000000, 8.0000000) is outside the fence"),
        (["--cells", "0"], "--cells must be at least 1"),
        (["-o", "m.csv"], "unknown mission file extension '.csv'"),
    ],
)
def test_bad_options_give_one_clear_line(tmp_path: Path, extra: list[str], message: str,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    args = [*BASE, "-o", str(tmp_path / "m.plan"), *extra]
    if "-o" in extra:
        args = [*BASE, "-o", str(tmp_path / extra[1])]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("mars plan: error: ")
    assert message in err


def test_plan_runs_as_a_command(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "mars", *BASE, "-o", str(tmp_path / "m.waypoints")],
                          check=False, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "est. flight time" in proc.stdout and "wrote" in proc.stderr
    assert (tmp_path / "m.fence.waypoints").exists() and (tmp_path / "m.rally.waypoints").exists()


def test_southern_and_western_origins_need_no_equals_sign(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sydney.plan"
    assert main(["plan", "--origin", "-33.8568,-151.2153", "--home", "-33.85685,-151.21525,3", "-o", str(out)]) == 0
    plan = read_mission(out)
    assert (plan.home.lat_deg, plan.home.lon_deg, plan.home.alt_m) == (-33.85685, -151.21525, 3.0)
    assert all(it.lat_deg < 0 and it.lon_deg < 0 for it in plan.mission if it.command == Cmd.NAV_WAYPOINT)
