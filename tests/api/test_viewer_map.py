"""The viewer on an offline base map in headless Chromium: ``mars serve --basemap`` with a PMTiles archive this
test builds (Pillow tiles, the ``pmtiles`` writer). The tiles load by HTTP range (206), the grid's corners land
on the screen where Web Mercator puts their lat/lon (pixel checks on a screenshot), no-go and outside cells are
hatched, and the scale bar, north arrow and cursor position are there.

``MARS_MAP_SCREENSHOT=path.png`` instead draws a landscape on the tiles and saves a screenshot of the page
(docs/map.png); the pixel checks, made for the plain test tiles, are then not made.
"""

from __future__ import annotations

import io
import math
import os
import re
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from PIL import Image

from mission import GridSpec
from tests.api.basemap_tiles import FIELD, plain, write_pmtiles
from tests.api.landscape import landscape_painter
from tests.geo import plane_ring

CHROMIUM = Path("/usr/bin/chromium")
ROOT = Path(__file__).resolve().parents[2]
OPERATOR, VIEWER = "op-token-for-map-tests", "viewer-token-for-map-tests"
pytestmark = [pytest.mark.browser, pytest.mark.integration, pytest.mark.timeout(300),
              pytest.mark.skipif(not CHROMIUM.exists(), reason="needs /usr/bin/chromium")]
ARGS = ["--headless", "--no-sandbox", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
BASE = GridSpec(rows=1, cols=1, cell_size_m=10.0, origin_lat_deg=47.3977, origin_lon_deg=8.5456)


# an L of 160 x 100 m (concave) with a pond in its long arm
AREA = {"type": "Polygon",
        "coordinates": [plane_ring(BASE, [(0, 0), (160, 0), (160, 50), (60, 50), (60, 100), (0, 100)])]}
POND = {"type": "Polygon", "coordinates": [plane_ring(BASE, [(92, 12), (118, 12), (118, 38), (92, 38)])]}
BBOX = (8.5440, 47.3960, 8.5490, 47.3985)


@pytest.fixture
def serve(tmp_path: Path) -> Iterator[tuple[str, Path]]:
    archive = tmp_path / "area.pmtiles"
    shot = os.environ.get("MARS_MAP_SCREENSHOT")
    write_pmtiles(archive, BBOX, range(14, 20), landscape_painter(POND) if shot else plain)
    log = tmp_path / "serve.log"
    env = {**os.environ, "MARS_OPERATOR_TOKEN": OPERATOR, "MARS_VIEWER_TOKEN": VIEWER}
    with log.open("w") as err:
        proc = subprocess.Popen([sys.executable, "-m", "mars", "serve", "--port", "0", "--db", str(tmp_path / "m.db"),
                                 "--basemap", str(archive)], cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=err)
    try:
        deadline = time.monotonic() + 120  # a hang bound (a starved machine starts a child slowly)
        url = None
        while url is None:
            found = re.findall(r"listening on (http://\S+)", log.read_text())
            url = found[-1] if found else None
            assert proc.poll() is None and time.monotonic() < deadline, log.read_text()
            time.sleep(0.05)
        yield url, archive
    finally:
        proc.terminate()
        proc.wait(timeout=20)


def _mercator(lon: float, lat: float, zoom: float) -> tuple[float, float]:
    """World pixel of a position at MapLibre's zoom (512-pixel world at zoom 0)."""
    size = 512 * 2 ** zoom
    s = math.sin(math.radians(lat))
    return (lon + 180) / 360 * size, (0.5 - math.log((1 + s) / (1 - s)) / (4 * math.pi)) * size


def _near(rgb: tuple[int, ...], ref: tuple[int, ...], tol: int) -> bool:
    return max(abs(a - b) for a, b in zip(rgb[:3], ref[:3])) <= tol


def test_the_grid_sits_on_the_offline_base_map_where_its_corners_are(serve: tuple[str, Path]) -> None:
    from playwright.sync_api import sync_playwright

    url, archive = serve
    with httpx.Client(base_url=url, headers={"Authorization": f"Bearer {OPERATOR}"}, timeout=20) as h:
        r = h.post("/api/v1/missions", json={"name": "map round", "area": AREA, "no_go": [POND], "cell_size_m": 10.0,
                                             "heading_deg": 0.0, "expected_targets": 2, "simulation": {"seed": 1}})
        assert r.status_code == 201, r.text
        mid = r.json()["mission_id"]
        area = h.get(f"/api/v1/missions/{mid}/area").json()
        h.post(f"/api/v1/missions/{mid}/detections", json={"row": 1, "col": 2, "present": True})
    rows, cols = area["rows"], area["cols"]
    assert (rows, cols) == (10, 16)
    statuses: list[int] = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        try:
            page = browser.new_page(viewport={"width": 1200, "height": 760})
            errors: list[str] = []
            page.on("pageerror", lambda exc: errors.append(str(exc)))
            page.on("response", lambda resp: statuses.append(resp.status) if "map.pmtiles" in resp.url else None)
            page.goto(f"{url}/?mission={mid}&token={OPERATOR}")
            page.wait_for_function("document.body.dataset.map === 'ready'", timeout=30000)
            page.wait_for_function("window.marsMap.loaded() && window.marsMap.areTilesLoaded()", timeout=30000)
            page.wait_for_timeout(300)  # one more frame after the last tile
            state = page.evaluate("""() => { const m = window.marsMap, c = m.getCenter();
                const r = m.getContainer().getBoundingClientRect();
                return {lon: c.lng, lat: c.lat, zoom: m.getZoom(), bearing: m.getBearing(), w: r.width, h: r.height}; }""")
            shot = Image.open(io.BytesIO(page.locator("#map").screenshot())).convert("RGB")
            assert page.locator(".maplibregl-ctrl-scale").inner_text().strip().endswith("m")
            assert page.locator(".maplibregl-ctrl-compass").count() == 1 and page.locator("#north").is_visible()
            cx, cy = _mercator(state["lon"], state["lat"], state["zoom"])

            def screen(lat: float, lon: float) -> tuple[float, float]:
                x, y = _mercator(lon, lat, state["zoom"])
                return x - cx + state["w"] / 2, y - cy + state["h"] / 2

            box = page.locator("#map").bounding_box()
            assert box is not None
            nw = area["corners"][0]
            x0, y0 = screen(nw["lat_deg"], nw["lon_deg"])
            page.mouse.move(box["x"] + x0 + 1, box["y"] + y0 + 1)
            page.wait_for_function("document.getElementById('cursor').textContent.includes(',')", timeout=30000)
            lat_s, lon_s = (float(v) for v in page.inner_text("#cursor").split(","))
            if os.environ.get("MARS_MAP_SCREENSHOT"):
                page.mouse.move(box["x"] + x0 + 120, box["y"] + y0 + 90)
                page.wait_for_timeout(200)
                page.screenshot(path=os.environ["MARS_MAP_SCREENSHOT"])
            assert not errors, errors
        finally:
            browser.close()
    if os.environ.get("MARS_MAP_SCREENSHOT"):
        return
    assert 206 in statuses and 200 not in statuses  # the archive is read by ranges only
    assert state["bearing"] == 0
    metres_per_px = 40075016.7 * math.cos(math.radians(47.3977)) / (512 * 2 ** state["zoom"])
    assert abs(lat_s - nw["lat_deg"]) * 111_000 < 4 * metres_per_px + 1
    assert abs(lon_s - nw["lon_deg"]) * 111_000 * math.cos(math.radians(47.4)) < 4 * metres_per_px + 1
    px = shot.load()
    cell_px = 10.0 / metres_per_px
    assert cell_px > 12  # the map was fitted to the grid
    # NW, NE and SW corners: cells (0, 0), (0, 15) and (9, 0) are inside the L. Just inside each corner the grid
    # is drawn (the heatmap's purple, not the field green); just outside it, the base map shows.
    for k, (di, dj) in ((0, (1, 1)), (1, (-1, 1)), (3, (1, -1))):
        corner = area["corners"][k]
        x, y = screen(corner["lat_deg"], corner["lon_deg"])
        inside = px[int(x + 4 * di), int(y + 4 * dj)]
        outside = px[int(x - 4 * di), int(y - 4 * dj)]
        assert _near(outside, FIELD, 40), (k, outside)
        assert not _near(inside, FIELD, 60), (k, inside)
    # hatching: the pond's cells (rows 1-3, cols 9-11) mix red stripes with a lighter fill; an outside cell
    # (row 8, col 12) mixes grey stripes with the field; an open cell (row 2, col 4) is one flat colour
    x_nw, y_nw = screen(nw["lat_deg"], nw["lon_deg"])

    def patch(r: int, c: int) -> list[tuple[int, int, int]]:
        xs = range(int(x_nw + (c + 0.15) * cell_px), int(x_nw + (c + 0.85) * cell_px))
        ys = range(int(y_nw + (r + 0.15) * cell_px), int(y_nw + (r + 0.85) * cell_px))
        return [px[x, y] for x in xs for y in ys]

    pond = patch(2, 10)
    red = sum(1 for q in pond if q[0] > 170 and q[1] < 110 and q[2] < 110)
    assert 0.1 * len(pond) < red < 0.9 * len(pond)
    outside_cell = patch(8, 12)
    grey = sum(1 for q in outside_cell if q[0] > FIELD[0] + 50 and q[2] > FIELD[2] + 40)  # grey over the green
    field = sum(1 for q in outside_cell if _near(q, FIELD, 40))
    assert grey > 0.05 * len(outside_cell) and field > 0.3 * len(outside_cell)
    open_cell = patch(2, 4)
    assert len(set(open_cell)) <= 3 and not any(_near(q, FIELD, 40) for q in open_cell)
    assert archive.stat().st_size > 1000
