"""Polygons on the Earth, exactly: every refusal of a GeoJSON geometry word for word (the operator reads them
when an area is refused) with the edges accepted, the geodesic sizes against pyproj's Geod, the circle's
vertices, and the cell masks of boxes in a grid's plane against hand counts."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
import shapely
from pyproj import Geod

from mission.errors import SpecError
from mission.geometry import (
    CIRCLE_VERTICES,
    MAX_VERTICES,
    cell_centres_uv,
    cells_touching,
    centres_inside,
    circle_ring,
    geodesic_area_m2,
    minimum_rectangle_heading_deg,
    polygons_of,
    to_geojson,
    to_plane,
)
from mission.grid import Grid, GridSpec
from tests.geo import plane_ring

GEOD = Geod(ellps="WGS84")
SQUARE = [[8.0, 47.0], [8.001, 47.0], [8.001, 47.001], [8.0, 47.001], [8.0, 47.0]]
GRID = Grid(GridSpec(rows=4, cols=6, cell_size_m=10.0, origin_lat_deg=47.0, origin_lon_deg=8.0))


def refused(words: str, geometry: Any, field: str = "area") -> None:
    with pytest.raises(SpecError) as err:
        polygons_of(field, geometry)
    assert str(err.value) == f"{field}: {words}" and err.value.field == field


def poly(*rings: Any) -> dict[str, Any]:
    return {"type": "Polygon", "coordinates": list(rings)}


# -- positions, rings, geometries -----------------------------------------------------------------------------
@pytest.mark.parametrize(("position", "words"), [
    (5, "a position must be [lon, lat], got 5"),
    ([8.0], "a position must be [lon, lat], got [8.0]"),
    ("8,47", "a position must be [lon, lat], got '8,47'"),
    (["east", 47.0], "a position must be two numbers [lon, lat], got ['east', 47.0]"),
    ([None, 47.0], "a position must be two numbers [lon, lat], got [None, 47.0]"),
    ([8.0, math.nan], "a position must be finite, got [8.0, nan]"),
    ([math.inf, 47.0], "a position must be finite, got [inf, 47.0]"),
    ([47.0, 90.5], "latitude 90.5 is outside [-90, 90] (GeoJSON positions are [lon, lat]; were they swapped?)"),
    ([8.0, -90.5], "latitude -90.5 is outside [-90, 90] (GeoJSON positions are [lon, lat]; were they swapped?)"),
    ([180.5, 47.0], "longitude 180.5 is outside [-180, 180]"),
    ([-180.5, 47.0], "longitude -180.5 is outside [-180, 180]"),
])
def test_a_bad_position_is_refused_word_for_word(position: Any, words: str) -> None:
    refused(words, poly([position, *SQUARE[1:]]))
    refused(words, poly([position, *SQUARE[1:]]), field="no_go[4]")


def test_positions_at_the_edges_of_the_globe_and_with_an_altitude_are_accepted() -> None:
    edge = [[-180.0, -90.0], [-179.0, -90.0], [-179.0, 90.0], [-180.0, 90.0], [-180.0, -90.0]]
    assert polygons_of("area", poly(edge)) == [[[tuple(p) for p in edge]]]
    east = [[180.0, 0.0], [179.0, 0.0], [179.0, 1.0], [180.0, 0.0]]
    assert polygons_of("area", poly(east))[0][0][0] == (180.0, 0.0)
    assert polygons_of("area", poly([[8.0, 47.0, 400.0], [8.001, 47.0, 410.0], [8.0, 47.001], [8.0, 47.0]])) == [
        [[(8.0, 47.0), (8.001, 47.0), (8.0, 47.001), (8.0, 47.0)]]]
    assert polygons_of("area", poly([("8", 47), (8.001, "47"), [8.0, 47.001]])) == [
        [[(8.0, 47.0), (8.001, 47.0), (8.0, 47.001), (8.0, 47.0)]]]


def test_an_open_ring_is_closed_and_a_ring_needs_three_distinct_vertices() -> None:
    assert polygons_of("area", poly(SQUARE[:-1])) == [[[tuple(p) for p in SQUARE]]]
    refused("a ring needs at least 3 distinct vertices, got 2", poly(SQUARE[:2]))
    refused("a ring needs at least 3 distinct vertices, got 2", poly([*SQUARE[:2], SQUARE[0]]))
    refused("a ring needs at least 3 distinct vertices, got 0", poly(SQUARE[:1]))  # one vertex: closed already
    refused("a ring needs at least 3 distinct vertices, got 0", poly([]))
    refused("a ring must be a list of positions, got dict", poly({"a": 1}))
    refused("a ring must be a list of positions, got str", poly(SQUARE, "hole"))
    tri = [[8.0, 47.0], [8.001, 47.0], [8.0, 47.001]]
    assert polygons_of("area", poly(tri)) == [[[*map(tuple, tri), tuple(tri[0])]]]


def test_an_edge_over_180_degrees_of_longitude_is_refused_and_180_exactly_is_not() -> None:
    words = ("the polygon crosses the antimeridian (an edge spans more than 180 degrees of longitude); split it at "
             "180 degrees into a MultiPolygon of two parts")
    refused(words, poly([[179.5, 0.0], [-179.5, 0.0], [-179.5, 1.0], [179.5, 0.0]]))
    refused(words, poly(SQUARE, [[179.5, 0.0], [-179.5, 0.0], [-179.5, 1.0]]))  # in a hole, too
    refused(words, poly([[90.25, 0.0], [-90.25, 0.0], [-90.25, 1.0], [90.25, 0.0]]))  # 180.5 degrees
    wide = [[-90.0, 0.0], [90.0, 0.0], [90.0, 1.0], [-90.0, 0.0]]  # edges of exactly 180 degrees
    assert polygons_of("area", poly(wide))[0][0][1] == (90.0, 0.0)


@pytest.mark.parametrize(("geometry", "words"), [
    ([SQUARE], "must be a GeoJSON object, got list"),
    (None, "must be a GeoJSON object, got NoneType"),
    ({"type": "Point", "coordinates": [8.0, 47.0]}, "must be a GeoJSON Polygon or MultiPolygon, got type 'Point'"),
    ({"coordinates": [SQUARE]}, "must be a GeoJSON Polygon or MultiPolygon, got type None"),
    ({"type": "polygon", "coordinates": [SQUARE]}, "must be a GeoJSON Polygon or MultiPolygon, got type 'polygon'"),
    ({"type": "Feature"}, "must be a GeoJSON object, got NoneType"),
    ({"type": "FeatureCollection", "features": []}, "a FeatureCollection needs a non-empty 'features' list"),
    ({"type": "FeatureCollection", "features": {"a": 1}}, "a FeatureCollection needs a non-empty 'features' list"),
    ({"type": "FeatureCollection"}, "a FeatureCollection needs a non-empty 'features' list"),
    ({"type": "MultiPolygon", "coordinates": []}, "a MultiPolygon needs a non-empty list of polygons"),
    ({"type": "MultiPolygon", "coordinates": "x"}, "a MultiPolygon needs a non-empty list of polygons"),
    ({"type": "MultiPolygon", "coordinates": [[SQUARE], []]}, "a polygon needs an outer ring"),
    ({"type": "MultiPolygon", "coordinates": [[SQUARE], "x"]}, "a polygon needs an outer ring"),
    ({"type": "Polygon", "coordinates": []}, "a polygon needs an outer ring"),
    ({"type": "Polygon"}, "a polygon needs an outer ring"),
])
def test_a_geometry_that_is_no_polygon_is_refused_word_for_word(geometry: Any, words: str) -> None:
    refused(words, geometry)
    refused(words, geometry, field="prior.features[0]")


def test_features_and_collections_of_polygons_are_read_in_order() -> None:
    other = [[9.0, 46.0], [9.001, 46.0], [9.0, 46.001], [9.0, 46.0]]
    fc = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": poly(SQUARE)},
        {"type": "Feature", "geometry": {"type": "MultiPolygon", "coordinates": [[other], [SQUARE]]}}]}
    got = polygons_of("area", fc)
    assert got == [[[tuple(p) for p in SQUARE]], [[tuple(p) for p in other]], [[tuple(p) for p in SQUARE]]]
    refused("must be a GeoJSON Polygon or MultiPolygon, got type 'Point'",
            {"type": "FeatureCollection", "features": [{"type": "Feature", "geometry": {"type": "Point"}}]})


def test_at_most_100000_vertices_counting_every_ring_closed() -> None:
    assert MAX_VERTICES == 100_000
    n = MAX_VERTICES - 1  # distinct vertices; the closing one makes 100,000
    ring = [[8.0 + 0.001 * math.cos(2 * math.pi * k / n), 47.0 + 0.001 * math.sin(2 * math.pi * k / n)]
            for k in range(n)]
    assert sum(len(r) for p in polygons_of("area", poly(ring)) for r in p) == MAX_VERTICES
    refused("more than 100000 vertices", poly([*ring, [8.0, 47.0]]))
    half = ring[: n // 2]  # two polygons over the limit together, each under it
    refused("more than 100000 vertices", {"type": "MultiPolygon", "coordinates": [[half], [half], [SQUARE]]})


def test_to_geojson_is_a_polygon_for_one_part_and_a_multipolygon_for_more() -> None:
    one = polygons_of("area", poly(SQUARE))
    assert to_geojson(one) == {"type": "Polygon", "coordinates": [SQUARE]}
    assert to_geojson(one + one) == {"type": "MultiPolygon", "coordinates": [[SQUARE], [SQUARE]]}
    assert type(to_geojson(one)["coordinates"][0][0]) is list


# -- sizes and circles ----------------------------------------------------------------------------------------
def _geod_area(ring: list[list[float]]) -> float:
    return abs(GEOD.polygon_area_perimeter([p[0] for p in ring], [p[1] for p in ring])[0])


def test_the_geodesic_area_subtracts_holes_and_adds_parts_whichever_way_the_rings_run() -> None:
    hole = [[8.0002, 47.0002], [8.0004, 47.0002], [8.0004, 47.0006], [8.0002, 47.0006], [8.0002, 47.0002]]
    square, hole_area = _geod_area(SQUARE), _geod_area(hole)
    assert 8_000 < square < 9_000 and 600 < hole_area < 700
    assert geodesic_area_m2(polygons_of("area", poly(SQUARE))) == pytest.approx(square, rel=1e-12)
    assert geodesic_area_m2(polygons_of("area", poly(SQUARE[::-1]))) == pytest.approx(square, rel=1e-12)
    assert geodesic_area_m2(polygons_of("area", poly(SQUARE, hole))) == pytest.approx(square - hole_area,
                                                                                      rel=1e-12)
    assert geodesic_area_m2(polygons_of("area", poly(SQUARE, hole[::-1]))) == pytest.approx(square - hole_area,
                                                                                            rel=1e-12)
    two = polygons_of("area", {"type": "MultiPolygon", "coordinates": [[SQUARE, hole], [hole]]})
    assert geodesic_area_m2(two) == pytest.approx(square, rel=1e-12)
    assert geodesic_area_m2([]) == 0.0


def test_a_circle_ring_has_n_vertices_on_the_geodesic_circle_from_north_clockwise_and_closes() -> None:
    assert CIRCLE_VERTICES == 64
    ring = circle_ring(47.0, 8.0, 250.0)
    assert len(ring) == 65 and ring[0] == ring[-1] and len(set(ring)) == 64
    lons = [p[0] for p in ring[:-1]]
    lats = [p[1] for p in ring[:-1]]
    az, _, dist = GEOD.inv([8.0] * 64, [47.0] * 64, lons, lats)
    assert np.allclose(dist, 250.0, rtol=0, atol=1e-6)
    assert np.allclose(np.mod(az, 360.0), np.arange(64) * 360.0 / 64, rtol=0, atol=1e-6)
    assert all(type(v) is float for p in ring for v in p)
    small = circle_ring(-33.9, 151.2, 10.0, n=6)
    assert len(small) == 7 and small[0] == small[-1]
    _, _, d6 = GEOD.inv([151.2] * 6, [-33.9] * 6, [p[0] for p in small[:-1]], [p[1] for p in small[:-1]])
    assert np.allclose(d6, 10.0, rtol=0, atol=1e-6)


# -- in a grid's plane ----------------------------------------------------------------------------------------
def test_to_plane_lays_the_polygons_in_the_grids_metres() -> None:
    rect = plane_ring(GRID, [(5.0, 5.0), (45.0, 5.0), (45.0, 25.0), (5.0, 25.0)])
    hole = plane_ring(GRID, [(10.0, 10.0), (20.0, 10.0), (20.0, 20.0), (10.0, 20.0)])
    shape = to_plane(GRID, polygons_of("area", poly(rect, hole)))
    assert shape.area == pytest.approx(40 * 20 - 10 * 10, abs=1e-6)
    assert shape.bounds == pytest.approx((5.0, 5.0, 45.0, 25.0), abs=1e-6)
    far = plane_ring(GRID, [(100.0, 0.0), (110.0, 0.0), (110.0, 10.0)])
    both = to_plane(GRID, polygons_of("area", {"type": "MultiPolygon", "coordinates": [[rect], [rect], [far]]}))
    assert both.area == pytest.approx(800 + 50, abs=1e-6)  # overlapping parts merged, not added twice


def test_no_polygon_has_no_area_and_a_tiny_one_is_kept() -> None:
    for field in ("area", "no_go[2]"):
        with pytest.raises(SpecError) as err:
            to_plane(GRID, [], field)
        assert str(err.value) == f"{field}: the polygon has no area" and err.value.field == field
    tiny = plane_ring(GRID, [(5.0, 5.0), (5.5, 5.0), (5.5, 5.5), (5.0, 5.5)])  # a quarter of a square metre
    assert to_plane(GRID, polygons_of("area", poly(tiny))).area == pytest.approx(0.25, abs=1e-6)


def test_an_invalid_polygon_is_refused_naming_its_field() -> None:
    bowtie = plane_ring(GRID, [(0.0, 0.0), (20.0, 20.0), (20.0, 0.0), (0.0, 20.0)])
    with pytest.raises(SpecError) as err:
        to_plane(GRID, polygons_of("no_go[3]", poly(bowtie)), "no_go[3]")
    assert err.value.field == "no_go[3]"
    assert str(err.value).startswith("no_go[3]: the polygon is not valid: Self-intersection[")
    assert str(err.value).endswith("] (a ring crosses itself or a hole lies outside its outer ring)")
    rect = plane_ring(GRID, [(0.0, 0.0), (20.0, 0.0), (20.0, 20.0), (0.0, 20.0)])
    outside = plane_ring(GRID, [(30.0, 0.0), (40.0, 0.0), (40.0, 10.0)])
    with pytest.raises(SpecError, match=r"^area: the polygon is not valid: Hole lies outside shell"):
        to_plane(GRID, polygons_of("area", poly(rect, outside)))


def test_cell_centres_are_half_a_cell_in() -> None:
    u, v = cell_centres_uv(GRID)
    assert u.shape == v.shape == (4, 6) and u.dtype == v.dtype == np.float64
    assert u[0].tolist() == [5.0, 15.0, 25.0, 35.0, 45.0, 55.0] and (u == u[0]).all()
    assert v[:, 0].tolist() == [5.0, 15.0, 25.0, 35.0] and (v.T == v[:, 0]).all()


def test_a_centre_counts_as_inside_strictly_inside_the_shape() -> None:
    mask = centres_inside(GRID, shapely.box(0.0, 0.0, 25.0, 15.0))  # centres on its right and top edges: out
    assert mask.dtype == np.bool_ and mask.shape == (4, 6)
    assert np.argwhere(mask).tolist() == [[0, 0], [0, 1]]
    ring = shapely.box(0.0, 0.0, 60.0, 40.0).difference(shapely.box(12.0, 12.0, 28.0, 18.0))
    assert int(centres_inside(GRID, ring).sum()) == 22 and not centres_inside(GRID, ring)[1, 1:3].any()


@pytest.mark.parametrize(("box", "cells"), [
    ((10.0, 10.0, 20.0, 20.0), [[1, 1]]),  # one cell's square: its neighbours only touch it
    ((10.5, 10.5, 19.5, 19.5), [[1, 1]]),
    ((5.0, 5.0, 15.0, 15.0), [[0, 0], [0, 1], [1, 0], [1, 1]]),
    ((-30.0, -30.0, 0.5, 0.5), [[0, 0]]),  # mostly off the grid
    ((59.5, 39.5, 90.0, 90.0), [[3, 5]]),
    ((-30.0, -30.0, 0.0, 0.0), []),  # only the grid's corner
    ((60.0, 0.0, 90.0, 40.0), []),  # along the grid's far edge
    ((0.0, 40.0, 60.0, 50.0), []),
    ((100.0, 100.0, 110.0, 110.0), []),
    ((-20.0, -20.0, -10.0, -10.0), []),
    ((0.0, 0.0, 60.0, 40.0), "all"),
])
def test_the_cells_whose_square_shares_interior_with_a_shape(box: tuple[float, float, float, float],
                                                             cells: Any) -> None:
    mask = cells_touching(GRID, shapely.box(*box))
    assert mask.dtype == np.bool_ and mask.shape == (4, 6)
    if cells == "all":
        assert mask.all()
    else:
        assert np.argwhere(mask).tolist() == cells


@pytest.mark.parametrize(("box", "cells"), [
    ((100.0, 10.0, 110.0, 20.0), []),  # past the far edge along the rows only
    ((10.0, 100.0, 20.0, 110.0), []),  # past the far edge along the columns only
    ((-20.0, 10.0, -10.0, 20.0), []),
    ((10.0, -20.0, 20.0, -10.0), []),
])
def test_a_shape_off_the_grid_on_one_axis_touches_no_cell(box: tuple[float, float, float, float],
                                                          cells: Any) -> None:
    mask = cells_touching(GRID, shapely.box(*box))
    assert mask.shape == (4, 6) and np.argwhere(mask).tolist() == cells


def test_cells_smaller_than_a_metre_touching_a_shape() -> None:
    """Half-metre cells: the cells counted are the shape's, however the cell size compares with one metre."""
    fine = Grid(GridSpec(rows=8, cols=12, cell_size_m=0.5, origin_lat_deg=47.0, origin_lon_deg=8.0))
    mask = cells_touching(fine, shapely.box(1.2, 0.7, 4.9, 3.1))  # columns 2-9, rows 1-6
    expected = np.zeros((8, 12), bool)
    expected[1:7, 2:10] = True
    assert np.array_equal(mask, expected)
    assert np.array_equal(cells_touching(fine, shapely.box(0.0, 0.0, 6.0, 4.0)), np.ones((8, 12), bool))


def test_cells_touching_a_thin_diagonal_strip() -> None:
    strip = shapely.Polygon([(0.0, 0.0), (1.0, 0.0), (31.0, 30.0), (30.0, 30.0)])
    assert np.argwhere(cells_touching(GRID, strip)).tolist() == [[0, 0], [0, 1], [1, 1], [1, 2], [2, 2], [2, 3]]


@pytest.mark.parametrize(("azimuth", "heading"), [(90.0, 0.0), (0.0, 90.0), (120.0, 30.0), (30.0, -60.0),
                                                  (45.0, -45.0), (135.0, 45.0), (100.0, 10.0), (80.0, -10.0),
                                                  (102.34, 12.34), (57.77, -32.23), (0.5, -89.5), (179.5, 89.5),
                                                  (0.99, -89.01)])
def test_the_heading_runs_the_rows_along_the_long_side_in_minus_90_to_90(azimuth: float, heading: float) -> None:
    """A 400 m x 40 m rectangle drawn with geodesics: its long side's azimuth minus 90 degrees, folded into
    (-90, 90] and rounded to 0.01 degree."""
    lon, lat = 8.5, 47.4
    a = (lon, lat)
    b = GEOD.fwd(lon, lat, azimuth, 400.0)[:2]
    c = GEOD.fwd(b[0], b[1], azimuth + 90.0, 40.0)[:2]
    d = GEOD.fwd(lon, lat, azimuth + 90.0, 40.0)[:2]
    ring = [list(a), list(b), list(c), list(d), list(a)]
    got = minimum_rectangle_heading_deg(polygons_of("area", poly(ring)))
    assert got == pytest.approx(heading, abs=0.011) and got == round(got, 2)
    assert math.copysign(1.0, got) == math.copysign(1.0, heading) or got == 0.0


def test_an_area_whose_vertices_lie_on_one_line_has_no_heading() -> None:
    """Three distinct vertices on a meridian make a ring GeoJSON accepts, but no rectangle bounds it."""
    line = polygons_of("area", poly([[8.0, 47.0], [8.0, 47.001], [8.0, 47.002]]))
    with pytest.raises(SpecError) as err:
        minimum_rectangle_heading_deg(line)
    assert str(err.value) == "area: the polygon has no area" and err.value.field == "area"


def test_a_north_square_area_gets_heading_zero_not_minus_zero_or_ninety() -> None:
    got = minimum_rectangle_heading_deg(polygons_of("area", poly(SQUARE)))
    assert got in (0.0, 90.0) and math.copysign(1.0, got) == 1.0
    wide = [[8.0, 47.0], [8.01, 47.0], [8.01, 47.001], [8.0, 47.001], [8.0, 47.0]]
    got = minimum_rectangle_heading_deg(polygons_of("area", poly(wide)))
    assert got == 0.0 and math.copysign(1.0, got) == 1.0
    tall = [[8.0, 47.0], [8.001, 47.0], [8.001, 47.01], [8.0, 47.01], [8.0, 47.0]]
    assert minimum_rectangle_heading_deg(polygons_of("area", poly(tall))) == 90.0


def test_the_heading_is_measured_from_the_first_polygons_first_vertex_over_every_part() -> None:
    """Two far-apart squares side by side east-west: the rectangle over both is long east-west."""
    east = [[p[0] + 0.05, p[1]] for p in SQUARE]
    got = minimum_rectangle_heading_deg(polygons_of("area", {"type": "MultiPolygon",
                                                             "coordinates": [[SQUARE], [east]]}))
    assert abs(got) < 1.0
