"""The ground station's MAVLink link: one asyncio UDP socket, a heartbeat, vehicle discovery, link states.

Identity: MARS speaks as **system 250, component 190** (``MAV_COMP_ID_MISSIONPLANNER``), heartbeat type
``MAV_TYPE_GCS`` with autopilot ``MAV_AUTOPILOT_INVALID``, once per second (``heartbeat_period_s``). Both ids are
settable; pick a system id no vehicle and no other ground station on the network uses.

* ``udpin://HOST:PORT`` binds and learns each vehicle's address from its packets; ``udpout://HOST:PORT`` sends
  to that address from an ephemeral local port (the heartbeat starts at once, so the vehicle learns us).
* A *vehicle* is a system whose component 1 (the autopilot) sends ``HEARTBEAT``; several may share one port.
  Each has a :class:`LinkState`: ``CONNECTING`` until its first heartbeat, ``CONNECTED``, ``LOST`` after
  ``lost_after_s`` (3 s) without one, ``RECONNECTED`` when heartbeats return.
* Messages addressed to another system or component (``target_system``/``target_component`` non-zero and not
  ours) are dropped; :meth:`Link.send` packs a message and sends it to the address of the vehicle it targets.
* :meth:`Link.subscribe` gives a bounded queue of the messages of one vehicle (or all).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import socket
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass
from enum import Enum
from typing import Any, Self

from mavlink_io.codec import Codec, Message
from mavlink_io.dialect import mars as mavlink
from mavlink_io.errors import LinkError, VehicleNotFoundError
from mavlink_io.urls import UdpMode, UdpUrl, parse_url

log = logging.getLogger(__name__)

#: Bad datagrams closer together than this form one burst, logged once (the rest are only counted).
BAD_BURST_QUIET_S = 5.0
GCS_SYSTEM_ID = 250
GCS_COMPONENT_ID = mavlink.MAV_COMP_ID_MISSIONPLANNER  # 190
AUTOPILOT_COMPONENT_ID = mavlink.MAV_COMP_ID_AUTOPILOT1  # 1
Address = tuple[Any, ...]


class LinkState(str, Enum):
    CONNECTING = "connecting"
    CONNECTED = "connected"
    LOST = "lost"
    RECONNECTED = "reconnected"


_ALLOWED = {
    LinkState.CONNECTING: {LinkState.CONNECTED},
    LinkState.CONNECTED: {LinkState.LOST},
    LinkState.LOST: {LinkState.RECONNECTED},
    LinkState.RECONNECTED: {LinkState.LOST},
}


@dataclass(slots=True)
class Vehicle:
    """What the link knows about one vehicle (mutable, owned by the link)."""

    system_id: int
    address: Address
    state: LinkState = LinkState.CONNECTING
    last_heartbeat_s: float = 0.0
    autopilot: int = mavlink.MAV_AUTOPILOT_GENERIC
    vehicle_type: int = mavlink.MAV_TYPE_GENERIC
    base_mode: int = 0
    custom_mode: int = 0
    system_status: int = 0

    @property
    def is_ardupilot(self) -> bool:
        return self.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA

    @property
    def armed(self) -> bool:
        return bool(self.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)

    def transition(self, new: LinkState) -> None:
        if new not in _ALLOWED[self.state]:
            raise RuntimeError(f"link state of vehicle {self.system_id}: expected one of "
                               f"{sorted(s.value for s in _ALLOWED[self.state])}, got {new.value}")
        self.state = new


class LinkMonitor:
    """The socket-free link-state machine: feed heartbeats and ticks, get ``(system_id, state)`` transitions."""

    def __init__(self, lost_after_s: float = 3.0) -> None:
        self.lost_after_s = lost_after_s
        self.vehicles: dict[int, Vehicle] = {}

    def heartbeat(self, system_id: int, address: Address, now: float, msg: Message | None = None
                  ) -> list[tuple[int, LinkState]]:
        changes: list[tuple[int, LinkState]] = []
        v = self.vehicles.get(system_id)
        if v is None:
            v = self.vehicles[system_id] = Vehicle(system_id, address)
        v.address = address
        v.last_heartbeat_s = now
        if msg is not None:
            v.autopilot, v.vehicle_type = int(msg.autopilot), int(msg.type)
            v.base_mode, v.custom_mode, v.system_status = int(msg.base_mode), int(msg.custom_mode), int(
                msg.system_status)
        if v.state is LinkState.CONNECTING:
            v.transition(LinkState.CONNECTED)
            changes.append((system_id, v.state))
        elif v.state is LinkState.LOST:
            v.transition(LinkState.RECONNECTED)
            changes.append((system_id, v.state))
        return changes

    def tick(self, now: float) -> list[tuple[int, LinkState]]:
        changes: list[tuple[int, LinkState]] = []
        for v in self.vehicles.values():
            if v.state in (LinkState.CONNECTED, LinkState.RECONNECTED) and \
                    now - v.last_heartbeat_s > self.lost_after_s:
                v.transition(LinkState.LOST)
                changes.append((v.system_id, v.state))
        return changes


class Subscription:
    """A bounded queue of incoming messages (oldest dropped when full); use as an async iterator or ``get``."""

    def __init__(self, link: Link, system_id: int | None, types: frozenset[str] | None, maxsize: int,
                 callback: Callable[[Message], None] | None = None) -> None:
        self._link = link
        self.system_id = system_id
        self.types = types
        self.queue: asyncio.Queue[Message] = asyncio.Queue(maxsize)
        self.dropped = 0
        self.callback = callback

    def wants(self, msg: Message) -> bool:
        if self.system_id is not None and msg.get_srcSystem() != self.system_id:
            return False
        return self.types is None or msg.get_type() in self.types

    def put(self, msg: Message) -> None:
        if self.callback is not None:
            self.callback(msg)
            return
        if self.queue.full():
            self.queue.get_nowait()
            self.dropped += 1
        self.queue.put_nowait(msg)

    async def get(self, timeout_s: float | None = None) -> Message:
        if timeout_s is None:
            return await self.queue.get()
        return await asyncio.wait_for(self.queue.get(), timeout_s)

    def close(self) -> None:
        self._link._subs.discard(self)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __aiter__(self) -> AsyncIterator[Message]:
        return self._iter()

    async def _iter(self) -> AsyncIterator[Message]:
        try:
            while True:
                yield await self.queue.get()
        finally:
            self.close()


class _Protocol(asyncio.DatagramProtocol):
    def __init__(self, link: Link) -> None:
        self.link = link

    def datagram_received(self, data: bytes, addr: Address) -> None:
        self.link._on_datagram(data, addr)

    def error_received(self, exc: Exception) -> None:
        log.debug("udp error: %s", exc)  # e.g. ICMP port unreachable while the peer is not up yet


class Link:
    """One UDP MAVLink endpoint. Create with ``await Link.open(url)``; close with ``await link.close()``
    (or ``async with``)."""

    def __init__(self, url: UdpUrl, *, system_id: int, component_id: int, heartbeat_period_s: float,
                 lost_after_s: float) -> None:
        self.url = url
        self.codec = Codec(system_id, component_id)
        self.system_id = system_id
        self.component_id = component_id
        self.heartbeat_period_s = heartbeat_period_s
        self.monitor = LinkMonitor(lost_after_s)
        self._transport: asyncio.DatagramTransport | None = None
        self._tasks: list[asyncio.Task[None]] = []
        self._subs: set[Subscription] = set()
        self._state_listeners: list[Callable[[int, LinkState, float], None]] = []
        self._vehicle_seen = asyncio.Event()
        self.packets_in = 0
        self.packets_out = 0
        self.bad_datagrams = 0  # datagrams holding anything but valid, known MAVLink messages
        self.bad_burst_quiet_s = BAD_BURST_QUIET_S
        self._bad_last_s = -float("inf")
        self._bad_burst = 0

    @classmethod
    async def open(cls, url: str | UdpUrl, *, system_id: int = GCS_SYSTEM_ID,
                   component_id: int = GCS_COMPONENT_ID, heartbeat_period_s: float = 1.0,
                   lost_after_s: float = 3.0) -> Link:
        parsed = parse_url(url) if isinstance(url, str) else url
        link = cls(parsed, system_id=system_id, component_id=component_id,
                   heartbeat_period_s=heartbeat_period_s, lost_after_s=lost_after_s)
        await link._start()
        return link

    async def _start(self) -> None:
        loop = asyncio.get_running_loop()
        family = socket.AF_INET6 if self.url.is_ipv6 else socket.AF_INET
        if self.url.mode is UdpMode.IN:
            local: Address = (self.url.host, self.url.port)
        else:
            local = (("::1" if self.url.is_ipv6 else "127.0.0.1") if self.url.is_local()
                     else ("::" if self.url.is_ipv6 else "0.0.0.0"), 0)
        try:
            transport, _ = await loop.create_datagram_endpoint(lambda: _Protocol(self), local_addr=local,
                                                               family=family)
        except OSError as exc:
            raise LinkError(f"cannot open {self.url}: {exc}") from exc
        self._transport = transport
        self._tasks.append(asyncio.create_task(self._heartbeat_loop(), name="mars-heartbeat"))
        self._tasks.append(asyncio.create_task(self._watchdog_loop(), name="mars-link-watchdog"))

    @property
    def local_address(self) -> Address:
        if self._transport is None:
            raise LinkError("link is closed")
        addr: Address = self._transport.get_extra_info("sockname")
        return addr

    @property
    def vehicles(self) -> dict[int, Vehicle]:
        return self.monitor.vehicles

    async def close(self) -> None:
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(asyncio.CancelledError):
                await task
        self._tasks.clear()
        if self._transport is not None:
            self._transport.close()
            self._transport = None

    async def __aenter__(self) -> Self:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    # --- receiving --------------------------------------------------------------------------------------

    def _for_us(self, msg: Message) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        if ts not in (0, self.system_id):
            return False
        return ts == 0 or tc in (0, self.component_id)

    def _on_datagram(self, data: bytes, addr: Address) -> None:
        now = asyncio.get_running_loop().time()
        msgs, bad = self.codec.decode_checked(data)
        if bad:
            self._on_bad(data, addr, now)
        for msg in msgs:
            self.packets_in += 1
            if not self._for_us(msg):
                continue
            if msg.get_type() == "HEARTBEAT" and msg.get_srcComponent() == AUTOPILOT_COMPONENT_ID \
                    and msg.get_srcSystem() != 0 and msg.type != mavlink.MAV_TYPE_GCS:
                for sysid, state in self.monitor.heartbeat(msg.get_srcSystem(), addr, now, msg):
                    self._notify(sysid, state, now)
                self._vehicle_seen.set()
            for sub in list(self._subs):
                if sub.wants(msg):
                    sub.put(msg)

    def _on_bad(self, data: bytes, addr: Address, now: float) -> None:
        """Count a bad datagram; log the first of each burst (a radio spewing noise must not flood the log)."""
        self.bad_datagrams += 1
        if now - self._bad_last_s > self.bad_burst_quiet_s:
            previous = f"; the previous burst had {self._bad_burst}" if self._bad_burst else ""
            log.warning("%s: ignoring malformed MAVLink data from %s (%d bytes); more are counted, not logged, "
                        "until %.3g s pass without one (%d so far%s)", self.url, addr, len(data),
                        self.bad_burst_quiet_s, self.bad_datagrams, previous)
            self._bad_burst = 0
        self._bad_burst += 1
        self._bad_last_s = now

    def _notify(self, system_id: int, state: LinkState, now: float) -> None:
        log.info("vehicle %d: link %s", system_id, state.value)
        for listener in list(self._state_listeners):
            listener(system_id, state, now)

    def on_state_change(self, listener: Callable[[int, LinkState, float], None]) -> Callable[[], None]:
        """Call ``listener(system_id, state, loop_time_s)`` on every link-state change; returns an unsubscriber."""
        self._state_listeners.append(listener)
        return lambda: self._state_listeners.remove(listener)

    def subscribe(self, system_id: int | None = None, types: set[str] | frozenset[str] | None = None, *,
                  maxsize: int = 4096) -> Subscription:
        sub = Subscription(self, system_id, frozenset(types) if types else None, maxsize)
        self._subs.add(sub)
        return sub

    def add_handler(self, callback: Callable[[Message], None], system_id: int | None = None,
                    types: set[str] | frozenset[str] | None = None) -> Subscription:
        """Call ``callback(msg)`` synchronously for each matching message (no queue, no task switch);
        ``close()`` the returned subscription to stop."""
        sub = Subscription(self, system_id, frozenset(types) if types else None, 1, callback)
        self._subs.add(sub)
        return sub

    async def wait_vehicle(self, system_id: int | None = None, *, timeout_s: float = 10.0) -> Vehicle:
        """The first vehicle (or vehicle ``system_id``) that sends a heartbeat; raises
        :class:`VehicleNotFoundError` after ``timeout_s``."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout_s
        while True:
            found = [v for v in self.vehicles.values() if system_id is None or v.system_id == system_id]
            if found:
                return found[0]
            self._vehicle_seen.clear()
            remaining = deadline - loop.time()
            if remaining <= 0:
                raise VehicleNotFoundError(system_id, timeout_s)
            with contextlib.suppress(asyncio.TimeoutError):
                await asyncio.wait_for(self._vehicle_seen.wait(), remaining)

    # --- sending ----------------------------------------------------------------------------------------

    def _addresses(self, system_id: int | None) -> list[Address]:
        if self.url.mode is UdpMode.OUT:
            return [self.url.address]
        if system_id:
            v = self.vehicles.get(system_id)
            if v is None:
                raise LinkError(f"no address known for vehicle {system_id} on {self.url}")
            return [v.address]
        return list({v.address for v in self.vehicles.values()})

    def send(self, msg: Message, *, system_id: int | None = None) -> None:
        """Pack ``msg`` with our identity and send it to vehicle ``system_id`` (default: its
        ``target_system``; broadcast to every known vehicle when that is 0)."""
        if self._transport is None:
            raise LinkError("link is closed")
        target = system_id if system_id is not None else getattr(msg, "target_system", 0)
        data = self.codec.pack(msg)
        for addr in self._addresses(target):
            self._transport.sendto(data, addr)
            self.packets_out += 1

    def send_bytes(self, data: bytes, address: Address) -> None:
        if self._transport is None:
            raise LinkError("link is closed")
        self._transport.sendto(data, address)

    async def _heartbeat_loop(self) -> None:
        hb = self.codec.mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                             mavlink.MAV_STATE_ACTIVE)
        while True:
            with contextlib.suppress(LinkError):
                self.send(hb, system_id=0)
            await asyncio.sleep(self.heartbeat_period_s)

    async def _watchdog_loop(self) -> None:
        loop = asyncio.get_running_loop()
        while True:
            await asyncio.sleep(min(0.25, self.monitor.lost_after_s / 4))
            now = loop.time()
            for sysid, state in self.monitor.tick(now):
                self._notify(sysid, state, now)
