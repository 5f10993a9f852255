"""The link: the link-state machine without sockets, then heartbeat, discovery, target filtering and
addressing over real loopback sockets with hand-driven vehicles (plain UDP sockets packing our dialect)."""

from __future__ import annotations

import asyncio
import itertools
import socket
import struct
import time

import pytest

from mavlink_io.codec import Codec
from mavlink_io.dialect import mars as mavlink
from mavlink_io.errors import LinkError, VehicleNotFoundError
from mavlink_io.link import Link, LinkMonitor, LinkState
from tests.waiting import until

SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)  # the Linux value: not every Python build exports it


def test_link_state_machine() -> None:
    mon = LinkMonitor(lost_after_s=3.0)
    assert mon.heartbeat(1, ("127.0.0.1", 1), 0.0) == [(1, LinkState.CONNECTED)]
    assert mon.heartbeat(1, ("127.0.0.1", 1), 1.0) == []
    assert mon.tick(3.9) == []
    assert mon.tick(4.1) == [(1, LinkState.LOST)]
    assert mon.tick(9.0) == []  # lost once, not again
    assert mon.heartbeat(1, ("127.0.0.1", 2), 9.5) == [(1, LinkState.RECONNECTED)]
    assert mon.vehicles[1].address == ("127.0.0.1", 2)  # follows the vehicle to its new address
    assert mon.tick(13.0) == [(1, LinkState.LOST)]
    with pytest.raises(RuntimeError, match="expected one of \\['reconnected'\\], got connected"):
        mon.vehicles[1].transition(LinkState.CONNECTED)


def _drain(queue: asyncio.Queue[mavlink.MAVLink_message]) -> list[mavlink.MAVLink_message]:
    out = []
    while not queue.empty():
        out.append(queue.get_nowait())
    return out


class RawVehicle:
    """A vehicle that is just a UDP socket: sends what the test packs, collects what it receives."""

    def __init__(self, system_id: int, *, vehicle_type: int = mavlink.MAV_TYPE_QUADROTOR, component_id: int = 1) -> None:
        self.codec = Codec(system_id, component_id)
        self.vehicle_type = vehicle_type
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)

    def send(self, msg: mavlink.MAVLink_message, addr: tuple[str, int]) -> None:
        self.sock.sendto(self.codec.pack(msg), addr)

    def heartbeat(self, addr: tuple[str, int]) -> None:
        self.send(self.codec.mav.heartbeat_encode(self.vehicle_type, mavlink.MAV_AUTOPILOT_PX4, 0, 0, 4), addr)

    def received(self) -> list[mavlink.MAVLink_message]:
        out = []
        while True:
            try:
                data, _ = self.sock.recvfrom(65535)
            except BlockingIOError:
                return out
            out += Codec.parse(data)

    def received_stamped(self) -> list[tuple[float, mavlink.MAVLink_message]]:
        """What arrived, each with the kernel's receive time (``SO_TIMESTAMPNS``; only differences are used)."""
        out = []
        while True:
            try:
                data, anc, _, _ = self.sock.recvmsg(65535, 64)
            except BlockingIOError:
                return out
            stamp = next((float(sec) + nsec * 1e-9 for level, kind, payload in anc
                          if level == socket.SOL_SOCKET and kind == SO_TIMESTAMPNS
                          for sec, nsec in [struct.unpack("qq", payload[:16])]), time.time())
            out += [(stamp, m) for m in Codec.parse(data)]

    def close(self) -> None:
        self.sock.close()


@pytest.mark.integration
def test_heartbeat_identity_and_period() -> None:
    """The link heartbeats as system 250 / component 190, a GCS, one per ``heartbeat_period_s`` and no faster.

    Waits for three heartbeats (a deadline, not a counting window). The sender sleeps a whole period between two,
    so a loaded machine can only stretch the spacing: the kernel's receive times are checked against a lower
    bound only (a burst of heartbeats fails; a slow machine does not)."""
    peer = RawVehicle(1)
    peer.sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)

    async def go() -> tuple[float, list[tuple[float, mavlink.MAVLink_message]]]:
        link = await Link.open(f"udpout://127.0.0.1:{peer.sock.getsockname()[1]}")
        hbs: list[tuple[float, mavlink.MAVLink_message]] = []

        def collect() -> bool:
            hbs.extend((t, m) for t, m in peer.received_stamped() if m.get_type() == "HEARTBEAT")
            return len(hbs) >= 3
        try:
            await until(collect, "three heartbeats")
        finally:
            await link.close()
        return link.heartbeat_period_s, hbs

    period, hbs = asyncio.run(go())
    peer.close()
    assert period == 1.0
    assert all((m.get_srcSystem(), m.get_srcComponent(), m.type) == (250, 190, mavlink.MAV_TYPE_GCS) for _, m in hbs)
    gaps = [b[0] - a[0] for a, b in itertools.pairwise(hbs[:3])]
    assert all(g > 0.9 * period for g in gaps), gaps


@pytest.mark.integration
def test_discovery_filtering_and_addressing_with_two_vehicles_on_one_port() -> None:
    v1, v2 = RawVehicle(1), RawVehicle(2)
    gcs_like = RawVehicle(9, vehicle_type=mavlink.MAV_TYPE_GCS)
    camera = RawVehicle(5, component_id=100)

    async def go() -> tuple[list[int], list[str], list[str], list[str]]:
        link = await Link.open("udpin://127.0.0.1:0")
        addr = ("127.0.0.1", link.local_address[1])
        try:
            with pytest.raises(VehicleNotFoundError, match="vehicle 1 within 0.2 s"):
                await link.wait_vehicle(1, timeout_s=0.2)
            with pytest.raises(LinkError, match="no address known for vehicle 2"):
                link.send(link.codec.mav.command_long_encode(2, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
            for v in (v1, v2, gcs_like, camera):
                v.heartbeat(addr)
            await link.wait_vehicle(2, timeout_s=2)
            await link.wait_vehicle(1, timeout_s=2)
            sub = link.subscribe(None, {"COMMAND_ACK"})
            for target in (250, 99, 0):
                v1.send(v1.codec.mav.command_ack_encode(400, 0, 0, 0, target, 0), addr)
            v1.send(v1.codec.mav.command_ack_encode(400, 0, 0, 0, 250, 77), addr)  # another component of ours
            # A last ack (command 401) to us: one socket, in order, so once it is through every ack before it was
            # either delivered or filtered out.
            v1.send(v1.codec.mav.command_ack_encode(401, 0, 0, 0, 250, 0), addr)
            got: list[mavlink.MAVLink_message] = []
            await until(lambda: got.extend(_drain(sub.queue)) or any(m.command == 401 for m in got), "the last ack")
            acks = [f"{m.target_system}" for m in got if m.command == 400]
            link.send(link.codec.mav.command_long_encode(2, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
            link.send(link.codec.mav.command_long_encode(1, 1, 401, 0, 1, 0, 0, 0, 0, 0, 0))  # after it, to 1
            at1: list[mavlink.MAVLink_message] = []
            at2: list[mavlink.MAVLink_message] = []

            def commands_arrived() -> bool:
                at1.extend(v1.received())
                at2.extend(v2.received())
                return any(m.get_type() == "COMMAND_LONG" for m in at2) and any(
                    m.get_type() == "COMMAND_LONG" and m.command == 401 for m in at1)
            await until(commands_arrived, "the commands at vehicles 2 and 1")
            return sorted(link.vehicles), acks, [f"{m.get_type()} {getattr(m, 'command', '')}" for m in at1], [
                m.get_type() for m in at2]
        finally:
            await link.close()

    vehicles, acks, at1, at2 = asyncio.run(go())
    for v in (v1, v2, gcs_like, camera):
        v.close()
    assert vehicles == [1, 2]           # neither a GCS heartbeat nor a camera's counts as a vehicle
    assert acks == ["250", "0"]         # addressed to us or broadcast; not to system 99, not to component 77
    assert "COMMAND_LONG" in at2 and "COMMAND_LONG 400" not in at1  # sent to the vehicle it targets only
