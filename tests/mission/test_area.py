"""Search areas: masks on concave polygons with holes and MultiPolygons against closed-form answers, sizes
against pyproj's geodesic area, the antimeridian, KML and QGC .plan files, and the first event round trip."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pyproj import Geod

from mission import AreaSpec, Grid, GridSpec, MissionConfig, Scenario, SearchArea, SpecError, lay_grid
from mission.area_formats import load_area, parse_area
from mission.events import MissionCreated, event_from_dict, event_to_dict
from mission.state import initial_state
from tests.geo import plane_ring

GEOD = Geod(ellps="WGS84")


def _grid(rows: int = 20, cols: int = 30, size: float = 5.0, lat: float = 47.4, lon: float = 8.5,
          heading: float = 0.0) -> GridSpec:
    return GridSpec(rows=rows, cols=cols, cell_size_m=size, origin_lat_deg=lat, origin_lon_deg=lon,
                    heading_deg=heading)


def _cells_where(grid: GridSpec, predicate: object) -> np.ndarray:
    r, c = np.indices(grid.shape)
    u, v = (c + 0.5) * grid.cell_size_m, (r + 0.5) * grid.cell_size_m
    return np.asarray(predicate(u, v))  # type: ignore[operator]


def test_concave_polygon_with_a_hole_masks_exactly_the_centres_inside() -> None:
    g = _grid()
    # an L (concave) of 150 x 100 m with its inner corner at (60, 40), and a 20 x 20 m hole at (10..30, 10..30)
    outer = plane_ring(g, [(0.5, 0.5), (149.5, 0.5), (149.5, 40.0), (60.0, 40.0), (60.0, 99.5), (0.5, 99.5)])
    hole = plane_ring(g, [(10.0, 10.0), (30.0, 10.0), (30.0, 30.0), (10.0, 30.0)])
    area = SearchArea.on(AreaSpec.parse({"type": "Polygon", "coordinates": [outer, hole]}), g)
    expected = _cells_where(g, lambda u, v: ((v < 40) | (u < 60)) & ~((u > 10) & (u < 30) & (v > 10) & (v < 30)))
    assert np.array_equal(area.inside, expected)
    assert not area.blocked.any()
    assert area.inside[1, 1] and not area.inside[3, 3] and not area.inside[15, 20]


def test_multipolygon_parts_and_no_go_polygon_and_circle() -> None:
    g = _grid()
    west = [plane_ring(g, [(0.0, 0.0), (50.0, 0.0), (50.0, 100.0), (0.0, 100.0)])]
    east = [plane_ring(g, [(100.0, 0.0), (150.0, 0.0), (150.0, 100.0), (100.0, 100.0)])]
    pond = {"type": "Polygon",
            "coordinates": [plane_ring(g, [(12.0, 12.0), (18.0, 12.0), (18.0, 18.0), (12.0, 18.0)])]}
    lat, lon = Grid(g).uv_to_latlon(125.0, 50.0)
    circle = {"circle": {"lat_deg": float(lat), "lon_deg": float(lon), "radius_m": 7.0}}
    area = SearchArea.on(AreaSpec.parse({"type": "MultiPolygon", "coordinates": [west, east]}, [pond, circle]), g)
    assert np.array_equal(area.inside, _cells_where(g, lambda u, v: (u < 50) | (u > 100)))
    # the pond (12..18 m) touches cells 2 and 3 in both axes; the circle (118..132 m, 43..57 m) cells 23..26,
    # 8..11 but the corner ones (their nearest corner is 7.07 m from the centre)
    expected = np.zeros(g.shape, dtype=bool)
    expected[2:4, 2:4] = True
    expected[8:12, 23:27] = True
    for r, c in ((8, 23), (8, 26), (11, 23), (11, 26)):
        expected[r, c] = False
    assert np.array_equal(area.blocked, expected)
    assert not area.walkable[2, 2] and area.walkable[0, 0] and not area.walkable[0, 15]


@settings(max_examples=40, deadline=None)
@given(lat=st.floats(-70, 70), lon=st.floats(-179, 179), size_m=st.floats(200, 20_000),
       aspect=st.floats(0.2, 1.0), heading=st.floats(0, 360))
def test_sizes_within_half_a_percent_of_the_geodesic_area(lat: float, lon: float, size_m: float, aspect: float,
                                                         heading: float) -> None:
    # a concave arrowhead drawn with geodesics from a point, on the ellipsoid
    pts = []
    for az, d in ((heading, size_m), (heading + 120, size_m * aspect), (heading + 180, size_m * 0.3),
                  (heading + 240, size_m * aspect)):
        lo, la, _ = GEOD.fwd(lon, lat, az, d)
        pts.append([lo, la])
    if max(p[0] for p in pts) - min(p[0] for p in pts) > 180:
        return  # this one crosses the antimeridian (refused, tested below)
    spec = AreaSpec.parse({"type": "Polygon", "coordinates": [[*pts, pts[0]]]})
    geodesic = abs(GEOD.polygon_area_perimeter([p[0] for p in pts], [p[1] for p in pts])[0])
    assert spec.area_m2 == pytest.approx(geodesic, rel=1e-9)
    cell = size_m / 40
    area = SearchArea.laid(spec, cell)
    assert area.plane_area_m2() == pytest.approx(geodesic, rel=0.005)
    assert float(area.inside.sum()) * cell * cell == pytest.approx(geodesic, rel=0.08)  # a 40-cell raster


def test_a_polygon_across_the_antimeridian_is_refused_and_its_split_form_is_laid() -> None:
    ring = [[179.999, 10.0], [-179.999, 10.0], [-179.999, 10.001], [179.999, 10.001], [179.999, 10.0]]
    with pytest.raises(SpecError, match="antimeridian"):
        AreaSpec.parse({"type": "Polygon", "coordinates": [ring]})
    split = {"type": "MultiPolygon", "coordinates": [
        [[[179.999, 10.0], [180.0, 10.0], [180.0, 10.001], [179.999, 10.001], [179.999, 10.0]]],
        [[[-180.0, 10.0], [-179.999, 10.0], [-179.999, 10.001], [-180.0, 10.001], [-180.0, 10.0]]]]}
    area = SearchArea.laid(AreaSpec.parse(split, heading_deg=0.0), 10.0)
    assert area.grid.cols in (22, 23) and area.grid.rows in (11, 12)  # 219 m x 111 m
    assert area.inside.sum() >= 0.85 * area.grid.n_cells


@pytest.mark.parametrize("bad, match", [
    ({"type": "Point", "coordinates": [8.5, 47.4]}, "Polygon or MultiPolygon"),
    ({"type": "Polygon", "coordinates": [[[8.5, 47.4], [8.6, 47.4], [8.5, 47.4]]]}, "3 distinct"),
    ({"type": "Polygon", "coordinates": [[[47.4, 8.5], [47.4, 95.0], [47.5, 95.0], [47.4, 8.5]]]}, "swapped"),
    ({"type": "Polygon", "coordinates": [[[0, 0], [0.001, 0.001], [0.001, 0], [0, 0.001], [0, 0]]]}, "not valid"),
])
def test_bad_polygons_get_a_clear_error(bad: dict[str, object], match: str) -> None:
    with pytest.raises(SpecError, match=match):
        SearchArea.laid(AreaSpec.parse(bad), 10.0)


def test_minimum_rectangle_heading_lays_few_cells_on_a_tilted_strip() -> None:
    g = _grid(rows=1, cols=1, heading=30.0)
    strip = {"type": "Polygon", "coordinates": [plane_ring(g, [(0, 0), (400, 0), (400, 50), (0, 50)])]}
    laid = lay_grid(AreaSpec.parse(strip), 10.0)
    assert laid.heading_deg == pytest.approx(30.0, abs=0.02) or laid.heading_deg == pytest.approx(300.0, abs=0.02)
    assert laid.n_cells <= 41 * 6
    north = lay_grid(AreaSpec.parse(strip, heading_deg=0.0), 10.0)
    assert north.n_cells > 2 * laid.n_cells


KML = """<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2" xmlns:gx="http://www.google.com/kml/ext/2.2">
<Document><name>search.kml</name>
 <Placemark><name>Sector A</name><styleUrl>#m_ylw-pushpin</styleUrl>
  <Polygon><tessellate>1</tessellate>
   <outerBoundaryIs><LinearRing><coordinates>
     8.5450,47.3970,0 8.5480,47.3970,0 8.5480,47.3990,0 8.5450,47.3990,0 8.5450,47.3970,0
   </coordinates></LinearRing></outerBoundaryIs>
   <innerBoundaryIs><LinearRing><coordinates>
     8.5460,47.3975,0 8.5465,47.3975,0 8.5465,47.3980,0 8.5460,47.3980,0 8.5460,47.3975,0
   </coordinates></LinearRing></innerBoundaryIs>
  </Polygon></Placemark>
</Document></kml>
"""

# as QGroundControl 4.x saves a Survey (trimmed of the transect settings irrelevant here)
PLAN = {
    "fileType": "Plan", "groundStation": "QGroundControl", "version": 1,
    "geoFence": {"circles": [{"circle": {"center": [47.3985, 8.5470], "radius": 12.0}, "inclusion": False,
                              "version": 1}],
                 "polygons": [{"inclusion": False, "polygon": [[47.3972, 8.5452], [47.3972, 8.5455],
                                                               [47.3974, 8.5455], [47.3974, 8.5452]],
                               "version": 1}], "version": 2},
    "mission": {"cruiseSpeed": 15, "firmwareType": 12, "hoverSpeed": 5, "globalPlanAltitudeMode": 1,
                "items": [{"TransectStyleComplexItem": {"CameraCalc": {"DistanceToSurface": 50}},
                           "complexItemType": "survey", "angle": 0, "entryLocation": 0, "flyAlternateTransects": False,
                           "polygon": [[47.3970, 8.5450], [47.3970, 8.5480], [47.3990, 8.5480], [47.3990, 8.5450]],
                           "splitConcavePolygons": False, "type": "ComplexItem", "version": 5}],
                "plannedHomePosition": [47.3968, 8.5449, 488], "vehicleType": 2, "version": 2},
    "rallyPoints": {"points": [], "version": 2},
}


def test_kml_and_plan_files_as_the_real_tools_write_them(tmp_path: Path) -> None:
    (tmp_path / "search.kml").write_text(KML, encoding="utf-8")
    (tmp_path / "survey.plan").write_text(json.dumps(PLAN, indent=4), encoding="utf-8")
    kml_area, kml_no_go = load_area(tmp_path / "search.kml")
    assert kml_area["type"] == "Polygon" and len(kml_area["coordinates"]) == 2 and kml_no_go == []
    plan_area, plan_no_go = load_area(tmp_path / "survey.plan")
    assert plan_area["coordinates"][0][0] == [8.5450, 47.3970]  # .plan's [lat, lon] turned into [lon, lat]
    assert len(plan_no_go) == 2 and plan_no_go[1]["circle"]["radius_m"] == 12.0
    spec = AreaSpec.parse(plan_area, plan_no_go, heading_deg=0.0)
    area = SearchArea.laid(spec, 10.0)
    assert area.blocked.sum() >= 9 and area.inside.mean() > 0.9
    a_kml = SearchArea.laid(AreaSpec.parse(kml_area, heading_deg=0.0), 10.0)
    assert a_kml.grid.shape == area.grid.shape and a_kml.inside.sum() < area.inside.sum()  # the hole
    with pytest.raises(SpecError, match="file not found"):
        load_area(tmp_path / "missing.kml")
    with pytest.raises(SpecError, match="no Polygon"):
        parse_area("<kml xmlns='http://www.opengis.net/kml/2.2'><Document/></kml>")


def _area_config(**kw: object) -> MissionConfig:
    g = _grid()
    outer = plane_ring(g, [(0.0, 0.0), (150.0, 0.0), (150.0, 40.0), (60.0, 40.0), (60.0, 100.0), (0.0, 100.0)])
    pond = {"type": "Polygon",
            "coordinates": [plane_ring(g, [(72.0, 12.0), (78.0, 12.0), (78.0, 28.0), (72.0, 28.0)])]}
    area = SearchArea.on(AreaSpec.parse({"type": "Polygon", "coordinates": [outer]}, [pond]), g)
    return MissionConfig(mission_id="m", grid=g, area=area, drone_starts=((0, 29),), expected_targets=3.0,
                         **kw)  # type: ignore[arg-type]


def test_the_first_event_carries_the_masks_and_replay_rebuilds_them() -> None:
    cfg = _area_config()
    data = event_to_dict(MissionCreated(t_s=1.0, config=cfg))
    back = event_from_dict(json.loads(json.dumps(data)))
    assert isinstance(back, MissionCreated) and back.config.area is not None
    assert np.array_equal(back.config.walls, cfg.walls) and back.config.walls.sum() > 0
    state = initial_state(back)
    pmf = state.belief.pmf()
    assert np.all(pmf[cfg.walls] == 0.0)
    assert pmf.sum() == pytest.approx(3.0)
    assert np.allclose(pmf[cfg.walkable], 3.0 / cfg.walkable.sum())


@pytest.mark.parametrize("start, match", [((3, 15), "no-go"), ((15, 20), "outside the search area")])
def test_starts_in_a_no_go_zone_or_outside_are_refused(start: tuple[int, int], match: str) -> None:
    with pytest.raises(SpecError, match=match):
        _area_config(person_start=start)


def test_scenarios_place_targets_and_starts_on_open_cells_only() -> None:
    cfg = _area_config()
    assert cfg.area is not None
    for seed in range(20):
        sc = Scenario.random(cfg.grid, 6, seed, area=cfg.area, n_drones=2)
        assert all(cfg.walkable[t] for t in sc.targets)
        assert cfg.walkable[sc.person_start] and all(cfg.walkable[d] for d in sc.drone_starts)
    again = Scenario.from_dict(json.loads(json.dumps(sc.to_dict())))
    assert again.area is not None and np.array_equal(again.area.walkable, cfg.walkable)
    assert math.isclose(float(cfg.walkable.sum()), float(again.area.walkable.sum()))


_JSON = st.recursive(st.none() | st.booleans() | st.floats(allow_nan=True) | st.integers() | st.text(max_size=5),
                     lambda inner: st.lists(inner, max_size=4) | st.dictionaries(
                         st.sampled_from(["type", "coordinates", "features", "geometry", "properties", "circle",
                                          "fileType", "mission", "items", "geoFence", "polygons", "circles", "name",
                                          "lat_deg", "lon_deg", "radius_m", "center", "polygon"]),
                         inner, max_size=4), max_leaves=20)


@settings(max_examples=300, deadline=None)
@given(area=_JSON, no_go=_JSON)
def test_any_json_for_an_area_is_parsed_or_refused_with_a_spec_error(area: object, no_go: object) -> None:
    try:
        geometry, zones = parse_area(area)
        AreaSpec.parse(geometry, [*zones, *(no_go if isinstance(no_go, list) else [no_go])])
    except SpecError:
        pass


def test_a_scenario_file_may_give_an_area_instead_of_a_grid() -> None:
    g = _grid()
    outer = plane_ring(g, [(0.0, 0.0), (80.0, 0.0), (80.0, 40.0), (0.0, 40.0)])
    pond = {"type": "Polygon", "coordinates": [plane_ring(g, [(42.0, 2.0), (58.0, 2.0), (58.0, 18.0), (42.0, 18.0)])]}
    sc = Scenario.from_dict({"area": {"area": {"type": "Polygon", "coordinates": [outer]}, "no_go": [pond],
                                      "heading_deg": 0.0}, "cell_size_m": 10, "targets": [[3, 7], [1, 1]],
                             "drone_starts": [[3, 0]]})
    assert sc.area is not None and sc.grid.shape == (4, 8) and sc.area.blocked[1, 4]
    with pytest.raises(SpecError, match="no-go"):
        Scenario.from_dict({"area": {"area": {"type": "Polygon", "coordinates": [outer]}, "no_go": [pond],
                                     "heading_deg": 0.0}, "cell_size_m": 10, "targets": [[1, 4]]})
    with pytest.raises(SpecError, match="or an 'area'"):
        Scenario.from_dict({"targets": [[0, 0]]})
