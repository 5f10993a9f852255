"""Our client and the MAVSDK backend against MAVSDK's vehicle-side MissionRawServer, an independent
implementation of the vehicle side of the mission protocol, over real loopback sockets; also through a lossy
proxy."""

from __future__ import annotations

import asyncio

import pytest

from mavlink_io import codec
from mavlink_io.client import MavlinkClient, connect
from mavlink_io.items import Cmd, Frame, MissionItem, missions_match
from mavlink_io.mission_protocol import Timeouts
from tests.mavlink_io.conftest import MissionServerPeer
from tests.mavlink_io.lossy_proxy import Faults, LossyProxy

pytestmark = [pytest.mark.integration, pytest.mark.timeout(60)]


def survey(n: int) -> list[MissionItem]:
    items = [MissionItem(seq=0, command=Cmd.NAV_TAKEOFF, current=True, param1=0.0, lat_deg=47.397742,
                         lon_deg=8.545594, alt_m=12.0)]
    items += [MissionItem(seq=i, command=Cmd.NAV_WAYPOINT, frame=Frame.GLOBAL_RELATIVE_ALT_INT, param2=1.5,
                          lat_deg=47.397742 + 3.6e-5 * (i // 9), lon_deg=8.545594 + 5.3e-5 * (i % 9), alt_m=12.0)
              for i in range(1, n - 1)]
    items.append(MissionItem(seq=n - 1, command=Cmd.NAV_RETURN_TO_LAUNCH, frame=Frame.MISSION))
    return items


def server_view(peer: MissionServerPeer) -> list[MissionItem]:
    """What the MAVSDK vehicle says it received, converted from its raw items."""
    assert peer.got.wait(5.0), "MissionRawServer reported no incoming mission"
    return [MissionItem(seq=r.seq, command=r.command, frame=r.frame, current=bool(r.current),
                        autocontinue=bool(r.autocontinue), param1=r.param1, param2=r.param2, param3=r.param3,
                        param4=r.param4, lat_deg=codec.e7_to_deg(r.x), lon_deg=codec.e7_to_deg(r.y), alt_m=r.z,
                        mission_type=r.mission_type) for r in peer.incoming[-1]]


@pytest.mark.parametrize("backend", ["ours", "mavsdk"])
def test_upload_is_received_intact_and_reads_back_equal(mission_raw_server: MissionServerPeer, backend: str) -> None:
    items = survey(40)

    async def go() -> list[MissionItem]:
        client = await connect(f"udpout://127.0.0.1:{mission_raw_server.port}", backend=backend, timeout_s=10)
        try:
            await client.upload(items, verify=True)
            return await client.download()
        finally:
            await client.close()

    downloaded = asyncio.run(go())
    assert missions_match(downloaded, items)
    assert missions_match(server_view(mission_raw_server), items)


def test_a_second_upload_replaces_the_first(mission_raw_server: MissionServerPeer) -> None:
    async def go() -> list[MissionItem]:
        client = await connect(f"udpout://127.0.0.1:{mission_raw_server.port}", timeout_s=10)
        try:
            await client.upload(survey(20))
            await client.upload(survey(7))
            return await client.download()
        finally:
            await client.close()

    assert missions_match(asyncio.run(go()), survey(7))


@pytest.mark.parametrize(("loss", "seed"), [(0.1, 11)])
def test_upload_and_verify_survive_a_lossy_duplicating_reordering_link(mission_raw_server: MissionServerPeer,
                                                                       loss: float, seed: int) -> None:
    """MissionRawServer stores every MISSION_ITEM_INT it receives, duplicates and stragglers included, so the
    link towards it only loses; the link back duplicates and reorders too. (The simulated vehicle's tests use
    every fault in both directions.)"""
    items = survey(30)
    with LossyProxy(("127.0.0.1", mission_raw_server.port), up=Faults(loss=loss),
                    down=Faults(loss=loss, duplicate=0.05, reorder=0.1), rng=seed) as proxy:
        async def go() -> list[MissionItem]:
            client = await connect(f"udpout://127.0.0.1:{proxy.port}", timeout_s=10,
                                   timeouts=Timeouts(step_s=0.6, item_s=0.1))
            assert isinstance(client, MavlinkClient)
            try:
                await client.upload(items, verify=True)
                return await client.download()
            finally:
                await client.close()

        got = asyncio.run(go())
    assert missions_match(got, items)
    assert proxy.stats.dropped > 3 and proxy.stats.duplicated > 0 and proxy.stats.reordered > 0
