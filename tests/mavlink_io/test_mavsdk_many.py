"""``MavsdkClient.connect_many``: one MAVSDK instance, one client per vehicle, in the order asked for."""

from __future__ import annotations

import asyncio

import pytest

from mavlink_io.errors import VehicleNotFoundError
from mavlink_io.items import Cmd, Frame, MissionItem, missions_match
from mavlink_io.mavsdk_backend import MavsdkClient
from sim_vehicle import SimFleet

pytestmark = [pytest.mark.integration, pytest.mark.timeout(60)]


def test_connect_many_gives_each_vehicle_its_own_client_and_names_a_missing_one() -> None:
    async def go() -> None:
        async with SimFleet(n=3, seed=4) as fleet:
            mavsdk, clients = await MavsdkClient.connect_many(fleet.gcs_url(), [3, 1], timeout_s=15)
            try:
                assert [c.system_id for c in clients] == [3, 1]
                lat, lon = fleet.status(3).lat_deg, fleet.status(3).lon_deg
                mission = _mission(lat, lon)
                await clients[0].upload(mission, verify=True)
                assert missions_match(await clients[0].download(), mission)
                assert await clients[1].download() == []  # vehicle 1 was not touched
                assert fleet.vehicles[1].server.items() == [] and len(fleet.vehicles[3].server.items()) == 3
            finally:
                mavsdk.destroy()
            with pytest.raises(VehicleNotFoundError, match="vehicle 7 within 1.0 s") as info:
                await MavsdkClient.connect_many(fleet.gcs_url(), [1, 7], timeout_s=1.0)
            assert info.value.system_id == 7

    asyncio.run(go())


def _mission(lat: float, lon: float) -> list[MissionItem]:
    return [MissionItem(seq=0, command=Cmd.NAV_TAKEOFF, current=True, lat_deg=lat, lon_deg=lon, alt_m=10.0),
            MissionItem(seq=1, command=Cmd.NAV_WAYPOINT, lat_deg=lat + 1e-4, lon_deg=lon, alt_m=12.0),
            MissionItem(seq=2, command=Cmd.NAV_RETURN_TO_LAUNCH, frame=Frame.MISSION)]
