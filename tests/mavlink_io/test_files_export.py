"""GeoJSON and KML exports have valid structure and carry the plan; extensions pick formats, or fail clearly."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import pytest

from mavlink_io.files import MissionFileError, UnknownFormatError, format_of, read_mission, write_mission
from mavlink_io.files.geojson import plan_to_geojson
from mavlink_io.waypoints import MissionPlan, build_plan, summarize
from mission.grid import Grid, GridSpec
from tests.mavlink_io.waypoint_helpers import snake

GRID = Grid(GridSpec(rows=5, cols=9, cell_size_m=4.0, origin_lat_deg=47.3977, origin_lon_deg=8.5456,
                     origin_alt_m=488.0, heading_deg=0.0))
KML = "{http://www.opengis.net/kml/2.2}"


def _plan(**kw: object) -> MissionPlan:
    return build_plan(GRID, snake(5, 9), alt_m=12, speed_m_s=5, **kw)  # type: ignore[arg-type]


def _position_ok(pos: list[float]) -> bool:
    return len(pos) == 3 and -180 <= pos[0] <= 180 and -90 <= pos[1] <= 90 and all(isinstance(v, float) for v in pos)


def _signed_area(ring: list[list[float]]) -> float:
    return sum(a[0] * b[1] - b[0] * a[1] for a, b in itertools.pairwise(ring))


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
def test_geojson_structure_and_content(tmp_path: Path, flavour: str) -> None:
    plan = _plan(flavour=flavour)
    write_mission(tmp_path / "m.geojson", plan)
    doc = json.loads((tmp_path / "m.geojson").read_text())
    assert doc["type"] == "FeatureCollection"
    for f in doc["features"]:
        assert f["type"] == "Feature" and set(f) == {"type", "geometry", "properties"}
        assert f["geometry"]["type"] in {"Point", "LineString", "Polygon"}
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert kinds.count("path") == 1 and kinds.count("home") == 1 and kinds.count("fence") == 1
    assert kinds.count("waypoint") == 45 and kinds.count("rally") == 1
    path = next(f for f in doc["features"] if f["properties"]["kind"] == "path")
    coords = path["geometry"]["coordinates"]
    assert all(_position_ok(c) for c in coords) and len(coords) >= 2
    s = summarize(plan)
    assert path["properties"]["items"] == s.items
    assert path["properties"]["path_length_m"] == pytest.approx(s.path_length_m, abs=1e-3)
    # waypoint points are the cell centres, lon first, in flight order
    wps = [f for f in doc["features"] if f["properties"]["kind"] == "waypoint"]
    for f, cell in zip(wps, snake(5, 9)):
        lon, lat, alt = f["geometry"]["coordinates"]
        assert GRID.cell_of(lat, lon) == cell and alt == 12.0
    fence = next(f for f in doc["features"] if f["properties"]["kind"] == "fence")
    ring = fence["geometry"]["coordinates"][0]
    assert ring[0] == ring[-1] and len(ring) == 5  # closed
    assert _signed_area(ring) > 0  # RFC 7946: exterior ring counter-clockwise


def test_geojson_has_no_nan(tmp_path: Path) -> None:
    text = json.dumps(plan_to_geojson(_plan()), allow_nan=False)  # raises on NaN
    assert "NaN" not in text


@pytest.mark.parametrize("end", ["rtl", "land"])
def test_kml_parses_with_lxml_and_carries_the_path(tmp_path: Path, end: str) -> None:
    from lxml import etree
    plan = _plan(end=end)
    write_mission(tmp_path / "m.kml", plan)
    root = etree.parse(str(tmp_path / "m.kml")).getroot()
    assert root.tag == f"{KML}kml"
    (line,) = root.iter(f"{KML}LineString")
    coords = [tuple(map(float, c.split(","))) for c in line.findtext(f"{KML}coordinates").split()]
    assert coords[0][2] == 0.0 and coords[-1][2] == 0.0 and max(c[2] for c in coords) == 12.0
    points = [pm for pm in root.iter(f"{KML}Placemark") if pm.findtext(f"{KML}name").startswith("WP ")]
    assert len(points) == 45
    for pm, cell in zip(points, snake(5, 9)):
        lon, lat, _alt = map(float, pm.find(f"{KML}Point").findtext(f"{KML}coordinates").split(","))
        assert GRID.cell_of(lat, lon) == cell
    (ring,) = root.iter(f"{KML}LinearRing")
    vertices = ring.findtext(f"{KML}coordinates").split()
    assert len(vertices) == 5 and vertices[0] == vertices[-1]


@pytest.mark.parametrize("name", ["m.PLAN", "m.Waypoints", "m.TXT", "m.GeoJSON", "m.KML"])
def test_extension_is_case_insensitive(tmp_path: Path, name: str) -> None:
    assert write_mission(tmp_path / name, _plan())[0].exists()


def test_unknown_extension_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(UnknownFormatError, match=r"unknown mission file extension '\.csv'; use one of \.plan"):
        write_mission(tmp_path / "m.csv", _plan())
    with pytest.raises(UnknownFormatError, match=r"'\(none\)'"):
        format_of("mission")
    with pytest.raises(MissionFileError, match="can be written but not read"):
        read_mission(tmp_path / "m.kml")
    with pytest.raises(MissionFileError, match="no such file"):
        read_mission(tmp_path / "missing.plan")
    bad = tmp_path / "binary.waypoints"
    bad.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(MissionFileError, match="cannot be read"):
        read_mission(bad)
