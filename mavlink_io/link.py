"""The ground station's MAVLink link: one transport (UDP, TCP or serial), a heartbeat, vehicle discovery, link
states, and who may speak as which vehicle (the signing key, or without one the address a system id was first
heard from). The identity, the link states and the refusal rules are described in docs/mavlink.md ("Ground-station
identity and the link", "Message signing").
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import AsyncIterator, Callable
from typing import Self

from mavlink_io.codec import Codec, Message, split_frames
from mavlink_io.dialect import mars as mavlink
from mavlink_io.errors import LinkError, VehicleNotFoundError
from mavlink_io.link_state import Address, LinkMonitor, LinkState, Vehicle
from mavlink_io.signing import FrameVerifier, Verdict, sign_outgoing
from mavlink_io.transport import Transport, open_transport
from mavlink_io.urls import LinkUrl, parse_url

log = logging.getLogger(__name__)

#: Bad datagrams (or refused frames) closer together than this form one burst, logged once (the rest are only
#: counted).
BAD_BURST_QUIET_S = 5.0
GCS_SYSTEM_ID = 250
GCS_COMPONENT_ID = mavlink.MAV_COMP_ID_MISSIONPLANNER  # 190
AUTOPILOT_COMPONENT_ID = mavlink.MAV_COMP_ID_AUTOPILOT1  # 1
__all__ = ["Address", "BurstLog", "Link", "LinkMonitor", "LinkState", "Subscription", "Vehicle"]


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


class BurstLog:
    """Counts occurrences of one kind; says when one opens a burst (``quiet_s`` without any before it), so a
    flood costs one log line."""

    def __init__(self, quiet_s: float) -> None:
        self.quiet_s = quiet_s
        self.total = 0
        self._last_s = -float("inf")
        self._burst = 0

    def note(self, now: float) -> str | None:
        """Count one; the tail of a log line if this one opens a burst, else ``None``."""
        self.total += 1
        text = None
        if now - self._last_s > self.quiet_s:
            previous = f"; the previous burst had {self._burst}" if self._burst else ""
            text = (f"more are counted, not logged, until {self.quiet_s:.3g} s pass without one "
                    f"({self.total} so far{previous})")
            self._burst = 0
        self._burst += 1
        self._last_s = now
        return text


class Link:
    """One MAVLink endpoint over UDP, TCP or serial. Create with ``await Link.open(url)``; close with
    ``await link.close()`` (or ``async with``). ``signing_key`` (32 bytes) turns on MAVLink 2 signing."""

    def __init__(self, url: LinkUrl, *, system_id: int, component_id: int, heartbeat_period_s: float,
                 lost_after_s: float, signing_key: bytes | None = None) -> None:
        self.url = url
        self.codec = Codec(system_id, component_id)
        self.system_id = system_id
        self.component_id = component_id
        self.heartbeat_period_s = heartbeat_period_s
        self.monitor = LinkMonitor(lost_after_s)
        self._transport: Transport | None = None
        self._tasks: list[asyncio.Task[None]] = []
        self._subs: set[Subscription] = set()
        self._state_listeners: list[Callable[[int, LinkState, float], None]] = []
        self._vehicle_seen = asyncio.Event()
        self.packets_in = 0
        self.packets_out = 0
        self.verifier: FrameVerifier | None = None
        self.set_signing_key(signing_key)
        self._bad = BurstLog(BAD_BURST_QUIET_S)  # datagrams holding anything but valid, known MAVLink messages
        #: frames refused by signing (unsigned, bad signature, old timestamp) or by the system-id pin (spoofed)
        self.refused: dict[str, int] = {**{v.value: 0 for v in Verdict if v is not Verdict.OK}, "spoofed": 0}
        self._refusals = BurstLog(BAD_BURST_QUIET_S)
        self._pins: dict[int, tuple[Address, float]] = {}  # system id -> (address, last heard there)

    @classmethod
    async def open(cls, url: str | LinkUrl, *, system_id: int = GCS_SYSTEM_ID,
                   component_id: int = GCS_COMPONENT_ID, heartbeat_period_s: float = 1.0,
                   lost_after_s: float = 3.0, signing_key: bytes | None = None) -> Link:
        parsed = parse_url(url) if isinstance(url, str) else url
        link = cls(parsed, system_id=system_id, component_id=component_id,
                   heartbeat_period_s=heartbeat_period_s, lost_after_s=lost_after_s, signing_key=signing_key)
        await link._start()
        return link

    async def _start(self) -> None:
        transport = open_transport(self.url, self._on_datagram)
        transport.on_peer_lost = self._unpin
        await transport.open()
        self._transport = transport
        self._tasks.append(asyncio.create_task(self._heartbeat_loop(), name="mars-heartbeat"))
        self._tasks.append(asyncio.create_task(self._watchdog_loop(), name="mars-link-watchdog"))

    def set_signing_key(self, key: bytes | None) -> None:
        """Sign (and require signatures) with ``key`` from now on; ``None`` turns signing off (and pins system
        ids again)."""
        self.verifier = FrameVerifier(key) if key is not None else None
        sign_outgoing(self.codec.mav, key)

    @property
    def transport(self) -> Transport:
        if self._transport is None:
            raise LinkError("link is closed")
        return self._transport

    @property
    def local_address(self) -> Address:
        return self.transport.local_address

    @property
    def vehicles(self) -> dict[int, Vehicle]:
        return self.monitor.vehicles

    @property
    def bad_datagrams(self) -> int:
        return self._bad.total

    @property
    def bad_burst_quiet_s(self) -> float:
        return self._bad.quiet_s

    @bad_burst_quiet_s.setter
    def bad_burst_quiet_s(self, value: float) -> None:
        self._bad.quiet_s = self._refusals.quiet_s = value

    async def close(self) -> None:
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(asyncio.CancelledError):
                await task
        self._tasks.clear()
        if self._transport is not None:
            await self._transport.close()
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
        """One datagram (UDP) or one whole frame cut from a stream (TCP, serial)."""
        now = asyncio.get_running_loop().time()
        if self.verifier is None:
            msgs, bad = self.codec.decode_checked(data)
        else:
            msgs, bad = self._decode_signed(data, addr, now)
        if bad:
            self._on_bad(data, addr, now)
        for msg in msgs:
            self.packets_in += 1
            if self.verifier is None and not self._pinned(msg.get_srcSystem(), addr, now):
                continue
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

    def _decode_signed(self, data: bytes, addr: Address, now: float) -> tuple[list[Message], bool]:
        """Only frames whose signature and timestamp pass; a datagram that is not whole frames is bad as a
        whole (a signed link has no use for noise)."""
        assert self.verifier is not None
        frames = split_frames(data)
        if not frames:
            return [], True
        msgs: list[Message] = []
        bad = False
        for frame in frames:
            verdict = self.verifier.check(frame)
            if verdict is not Verdict.OK:
                self._refuse(verdict.value, addr, now, f"system {frame[5] if frame[0] == 0xFD else frame[3]}")
                continue
            got, frame_bad = self.codec.decode_checked(frame)
            msgs += got
            bad = bad or frame_bad
        return msgs, bad

    def _pinned(self, system_id: int, addr: Address, now: float) -> bool:
        """Whether ``system_id`` may speak from ``addr``: the first address it was heard from keeps it while
        frames keep coming from there (``lost_after_s`` of silence releases it)."""
        pin = self._pins.get(system_id)
        if pin is None or pin[0] == addr or now - pin[1] > self.monitor.lost_after_s:
            if pin is not None and pin[0] != addr:
                log.warning("%s: system %d is now heard from %s (silent at %s for %.3g s)", self.url, system_id,
                            addr, pin[0], now - pin[1])
            self._pins[system_id] = (addr, now)
            return True
        self._refuse("spoofed", addr, now, f"system {system_id}, which is pinned to {pin[0]}")
        return False

    def _unpin(self, addr: Address) -> None:
        for sysid in [s for s, (a, _) in self._pins.items() if a == addr]:
            del self._pins[sysid]

    def _refuse(self, why: str, addr: Address, now: float, claim: str) -> None:
        self.refused[why] += 1
        tail = self._refusals.note(now)
        if tail is not None:
            log.warning("%s: refused a frame from %s claiming %s (%s); %s; refused so far: %s", self.url, addr,
                        claim, why, tail, {k: v for k, v in self.refused.items() if v})

    def _on_bad(self, data: bytes, addr: Address, now: float) -> None:
        """Count a bad datagram; log the first of each burst (a radio spewing noise must not flood the log)."""
        tail = self._bad.note(now)
        if tail is not None:
            log.warning("%s: ignoring malformed MAVLink data from %s (%d bytes); %s", self.url, addr, len(data), tail)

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
        transport = self.transport
        if transport.fixed_peer is not None:
            return [transport.fixed_peer]
        if system_id:
            v = self.vehicles.get(system_id)
            if v is None:
                raise LinkError(f"no address known for vehicle {system_id} on {self.url}")
            return [v.address]
        return list(dict.fromkeys([*(v.address for v in self.vehicles.values()), *transport.peers()]))

    def send(self, msg: Message, *, system_id: int | None = None) -> None:
        """Pack ``msg`` with our identity (signed, with a key) and send it to vehicle ``system_id`` (default: its
        ``target_system``; broadcast to every known vehicle and connected peer when that is 0)."""
        transport = self.transport
        target = system_id if system_id is not None else getattr(msg, "target_system", 0)
        data = self.codec.pack(msg)
        for addr in self._addresses(target):
            transport.sendto(data, addr)
            self.packets_out += 1

    def send_bytes(self, data: bytes, address: Address) -> None:
        self.transport.sendto(data, address)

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
