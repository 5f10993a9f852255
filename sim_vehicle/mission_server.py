"""The vehicle side of the MAVLink mission protocol, as a pure state machine.

:meth:`MissionServer.handle` takes one received message (and who sent it) and returns the replies;
:meth:`MissionServer.tick` resends item requests whose answer did not come (a per-step timeout, a bounded number
of retries, then the transfer is cancelled). No sockets, no clock: the caller passes ``now_s``. What it answers
to what, and why (duplicates, lost acks, MAVSDK's quirks): docs/sim.md ("Mission protocol details").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

from mavlink_io import codec
from mavlink_io.dialect import mars as mavlink
from mavlink_io.enums import (
    FENCE_COMMANDS, POSITIONAL_COMMANDS, MavCmd, MavFrame, MavMissionResult, MavMissionType,
)
from mavlink_io.items import MissionItem
from sim_vehicle.outbox import Out, Peer

#: the frames this vehicle accepts in an uploaded item (others: ``MAV_MISSION_UNSUPPORTED_FRAME``)
SUPPORTED_FRAMES = frozenset({MavFrame.GLOBAL, MavFrame.MISSION, MavFrame.GLOBAL_RELATIVE_ALT,
                              MavFrame.GLOBAL_INT, MavFrame.GLOBAL_RELATIVE_ALT_INT})
RALLY_COMMANDS = frozenset({MavCmd.NAV_RALLY_POINT})
TYPES = (MavMissionType.MISSION, MavMissionType.FENCE, MavMissionType.RALLY)


@dataclass(slots=True)
class _Upload:
    peer: Peer
    mission_type: int
    count: int
    items: list[MissionItem] = field(default_factory=list)
    last_send_s: float = 0.0
    progress_s: float = 0.0


@dataclass(frozen=True, slots=True)
class ServerConfig:
    """``item_timeout_s``: re-request an item not received after this long (the spec allows 250 ms for item
    requests); ``give_up_s``: cancel an upload that made no progress for this long; ``ack_repeats``: extra
    copies of an upload's final ACK, ``item_timeout_s`` apart, so that a GCS that never resends its last item
    (MAVSDK does not) still completes on a lossy link. The repeats stop as soon as that GCS sends another
    mission message (it has moved on), so a stale ACK can never end its next transfer."""

    capacity: tuple[tuple[int, int], ...] = ((0, 500), (1, 100), (2, 20))
    item_timeout_s: float = 0.2
    give_up_s: float = 5.0
    ack_repeats: int = 3


def _key(peer: Peer) -> tuple[int, int, object]:
    return (peer.system_id, peer.component_id, peer.address)


class MissionServer:
    """Stores the mission, fence and rally lists of one vehicle and serves them.

    ``on_change(mission_type)`` is called when a list is replaced or cleared. ``home_item`` (ArduPilot
    flavour) returns the item reported at seq 0 of the mission list on download (the vehicle's home).
    ``check(mission_type, items)`` may refuse a complete upload with a reason (``MAV_MISSION_DENIED``; the
    list stays as it was), as an autopilot refuses a mission that leaves its geofence.
    """

    def __init__(self, mav: mavlink.MAVLink, *, config: ServerConfig = ServerConfig(),
                 on_change: Callable[[int], None] | None = None,
                 home_item: Callable[[], MissionItem] | None = None,
                 check: Callable[[int, list[MissionItem]], str | None] | None = None) -> None:
        self._mav = mav
        self.config = config
        self._capacity = dict(config.capacity)
        self._lists: dict[int, list[MissionItem]] = {int(t): [] for t in TYPES}
        self._upload: _Upload | None = None
        self._done: tuple[tuple[int, int, object], int, int] | None = None  # (peer, type, count) of last upload
        self._ack_repeat: tuple[Peer, int, int, float] | None = None  # (peer, type, copies left, next time)
        self._last_served: tuple[tuple[int, int, object], str, int, int, float] | None = None
        self._on_change = on_change
        self._home_item = home_item
        self._check = check
        self.current_seq = 0

    # -- state --------------------------------------------------------------------------------------
    def items(self, mission_type: int = MavMissionType.MISSION) -> list[MissionItem]:
        return list(self._lists[int(mission_type)])

    def set_items(self, mission_type: int, items: list[MissionItem]) -> None:
        self._lists[int(mission_type)] = [it.with_seq(i) for i, it in enumerate(items)]
        self._changed(int(mission_type))

    @property
    def uploading(self) -> bool:
        return self._upload is not None

    def reset(self) -> None:
        """Forget everything (a reboot without persistent storage)."""
        self._lists = {int(t): [] for t in TYPES}
        self._upload = None
        self._done = None
        self._ack_repeat = None
        self.current_seq = 0

    def _changed(self, mission_type: int) -> None:
        if mission_type == MavMissionType.MISSION:
            self.current_seq = 0
        if self._on_change is not None:
            self._on_change(mission_type)

    # -- messages -----------------------------------------------------------------------------------
    def _ack(self, peer: Peer, result: int, mission_type: int) -> Out:
        msg = self._mav.mission_ack_encode(peer.system_id, peer.component_id, result, mission_type)
        return Out(msg, peer)

    def _request(self, up: _Upload, now_s: float) -> Out:
        up.last_send_s = now_s
        seq = len(up.items)
        msg = self._mav.mission_request_int_encode(up.peer.system_id, up.peer.component_id, seq, up.mission_type)
        return Out(msg, up.peer)

    def _count(self, mission_type: int) -> int:
        count = len(self._lists[mission_type])
        if mission_type == MavMissionType.MISSION and self._home_item is not None:
            count = max(count, 1)  # ArduPilot always reports its home at seq 0
        return count

    def _re_request(self, up: _Upload, now_s: float) -> list[Out]:
        """Ask again for the expected item, unless we just did: a link that duplicates datagrams would
        otherwise multiply requests, and MAVSDK counts every repeated request against its retry budget."""
        if now_s - up.last_send_s < self.config.item_timeout_s / 2:
            return []
        return [self._request(up, now_s)]

    def _item_msg(self, peer: Peer, mission_type: int, seq: int) -> Out:
        if mission_type == MavMissionType.MISSION and seq == 0 and self._home_item is not None:
            item = self._home_item()
        else:
            item = self._lists[mission_type][seq]
        item = replace(item, current=mission_type == MavMissionType.MISSION and seq == self.current_seq)
        msg = codec.item_to_int(self._mav, item, target_system=peer.system_id, target_component=peer.component_id)
        return Out(msg, peer)

    def handle(self, msg: Any, peer: Peer, now_s: float) -> list[Out]:
        """Replies to one mission-protocol message (other messages return ``[]``)."""
        name = msg.get_type()
        handler = _HANDLERS.get(name)
        if handler is None:
            return []
        if self._ack_repeat is not None and _key(self._ack_repeat[0]) == _key(peer):
            self._ack_repeat = None
        return handler(self, msg, peer, now_s)

    def tick(self, now_s: float) -> list[Out]:
        """Re-request the pending item after a timeout; cancel an upload that stopped making progress;
        repeat a final ACK."""
        out: list[Out] = []
        rep = self._ack_repeat
        if rep is not None and now_s >= rep[3]:
            peer, mtype, left, _ = rep
            out.append(self._ack(peer, MavMissionResult.ACCEPTED, mtype))
            self._ack_repeat = (peer, mtype, left - 1, now_s + self.config.item_timeout_s) if left > 1 else None
        up = self._upload
        if up is None or now_s - up.last_send_s < self.config.item_timeout_s:
            return out
        if now_s - up.progress_s >= self.config.give_up_s:
            self._upload = None
            return out + [self._ack(up.peer, MavMissionResult.OPERATION_CANCELLED, up.mission_type)]
        return out + [self._request(up, now_s)]

    # -- upload -------------------------------------------------------------------------------------
    def _on_count(self, msg: Any, peer: Peer, now_s: float) -> list[Out]:
        mtype = int(getattr(msg, "mission_type", 0))
        if mtype not in self._lists:
            return [self._ack(peer, MavMissionResult.UNSUPPORTED, mtype)]
        count = int(msg.count)
        up = self._upload
        if up is not None and _key(up.peer) == _key(peer) and up.mission_type == mtype and up.count == count \
                and not up.items:
            return self._re_request(up, now_s)  # a resent count: our first request may have been lost
        if up is not None and _key(up.peer) != _key(peer):
            return [self._ack(peer, MavMissionResult.DENIED, mtype)]  # someone else is uploading
        self._upload = None
        if count > self._capacity[mtype]:
            return [self._ack(peer, MavMissionResult.NO_SPACE, mtype)]
        if count == 0:
            self._lists[mtype] = []
            self._done = (_key(peer), mtype, 0)
            self._changed(mtype)
            return [self._ack(peer, MavMissionResult.ACCEPTED, mtype)]
        self._done = None
        self._upload = _Upload(peer, mtype, count, progress_s=now_s)
        return [self._request(self._upload, now_s)]

    def _on_item(self, msg: Any, peer: Peer, now_s: float) -> list[Out]:
        mtype = int(getattr(msg, "mission_type", 0))
        seq = int(msg.seq)
        up = self._upload
        if up is None or _key(up.peer) != _key(peer) or up.mission_type != mtype:
            if self._done is not None and self._done == (_key(peer), mtype, seq + 1):
                return [self._ack(peer, MavMissionResult.ACCEPTED, mtype)]  # our ACK was lost
            return []
        expected = len(up.items)
        if seq < expected:
            return self._re_request(up, now_s)  # a resend (or duplicate) of an item we have
        if seq > expected:
            self._upload = None
            return [self._ack(peer, MavMissionResult.INVALID_SEQUENCE, mtype)]
        item = codec.item_from_wire(msg)
        result = self._validate(item, mtype)
        if result != MavMissionResult.ACCEPTED:
            self._upload = None
            return [self._ack(peer, result, mtype)]
        up.items.append(item)
        up.progress_s = now_s
        if len(up.items) < up.count:
            return [self._request(up, now_s)]
        self._upload = None
        if self._check is not None and self._check(mtype, up.items) is not None:
            return [self._ack(peer, MavMissionResult.DENIED, mtype)]
        self._lists[mtype] = [it.with_seq(i) for i, it in enumerate(up.items)]
        self._done = (_key(peer), mtype, up.count)
        if self.config.ack_repeats > 0:
            self._ack_repeat = (peer, mtype, self.config.ack_repeats, now_s + self.config.item_timeout_s)
        self._changed(mtype)
        return [self._ack(peer, MavMissionResult.ACCEPTED, mtype)]

    @staticmethod
    def _validate(item: MissionItem, mtype: int) -> int:
        if item.frame not in SUPPORTED_FRAMES:
            return MavMissionResult.UNSUPPORTED_FRAME
        if mtype == MavMissionType.FENCE and item.command not in FENCE_COMMANDS:
            return MavMissionResult.UNSUPPORTED
        if mtype == MavMissionType.RALLY and item.command not in RALLY_COMMANDS:
            return MavMissionResult.UNSUPPORTED
        if mtype == MavMissionType.MISSION and (item.command in FENCE_COMMANDS | RALLY_COMMANDS):
            return MavMissionResult.UNSUPPORTED
        if item.command in POSITIONAL_COMMANDS and item.frame != MavFrame.MISSION:
            if not (math.isfinite(item.lat_deg) and -90.0 <= item.lat_deg <= 90.0):
                return MavMissionResult.INVALID_PARAM5_X
            if not (math.isfinite(item.lon_deg) and -180.0 <= item.lon_deg <= 180.0):
                return MavMissionResult.INVALID_PARAM6_Y
            if not math.isfinite(item.alt_m):
                return MavMissionResult.INVALID_PARAM7
        return MavMissionResult.ACCEPTED

    # -- download and clear -------------------------------------------------------------------------
    def _copies(self, peer: Peer, what: str, mtype: int, seq: int, now_s: float) -> int:
        """1, or 2 when this peer repeats the request it just made: a reply was lost, so the link is lossy and
        a second copy halves the chance that this attempt fails too (MAVSDK gives up after 5 attempts)."""
        key = (_key(peer), what, mtype, seq)
        last = self._last_served
        self._last_served = (*key, now_s)
        return 2 if last is not None and last[:4] == key and now_s - last[4] < 3.0 else 1

    def _on_request_list(self, msg: Any, peer: Peer, now_s: float) -> list[Out]:
        mtype = int(getattr(msg, "mission_type", 0))
        if mtype not in self._lists:
            return [self._ack(peer, MavMissionResult.UNSUPPORTED, mtype)]
        count = self._count(mtype)
        out = Out(self._mav.mission_count_encode(peer.system_id, peer.component_id, count, mtype), peer)
        return [out] * self._copies(peer, "list", mtype, 0, now_s)

    def _on_request(self, msg: Any, peer: Peer, now_s: float) -> list[Out]:
        mtype = int(getattr(msg, "mission_type", 0))
        if mtype not in self._lists:
            return [self._ack(peer, MavMissionResult.UNSUPPORTED, mtype)]
        seq = int(msg.seq)
        if not 0 <= seq < self._count(mtype):
            return [self._ack(peer, MavMissionResult.INVALID_SEQUENCE, mtype)]
        return [self._item_msg(peer, mtype, seq)] * self._copies(peer, "item", mtype, seq, now_s)

    def _on_ack(self, msg: Any, peer: Peer, now_s: float) -> list[Out]:
        up = self._upload
        if up is not None and _key(up.peer) == _key(peer) and int(getattr(msg, "mission_type", 0)) == up.mission_type:
            self._upload = None  # the GCS gave up on its upload
        return []

    def _on_clear(self, msg: Any, peer: Peer, now_s: float) -> list[Out]:
        mtype = int(getattr(msg, "mission_type", 0))
        if mtype == MavMissionType.ALL:
            types = [int(t) for t in TYPES]
        elif mtype in self._lists:
            types = [mtype]
        else:
            return [self._ack(peer, MavMissionResult.UNSUPPORTED, mtype)]
        for t in types:
            self._lists[t] = []
            self._changed(t)
        self._done = None
        return [self._ack(peer, MavMissionResult.ACCEPTED, mtype)]


_HANDLERS: dict[str, Callable[[MissionServer, Any, Peer, float], list[Out]]] = {
    "MISSION_COUNT": MissionServer._on_count,
    "MISSION_ITEM_INT": MissionServer._on_item,
    "MISSION_ITEM": MissionServer._on_item,
    "MISSION_REQUEST_LIST": MissionServer._on_request_list,
    "MISSION_REQUEST_INT": MissionServer._on_request,
    "MISSION_REQUEST": MissionServer._on_request,
    "MISSION_ACK": MissionServer._on_ack,
    "MISSION_CLEAR_ALL": MissionServer._on_clear,
}
