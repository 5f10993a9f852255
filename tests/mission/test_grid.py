from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission import Grid, GridSpec, SpecError, geodesic_distance_m


def _grid(lat: float = 47.4, lon: float = 8.5, heading: float = 0.0, rows: int = 5, cols: int = 9,
          size: float = 4.0) -> Grid:
    return Grid(GridSpec(rows=rows, cols=cols, cell_size_m=size, origin_lat_deg=lat, origin_lon_deg=lon,
                         origin_alt_m=400.0, heading_deg=heading))


def test_cell_zero_centre_is_half_a_cell_south_east_of_the_origin() -> None:
    g = _grid()
    lat, lon = g.cell_center(0, 0)
    assert float(lat) < 47.4 and float(lon) > 8.5
    assert geodesic_distance_m(47.4, 8.5, float(lat), float(lon)) == pytest.approx(2.0 * math.sqrt(2), abs=1e-6)


def test_rows_go_south_and_columns_go_east_at_heading_zero() -> None:
    g = _grid()
    lat00, lon00 = g.cell_center(0, 0)
    lat10, lon10 = g.cell_center(1, 0)
    lat01, lon01 = g.cell_center(0, 1)
    assert lat10 < lat00 and lon10 == pytest.approx(lon00, abs=1e-9)
    assert lon01 > lon00 and lat01 == pytest.approx(lat00, abs=1e-9)


def test_heading_ninety_turns_rows_to_the_west() -> None:
    g = _grid(heading=90.0)
    lat00, lon00 = g.cell_center(0, 0)
    _, lon10 = g.cell_center(1, 0)
    lat01, _ = g.cell_center(0, 1)
    assert lon10 < lon00  # rows now advance to the west
    assert lat01 < lat00  # columns advance to the south


@pytest.mark.parametrize(
    "lat, lon, heading",
    [(0.0, 0.0, 0.0), (89.9, 10.0, 33.0), (-89.5, -179.99, 270.0), (0.0, 179.9999, 0.0), (65.0, -179.9995, 45.0),
     (-33.9, 151.2, 123.4)],
)
def test_round_trip_under_a_millimetre_anywhere(lat: float, lon: float, heading: float) -> None:
    g = _grid(lat=lat, lon=lon, heading=heading, rows=500, cols=500, size=4.0)
    rng = np.random.default_rng(7)
    r, c = rng.uniform(-10, 510, size=(2, 2000))
    la, lo = g.cell_center(r - 0.5, c - 0.5)
    assert np.all(la <= 90) and np.all(np.abs(lo) <= 180)
    rf, cf = g.latlon_to_cell_float(la, lo)
    err_m = np.hypot(rf - r, cf - c) * g.cell_size_m
    assert err_m.max() < 1e-3


@settings(max_examples=60, deadline=None)
@given(
    lat=st.floats(-89.0, 89.0), lon=st.floats(-180.0, 180.0), heading=st.floats(0.0, 360.0),
    row=st.integers(0, 99), col=st.integers(0, 99),
)
def test_round_trip_property(lat: float, lon: float, heading: float, row: int, col: int) -> None:
    g = _grid(lat=lat, lon=lon, heading=heading, rows=100, cols=100, size=7.5)
    la, lo = g.cell_center(row, col)
    assert g.cell_of(float(la), float(lo)) == (row, col)
    rf, cf = g.latlon_to_cell_float(la, lo)
    assert abs(float(rf) - (row + 0.5)) * 7.5 < 1e-3 and abs(float(cf) - (col + 0.5)) * 7.5 < 1e-3


@pytest.mark.parametrize("lat", [0.0, 45.0, 70.0, -60.0])
def test_distances_agree_with_geod_over_two_km(lat: float) -> None:
    g = _grid(lat=lat, lon=20.0, heading=17.0, rows=200, cols=200, size=10.0)
    la, lo = g.cell_center(np.array([0, 0, 199, 57]), np.array([0, 199, 199, 150]))
    pairs = [(0, 1), (0, 2), (1, 3), (2, 3)]
    for i, j in pairs:
        expected = math.hypot(*(np.subtract(*(np.array([[0, 0], [0, 199], [199, 199], [57, 150]])[[i, j]])) * 10.0))
        measured = geodesic_distance_m(float(la[i]), float(lo[i]), float(la[j]), float(lo[j]))
        assert measured == pytest.approx(expected, rel=1e-3)


def test_outside_positions_are_reported_cleanly() -> None:
    g = _grid()
    lat, lon = g.cell_center(np.array([-1, 2, 5, 2]), np.array([0, -1, 0, 9]))
    row, col, inside = g.latlon_to_cell(lat, lon)
    assert not inside.any()
    assert (row == -1).all() and (col == -1).all()
    assert g.cell_of(float(lat[0]), float(lon[0])) is None
    _, _, ok = g.latlon_to_cell(np.nan, 8.5)
    assert not bool(ok)


def test_vectorized_centres_have_the_grid_shape() -> None:
    lat, lon = _grid().cell_centers()
    assert lat.shape == (5, 9) and lon.shape == (5, 9)


@pytest.mark.parametrize(
    "field, value",
    [("rows", 0), ("cols", -3), ("rows", 2.5), ("cell_size_m", 0.0), ("cell_size_m", -1.0),
     ("cell_size_m", float("nan")), ("origin_lat_deg", 91.0), ("origin_lon_deg", float("inf")),
     ("origin_lat_deg", float("nan")), ("heading_deg", float("nan")), ("rows", 10**6), ("cell_size_m", 1e9),
     ("origin_alt_m", 1e7)],
)
def test_invalid_specs_name_the_field(field: str, value: float) -> None:
    kwargs: dict[str, float] = {"rows": 5, "cols": 9, "cell_size_m": 4.0, "origin_lat_deg": 47.0,
                                "origin_lon_deg": 8.0}
    kwargs[field] = value
    if field == "rows" and value == 10**6:
        kwargs["cols"] = 10**6
    with pytest.raises(SpecError) as info:
        GridSpec(**kwargs)  # type: ignore[arg-type]
    assert info.value.field == field
    assert field in str(info.value)


def test_outline_with_margin_encloses_the_grid() -> None:
    g = _grid()
    inner = g.outline()
    outer = g.outline(margin_m=5.0)
    assert geodesic_distance_m(*inner[0], *outer[0]) == pytest.approx(5.0 * math.sqrt(2), rel=1e-6)


def test_spec_dict_round_trip() -> None:
    spec = _grid(heading=370.0).spec
    assert spec.heading_deg == pytest.approx(10.0)
    assert GridSpec.from_dict(spec.to_dict()) == spec
    with pytest.raises(SpecError, match="cell_size_m"):
        GridSpec.from_dict({"rows": 1, "cols": 1, "origin_lat_deg": 0, "origin_lon_deg": 0})
