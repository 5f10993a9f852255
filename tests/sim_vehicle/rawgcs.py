"""A minimal ground station on a real UDP socket (pymavlink-generated dialect only), for integration tests."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from typing import Any, Self

from mavlink_io import codec
from mavlink_io.dialect import mars as mavlink
from mavlink_io.items import MissionItem


class RawGcs(asyncio.DatagramProtocol):
    """Sends a 1 Hz heartbeat to ``address`` and records everything it receives."""

    def __init__(self, address: tuple[str, int], *, system_id: int = 246, component_id: int = 190) -> None:
        self.address = address
        self.codec = codec.Codec(system_id, component_id)
        self.mav = self.codec.mav
        self.received: list[tuple[float, Any, mavlink.MAVLink_message]] = []
        self.transport: asyncio.DatagramTransport | None = None
        self._hb: asyncio.Task[None] | None = None
        self.on_message: Callable[[mavlink.MAVLink_message], None] | None = None

    async def __aenter__(self) -> Self:
        loop = asyncio.get_running_loop()
        await loop.create_datagram_endpoint(lambda: self, local_addr=("127.0.0.1", 0))
        self._hb = asyncio.create_task(self._heartbeat())
        return self

    async def __aexit__(self, *exc: object) -> None:
        if self._hb is not None:
            self._hb.cancel()
        if self.transport is not None:
            self.transport.close()

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]

    def datagram_received(self, data: bytes, addr: Any) -> None:
        now = time.monotonic()
        for msg in codec.Codec.parse(data):
            self.received.append((now, addr, msg))
            if self.on_message is not None:
                self.on_message(msg)

    async def _heartbeat(self) -> None:
        while True:
            self.send(self.mav.heartbeat_encode(6, 8, 0, 0, 4, 3))  # MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID
            await asyncio.sleep(1.0)

    def send(self, msg: mavlink.MAVLink_message) -> None:
        assert self.transport is not None
        self.transport.sendto(self.codec.pack(msg), self.address)

    def of(self, name: str, system_id: int | None = None, since: float = 0.0) -> list[mavlink.MAVLink_message]:
        return [m for t, _, m in self.received if t >= since and m.get_type() == name
                and (system_id is None or m.get_srcSystem() == system_id)]

    async def wait(self, name: str, *, system_id: int | None = None, since: float = 0.0,
                   where: Callable[[mavlink.MAVLink_message], bool] = lambda m: True,
                   timeout_s: float = 5.0) -> mavlink.MAVLink_message:
        deadline = time.monotonic() + timeout_s
        while True:
            for m in self.of(name, system_id, since):
                if where(m):
                    return m
            if time.monotonic() > deadline:
                raise AssertionError(f"no {name} from system {system_id} within {timeout_s} s")
            await asyncio.sleep(0.02)

    async def upload(self, system_id: int, items: list[MissionItem], mission_type: int = 0,
                     timeout_s: float = 10.0) -> int:
        """Upload by the mission protocol (answering the vehicle's requests); returns the ACK's result."""
        t0 = time.monotonic()
        self.send(self.mav.mission_count_encode(system_id, 1, len(items), mission_type))
        answered = 0
        while time.monotonic() - t0 < timeout_s:
            reqs = self.of("MISSION_REQUEST_INT", system_id, t0)
            for req in reqs[answered:]:
                self.send(codec.item_to_int(self.mav, items[req.seq], target_system=system_id, target_component=1))
            answered = len(reqs)
            acks = self.of("MISSION_ACK", system_id, t0)
            if acks:
                return int(acks[0].type)
            await asyncio.sleep(0.01)
        raise AssertionError("upload timed out")

    def command(self, system_id: int, command: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.send(self.mav.command_long_encode(system_id, 1, command, 0, *p))
