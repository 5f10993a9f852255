"""The bridge against the relay (real sockets on loopback) and a pytak team member."""

from __future__ import annotations

import asyncio
import logging
import socket
import ssl
import struct
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from api.service import MissionRuntime, MissionService
from api.tak import TakEndpoint, TakOptions, attach
from api.tak.bridge import TakBridge
from api.tak.cot import Cot, to_xml
from api.tak.link import LinkState
from bench._tak_relay import TakRelay
from mission import MissionConfig, PersonMoved, Reading, Scenario
from tests.tak.certs import make_pki
from tests.tak.member import Member
from tests.tak.parse_cases import HOSTILE_FRAMES
from tests.tak.pictures import GRID

pytestmark = [pytest.mark.anyio, pytest.mark.integration]


async def until(cond: Callable[[], bool], timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise TimeoutError("condition not met")
        await asyncio.sleep(0.02)


def options(*urls: str, **kw: Any) -> TakOptions:
    ep = {k: kw.pop(k) for k in ("proto", "cert", "key", "ca", "multicast_if") if k in kw}
    return TakOptions(endpoints=[TakEndpoint.parse(u, **ep) for u in urls], backoff_s=0.1, max_backoff_s=0.5, **kw)


def scenario() -> Scenario:
    return Scenario(grid=GRID, targets=((2, 3), (4, 1)), person_start=(0, 0), drone_starts=((4, 8),))


async def simulated(service: MissionService, mission_id: str = "m1", **config: Any) -> MissionRuntime:
    return await service.create(MissionConfig.for_scenario(mission_id, scenario(), **config))


def mine(mission_id: str, what: str) -> Callable[[Cot], bool]:
    return lambda c: c.uid == f"mars.{mission_id}.{what}"


async def connected(bridge: TakBridge) -> None:
    await until(lambda: all(link.state is LinkState.CONNECTED for link in bridge.links))


async def test_team_member_sees_drone_route_pin_and_alerts(service: MissionService) -> None:
    async with TakRelay() as relay, Member(f"tcp://127.0.0.1:{relay.port}") as member:
        runtime = await simulated(service)
        async with attach(service, options(f"tcp://127.0.0.1:{relay.port}")) as bridge:
            await connected(bridge)
            drone = await member.wait_for(mine("m1", "drone.1"))
            assert drone.type == "a-f-A-M-H-Q" and drone.hae_m == GRID.origin_alt_m + runtime.config.survey_alt_m
            route = await member.wait_for(mine("m1", "route"))
            assert route.type == "b-m-r" and "turn 0:" in route.xml_detail
            await member.wait_for(mine("m1", "pin"))
            await member.wait_for(mine("m1", "grid"))
            person = await member.wait_for(mine("m1", "person"))
            assert person.type == "a-f-G-U-C"
            # a turn: the drone flies its leg, the route is re-sent with the new turn's explanation
            mark = len(member.events)
            await runtime.person_action(runtime.recommended() or "E")
            moved = await member.wait_for(lambda c: c.uid == "mars.m1.route" and "turn 1:" in c.xml_detail, after=mark)
            assert moved.stale_s > moved.time_s
            drone_now = runtime.centres.cell(runtime.state.drones[1])
            await member.wait_for(lambda c: c.uid == "mars.m1.drone.1" and (c.lat_deg, c.lon_deg) == (
                drone_now["lat_deg"], drone_now["lon_deg"]), after=mark)
            # readings that make a likely target of a cell no drone has read yet: an alert as GeoChat and a point
            pmf = runtime.state.pmf()
            unread = np.isclose(pmf, 2 / GRID.n_cells) & ~runtime.state.belief.resolved  # still at the prior
            r, c = (int(v) for v in np.argwhere(unread)[-1])
            await runtime.submit([Reading(time.time(), r, c, True, source="http") for _ in range(3)])
            chat = await member.wait_for(lambda c: c.type == "b-t-f")
            assert f"likely target at cell ({r}, {c})" in chat.xml_detail
            await member.wait_for(mine("m1", f"alert.likely_target.{r}.{c}"))
            # heatmap cells
            heat = await member.wait_for(mine("m1", f"heat.{r}.{c}"))
            assert "fillColor" in heat.xml_detail
            health = bridge.status()
            assert health["links"][0]["state"] == "connected" and health["links"][0]["sent"] > 0
    assert relay.stats()["dropped_early"] == 0  # the bridge sent nothing in the first half second


async def test_the_relay_never_serves_a_client_that_spoke_in_its_first_half_second() -> None:
    """The relay keeps OpenTAKServer's behaviour (so the bridge's tests would catch a bridge that spoke early)."""
    async with TakRelay() as relay:
        _, writer = await asyncio.open_connection("127.0.0.1", relay.port)
        now = time.time()
        early = Cot(uid="early", type="a-f-G-U-C", lat_deg=1, lon_deg=1, time_s=now, stale_s=now + 60, callsign="E",
                    group_name="Cyan", group_role="Team Member")
        writer.write(to_xml(early))
        await writer.drain()
        async with Member(f"tcp://127.0.0.1:{relay.port}") as member:
            await until(lambda: member.uid in relay.known())
            writer.write(to_xml(early.restamped(time.time(), 60)))
            await writer.drain()
            await member.report(1.0, 1.0)
            await until(lambda: relay.dropped_early == 1 and relay.relayed == 0 and len(relay.clients) == 2)
            assert "early" not in relay.known()
        writer.close()


async def test_a_mission_may_opt_out(service: MissionService) -> None:
    async with TakRelay() as relay, Member(f"tcp://127.0.0.1:{relay.port}") as member:
        await simulated(service, "quiet", tak_publish=False)
        await simulated(service, "loud")
        async with attach(service, options(f"tcp://127.0.0.1:{relay.port}")):
            await member.wait_for(mine("loud", "route"))
            await member.wait_for(mine("loud", "drone.1"))
    assert not any(uid.startswith("mars.quiet.") for uid in member.uids())


async def test_position_reports_move_the_person_cell_by_cell(service: MissionService) -> None:
    async with TakRelay() as relay, Member(f"tcp://127.0.0.1:{relay.port}", uid="ANDROID-walker") as member:
        runtime = await service.create(MissionConfig(mission_id="walk", grid=GRID, pacing="live", person_start=(0, 0),
                                                     tak_person_uid="ANDROID-walker"))
        async with attach(service, options(f"tcp://127.0.0.1:{relay.port}")) as bridge:
            await connected(bridge)
            await until(lambda: member.uid in relay.known())
            lat, lon = runtime.centres.cell((2, 3))["lat_deg"], runtime.centres.cell((2, 3))["lon_deg"]
            await member.report(lat, lon)
            await until(lambda: runtime.state.person == (2, 3))
            moves = [e for _, e in service.store.events("walk") if isinstance(e, PersonMoved)]
            assert [(m.row, m.col) for m in moves] == [(1, 0), (2, 0), (2, 1), (2, 2), (2, 3)]
            await member.wait_for(mine("walk", "route"))
            assert "mars.walk.person" not in member.uids()  # the person is a TAK user: MARS does not draw them
            await member.report(0.0, 0.0)  # off the grid: counted, the person stays
            await until(lambda: bridge.counters["refused_off_grid"] == 1)
            assert runtime.state.person == (2, 3)


def marker(uid: str, lat: float, lon: float, kind: str = "a-h-G") -> bytes:
    now = time.time()
    return to_xml(Cot(uid=uid, type=kind, how="h-g-i-g-o", lat_deg=lat, lon_deg=lon, time_s=now, stale_s=now + 600,
                      callsign="suspicious"))


async def test_a_marker_in_the_grid_is_a_detection(service: MissionService) -> None:
    async with TakRelay() as relay, Member(f"tcp://127.0.0.1:{relay.port}") as member:
        runtime = await service.create(MissionConfig(mission_id="mk", grid=GRID))
        async with attach(service, options(f"tcp://127.0.0.1:{relay.port}")) as bridge:
            await connected(bridge)
            await until(lambda: member.uid in relay.known())
            where = runtime.centres.cell((3, 4))
            await member.send(marker("mk-1", where["lat_deg"], where["lon_deg"]))
            await until(lambda: bridge.counters["detections"] == 1)
            readings = [e for _, e in service.store.events("mk") if isinstance(e, Reading)]
            assert [(r.row, r.col, r.present, r.source) for r in readings] == [(3, 4, True, "tak")]
            await member.send(marker("mk-1", where["lat_deg"], where["lon_deg"]))  # re-sent: the same marker
            now = time.time()
            await member.send(to_xml(Cot(uid="del-1", type="t-x-d-d", lat_deg=0, lon_deg=0, time_s=now, stale_s=now + 5,
                                         xml_detail='<link uid="mk-1" relation="none" type="a-h-G" />')))
            await member.send(marker("mk-2", 10.0, 10.0))  # off the grid
            await member.send(marker("other", where["lat_deg"], where["lon_deg"], kind="a-f-G"))  # not a marker type
            await until(lambda: bridge.counters["received"] >= 5)
            assert bridge.counters["ignored_marker_update"] == 1 and bridge.counters["ignored_deletion"] == 1
            assert bridge.counters["refused_off_grid"] == 1 and bridge.counters["detections"] == 1
            assert len([e for _, e in service.store.events("mk") if isinstance(e, Reading)]) == 1


async def test_hostile_cot_changes_nothing_and_is_logged_once_per_burst(
        service: MissionService, caplog: pytest.LogCaptureFixture) -> None:
    async with TakRelay() as relay, Member(f"tcp://127.0.0.1:{relay.port}") as member:
        runtime = await service.create(MissionConfig(mission_id="h", grid=GRID))
        async with attach(service, options(f"tcp://127.0.0.1:{relay.port}")) as bridge:
            await connected(bridge)
            await until(lambda: member.uid in relay.known())
            before = service.store.events("h")
            with caplog.at_level(logging.WARNING, logger="api.tak.bridge"):
                for frame in HOSTILE_FRAMES:  # the relay passes on what it cannot parse? no: send them directly
                    await bridge_input(bridge, frame)
                await until(lambda: sum(v for k, v in bridge.counters.items() if k.startswith("refused")) >= len(
                    HOSTILE_FRAMES))
            assert service.store.events("h") == before and runtime.state.person == (0, 0)
            assert len([r for r in caplog.records if "TAK input refused" in r.getMessage()]) == 1
            assert bridge.counters["refused_hostile"] >= 2 and bridge.counters["refused_malformed"] >= 5


async def bridge_input(bridge: TakBridge, frame: bytes) -> None:
    """``frame`` as the bridge's link reads it from the wire."""
    await bridge.links[0]._frame(frame)


async def test_link_drop_mid_mission_reconnects_and_resends(service: MissionService) -> None:
    async with TakRelay() as relay:
        runtime = await simulated(service)
        async with attach(service, options(f"tcp://127.0.0.1:{relay.port}")) as bridge:
            await connected(bridge)
            assert relay.kick_all() >= 1
            await until(lambda: bridge.links[0].connects == 2 and bridge.links[0].state is LinkState.CONNECTED)
            await runtime.person_action(runtime.recommended() or "E")  # the mission went on meanwhile
            assert runtime.state.moves + runtime.state.acts == 1
            relay.kick_all()
            await runtime.person_action(runtime.recommended() or "E")  # while the link is down
            async with Member(f"tcp://127.0.0.1:{relay.port}") as member:
                await until(lambda: bridge.links[0].connects >= 3 and bridge.links[0].state is LinkState.CONNECTED)
                route = await member.wait_for(lambda c: c.uid == "mars.m1.route" and "turn 2:" in c.xml_detail)
                assert route.type == "b-m-r"
                await member.wait_for(mine("m1", "drone.1"))  # the whole picture again, not only what changed


async def test_protobuf_negotiated_and_forced(service: MissionService) -> None:
    async with TakRelay(offer_proto=True) as relay, Member(f"tcp://127.0.0.1:{relay.port}") as member:
        await simulated(service)
        async with attach(service, options(f"tcp://127.0.0.1:{relay.port}")) as bridge:
            await until(lambda: bridge.links[0].proto == 1)
            await member.wait_for(mine("m1", "route"))  # relayed to the XML client as XML
    async with (TakRelay() as relay, Member(f"tcp://127.0.0.1:{relay.port}") as member,
                attach(service, options(f"tcp://127.0.0.1:{relay.port}", proto="1")) as bridge):
        assert bridge.links[0].proto == 1
        await member.wait_for(mine("m1", "drone.1"))
        assert any(c.proto == 1 for c in relay.clients)


async def test_udp_unicast(service: MissionService) -> None:
    loop = asyncio.get_running_loop()
    got: asyncio.Queue[bytes] = asyncio.Queue()

    class Sink(asyncio.DatagramProtocol):
        def datagram_received(self, data: bytes, addr: Any) -> None:
            got.put_nowait(data)

    transport, _ = await loop.create_datagram_endpoint(Sink, local_addr=("127.0.0.1", 0))
    port = transport.get_extra_info("sockname")[1]
    try:
        await simulated(service)
        async with attach(service, options(f"udp://127.0.0.1:{port}")):
            uids = set()
            while "mars.m1.route" not in uids:
                uids.add(parse_uid(await asyncio.wait_for(got.get(), 20)))
    finally:
        transport.close()


def parse_uid(data: bytes) -> str:
    from api.tak.parse import parse_frame

    return parse_frame(data).uid


async def test_a_stalled_server_never_holds_the_mission_up(service: MissionService) -> None:
    """A peer that accepts and never reads: the outbox stays bounded, turns go on."""
    peers: list[asyncio.StreamWriter] = []

    async def accept(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        peers.append(writer)

    server = await asyncio.start_server(accept, "127.0.0.1", 0)
    port = server.sockets[0].getsockname()[1]
    try:
        runtime = await simulated(service)
        async with attach(service, options(f"tcp://127.0.0.1:{port}", outbox_size=16)) as bridge:
            await until(lambda: bridge.links[0].state is LinkState.CONNECTED)
            for _ in range(12):
                if runtime.state.ended:
                    break
                await runtime.person_action(runtime.recommended() or "E")
            assert len(bridge.links[0].outbox) <= 16
    finally:
        for peer in peers:
            peer.transport.abort()
        server.close()
        await server.wait_closed()


async def test_udp_multicast_mesh_both_ways(service: MissionService) -> None:
    """ATAK's mesh without a server: SA multicast, here on the loopback interface."""
    group = "239.2.3.1"
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((group, 0))
    port = sock.getsockname()[1]
    sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                    struct.pack("4s4s", socket.inet_aton(group), socket.inet_aton("127.0.0.1")))
    sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton("127.0.0.1"))
    sock.setblocking(False)
    loop = asyncio.get_running_loop()
    try:
        runtime = await service.create(MissionConfig(mission_id="mesh", grid=GRID))
        async with attach(service, options(f"udp+multicast://{group}:{port}", multicast_if="127.0.0.1")) as bridge:
            uids: set[str] = set()
            async with asyncio.timeout(60):
                while "mars.mesh.route" not in uids:
                    uids.add(parse_uid(await loop.sock_recv(sock, 65536)))
            where = runtime.centres.cell((1, 1))
            sock.sendto(marker("mesh-1", where["lat_deg"], where["lon_deg"]), (group, port))
            await until(lambda: bridge.counters["detections"] == 1)
    finally:
        sock.close()


async def test_tls_with_a_client_certificate(service: MissionService, tmp_path: Path) -> None:
    """tls:// with the client certificate a TAK server issued; a server that requires one."""
    pki = make_pki(tmp_path)
    ctx = ssl.create_default_context(ssl.Purpose.CLIENT_AUTH, cafile=str(pki["ca"]))
    ctx.load_cert_chain(pki["server_cert"], pki["server_key"])
    ctx.verify_mode = ssl.CERT_REQUIRED
    async with TakRelay(ssl_context=ctx) as relay:
        await simulated(service)
        url = f"tls://127.0.0.1:{relay.port}"
        tls = {"cert": str(pki["client_cert"]), "key": str(pki["client_key"]), "ca": str(pki["ca"])}
        async with attach(service, options(url, **tls)) as bridge:
            await connected(bridge)
            await until(lambda: len(relay.known()) == 1)  # its SA came through the TLS session
        async with attach(service, options(url, cert=str(pki["server_cert"]), key=str(pki["server_key"]))) as bad:
            await until(lambda: bad.links[0].last_error is not None)  # a server it cannot verify: no link
            assert bad.links[0].state is not LinkState.CONNECTED
