"""The link over TCP and serial, against the simulated vehicle in-process: a TCP client that connects before
and after the vehicle is up and rides out its restart, a TCP server that takes a vehicle connecting to it (and a
new connection after it restarts), and a pair of pseudo-terminal "radios" at 57600 baud that split every frame
across reads and add noise."""

from __future__ import annotations

import asyncio
import socket
import termios
from collections.abc import Callable

import pytest

from mavlink_io.client import MavlinkClient, connect
from mavlink_io.items import missions_match
from mavlink_io.link import Link
from mavlink_io.transport import SerialTransport, TcpTransport
from mavlink_io.waypoints import build_plan
from mission.grid import Grid
from mission.scenario import STUDY_GRID
from sim_vehicle import SimFleet
from tests.mavlink_io.pty_radio import PtyRadio

pytestmark = [pytest.mark.integration, pytest.mark.timeout(120)]
GRID = Grid(STUDY_GRID)
PLAN = build_plan(GRID, [(0, 0), (0, 1), (0, 2), (1, 2), (1, 1), (2, 1), (2, 2)], alt_m=10.0, speed_m_s=5.0)


def free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


async def until(cond: Callable[[], bool], what: str, timeout_s: float = 20.0) -> None:
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    while not cond():
        if loop.time() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        await asyncio.sleep(0.02)


async def round_trip(client: MavlinkClient) -> None:
    await client.upload(list(PLAN.mission), verify=True)
    assert missions_match(await client.download(0), list(PLAN.mission))


def test_tcp_client_connects_before_and_after_the_vehicle_is_up_and_after_it_restarts() -> None:
    port = free_tcp_port()

    async def go() -> tuple[int, int]:
        link = await Link.open(f"tcpout://127.0.0.1:{port}", lost_after_s=1.0)
        transport = link.transport
        assert isinstance(transport, TcpTransport)
        transport.retry_s = 0.1
        try:
            await until(lambda: transport.failed_connects >= 2, "refused connects while nobody listens")
            assert not link.vehicles
            async with SimFleet(None, f"tcpin://127.0.0.1:{port}", seed=4) as fleet:
                vehicle = await link.wait_vehicle(1, timeout_s=10)
                client = MavlinkClient(link, vehicle, owns_link=False)
                await round_trip(client)
                assert fleet.vehicle(1).fc.mission  # the vehicle holds it
            # the vehicle's process is gone: the link notices, keeps trying, and takes the next one
            await until(lambda: not transport.connected, "the closed connection")
            refused = transport.failed_connects
            await until(lambda: transport.failed_connects > refused, "a refused reconnect")
            t_restart = asyncio.get_running_loop().time()
            async with SimFleet(None, f"tcpin://127.0.0.1:{port}", seed=5) as fleet:
                await until(lambda: transport.connects == 2 and link.vehicles[1].last_heartbeat_s > t_restart,
                            "a heartbeat from the restarted vehicle")
                client = MavlinkClient(link, link.vehicles[1], owns_link=False)
                await round_trip(client)
            return transport.connects, transport.failed_connects
        finally:
            await link.close()

    connects, failed = asyncio.run(go())
    assert connects == 2 and failed >= 3


def test_tcp_server_takes_a_vehicle_that_connects_and_its_next_connection() -> None:
    async def go() -> int:
        link = await Link.open("tcpin://127.0.0.1:0", lost_after_s=1.0)
        port = link.local_address[1]
        try:
            for seed in (6, 7):  # the second vehicle process connects from another port: its frames are taken
                async with SimFleet(None, f"tcpout://127.0.0.1:{port}", seed=seed):
                    await until(lambda: 1 in link.vehicles and link.vehicles[1].state.value != "lost",
                                "a heartbeat over the accepted connection")
                    await round_trip(MavlinkClient(link, link.vehicles[1], owns_link=False))
                await until(lambda: not link.transport.peers(), "the closed connection")
            return link.refused["spoofed"]
        finally:
            await link.close()

    assert asyncio.run(go()) == 0


def test_serial_radio_pair_at_57600_baud_splits_frames_and_adds_noise() -> None:
    async def go(radio: PtyRadio) -> tuple[int, int]:
        async with SimFleet(None, radio.url(0), seed=8, speedup=20.0) as fleet:
            client = await connect(radio.url(1), timeout_s=15)
            assert isinstance(client, MavlinkClient)
            try:
                assert client.timeouts.window == 4  # a slow radio: few requests in flight
                await round_trip(client)
                await client.upload(list(PLAN.mission), verify=True)
                transport = client.link.transport
                assert isinstance(transport, SerialTransport)
                assert fleet.vehicle(1).fc.mission
                vehicle_side = fleet._transport
                assert isinstance(vehicle_side, SerialTransport)
                return transport.framer.frames, transport.framer.junk_bytes + vehicle_side.framer.junk_bytes
            finally:
                await client.close()

    with PtyRadio(57600, seed=1, noise_every=150) as radio:
        frames, junk = asyncio.run(go(radio))
        assert radio.speeds(0) == (termios.B57600, termios.B57600)
        assert radio.speeds(1) == (termios.B57600, termios.B57600)
        print(f"\nserial: {radio.bytes_relayed} bytes in {radio.pieces} pieces, {radio.noise_bytes} noise bytes; "
              f"ground station cut {frames} frames; both sides skipped {junk} junk bytes")
        assert radio.pieces > frames  # frames did arrive split across reads
        assert radio.noise_bytes > 0 and junk > 0


def test_serial_device_that_cannot_be_opened_is_one_clear_error(tmp_path: object) -> None:
    from mavlink_io.errors import LinkError

    async def go() -> None:
        await Link.open("serial:///dev/mars-no-such-radio:57600")

    with pytest.raises(LinkError, match="cannot open serial:///dev/mars-no-such-radio:57600"):
        asyncio.run(go())

