"""``mars plan --area`` and ``mars eval --area`` on the example concave area with its no-go strip."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mars.cli import main
from mavlink_io.files import read_mission
from mavlink_io.items import Cmd
from mission import Grid
from mission.area import AreaSpec, SearchArea
from mission.area_formats import load_area

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples"
AREA = str(EXAMPLES / "concave-area.geojson")
STRIP = str(EXAMPLES / "no-go-strip.geojson")


def _area() -> SearchArea:
    geometry, _ = load_area(AREA)
    strip, _ = load_area(STRIP)
    return SearchArea.laid(AreaSpec.parse(geometry, [strip]), 4.0)


@pytest.mark.parametrize("planner", ["lawnmower", "mars"])
def test_plan_over_an_area_flies_around_the_no_go_strip_with_the_fence(
        tmp_path: Path, planner: str, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "survey.plan"
    assert main(["plan", "--area", AREA, "--no-go", STRIP, "--cell-size", "4", "--planner", planner,
                 "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "area              853 m2 (geodesic), grid 10x7 of 4 m: 52 open cells, 3 in no-go zones" in text
    assert "home              47.39772" in text and "first waypoint    47.39772" in text
    plan = read_mission(out)
    area = _area()
    grid = Grid(area.grid)
    wps = [it for it in plan.mission if it.command == Cmd.NAV_WAYPOINT]
    cells = {grid.cell_of(it.lat_deg, it.lon_deg) for it in wps}
    assert None not in cells
    assert all(area.walkable[c] for c in cells if c is not None)  # never over the strip, never outside
    assert cells == {(int(r), int(c)) for r, c in zip(*np.nonzero(area.walkable))}  # and every open cell
    kinds = [it.command for it in plan.fence]
    assert kinds.count(Cmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION) == 6  # the L
    assert kinds.count(Cmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION) == 4  # the strip
    doc = json.loads(out.read_text())
    assert [p["inclusion"] for p in doc["geoFence"]["polygons"]] == [True, False]


def test_plan_warns_of_a_far_first_waypoint_and_refuses_a_home_outside_the_fence(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "m.plan"
    assert main(["plan", "--grid", "3x3", "--origin", "47.3977,8.5456", "--home", "47.40,8.5456",
                 "--fence-margin", "500", "-o", str(out)]) == 0
    assert "warning: the first waypoint is 258 m from home" not in capsys.readouterr().err
    assert main(["plan", "--grid", "3x3", "--origin", "47.3977,8.5456", "--home", "47.40,8.5456",
                 "--fence-margin", "500", "--warn-distance", "100", "-o", str(out)]) == 0
    assert "warning: the first waypoint is 258 m from home" in capsys.readouterr().err
    assert main(["plan", "--area", AREA, "--home", "8.5456,47.3977", "-o", str(out)]) == 2
    assert "outside the inclusion fence" in capsys.readouterr().err
    assert main(["plan", "--area", AREA, "--origin", "47.3977,8.5456", "-o", str(out)]) == 2
    assert main(["plan", "--area", str(tmp_path / "none.kml"), "-o", str(out)]) == 2
    assert "file not found" in capsys.readouterr().err


def test_eval_plays_the_study_game_on_the_masked_map(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r.json"
    assert main(["eval", "--area", AREA, "--no-go", STRIP, "--episodes", "3", "--human", "compliant",
                 "--drone-planner", "mars,lawnmower", "--no-progress", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["config"]["grid"] == "10x7" and doc["config"]["open_cells"] == 52
    assert [r["drone_planner"] for r in doc["results"]] == ["mars", "lawnmower"]
    assert all(r["unfinished"] == 0 for r in doc["results"])
    assert "52 open, 15 outside, 3 no-go" in capsys.readouterr().err
