"""Per-vehicle link state: the socket-free :class:`LinkMonitor` (heartbeats and ticks in, state changes out)
and what the link knows about each :class:`Vehicle`. Used by :mod:`mavlink_io.link`."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Any

from mavlink_io.codec import Message
from mavlink_io.dialect import mars as mavlink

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
