"""The area as a MAVLink geofence on the simulated vehicle: uploaded with the mission (fence first), a mission
that crosses a no-go zone refused as an autopilot refuses it, one that goes around accepted, and MAVSDK's
geofence plugin reading back the polygons and circle that were uploaded."""

from __future__ import annotations

import asyncio

import pytest
from mavsdk.asyncio.plugins.geofence import GeofenceAsync
from mavsdk.plugins.geofence import FenceType

from mavlink_io.client import connect
from mavlink_io.errors import MissionRejectedError
from mavlink_io.files._common import polygon_rings
from mavlink_io.geofence import area_fence_items, fence_problem
from mavlink_io.items import Cmd, missions_match
from mavlink_io.waypoints import Home, build_plan
from mission import AreaSpec, Grid, GridSpec, SearchArea
from planner import coverage_path
from sim_vehicle import SimFleet
from tests.geo import plane_ring
from tests.sim_vehicle.conftest import mavsdk_gcs

pytestmark = [pytest.mark.integration, pytest.mark.anyio, pytest.mark.timeout(90)]


def _area(lat: float, lon: float) -> SearchArea:
    """60 x 40 m around the vehicle's home (at plane (0, 0)), a no-go strip across most of it at 18-22 m east,
    and a no-go circle of 3 m further east."""
    base = Grid(GridSpec(rows=1, cols=1, cell_size_m=4.0, origin_lat_deg=lat, origin_lon_deg=lon))

    area = {"type": "Polygon", "coordinates": [plane_ring(base, [(-10, -10), (50, -10), (50, 30), (-10, 30)])]}
    strip = {"type": "Polygon", "coordinates": [plane_ring(base, [(18, -12), (22, -12), (22, 21), (18, 21)])]}
    c_lat, c_lon = base.uv_to_latlon(38.0, 10.0)
    circle = {"circle": {"lat_deg": float(c_lat), "lon_deg": float(c_lon), "radius_m": 3.0}}
    return SearchArea.laid(AreaSpec.parse(area, [strip, circle], heading_deg=0.0), 4.0)


async def test_a_mission_across_a_no_go_zone_is_refused_and_one_around_it_flies_inside_the_fence() -> None:
    async with SimFleet(None, "udpin://127.0.0.1:0", 1, speedup=1.0, seed=5) as fleet:
        st = fleet.status(1)
        area = _area(st.lat_deg, st.lon_deg)
        grid = Grid(area.grid)
        home = Home(st.lat_deg, st.lon_deg, 0.0)
        start = grid.cell_of(st.lat_deg, st.lon_deg)
        assert start is not None and area.walkable[start]
        fence = area_fence_items(area)
        row = [(start[0], c) for c in range(start[1], area.grid.cols)]  # straight east, over the strip
        assert any(area.blocked[c] for c in row)
        across = build_plan(grid, row, alt_m=10.0, speed_m_s=5.0, home=home, fence=fence)
        around = build_plan(grid, [start, *coverage_path(grid.shape, start, walls=area.walls)], alt_m=10.0,
                            speed_m_s=5.0, home=home, fence=fence)
        client = await connect(fleet.gcs_url(), timeout_s=10)
        try:
            await client.upload(list(fence), verify=True)
            with pytest.raises(MissionRejectedError, match="DENIED"):
                await client.upload(list(across.mission), verify=False)
            assert await client.download(0) == []  # the refused mission was not stored
            await client.upload([*around.mission, *around.rally], verify=True)
            assert missions_match(await client.download(0), list(around.mission))
        finally:
            await client.close()
        track = [(st.lat_deg, st.lon_deg), *[(it.lat_deg, it.lon_deg) for it in around.mission
                                             if it.command == Cmd.NAV_WAYPOINT]]
        assert fence_problem(grid, fence, track) is None
        assert fence_problem(grid, fence, [(st.lat_deg, st.lon_deg),
                                           *[(it.lat_deg, it.lon_deg) for it in across.mission
                                             if it.command == Cmd.NAV_WAYPOINT]]) is not None

        async with mavsdk_gcs(fleet, healthy=False) as (_, [system]):
            data = await asyncio.wait_for(GeofenceAsync(system).download_geofence(), 20.0)
        ours = polygon_rings(fence)
        assert len(data.polygons) == len(ours) == 2
        for got, (inclusion, ring) in zip(data.polygons, ours):
            want = FenceType.INCLUSION if inclusion else FenceType.EXCLUSION
            assert got.fence_type == want
            assert [(round(p.latitude_deg, 7), round(p.longitude_deg, 7)) for p in got.points] == \
                [(round(lat, 7), round(lon, 7)) for lat, lon in ring]
        assert len(data.circles) == 1 and data.circles[0].radius == pytest.approx(3.0)
        assert data.circles[0].fence_type == FenceType.EXCLUSION
