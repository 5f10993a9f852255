"""A search area's geofence in every mission file: .plan geoFence polygons and circles (read back equal),
GeoJSON and KML fence features."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

from mavlink_io.files import read_mission, write_mission
from mavlink_io.geofence import area_fence_items
from mavlink_io.items import Cmd, missions_match
from mavlink_io.waypoints import build_plan
from mission import AreaSpec, Grid, GridSpec, SearchArea
from planner import coverage_path
from tests.geo import plane_ring

BASE = Grid(GridSpec(rows=1, cols=1, cell_size_m=5.0, origin_lat_deg=-33.86, origin_lon_deg=151.21))


def _plan():  # type: ignore[no-untyped-def]
    outer = plane_ring(BASE, [(0, 0), (60, 0), (60, 40), (0, 40)])
    hole = plane_ring(BASE, [(5, 25), (12, 25), (12, 32), (5, 32)])
    strip = {"type": "Polygon", "coordinates": [plane_ring(BASE, [(28, 0), (32, 0), (32, 28), (28, 28)])]}
    lat, lon = BASE.uv_to_latlon(48.0, 12.0)
    circle = {"circle": {"lat_deg": float(lat), "lon_deg": float(lon), "radius_m": 4.0}}
    area = SearchArea.laid(AreaSpec.parse({"type": "Polygon", "coordinates": [outer, hole]}, [strip, circle],
                                          heading_deg=0.0), 5.0)
    grid = Grid(area.grid)
    path = [(0, 0), *coverage_path(grid.shape, (0, 0), walls=area.walls)]
    return area, build_plan(grid, path, alt_m=15.0, speed_m_s=4.0, fence=area_fence_items(area))


def test_every_format_carries_the_inclusion_polygon_the_hole_the_strip_and_the_circle(tmp_path: Path) -> None:
    _area, plan = _plan()
    kinds = [it.command for it in plan.fence]
    assert kinds.count(Cmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION) == 4
    assert kinds.count(Cmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION) == 8  # the hole and the strip
    assert kinds.count(Cmd.NAV_FENCE_CIRCLE_EXCLUSION) == 1
    write_mission(tmp_path / "m.plan", plan)
    back = read_mission(tmp_path / "m.plan")
    assert missions_match(list(back.fence), list(plan.fence))
    fence_doc = json.loads((tmp_path / "m.plan").read_text())["geoFence"]
    assert [p["inclusion"] for p in fence_doc["polygons"]] == [True, False, False]
    assert fence_doc["circles"][0]["circle"]["radius"] == 4.0 and not fence_doc["circles"][0]["inclusion"]

    write_mission(tmp_path / "m.geojson", plan)
    fences = [f for f in json.loads((tmp_path / "m.geojson").read_text())["features"]
              if f["properties"]["kind"] == "fence"]
    assert [f["properties"]["inclusion"] for f in fences] == [True, False, False, False]
    assert fences[-1]["properties"]["shape"] == "circle" and fences[-1]["properties"]["radius_m"] == 4.0

    write_mission(tmp_path / "m.kml", plan)
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    names = [n.text for n in ET.parse(tmp_path / "m.kml").getroot().iterfind(".//k:Folder/k:Placemark/k:name", ns)
             if n.text and n.text.startswith("Fence")]
    assert names == ["Fence 0 (inclusion)", "Fence 1 (exclusion)", "Fence 2 (exclusion)", "Fence 3 (exclusion)"]
