"""Our client (and the MAVSDK backend) against the simulated vehicle in-process, over real loopback sockets:
every mission type, both flavours, a flight to the end with telemetry events, several vehicles on one port,
link loss and recovery, and a lossy, duplicating, reordering link."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator

import pytest

from mavlink_io.client import MavlinkClient, VehicleClient, connect
from mavlink_io.items import MissionItem, missions_match
from mavlink_io.link import Link, LinkState
from mavlink_io.mission_protocol import Timeouts
from mavlink_io.telemetry import TelemetryIn, events
from mavlink_io.waypoints import build_plan
from mission.events import DroneMoved, ItemReached, Reading
from mission.grid import Grid
from mission.scenario import STUDY_GRID
from sim_vehicle import LinkFaults, SimFleet
from tests.mavlink_io.lossy_proxy import LossyProxy
from tests.mavlink_io.test_against_mavsdk import survey
from tests.waiting import until

pytestmark = [pytest.mark.integration, pytest.mark.timeout(90)]
GRID = Grid(STUDY_GRID)


def plan(flavour: str = "px4"):  # type: ignore[no-untyped-def]
    return build_plan(GRID, [(0, 0), (0, 1), (0, 2), (1, 2), (1, 1)], alt_m=10.0, speed_m_s=5.0, flavour=flavour)


@contextlib.asynccontextmanager
async def sim_client(flavour: str = "px4", *, speedup: float = 1.0, n: int = 1,
                     backend: str = "ours") -> AsyncIterator[tuple[SimFleet, VehicleClient]]:
    async with SimFleet(None, "udpin://127.0.0.1:0", n, speedup=speedup, flavour=flavour, seed=3) as fleet:
        client = await connect(fleet.gcs_url(), backend=backend, timeout_s=10)
        try:
            yield fleet, client
        finally:
            await client.close()


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
def test_mission_fence_and_rally_round_trip(flavour: str) -> None:
    p = plan(flavour)

    async def go() -> tuple[list[MissionItem], list[MissionItem], list[MissionItem]]:
        async with sim_client(flavour) as (_fleet, client):
            await client.upload([*p.mission, *p.fence, *p.rally], verify=True)
            return await client.download(0), await client.download(1), await client.download(2)

    mission, fence, rally = asyncio.run(go())
    assert missions_match(fence, list(p.fence)) and missions_match(rally, list(p.rally))
    if flavour == "ardupilot":  # seq 0 is the home the vehicle keeps
        assert missions_match(mission[1:], list(p.mission)[1:])
    else:
        assert missions_match(mission, list(p.mission))


def test_clear_empties_every_type() -> None:
    p = plan()

    async def go() -> list[int]:
        async with sim_client() as (_fleet, client):
            await client.upload([*p.mission, *p.fence])
            await client.clear()
            return [len(await client.download(t)) for t in (0, 1, 2)]

    assert asyncio.run(go()) == [0, 0, 0]


def test_fly_to_the_end_with_telemetry_events() -> None:
    p = plan()

    async def go() -> tuple[list[object], list[object], int]:
        async with sim_client(speedup=20.0) as (fleet, client):
            assert isinstance(client, MavlinkClient)
            got: list[object] = []
            stream = client.telemetry(GRID)

            async def collect() -> None:
                async for ev in stream:
                    got.append(ev)

            task = asyncio.create_task(collect())
            await client.upload(list(p.mission))
            await client.arm()
            await client.takeoff(10.0)
            await client.start_mission()
            progress = []
            async for prog in client.mission_progress():
                progress.append(prog)
                if prog.complete:
                    break
            # every reading the vehicle sent is acknowledged (the last acks may still be on their way)
            await until(lambda: len(fleet.vehicle(1).detections) == 0, "every detection acknowledged")
            unacked = len(fleet.vehicle(1).detections)
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
            return got, progress, unacked

    got, progress, unacked = asyncio.run(asyncio.wait_for(go(), 60))
    assert unacked == 0
    reached = [e.seq for e in got if isinstance(e, ItemReached)]
    cells = [(e.row, e.col) for e in got if isinstance(e, DroneMoved)]
    readings = [e for e in got if isinstance(e, Reading)]
    assert progress[-1].complete
    assert reached == sorted(set(reached)) and len(reached) >= 5
    # the vehicle reads every cell it enters (its sensor runs in each physics step); the position telemetry is
    # sampled, so on a loaded machine it may jump over a cell: each cell it reports was read
    read = {(r.row, r.col) for r in readings}
    assert {(0, 1), (0, 2), (1, 2), (1, 1)} <= read
    assert cells and set(cells) <= read | {(0, 0)}
    assert readings and len({(r.system_id, r.seq) for r in readings}) == len(readings)  # no duplicates
    assert all(r.source == "mavlink" and 0 <= r.row < 5 and 0 <= r.col < 9 for r in readings)


def test_several_vehicles_on_one_port_each_get_their_own_mission() -> None:
    async def go() -> dict[int, list[MissionItem]]:
        async with SimFleet(None, "udpin://127.0.0.1:0", 3, seed=4) as fleet:
            link = await Link.open(fleet.gcs_url())
            try:
                vehicles = [await link.wait_vehicle(s, timeout_s=5) for s in (1, 2, 3)]
                clients = [MavlinkClient(link, v, owns_link=False) for v in vehicles]
                await asyncio.gather(*(c.upload(survey(10 + 5 * c.system_id)) for c in clients))
                out = {c.system_id: await c.download() for c in clients}
                for c in clients:
                    await c.close()
                return out
            finally:
                await link.close()

    got = asyncio.run(go())
    assert {s: len(m) for s, m in got.items()} == {1: 15, 2: 20, 3: 25}
    assert all(missions_match(m, survey(10 + 5 * s)) for s, m in got.items())


def test_link_state_goes_lost_and_reconnected() -> None:
    async def go() -> list[tuple[int, LinkState]]:
        async with SimFleet(None, "udpin://127.0.0.1:0", 2, seed=5) as fleet:
            link = await Link.open(fleet.gcs_url(), lost_after_s=1.5)
            seen: list[tuple[int, LinkState]] = []
            link.on_state_change(lambda s, st, _t: seen.append((s, st)))
            try:
                await link.wait_vehicle(1, timeout_s=5)
                await link.wait_vehicle(2, timeout_s=5)
                fleet.set_link_outage(1, True, duration_s=2.5)
                for _ in range(60):
                    await asyncio.sleep(0.1)
                    if (1, LinkState.RECONNECTED) in seen:
                        break
                return seen
            finally:
                await link.close()

    seen = asyncio.run(go())
    ones = [st for s, st in seen if s == 1]
    assert ones == [LinkState.CONNECTED, LinkState.LOST, LinkState.RECONNECTED]
    assert [st for s, st in seen if s == 2] == [LinkState.CONNECTED]  # the other vehicle kept its link


def test_telemetry_stream_reports_link_state_events() -> None:
    async def go() -> list[str]:
        async with SimFleet(None, "udpin://127.0.0.1:0", 1, seed=6) as fleet:
            link = await Link.open(fleet.gcs_url(), lost_after_s=1.5)
            stream = events(link, TelemetryIn(link.codec.mav), system_id=1)
            states: list[str] = []
            try:
                async def read() -> None:
                    async for ev in stream:
                        if type(ev).__name__ == "LinkStateChanged":
                            states.append(ev.state)  # type: ignore[union-attr]
                            if len(states) == 3:
                                return
                task = asyncio.create_task(read())
                await link.wait_vehicle(1, timeout_s=5)
                fleet.set_link_outage(1, True, duration_s=2.0)
                await asyncio.wait_for(task, 10)
                return states
            finally:
                await stream.aclose()
                await link.close()

    assert asyncio.run(go()) == ["connected", "lost", "reconnected"]


def test_upload_verify_through_the_lossy_proxy_with_every_fault_both_ways() -> None:
    seed = 21
    items = survey(80)

    async def go(proxy_port: int) -> list[MissionItem]:
        client = await connect(f"udpout://127.0.0.1:{proxy_port}", timeout_s=10)
        try:
            await client.upload(items, verify=True)
            return await client.download()
        finally:
            await client.close()

    async def main() -> tuple[list[MissionItem], object]:
        async with SimFleet(None, "udpin://127.0.0.1:0", 1, seed=seed) as fleet:
            with LossyProxy(("127.0.0.1", fleet.port), loss=0.1, duplicate=0.1, reorder=0.2, rng=seed) as proxy:
                return await go(proxy.port), proxy.stats

    got, stats = asyncio.run(main())
    assert missions_match(got, items)
    assert stats.dropped > 10 and stats.duplicated > 10 and stats.reordered > 10  # type: ignore[attr-defined]


def test_sim_side_faults_too() -> None:
    items = survey(50)

    async def go() -> list[MissionItem]:
        faults = LinkFaults(loss=0.15, duplicate=0.1, reorder=0.1)
        async with SimFleet(None, "udpin://127.0.0.1:0", 1, seed=8, faults=faults) as fleet:
            client = await connect(fleet.gcs_url(), timeout_s=10, timeouts=Timeouts(item_s=0.15))
            try:
                await client.upload(items)
                return await client.download()
            finally:
                await client.close()

    assert missions_match(asyncio.run(go()), items)


def test_mavsdk_backend_against_the_sim() -> None:
    p = plan()

    async def go() -> list[MissionItem]:
        async with sim_client(backend="mavsdk") as (_fleet, client):
            await client.upload(list(p.mission), verify=True)
            await client.arm()
            return await client.download()

    assert missions_match(asyncio.run(go()), list(p.mission))
