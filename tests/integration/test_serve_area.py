"""``mars serve --vehicle`` on a mission with a search area: the vehicle receives the area as its inclusion fence
and the no-go zone as an exclusion fence with each leg, and every leg stays out of the no-go cells."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest

from mavlink_io.geofence import area_fence_items
from mavlink_io.items import missions_match
from mission import AreaSpec, Grid, GridSpec, Scenario, SearchArea
from sim_vehicle import SimFleet
from tests.geo import plane_ring
from tests.integration.test_serve_vehicle import (
    MID,
    Serve,
    _act,
    _client,
    _events,
    _link_back,
    _turn_over,
    _until,
)

pytestmark = pytest.mark.integration


def _area() -> SearchArea:
    base = Grid(GridSpec(rows=1, cols=1, cell_size_m=4.0, origin_lat_deg=47.397742, origin_lon_deg=8.545594))

    area = {"type": "Polygon", "coordinates": [plane_ring(base, [(0, 0), (36, 0), (36, 20), (0, 20)])]}
    strip = {"type": "Polygon", "coordinates": [plane_ring(base, [(17, 0.5), (19, 0.5), (19, 14), (17, 14)])]}
    return SearchArea.laid(AreaSpec.parse(area, [strip], heading_deg=0.0), 4.0)


def test_legs_carry_the_area_fence_and_avoid_the_no_go_strip(tmp_path: Path) -> None:
    area = _area()
    scenario = Scenario.random(area.grid, 3, 4, area=area)

    async def main() -> None:
        async with SimFleet(scenario, "udpin://127.0.0.1:0", 1, speedup=4.0, seed=4) as fleet:
            serve = await Serve.start(tmp_path / "field.db", fleet.gcs_url(), tmp_path / "serve.log")
            try:
                async with await _client(serve) as http:
                    r = await http.post("/api/v1/missions", json={"mission_id": MID, "pacing": "turns",
                                                                  "simulation": {"scenario": scenario.to_dict()}})
                    assert r.status_code == 201, r.text
                    await _until(_link_back, http, 0)
                    last = await _act(http)
                    await _until(_turn_over, http, last, 40)
                    last = await _act(http)
                    await _until(_turn_over, http, last, 40)
                    events = await _events(http)
            finally:
                await serve.kill9()
            fence = fleet.vehicles[1].server.items(1)
            assert missions_match(fence, list(area_fence_items(area)))
            legs = [e["event"] for e in events if e["event"]["type"] == "LegAssigned"]
            cells = [tuple(c) for leg in legs for c in leg["cells"]]
            moved = [(e["event"]["row"], e["event"]["col"]) for e in events if e["event"]["type"] == "DroneMoved"]
            assert cells and all(area.walkable[c] for c in cells)
            assert moved and all(not area.blocked[c] for c in moved)

    asyncio.run(asyncio.wait_for(main(), 85))
