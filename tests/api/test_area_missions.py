"""Missions on a polygon area: the grid laid over it, outside cells without mass, no-go zones as walls (422s)."""

from __future__ import annotations

from typing import Any

import httpx
import numpy as np
import pytest

from mission import Grid, GridSpec
from tests.api.conftest import OP, VIEW
from tests.geo import plane_ring

pytestmark = pytest.mark.anyio

BASE = GridSpec(rows=1, cols=1, cell_size_m=10.0, origin_lat_deg=47.3977, origin_lon_deg=8.5456)


# an L of 120 x 80 m (concave), and a pond in its long arm
AREA = {"type": "Polygon",
        "coordinates": [plane_ring(BASE, [(0, 0), (120, 0), (120, 40), (40, 40), (40, 80), (0, 80)])]}
POND = {"type": "Polygon", "coordinates": [plane_ring(BASE, [(62, 2), (78, 2), (78, 38), (62, 38)])]}


async def create(client: httpx.AsyncClient, **body: Any) -> httpx.Response:
    return await client.post("/api/v1/missions", json={"area": AREA, "no_go": [POND], "cell_size_m": 10.0,
                                                       "heading_deg": 0.0, "expected_targets": 2,
                                                       "simulation": {"seed": 3}, **body}, headers=OP)


async def test_a_mission_on_an_area_lays_its_grid_and_leaves_outside_and_no_go_cells_empty(
        client: httpx.AsyncClient) -> None:
    r = await create(client, simulation=None)  # a field mission: no drone turn has read a cell yet
    assert r.status_code == 201, r.text
    m = r.json()
    assert (m["grid"]["rows"], m["grid"]["cols"]) == (8, 12)
    pmf = np.array((await client.get(f"/api/v1/missions/{m['mission_id']}/pmf", headers=VIEW)).json()["p"])
    assert pmf.shape == (8, 12)
    assert np.all(pmf[4:, 4:] == 0.0)  # outside the L
    assert np.all(pmf[0:4, 6:8] == 0.0)  # the pond
    assert pmf.sum() == pytest.approx(2.0)
    assert m["person"]["row"] == 0 and m["person"]["col"] == 0


async def test_starting_in_a_no_go_zone_is_a_422_naming_the_field(client: httpx.AsyncClient) -> None:
    r = await create(client, person_start=[1, 6])
    assert r.status_code == 422
    assert "person_start" in r.text and "no-go" in r.text
    r = await create(client, drone_starts=[[6, 8]])
    assert r.status_code == 422 and "outside the search area" in r.text


async def test_bad_areas_are_422s(client: httpx.AsyncClient) -> None:
    crossing = {"type": "Polygon", "coordinates": [[[179.9, 1], [-179.9, 1], [-179.9, 1.1], [179.9, 1]]]}
    r = await create(client, area=crossing, no_go=[])
    assert r.status_code == 422 and "antimeridian" in r.text
    r = await client.post("/api/v1/missions", json={"no_go": [POND]}, headers=OP)
    assert r.status_code == 422 and "no_go" in r.text


async def test_the_person_cannot_walk_into_the_pond(client: httpx.AsyncClient) -> None:
    r = await create(client, person_start=[0, 5], simulation={"targets": [[7, 0], [3, 3]]})  # both walkable to
    assert r.status_code == 201, r.text
    mid = r.json()["mission_id"]
    r = await client.post(f"/api/v1/missions/{mid}/actions", json={"action": "E"}, headers=OP)
    assert r.status_code == 422 and "no-go" in r.text
    r = await client.post(f"/api/v1/missions/{mid}/actions", json={"action": "W"}, headers=OP)
    assert r.status_code == 200, r.text


async def test_a_last_known_point_prior_is_served_as_the_pmf(client: httpx.AsyncClient) -> None:
    lat, lon = Grid(BASE).uv_to_latlon(15.0, 15.0)
    prior = {"kind": "lkp", "lat_deg": float(lat), "lon_deg": float(lon), "rings_m": [12, 30, 60],
             "percentiles": [50, 80, 95]}
    r = await create(client, prior=prior, simulation=None)  # a field mission: no drone turn has read a cell
    assert r.status_code == 201, r.text
    pmf = np.array((await client.get(f"/api/v1/missions/{r.json()['mission_id']}/pmf", headers=VIEW)).json()["p"])
    assert pmf.sum() == pytest.approx(2.0)
    assert np.unravel_index(int(np.argmax(pmf)), pmf.shape) in {(0, 0), (0, 1), (1, 0), (1, 1), (2, 1), (1, 2)}
    assert pmf[1, 1] > 10 * pmf[0, 11] > 0 and pmf[7, 11] == 0.0
    bad = await create(client, prior={"kind": "lkp", "lat_deg": float(lat), "lon_deg": float(lon),
                                      "rings_m": [5], "percentiles": [150]})
    assert bad.status_code == 422 and "percentiles" in bad.text


async def test_the_pmf_png_hatches_walls_and_its_geojson_marks_them(client: httpx.AsyncClient) -> None:
    import io

    from PIL import Image

    r = await create(client)
    mid = r.json()["mission_id"]
    png = await client.get(f"/api/v1/missions/{mid}/pmf", params={"format": "png", "cell_px": 24, "legend": False},
                           headers=VIEW)
    img = Image.open(io.BytesIO(png.content)).convert("RGB")
    assert img.size == (12 * 24, 8 * 24)

    def cell_colours(r: int, c: int) -> set[tuple[int, int, int]]:
        return {img.getpixel((c * 24 + x, r * 24 + y)) for x in range(2, 22) for y in range(2, 22)}

    assert cell_colours(6, 8) == {(40, 38, 46), (150, 150, 160)}  # outside the L: hatched
    assert cell_colours(1, 6) == {(40, 38, 46), (150, 150, 160)}  # the pond: hatched
    assert len(cell_colours(1, 1)) == 1 and (150, 150, 160) not in cell_colours(1, 1)  # open: one heat colour
    doc = (await client.get(f"/api/v1/missions/{mid}/pmf", params={"format": "geojson"}, headers=VIEW)).json()
    shut = {(f["properties"]["row"], f["properties"]["col"]) for f in doc["features"] if not f["properties"]["open"]}
    assert (6, 8) in shut and (1, 6) in shut and (1, 1) not in shut and len(doc["features"]) == 96


async def test_a_target_cut_off_by_the_pond_is_a_422_and_random_ones_stay_on_the_persons_side(
        client: httpx.AsyncClient) -> None:
    # the pond spans the long arm's whole width (rows 0-3, columns 6-7): columns 8-11 cannot be walked to
    r = await create(client, simulation={"targets": [[0, 1], [2, 10]]})
    assert r.status_code == 422, r.text
    assert "cell (2, 10) cannot be reached from the person's start (0, 0)" in r.text
    for seed in range(6):
        r = await create(client, simulation={"seed": seed}, expected_targets=3)
        assert r.status_code == 201, r.text
        m = r.json()
        truth = (await client.get(f"/api/v1/missions/{m['mission_id']}", headers=OP)).json()
        assert truth["status"] != "ended"
