"""Against a real TAK server: OpenTAKServer 1.7.13 started by the fixture on 127.0.0.1 (``make test-tak-server``).

``mars demo --tak`` publishes a simulated mission through the server and a pytak team member receives the
drone moving, the route and pin each turn and the alerts; the member's own position reports move the person.
"""

from __future__ import annotations

import asyncio
import os
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from api.service import MissionService
from api.tak import PublishOptions, TakEndpoint, TakOptions, attach
from mission import MissionConfig, PersonMoved
from tests.tak import ots
from tests.tak.member import Member
from tests.tak.pictures import GRID
from tests.tak.serve_proc import ROOT

pytestmark = [pytest.mark.anyio, pytest.mark.integration]


# one fresh server per test: after the demo test, the same server instance relayed nothing to the next test's
# bridge (both tests pass alone; cause not found, see docs/tak.md)
@pytest.fixture
def tak_server() -> Iterator[ots.OpenTakServer]:
    why = ots.missing()
    if why is not None:
        pytest.skip(why)
    with ots.open_tak_server(Path(os.environ["MARS_OTS_VENV"])) as server:
        yield server


async def test_mars_demo_through_opentakserver(tak_server: ots.OpenTakServer) -> None:
    url = f"tcp://127.0.0.1:{tak_server.cot_port}"
    async with Member(url) as member:
        env = {k: v for k, v in os.environ.items() if not k.startswith("MARS_")}
        demo = await asyncio.create_subprocess_exec(
            sys.executable, "-m", "mars", "demo", "--once", "--port", "0", "--max-turns", "30", "--speedup", "50",
            "--tak", url, cwd=ROOT, env=env, stdout=asyncio.subprocess.DEVNULL, stderr=asyncio.subprocess.DEVNULL)
        async with asyncio.timeout(300):
            assert await demo.wait() == 0
        drone_at = {(c.lat_deg, c.lon_deg) for _, c in member.events if c.type == "a-f-A-M-H-Q"}
        turns = {c.xml_detail.split("<remarks>turn ")[1].split(":")[0] for _, c in member.events if c.type == "b-m-r"}
        pins = {(c.lat_deg, c.lon_deg) for _, c in member.events if c.uid.endswith(".pin")}
        chats = [c for _, c in member.events if c.type == "b-t-f"]
        assert len(drone_at) >= 3, "the drone moved"
        assert len(turns) >= 5, "the route was re-sent turn after turn"
        assert len(pins) >= 2, "the pin moved"
        assert chats and "MARS " in chats[0].xml_detail, "alerts arrived as GeoChat"


async def test_member_position_moves_the_person_through_opentakserver(
        tak_server: ots.OpenTakServer, tmp_path: Path) -> None:
    from mission import EventStore

    store = EventStore(tmp_path / "m.db")
    service = MissionService(store)
    await service.start()
    url = f"tcp://127.0.0.1:{tak_server.cot_port}"
    try:
        runtime = await service.create(MissionConfig(mission_id="ots", grid=GRID, pacing="live",
                                                     tak_person_callsign="Walker"))
        options = TakOptions(endpoints=[TakEndpoint.parse(url)], backoff_s=0.2, max_backoff_s=1.0,
                             publish=PublishOptions(sender_uid="MARS-person-test"))
        async with attach(service, options), Member(url, uid="ANDROID-w", callsign="Walker") as member:
            await member.wait_for(lambda c: c.uid == "mars.ots.route")  # the server relays to the member
            target = runtime.centres.cell((1, 2))
            async with asyncio.timeout(60):
                while runtime.state.person != (1, 2):  # a report may be dropped: report again until it lands
                    await member.report(target["lat_deg"], target["lon_deg"])
                    await asyncio.sleep(1.0)
        moves = [(e.row, e.col) for _, e in store.events("ots") if isinstance(e, PersonMoved)]
        assert moves == [(1, 0), (1, 1), (1, 2)]
    finally:
        await service.stop()
        store.close()
