"""The heatmap on TAK maps is the PNG's colours cell by cell; the KMZ overlay sits on the grid's corners."""

from __future__ import annotations

import io
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from PIL import Image

from api.heatmap import heatmap_png
from api.kmz import IMAGE, overlay_kml, pmf_kmz
from api.tak.cot import rgb_of
from api.tak.publish import PublishOptions, heat_cells, heat_cots
from mission import GridSpec
from mission.grid import Grid
from tests.tak.pictures import picture

NOW = 1_797_000_000.0
CELL_PX = 6  # below 8: no cell edge lines in the PNG, every pixel of a cell is its colour


def _fill(cot_detail: str) -> tuple[int, int, int, int]:
    root = ET.fromstring(f"<d>{cot_detail}</d>")
    el = root.find("fillColor")
    assert el is not None
    return rgb_of(int(el.get("value", "")))


@settings(max_examples=30, deadline=None)
@given(arrays(np.float64, (5, 9), elements=st.floats(0.0, 1.0)), st.floats(0.0, 0.5), st.integers(1, 45))
def test_heat_cells_have_the_png_colour_of_their_cell(pmf: np.ndarray, threshold: float, cap: int) -> None:
    pic = picture()
    opts = PublishOptions(heat_threshold=threshold, heat_max_cells=cap, heat_alpha=150)
    cots = heat_cots(pic, NOW, opts, pmf)
    above = int((pmf >= threshold).sum())
    assert len(cots) == min(cap, above)
    png = np.asarray(Image.open(io.BytesIO(heatmap_png(pmf, cell_px=CELL_PX, legend=False))).convert("RGB"))
    for cot in cots:
        row, col = (int(x) for x in cot.uid.split(".")[-2:])  # mars.<mission>.heat.<row>.<col>
        a, *rgb = _fill(cot.xml_detail)
        assert a == 150
        assert tuple(rgb) == tuple(png[row * CELL_PX + CELL_PX // 2, col * CELL_PX + CELL_PX // 2])
        assert pmf[row, col] >= threshold
    # the most probable cells are the ones drawn
    drawn = {tuple(int(x) for x in cot.uid.split(".")[-2:]) for cot in cots}
    if drawn:
        lowest_drawn = min(pmf[c] for c in drawn)
        assert all(pmf[rc] <= lowest_drawn for rc in zip(*np.nonzero(pmf >= threshold)) if rc not in drawn)


def test_heat_cell_shape_is_the_cell() -> None:
    pic = picture()
    pmf = np.full((5, 9), 0.001)
    pmf[2, 3] = 0.8
    (cot,) = heat_cots(pic, NOW, PublishOptions(heat_threshold=0.5), pmf)
    ring = [tuple(float(x) for x in el.get("point", "").split(","))
            for el in ET.fromstring(f"<d>{cot.xml_detail}</d>").iter("link")]
    assert ring[:-1] == pic.grid.cell_corners(2, 3) and ring[-1] == ring[0]
    assert heat_cells(pmf, PublishOptions(heat_threshold=0.9)) == []


def _kml(data: bytes) -> tuple[ET.Element, bytes]:
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        assert z.namelist()[0] == "doc.kml"
        return ET.fromstring(z.read("doc.kml")), z.read(IMAGE)


NS = {"k": "http://www.opengis.net/kml/2.2", "gx": "http://www.google.com/kml/ext/2.2"}


def test_kmz_overlay_on_the_grid_corners() -> None:
    grid = picture().grid
    pmf = np.linspace(0, 1, 45).reshape(5, 9)
    root, png = _kml(pmf_kmz(grid, pmf, name="m1"))
    assert png == heatmap_png(pmf, legend=False)
    box = root.find(".//k:GroundOverlay/k:LatLonBox", NS)
    assert box is not None
    nw, ne, _se, sw = grid.outline()
    assert float(box.findtext("k:north", "", NS)) == nw[0] == pytest.approx(ne[0], abs=1e-9)
    assert float(box.findtext("k:west", "", NS)) == nw[1] == pytest.approx(sw[1], abs=1e-9)
    assert float(box.findtext("k:south", "", NS)) == sw[0] and float(box.findtext("k:east", "", NS)) == ne[1]
    assert root.findtext(".//k:Icon/k:href", "", NS) == IMAGE


def test_turned_grid_gets_its_four_corners() -> None:
    grid = Grid(GridSpec(rows=3, cols=4, cell_size_m=10, origin_lat_deg=47.0, origin_lon_deg=8.0, heading_deg=30))
    root = ET.fromstring(overlay_kml(grid, "t"))
    text = root.findtext(".//gx:LatLonQuad/k:coordinates", "", NS)
    corners = [tuple(float(x) for x in pair.split(",")) for pair in text.split()]
    nw, ne, se, sw = grid.outline()
    assert corners == [(p[1], p[0]) for p in (sw, se, ne, nw)]
