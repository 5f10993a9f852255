"""Two and five vehicles behind one socket: each answers only for its own system id."""

from __future__ import annotations

import asyncio
import time

import pytest

from sim_vehicle import SimFleet
from tests.sim_vehicle.conftest import mavsdk_gcs
from tests.sim_vehicle.rawgcs import RawGcs
from tests.waiting import until

pytestmark = [pytest.mark.integration, pytest.mark.anyio, pytest.mark.timeout(60)]


def _raw_items(lat: float, lon: float, n: int):  # type: ignore[no-untyped-def]
    from mavsdk.plugins.mission_raw import MissionItem as RawItem

    return [RawItem(i, 6, 16, 1 if i == 0 else 0, 1, 0.0, 0.5, 0.0, float("nan"), round((lat + 1e-4 * i) * 1e7),
                    round(lon * 1e7), 10.0 + i, 0) for i in range(n)]


@pytest.mark.parametrize("n", [2, 5])
async def test_mavsdk_sees_every_vehicle_and_each_keeps_its_own_mission(n: int) -> None:
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    async with SimFleet(n=n, seed=20 + n, speedup=5.0) as fleet, mavsdk_gcs(fleet, systems=n) as (_, systems):
        ids = [s._system.get_system_id() for s in systems]
        assert ids == list(range(1, n + 1))

        async def upload(system, sid: int) -> list:  # type: ignore[no-untyped-def]
            st = fleet.status(sid)
            raw = MissionRawAsync(system)
            items = _raw_items(st.lat_deg, st.lon_deg, sid + 1)
            await raw.upload_mission(items)
            return [(d.seq, d.x, d.y) for d in await raw.download_mission()], [(i.seq, i.x, i.y) for i in items]

        results = await asyncio.gather(*(upload(s, sid) for s, sid in zip(systems, ids)))
        for sid, (down, up) in zip(ids, results):
            assert down == up
            assert fleet.status(sid).mission_count == sid + 1
        await ActionAsync(systems[-1]).arm()
        assert fleet.status(n).armed and not any(fleet.status(sid).armed for sid in ids[:-1])


async def test_five_vehicles_answer_only_for_themselves_and_to_the_sender() -> None:
    async with SimFleet(n=5, seed=3) as fleet, RawGcs(fleet.address, system_id=246, component_id=191) as gcs:
        for sid in range(1, 6):
            await gcs.wait("HEARTBEAT", system_id=sid, timeout_s=3)
        t0 = time.monotonic()
        gcs.command(3, 512, 148)  # REQUEST_MESSAGE AUTOPILOT_VERSION to vehicle 3 only
        ack = await gcs.wait("COMMAND_ACK", since=t0)
        # The fleet reads one socket in order: once vehicle 3 has answered a second command (a barrier), any
        # other vehicle that took the first one as its own would have answered it too.
        gcs.command(3, 512, 245)  # REQUEST_MESSAGE EXTENDED_SYS_STATE
        await gcs.wait("COMMAND_ACK", since=t0, where=lambda m: m.command == 512 and m is not ack)
        acks = gcs.of("COMMAND_ACK", since=t0)
        assert [a.get_srcSystem() for a in acks] == [3, 3]
        assert (ack.target_system, ack.target_component, ack.result) == (246, 191, 0)
        versions = gcs.of("AUTOPILOT_VERSION", since=t0)
        assert [v.get_srcSystem() for v in versions] == [3]
        # A broadcast read is answered by everyone, each with its own id.
        t1 = time.monotonic()
        gcs.send(gcs.mav.param_request_read_encode(0, 0, b"MAV_SYS_ID", -1))
        await until(lambda: len(gcs.of("PARAM_VALUE", since=t1)) >= 5, "five answers to the broadcast")
        t2 = time.monotonic()
        gcs.command(1, 512, 245)  # a barrier, as above: any extra answer would be in before its ack
        await gcs.wait("COMMAND_ACK", system_id=1, since=t2)
        values = gcs.of("PARAM_VALUE", since=t1)
        import struct
        got = sorted((v.get_srcSystem(), struct.unpack("<i", struct.pack("<f", v.param_value))[0]) for v in values)
        assert got == [(s, s) for s in range(1, 6)]
