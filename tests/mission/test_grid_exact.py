"""The grid's specification at its edges, word for word (a bad scenario or API request shows these), and the
conversions' small contracts: cell membership, the corners' order, outside positions, WGS84 distances."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mission.errors import SpecError
from mission.grid import MAX_CELLS, MAX_EXTENT_M, Grid, GridSpec, geodesic_distance_m

BASE: dict[str, object] = {
    "rows": 5,
    "cols": 9,
    "cell_size_m": 4.0,
    "origin_lat_deg": 47.0,
    "origin_lon_deg": 8.0,
}


def _spec(**kw: object) -> GridSpec:
    return GridSpec(**{**BASE, **kw})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "kw, message",
    [
        ({"rows": True}, "rows: must be an integer, got True"),
        ({"cols": 2.0}, "cols: must be an integer, got 2.0"),
        ({"rows": 0}, "rows: must be positive, got 0"),
        ({"cols": -1}, "cols: must be positive, got -1"),
        (
            {"rows": 4096, "cols": 4097},
            f"rows: grid of 4096x4097 cells exceeds the limit of {MAX_CELLS} cells",
        ),
        ({"cell_size_m": "wide"}, "cell_size_m: must be a number, got 'wide'"),
        ({"cell_size_m": None}, "cell_size_m: must be a number, got None"),
        ({"cell_size_m": float("inf")}, "cell_size_m: must be finite, got inf"),
        ({"cell_size_m": 0.0}, "cell_size_m: must be positive, got 0.0"),
        ({"cell_size_m": 0.0099}, "cell_size_m: must be at least 0.01 m, got 0.0099"),
        (
            {"rows": 1, "cols": 2001, "cell_size_m": 100.0},
            "cell_size_m: grid side of 200100 m exceeds 200000 m",
        ),
        (
            {"rows": 2001, "cols": 1, "cell_size_m": 100.0},
            "cell_size_m: grid side of 200100 m exceeds 200000 m",
        ),
        ({"origin_lat_deg": 90.5}, "origin_lat_deg: must be in [-90, 90], got 90.5"),
        ({"origin_lat_deg": -90.5}, "origin_lat_deg: must be in [-90, 90], got -90.5"),
        ({"origin_lon_deg": 180.5}, "origin_lon_deg: must be in [-180, 180], got 180.5"),
        ({"origin_lon_deg": -180.5}, "origin_lon_deg: must be in [-180, 180], got -180.5"),
        ({"origin_alt_m": -1000.5}, "origin_alt_m: must be in [-1000, 10000] m, got -1000.5"),
        ({"origin_alt_m": 10000.5}, "origin_alt_m: must be in [-1000, 10000] m, got 10000.5"),
        ({"heading_deg": float("nan")}, "heading_deg: must be finite, got nan"),
        ({"origin_alt_m": float("nan")}, "origin_alt_m: must be finite, got nan"),
        ({"origin_lat_deg": "north"}, "origin_lat_deg: must be a number, got 'north'"),
        ({"origin_lon_deg": float("-inf")}, "origin_lon_deg: must be finite, got -inf"),
    ],
)
def test_a_bad_grid_is_refused_naming_its_field_and_why(kw: dict[str, object], message: str) -> None:
    with pytest.raises(SpecError) as err:
        _spec(**kw)
    assert str(err.value) == message and err.value.field == message.split(":")[0]


def test_the_edges_themselves_are_accepted_and_normalised() -> None:
    assert _spec(rows=4096, cols=4096).n_cells == MAX_CELLS
    assert _spec(rows=1, cols=2000, cell_size_m=100.0).cols * 100.0 == MAX_EXTENT_M
    assert _spec(cell_size_m=0.01).cell_size_m == 0.01 and _spec(cell_size_m="2.5").cell_size_m == 2.5
    for lat in (-90.0, 90.0):
        assert _spec(origin_lat_deg=lat).origin_lat_deg == lat
    for lon in (-180.0, 180.0):
        assert _spec(origin_lon_deg=lon).origin_lon_deg == lon
    for alt in (-1000.0, 10000.0):
        assert _spec(origin_alt_m=alt).origin_alt_m == alt
    spec = _spec(rows=np.int64(3), cols=np.int32(4), origin_lat_deg=np.float32(47.5), heading_deg=-90.0)
    assert (spec.rows, spec.cols, spec.shape, spec.n_cells, spec.heading_deg) == (3, 4, (3, 4), 12, 270.0)
    assert type(spec.rows) is int and type(spec.cols) is int and type(spec.origin_lat_deg) is float
    assert _spec(heading_deg=720.0).heading_deg == 0.0 and _spec().origin_alt_m == 0.0


def test_a_grid_from_a_dict_needs_its_five_fields_and_ignores_others() -> None:
    for missing in ("rows", "cols", "cell_size_m", "origin_lat_deg", "origin_lon_deg"):
        data = {k: v for k, v in BASE.items() if k != missing}
        with pytest.raises(SpecError) as err:
            GridSpec.from_dict(data)
        assert str(err.value) == f"{missing}: is required"
    spec = GridSpec.from_dict({**BASE, "origin_alt_m": 12.0, "heading_deg": 30.0, "colour": "red"})
    assert spec == _spec(origin_alt_m=12.0, heading_deg=30.0)
    assert spec.to_dict() == {**BASE, "origin_alt_m": 12.0, "heading_deg": 30.0}


def test_contains_is_exactly_the_grid() -> None:
    g = Grid(_spec())
    assert (g.rows, g.cols, g.shape, g.cell_size_m) == (5, 9, (5, 9), 4.0)
    inside = [(r, c) for r in range(-1, 7) for c in range(-1, 11) if g.contains(r, c)]
    assert inside == [(r, c) for r in range(5) for c in range(9)]


def test_a_position_is_in_the_cell_whose_square_holds_it() -> None:
    g = Grid(_spec())
    # a point 1 mm inside each side of cell (2, 3), and 1 mm outside the grid on each side
    for u, v, cell in [
        (12.001, 8.001, (2, 3)),
        (15.999, 11.999, (2, 3)),
        (0.001, 0.001, (0, 0)),
        (35.999, 19.999, (4, 8)),
    ]:
        lat, lon = g.uv_to_latlon(u, v)
        assert g.cell_of(float(lat), float(lon)) == cell
    for u, v in [(-0.001, 1.0), (1.0, -0.001), (36.001, 1.0), (1.0, 20.001)]:
        lat, lon = g.uv_to_latlon(u, v)
        row, col, inside = g.latlon_to_cell(lat, lon)
        assert (int(row), int(col), bool(inside)) == (-1, -1, False) and g.cell_of(
            float(lat), float(lon)
        ) is None
    row, col, inside = g.latlon_to_cell(np.array([np.nan, 47.0]), np.array([8.0, np.nan]))
    assert row.tolist() == [-1, -1] and col.tolist() == [-1, -1] and inside.tolist() == [False, False]
    assert row.dtype == np.int64 and col.dtype == np.int64


def test_the_corners_go_clockwise_from_the_origin_side_and_the_outline_grows_by_its_margin() -> None:
    g = Grid(_spec())

    def at(*uv: tuple[float, float]) -> list[tuple[float, float]]:
        return [(float(a), float(b)) for a, b in (g.uv_to_latlon(u, v) for u, v in uv)]

    assert np.allclose(
        g.cell_corners(1, 2), at((8.0, 4.0), (12.0, 4.0), (12.0, 8.0), (8.0, 8.0)), rtol=0, atol=1e-12
    )
    outline = g.outline(margin_m=2.0)
    assert np.allclose(
        outline, at((-2.0, -2.0), (38.0, -2.0), (38.0, 22.0), (-2.0, 22.0)), rtol=0, atol=1e-12
    )
    assert np.allclose(
        g.outline(), at((0.0, 0.0), (36.0, 0.0), (36.0, 20.0), (0.0, 20.0)), rtol=0, atol=1e-12
    )


def test_the_centres_are_half_a_cell_in_and_shaped_like_the_grid() -> None:
    g = Grid(_spec(heading_deg=30.0))
    lat, lon = g.cell_centers()
    assert lat.shape == (5, 9) and lon.shape == (5, 9)
    c_lat, c_lon = g.cell_center(3, 7)
    assert (float(lat[3, 7]), float(lon[3, 7])) == (float(c_lat), float(c_lon))
    u, v = g.latlon_to_uv(c_lat, c_lon)
    assert (float(u), float(v)) == pytest.approx((30.0, 14.0), abs=1e-6)
    rf, cf = g.latlon_to_cell_float(c_lat, c_lon)
    assert (float(rf), float(cf)) == pytest.approx((3.5, 7.5), abs=1e-6)


def test_wgs84_distances_match_the_reference_arcs() -> None:
    assert geodesic_distance_m(0.0, 0.0, 1.0, 0.0) == pytest.approx(
        110_574.389, abs=1e-3
    )  # a meridian degree
    assert geodesic_distance_m(0.0, 0.0, 0.0, 1.0) == pytest.approx(
        111_319.491, abs=1e-3
    )  # an equator degree
    assert isinstance(geodesic_distance_m(0.0, 0.0, 0.0, 1.0), float)
    # the projection is centred on the grid: a 2 km grid's far corner is where the geodesic puts it
    g = Grid(_spec(rows=500, cols=500, cell_size_m=4.0, heading_deg=0.0))
    far = g.uv_to_latlon(2000.0, 2000.0)
    assert geodesic_distance_m(47.0, 8.0, float(far[0]), float(far[1])) == pytest.approx(
        2000 * math.sqrt(2), abs=1e-3
    )
