"""The PMF as pictures for other tools: GeoJSON rings that follow RFC 7946, a PNG whose legend title fits."""

from __future__ import annotations

import io

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from api.app import STATIC_DIR
from api.heatmap import LEGEND_TITLE, heatmap_png, pmf_geojson
from mission import Grid, GridSpec


def _signed_area(ring: list[list[float]]) -> float:
    """Shoelace area in (lon, lat): positive for a counter-clockwise ring."""
    x = np.array([p[0] for p in ring])
    y = np.array([p[1] for p in ring])
    return float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]) / 2)


@settings(max_examples=25, deadline=None)
@given(heading=st.floats(-360, 360), lat=st.floats(-80, 80), lon=st.floats(-179, 179),
       rows=st.integers(1, 4), cols=st.integers(1, 4))
def test_every_pmf_ring_is_counter_clockwise(heading: float, lat: float, lon: float, rows: int, cols: int) -> None:
    grid = Grid(GridSpec(rows=rows, cols=cols, cell_size_m=10.0, origin_lat_deg=lat, origin_lon_deg=lon,
                         heading_deg=heading))
    doc = pmf_geojson(grid, np.full((rows, cols), 0.1))
    for feature in doc["features"]:
        ring = feature["geometry"]["coordinates"][0]
        assert ring[0] == ring[-1]
        assert _signed_area(ring) > 0, (heading, feature["properties"])


def test_the_png_legend_title_is_whole_and_fits() -> None:
    # the whole title, the viewer's own ("P(target), log" was what fitted of it before)
    assert f'<div class="legend-title">{LEGEND_TITLE}</div>' in (STATIC_DIR / "index.html").read_text()
    for shape in ((5, 9), (2, 2), (40, 3)):
        img = np.asarray(Image.open(io.BytesIO(heatmap_png(np.full(shape, 0.05)))).convert("L"))
        title_band = img[:16]
        assert (title_band < 128).any()  # the title is drawn
        assert (img[:, -4:] > 250).all(), shape  # and nothing touches the right edge: it fits
