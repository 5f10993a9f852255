"""A search area exactly as the operator draws it and the log stores it: its no-go zones and every refusal word
for word, the grid laid over it (size, origin, the 1% edge rule, the cell limit), its masks against hand counts,
and the packed masks of the mission's first event, bit for bit."""

from __future__ import annotations

import base64
import math
import zlib
from typing import Any

import numpy as np
import pytest
from pyproj import Geod

from mission.area import MAX_NO_GO, AreaSpec, NoGoZone, SearchArea, everything_open, lay_grid
from mission.errors import SpecError
from mission.geometry import geodesic_area_m2, minimum_rectangle_heading_deg, polygons_of, to_plane
from mission.grid import MAX_CELLS, Grid, GridSpec
from tests.geo import plane_ring

GEOD = Geod(ellps="WGS84")
# the reference plane: 10 m cells from (47, 8), heading 0; u east along columns, v along rows
REF = GridSpec(rows=4, cols=10, cell_size_m=10.0, origin_lat_deg=47.0, origin_lon_deg=8.0)


def ring(*uv: tuple[float, float]) -> list[list[float]]:
    return plane_ring(REF, list(uv))


def poly(*rings: list[list[float]]) -> dict[str, Any]:
    return {"type": "Polygon", "coordinates": list(rings)}


RECT = poly(ring((0, 0), (100, 0), (100, 40), (0, 40)))  # 10 x 4 cells of REF
BOX_1_1 = poly(ring((10.5, 10.5), (19.5, 10.5), (19.5, 19.5), (10.5, 19.5)))  # inside the square of cell (1, 1)


def centre(u: float, v: float) -> tuple[float, float]:
    lat, lon = Grid(REF).uv_to_latlon(u, v)
    return float(lat), float(lon)


def refused(field: str, words: str, fn: Any, *args: Any, **kw: Any) -> None:
    with pytest.raises(SpecError) as err:
        fn(*args, **kw)
    assert str(err.value) == f"{field}: {words}" and err.value.field == field


def pack(mask: np.ndarray) -> str:
    """The stored form, written out here: the bits in row order, zlib at level 9, base64."""
    return base64.b64encode(zlib.compress(np.packbits(mask.ravel()).tobytes(), 9)).decode()


# -- no-go zones ----------------------------------------------------------------------------------------------
def test_a_circle_zone_is_read_with_its_name() -> None:
    z = NoGoZone.parse({"circle": {"lat_deg": "47.0", "lon_deg": 8, "radius_m": 12.5}, "name": "pond"}, 3)
    assert (z.center_lat_deg, z.center_lon_deg, z.radius_m, z.name, z.polygons) == (47.0, 8.0, 12.5, "pond", ())
    assert z.is_circle and type(z.center_lon_deg) is float
    assert z.to_dict() == {"circle": {"lat_deg": 47.0, "lon_deg": 8.0, "radius_m": 12.5}, "name": "pond"}
    assert NoGoZone.parse(z.to_dict()) == z
    long = NoGoZone.parse({"circle": {"lat_deg": 47.0, "lon_deg": 8.0, "radius_m": 1.0}, "name": "n" * 250})
    assert long.name == "n" * 200  # as a polygon zone's name: at most 200 characters
    assert NoGoZone.parse({"circle": {"lat_deg": 47.0, "lon_deg": 8.0, "radius_m": 1.0},
                           "properties": {"name": "well"}}).name == "well"


def test_a_polygon_zone_is_read_with_its_name_from_the_feature_or_its_properties() -> None:
    z = NoGoZone.parse({"type": "Feature", "geometry": BOX_1_1, "properties": {"name": "barn"}})
    assert not z.is_circle and z.radius_m is None and z.name == "barn"
    assert z.polygons == tuple(polygons_of("x", BOX_1_1)) and z.rings() == list(z.polygons)
    assert z.to_dict() == {**BOX_1_1, "name": "barn"}
    assert NoGoZone.parse(z.to_dict()) == z
    assert NoGoZone.parse({**BOX_1_1, "name": "top", "properties": {"name": "props"}}).name == "top"
    assert NoGoZone.parse({**BOX_1_1, "properties": "x"}).name == ""
    assert NoGoZone.parse({**BOX_1_1, "name": None, "properties": {"name": None}}).name == ""
    assert NoGoZone.parse({**BOX_1_1, "name": "n" * 250}).name == "n" * 200
    assert NoGoZone.parse({**BOX_1_1, "name": 42}).name == "42"
    assert NoGoZone().name == "" and NoGoZone().polygons == () and not NoGoZone().is_circle


@pytest.mark.parametrize(("value", "words"), [
    ([1, 2], "must be a GeoJSON polygon or a circle object, got list"),
    ("circle", "must be a GeoJSON polygon or a circle object, got str"),
    ({"circle": [47.0, 8.0, 5.0]}, "circle must be {lat_deg, lon_deg, radius_m}"),
    ({"circle": {"lat_deg": 47.0, "lon_deg": 8.0}}, "circle needs numbers lat_deg, lon_deg and radius_m"),
    ({"circle": {"lat_deg": 47.0, "lon_deg": "east", "radius_m": 5}},
     "circle needs numbers lat_deg, lon_deg and radius_m"),
    ({"circle": {"lat_deg": None, "lon_deg": 8.0, "radius_m": 5}}, "circle needs numbers lat_deg, lon_deg and radius_m"),
    ({"circle": {"lat_deg": 90.5, "lon_deg": 8.0, "radius_m": 5}}, "circle centre (90.5, 8.0) is not a position"),
    ({"circle": {"lat_deg": -90.5, "lon_deg": 8.0, "radius_m": 5}}, "circle centre (-90.5, 8.0) is not a position"),
    ({"circle": {"lat_deg": 47.0, "lon_deg": 180.5, "radius_m": 5}},
     "circle centre (47.0, 180.5) is not a position"),
    ({"circle": {"lat_deg": 47.0, "lon_deg": -180.5, "radius_m": 5}},
     "circle centre (47.0, -180.5) is not a position"),
    ({"circle": {"lat_deg": math.nan, "lon_deg": 8.0, "radius_m": 5}}, "circle centre (nan, 8.0) is not a position"),
    ({"circle": {"lat_deg": 47.0, "lon_deg": math.inf, "radius_m": 5}}, "circle centre (47.0, inf) is not a position"),
    ({"circle": {"lat_deg": 47.0, "lon_deg": 8.0, "radius_m": 0}}, "circle radius_m must be in (0, 100000], got 0.0"),
    ({"circle": {"lat_deg": 47.0, "lon_deg": 8.0, "radius_m": -1}}, "circle radius_m must be in (0, 100000], got -1.0"),
    ({"circle": {"lat_deg": 47.0, "lon_deg": 8.0, "radius_m": 100_000.5}},
     "circle radius_m must be in (0, 100000], got 100000.5"),
    ({"circle": {"lat_deg": 47.0, "lon_deg": 8.0, "radius_m": math.nan}},
     "circle radius_m must be in (0, 100000], got nan"),
    ({"circle": {"lat_deg": 47.0, "lon_deg": 8.0, "radius_m": math.inf}},
     "circle radius_m must be in (0, 100000], got inf"),
    ({"type": "Point"}, "must be a GeoJSON Polygon or MultiPolygon, got type 'Point'"),
])
def test_a_bad_zone_is_refused_word_for_word_naming_its_index(value: Any, words: str) -> None:
    refused("no_go[7]", words, NoGoZone.parse, value, 7)
    refused("no_go[0]", words, NoGoZone.parse, value)


def test_circles_at_the_edges_are_accepted() -> None:
    for lat, lon, radius in ((90.0, 180.0, 100_000.0), (-90.0, -180.0, 1e-6)):
        z = NoGoZone.parse({"circle": {"lat_deg": lat, "lon_deg": lon, "radius_m": radius}})
        assert (z.center_lat_deg, z.center_lon_deg, z.radius_m) == (lat, lon, radius)


def test_a_circle_zone_is_a_polygon_around_the_whole_circle() -> None:
    lat, lon = centre(50.0, 20.0)
    z = NoGoZone.parse({"circle": {"lat_deg": lat, "lon_deg": lon, "radius_m": 30.0}})
    (polygon,) = z.rings()
    (outer,) = polygon
    assert len(outer) == 65 and outer[0] == outer[-1]
    _, _, dist = GEOD.inv([lon] * 64, [lat] * 64, [p[0] for p in outer[:-1]], [p[1] for p in outer[:-1]])
    grown = 30.0 / math.cos(math.pi / 64)  # circumscribed: its edges' midpoints lie on the circle
    assert np.allclose(dist, grown, rtol=0, atol=1e-6) and grown > 30.0


# -- the area -------------------------------------------------------------------------------------------------
def test_an_area_is_read_with_its_zones_and_heading() -> None:
    circle = {"circle": {"lat_deg": 47.0, "lon_deg": 8.0, "radius_m": 5.0}}
    spec = AreaSpec.parse(RECT, [BOX_1_1, circle], heading_deg=370)
    assert spec.polygons == tuple(polygons_of("area", RECT)) and spec.heading_deg == 10.0
    assert spec.no_go == (NoGoZone.parse(BOX_1_1, 0), NoGoZone.parse(circle, 1)) and spec.heading() == 10.0
    assert spec.to_dict() == {"area": RECT, "no_go": [{**BOX_1_1, "name": ""}, {**circle, "name": ""}],
                              "heading_deg": 10.0}
    assert AreaSpec.from_dict(spec.to_dict()) == spec
    assert AreaSpec.parse(RECT, heading_deg=-90).heading_deg == 270.0
    assert AreaSpec.parse(RECT, (), heading_deg="45").heading_deg == 45.0  # type: ignore[arg-type]
    assert AreaSpec.parse(RECT, heading_deg=0).heading_deg == 0.0


def test_without_a_heading_the_grid_takes_the_areas_minimum_rectangle() -> None:
    spec = AreaSpec.parse(RECT)
    assert spec.heading_deg is None and spec.no_go == ()
    assert spec.heading() == minimum_rectangle_heading_deg(spec.polygons) == 0.0
    tilted = AreaSpec.parse(poly([[8.0, 47.0], [8.003, 47.003], [8.0029, 47.0031], [7.9999, 47.0001]]))
    assert tilted.heading() == minimum_rectangle_heading_deg(tilted.polygons) and tilted.heading() != 0.0
    assert AreaSpec.from_dict({"area": RECT}) == spec
    assert AreaSpec.from_dict({"area": RECT, "no_go": None, "heading_deg": None}) == spec
    assert spec.to_dict() == {"area": RECT, "no_go": [], "heading_deg": None}


def test_the_areas_size_is_geodesic_with_its_holes_taken_out() -> None:
    hole = ring((10, 10), (30, 10), (30, 30), (10, 30))
    spec = AreaSpec.parse(poly(RECT["coordinates"][0], hole), [BOX_1_1])
    assert spec.area_m2 == geodesic_area_m2(spec.polygons)
    assert spec.area_m2 == pytest.approx(4000.0 - 400.0, rel=1e-3)  # the zone is not taken out
    assert spec.geojson == poly(RECT["coordinates"][0], hole)


@pytest.mark.parametrize(("no_go", "heading", "field", "words"), [
    ({"a": 1}, None, "no_go", "must be a list of polygons or circles"),
    ("zones", None, "no_go", "must be a list of polygons or circles"),
    (None, None, "no_go", "must be a list of polygons or circles"),
    ([], math.nan, "heading_deg", "must be finite, got nan"),
    ([], math.inf, "heading_deg", "must be finite, got inf"),
    ([BOX_1_1, 5], None, "no_go[1]", "must be a GeoJSON polygon or a circle object, got int"),
])
def test_a_bad_zone_list_or_heading_is_refused_word_for_word(no_go: Any, heading: Any, field: str, words: str
                                                            ) -> None:
    refused(field, words, AreaSpec.parse, RECT, no_go, heading)


def test_a_bad_area_polygon_is_refused_naming_the_area() -> None:
    refused("area", "must be a GeoJSON Polygon or MultiPolygon, got type 'Point'", AreaSpec.parse,
            {"type": "Point", "coordinates": [8.0, 47.0]})
    refused("area", "a ring needs at least 3 distinct vertices, got 2", AreaSpec.parse,
            poly(RECT["coordinates"][0][:2]), [BOX_1_1])
    refused("area", "must be a GeoJSON object, got NoneType", AreaSpec.from_dict, {"no_go": [BOX_1_1]})


def test_at_most_256_no_go_zones() -> None:
    assert MAX_NO_GO == 256
    circle = {"circle": {"lat_deg": 47.0, "lon_deg": 8.0, "radius_m": 5.0}}
    assert len(AreaSpec.parse(RECT, [circle] * 256).no_go) == 256
    assert len(AreaSpec.parse(RECT, tuple([circle] * 2)).no_go) == 2
    refused("no_go", "at most 256 zones", AreaSpec.parse, RECT, [circle] * 257)


# -- laying the grid ------------------------------------------------------------------------------------------
def test_the_grid_laid_is_the_smallest_that_covers_the_area_from_its_corner() -> None:
    g = lay_grid(AreaSpec.parse(RECT, heading_deg=0.0), 10.0, origin_alt_m=350.0)
    assert (g.rows, g.cols, g.cell_size_m, g.heading_deg, g.origin_alt_m) == (4, 10, 10.0, 0.0, 350.0)
    assert (g.origin_lat_deg, g.origin_lon_deg) == pytest.approx((47.0, 8.0), abs=1e-9)
    assert lay_grid(AreaSpec.parse(RECT, heading_deg=0.0), 10.0).origin_alt_m == 0.0
    assert lay_grid(AreaSpec.parse(RECT, heading_deg=0.0), 20.0).shape == (2, 5)
    assert lay_grid(AreaSpec.parse(RECT, heading_deg=0.0), 30.0).shape == (2, 4)


def test_the_grid_starts_at_the_areas_far_corner_whichever_vertex_comes_first() -> None:
    """The first vertex (the first grid's origin) at (30, 20): the grid moves to cover the area from (0, 0)."""
    spec = AreaSpec.parse(poly(ring((30, 20), (30, 40), (0, 40), (0, 0), (100, 0), (100, 20))), heading_deg=0.0)
    g = lay_grid(spec, 10.0)
    assert (g.rows, g.cols) == (4, 10)
    assert (g.origin_lat_deg, g.origin_lon_deg) == pytest.approx((47.0, 8.0), abs=1e-8)
    area = SearchArea.on(spec, g)
    expected = np.ones((4, 10), bool)
    expected[2:4, 3:10] = False  # the cut-out corner: rows 2-3, columns 3-9
    assert np.array_equal(area.inside, expected)


@pytest.mark.parametrize(("far_u", "cols"), [(100.05, 10), (100.09, 10), (100.11, 11), (100.5, 11), (99.95, 10),
                                             (99.91, 10), (99.89, 10), (90.2, 10), (90.05, 9)])
def test_an_edge_within_1_percent_of_a_cell_past_a_boundary_adds_no_column(far_u: float, cols: int) -> None:
    spec = AreaSpec.parse(poly(ring((0, 0), (far_u, 0), (far_u, 40), (0, 40))), heading_deg=0.0)
    g = lay_grid(spec, 10.0)
    assert (g.rows, g.cols) == (4, cols)


@pytest.mark.parametrize(("near_u", "cols", "origin_u"), [(-0.05, 10, 0.0), (-0.11, 11, -10.0), (0.05, 10, 0.0),
                                                         (9.95, 9, 10.0), (9.89, 10, 0.0)])
def test_an_edge_within_1_percent_of_a_cell_before_a_boundary_moves_the_origin_no_column(
        near_u: float, cols: int, origin_u: float) -> None:
    """The first vertex (the first grid's origin) at (100, 0): the west edge at ``near_u`` decides the origin."""
    spec = AreaSpec.parse(poly(ring((100, 0), (100, 40), (near_u, 40), (near_u, 0))), heading_deg=0.0)
    g = lay_grid(spec, 10.0)
    want = centre(origin_u, 0.0)
    assert (g.rows, g.cols) == (4, cols)
    assert (g.origin_lat_deg, g.origin_lon_deg) == pytest.approx(want, abs=1e-8)


def test_a_sliver_thinner_than_1_percent_of_a_cell_still_gets_one_column() -> None:
    spec = AreaSpec.parse(poly(ring((0, 0), (0.05, 0), (0.05, 50), (0, 50))), heading_deg=0.0)
    g = lay_grid(spec, 10.0)
    assert (g.rows, g.cols) == (5, 1)
    flat = AreaSpec.parse(poly(ring((0, 0), (50, 0), (50, 0.05), (0, 0.05))), heading_deg=0.0)
    assert lay_grid(flat, 10.0).shape == (1, 5)


@pytest.mark.parametrize("heading", [0.0, 30.0, 250.0])
def test_an_area_within_one_cell_of_its_first_vertex_gets_that_cell_there(heading: float) -> None:
    """The first grid tried, one cell at the first vertex, fits: it is the grid, origin the vertex the operator
    gave (to the bit), at the area's heading and the altitude asked for."""
    plane = GridSpec(rows=1, cols=1, cell_size_m=10.0, origin_lat_deg=47.0, origin_lon_deg=8.0, heading_deg=heading)
    square = plane_ring(plane, [(1.0, 0.5), (8.0, 0.5), (8.0, 9.0), (1.0, 9.0)])
    spec = AreaSpec.parse(poly(square), heading_deg=heading)
    g = lay_grid(spec, 10.0, origin_alt_m=350.0)
    assert (g.rows, g.cols, g.heading_deg, g.origin_alt_m) == (1, 1, heading, 350.0)
    assert (g.origin_lon_deg, g.origin_lat_deg) == tuple(square[0])
    assert lay_grid(spec, 10.0).origin_alt_m == 0.0


def test_the_grid_laid_covers_every_vertex_where_its_projections_disagree_at_the_1_percent_edge() -> None:
    """A 37 km sliver in 5 m cells: each grid projects from its own centre, and one vertex lies 0.99 of a cell
    past a row boundary in one grid and 1.04% of a cell before it in the next. Whichever grid is laid covers
    every vertex to within 1% of a cell."""
    sliver = [[142.5462699812219, 61.7276615255943], [142.18899365163225, 61.81615844919953],
              [141.924913709985, 61.878346805147494], [142.5462699812219, 61.7276615255943]]
    spec = AreaSpec.parse(poly(sliver))
    g = lay_grid(spec, 5.0)
    lon = np.array([p[0] for p in sliver])
    lat = np.array([p[1] for p in sliver])
    u, v = Grid(g).latlon_to_uv(lat, lon)
    assert g.heading_deg == spec.heading() == 27.41 and g.cols == 7365
    assert u.min() / 5.0 >= -0.01 and v.min() / 5.0 >= -0.01
    assert u.max() / 5.0 <= g.cols + 0.01 and v.max() / 5.0 <= g.rows + 0.01


def test_a_30_km_area_whose_grid_moves_a_column_each_try_is_still_covered() -> None:
    """A quadrilateral 30 km across (49.9 N, 155.2 E) in 10 m cells, at its own heading: after the first grid (one
    cell at the first vertex), each grid, projected from its own centre, moves the first column again (by 5, then
    by -1 with one column more) until the fourth grid fits, the last the loop tries. It covers every vertex to
    within 1% of a cell."""
    quad = [[155.4177798840147, 49.86385650525552], [155.197818043919, 50.06121044242519],
            [155.03421631937826, 49.80902884358604], [155.43817384008705, 49.71359043869698],
            [155.4177798840147, 49.86385650525552]]
    spec = AreaSpec.parse(poly(quad))
    g = lay_grid(spec, 10.0)
    u, v = Grid(g).latlon_to_uv(np.array([p[1] for p in quad]), np.array([p[0] for p in quad]))
    assert g.heading_deg == spec.heading() and (g.rows, g.cols) == (3039, 3100)
    assert u.min() / 10.0 >= -0.01 and v.min() / 10.0 >= -0.01
    assert u.max() / 10.0 <= g.cols + 0.01 and v.max() / 10.0 <= g.rows + 0.01


def test_the_grid_is_laid_at_the_areas_heading() -> None:
    g = lay_grid(AreaSpec.parse(RECT, heading_deg=90.0), 10.0)
    assert g.heading_deg == 90.0 and (g.rows, g.cols) == (10, 4)


def test_a_grid_of_more_than_the_cell_limit_is_refused_word_for_word() -> None:
    assert MAX_CELLS == 4096 * 4096
    # 4095 cells a side; in the laid grid's own projection two corners lie a few hundredths of a cell past a row
    # and a column boundary, which adds a row and a column: 4096 x 4096, exactly the limit. A millimetre more
    # adds a row.
    square = AreaSpec.parse(poly(ring((0, 0), (40.95, 0), (40.95, 40.95), (0, 40.95))), heading_deg=0.0)
    g = lay_grid(square, 0.01)
    assert (g.rows, g.cols) == (4096, 4096)
    over = AreaSpec.parse(poly(ring((0, 0), (40.951, 0), (40.951, 40.951), (0, 40.951))), heading_deg=0.0)
    refused("cell_size_m", "0.01 m cells over this area make a 4097x4096 grid, more than 16777216 cells; use "
            "larger cells", lay_grid, over, 0.01)
    big = AreaSpec.parse(poly(ring((0, 0), (41, 0), (41, 41), (0, 41))), heading_deg=0.0)
    # 4100 cells a side and, as above, a sliver row and column more from the corners' few hundredths of a cell
    refused("cell_size_m", "0.01 m cells over this area make a 4101x4101 grid, more than 16777216 cells; use "
            "larger cells", lay_grid, big, 0.01)


# -- masks ----------------------------------------------------------------------------------------------------
def test_masks_of_an_area_with_a_hole_a_zone_and_two_circles_by_hand() -> None:
    hole = ring((41, 1), (59, 1), (59, 19), (41, 19))  # holds the centres of cells (0, 4), (0, 5), (1, 4), (1, 5)
    lat1, lon1 = centre(75.0, 25.0)  # a 3 m circle inside cell (2, 7)
    lat2, lon2 = centre(30.0, 30.0)  # a 6 m circle on the corner of cells (2, 2), (2, 3), (3, 2), (3, 3)
    spec = AreaSpec.parse(poly(RECT["coordinates"][0], hole), [
        BOX_1_1, {"circle": {"lat_deg": lat1, "lon_deg": lon1, "radius_m": 3.0}},
        {"circle": {"lat_deg": lat2, "lon_deg": lon2, "radius_m": 6.0}}], heading_deg=0.0)
    area = SearchArea.on(spec, REF)
    inside = np.ones((4, 10), bool)
    inside[0:2, 4:6] = False
    blocked = np.zeros((4, 10), bool)
    blocked[1, 1] = blocked[2, 7] = True
    blocked[2:4, 2:4] = True
    assert np.array_equal(area.inside, inside) and np.array_equal(area.blocked, blocked)
    assert np.array_equal(area.walkable, inside & ~blocked) and np.array_equal(area.walls, ~(inside & ~blocked))
    assert int(area.walkable.sum()) == 40 - 4 - 6
    for mask in (area.inside, area.blocked, area.walkable):
        assert mask.dtype == np.bool_ and not mask.flags.writeable
    assert area.spec is spec and area.grid == REF


def test_a_bad_zone_is_refused_by_its_index_when_the_masks_are_computed() -> None:
    bowtie = poly(ring((0, 0), (20, 20), (20, 0), (0, 20)))
    spec = AreaSpec.parse(RECT, [BOX_1_1, bowtie], heading_deg=0.0)
    with pytest.raises(SpecError) as err:
        SearchArea.on(spec, REF)
    assert err.value.field == "no_go[1]" and str(err.value).startswith("no_go[1]: the polygon is not valid: ")
    with pytest.raises(SpecError) as err:
        SearchArea.on(AreaSpec.parse(bowtie, heading_deg=0.0), REF)
    assert err.value.field == "area"


def test_the_laid_area_has_the_laid_grid_and_its_plane_polygon() -> None:
    spec = AreaSpec.parse(RECT, heading_deg=0.0)
    area = SearchArea.laid(spec, 10.0, origin_alt_m=12.0)
    assert area.grid == lay_grid(spec, 10.0, origin_alt_m=12.0) and area.grid.origin_alt_m == 12.0
    assert SearchArea.laid(spec, 10.0).grid.origin_alt_m == 0.0
    assert bool(area.inside.all()) and not area.blocked.any()
    assert area.plane().equals(to_plane(Grid(area.grid), spec.polygons, "area"))
    assert area.plane_area_m2() == pytest.approx(4000.0, abs=1e-3) and type(area.plane_area_m2()) is float


def test_the_plane_of_a_stored_area_whose_polygon_is_invalid_is_refused_naming_the_area() -> None:
    """Stored masks are used as they are, so an invalid polygon is only met when its plane is asked for."""
    bowtie = AreaSpec.parse(poly(ring((0, 0), (20, 20), (20, 0), (0, 20))), heading_deg=0.0)
    area = SearchArea(bowtie, REF, np.ones((4, 10), bool), np.zeros((4, 10), bool))
    for ask in (area.plane, area.plane_area_m2):
        with pytest.raises(SpecError) as err:
            ask()
        assert err.value.field == "area" and str(err.value).startswith("area: the polygon is not valid: ")


def test_masks_that_do_not_fit_the_grid_or_leave_nothing_open_are_refused() -> None:
    spec = AreaSpec.parse(RECT)
    ones, zeros = np.ones((4, 10), bool), np.zeros((4, 10), bool)
    refused("area", "inside mask of shape (3, 10) does not fit grid (4, 10)", SearchArea, spec, REF,
            np.ones((3, 10), bool), zeros)
    refused("area", "blocked mask of shape (4, 9) does not fit grid (4, 10)", SearchArea, spec, REF, ones,
            np.zeros((4, 9), bool))
    words = ("no cell of the grid is inside the area and outside every no-go zone (cells larger than the area, or "
             "the no-go zones cover it)")
    refused("area", words, SearchArea, spec, REF, ones, ones)
    refused("area", words, SearchArea, spec, REF, zeros, zeros)
    one = zeros.copy()
    one[3, 9] = True
    area = SearchArea(spec, REF, np.ones((4, 10), np.int64), ones.astype(np.uint8) - one)  # type: ignore[arg-type]
    assert area.inside.dtype == area.blocked.dtype == np.bool_ and int(area.walkable.sum()) == 1
    assert not area.inside.flags.writeable and not area.blocked.flags.writeable


def test_everything_open_is_every_cell_inside_and_none_blocked_read_only() -> None:
    inside, blocked = everything_open((3, 4))
    assert inside.shape == blocked.shape == (3, 4) and inside.dtype == blocked.dtype == np.bool_
    assert bool(inside.all()) and not blocked.any()
    assert not inside.flags.writeable and not blocked.flags.writeable


# -- stored masks ---------------------------------------------------------------------------------------------
def test_the_stored_area_holds_the_spec_and_its_masks_packed_bit_for_bit() -> None:
    spec = AreaSpec.parse(RECT, [BOX_1_1], heading_deg=0.0)
    area = SearchArea.on(spec, REF)
    data = area.to_dict()
    assert data == {**spec.to_dict(), "inside": pack(area.inside), "blocked": pack(area.blocked)}
    assert data["inside"] == "eNr7/x8IAA72BPw="  # 40 ones: zlib's level-9 header, then the bits
    assert base64.b64decode(data["blocked"])[:2] == b"\x78\xda"
    back = SearchArea.from_dict(data, REF)
    assert np.array_equal(back.inside, area.inside) and np.array_equal(back.blocked, area.blocked)
    assert back.spec == spec and back.grid == REF


def test_stored_masks_are_used_as_they_are_and_recomputed_only_when_absent() -> None:
    spec = AreaSpec.parse(RECT, heading_deg=0.0)
    odd = np.ones((4, 10), bool)
    odd[0, 0] = odd[3, 9] = False  # not what the polygon gives: the log's word counts
    stored = {**spec.to_dict(), "inside": pack(odd), "blocked": pack(~odd)}
    back = SearchArea.from_dict(stored, REF)
    assert np.array_equal(back.inside, odd) and np.array_equal(back.blocked, ~odd) and back.spec == spec
    for partial in ({**spec.to_dict(), "inside": pack(odd)}, {**spec.to_dict(), "blocked": pack(~odd)},
                    {**spec.to_dict(), "inside": pack(odd), "blocked": None}, spec.to_dict()):
        again = SearchArea.from_dict(partial, REF)
        assert bool(again.inside.all()) and not again.blocked.any() and again.spec == spec and again.grid == REF


@pytest.mark.parametrize("data", [None, [], "area", 5])
def test_a_stored_area_that_is_no_object_is_refused(data: Any) -> None:
    refused("area", "must be an object with 'area' (GeoJSON) and optional 'no_go'", SearchArea.from_dict, data, REF)


def test_a_corrupt_stored_mask_is_refused_word_for_word() -> None:
    spec = AreaSpec.parse(RECT, heading_deg=0.0).to_dict()
    good = pack(np.ones((4, 10), bool))
    for bad in ("not base64!", good[:-4], base64.b64encode(b"not zlib").decode(), good[:4] + "*" + good[4:],
                good + "\n", "é"):
        refused("area", "stored mask is corrupt", SearchArea.from_dict, {**spec, "inside": bad, "blocked": good},
                REF)


def test_a_stored_mask_must_have_the_grids_cells_to_within_its_last_byte() -> None:
    """A mask packs to whole bytes: a grid of n cells takes a mask of n to n + 7 bits."""
    spec = AreaSpec.parse(poly(ring((0, 0), (410, 0), (410, 10), (0, 10))), heading_deg=0.0).to_dict()
    bits48 = pack(np.ones(48, bool))  # six bytes
    for cols in (41, 44, 48):  # 41 + 7 = 48
        grid = GridSpec(rows=1, cols=cols, cell_size_m=10.0, origin_lat_deg=47.0, origin_lon_deg=8.0)
        area = SearchArea.from_dict({**spec, "inside": bits48, "blocked": pack(np.zeros(cols, bool))}, grid)
        assert area.inside.shape == (1, cols) and bool(area.inside.all())
    for rows, cols in ((1, 40), (1, 49), (7, 7), (2, 20)):
        grid = GridSpec(rows=rows, cols=cols, cell_size_m=10.0, origin_lat_deg=47.0, origin_lon_deg=8.0)
        refused("area", f"stored mask does not fit the {rows}x{cols} grid", SearchArea.from_dict,
                {**spec, "inside": bits48, "blocked": bits48}, grid)
