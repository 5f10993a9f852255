"""An in-memory, virtual-time network for the socket-free protocol machines, and a small vehicle-side mission
peer. The network loses, duplicates, delays and reorders messages with a seeded generator; time only moves
when nothing is deliverable, so a test of many timeouts runs in milliseconds.

The peer answers like a vehicle: MISSION_COUNT -> requests (with its own timeout and re-request),
MISSION_REQUEST_LIST -> MISSION_COUNT, requests -> items, MISSION_CLEAR_ALL -> ACK, and it re-ACKs a duplicate
last item, as the spec asks of a vehicle.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mavlink_io import codec
from mavlink_io.codec import Codec, Message
from mavlink_io.items import MissionItem


@dataclass
class Faults:
    loss: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0  # probability of an extra delay that lets later packets overtake
    delay_s: float = 0.001


class VehiclePeer:
    """Vehicle side of the mission protocol (system 1, component 1), for tests only."""

    def __init__(self, *, system_id: int = 1, request_timeout_s: float = 0.3, legacy_requests: bool = False,
                 reject_count_with: int | None = None) -> None:
        self.codec = Codec(system_id, 1)
        self.mav = self.codec.mav
        self.lists: dict[int, list[MissionItem]] = {0: [], 1: [], 2: []}
        self.incoming: dict[int, MissionItem] = {}
        self.upload_count: int | None = None
        self.upload_type = 0
        self.gcs: tuple[int, int] = (250, 190)
        self.request_timeout_s = request_timeout_s
        self.legacy_requests = legacy_requests
        self.reject_count_with = reject_count_with
        self.deadline: float | None = None
        self.next_seq = 0
        self.accepted_uploads = 0

    def _req(self, seq: int) -> Message:
        enc = self.mav.mission_request_encode if self.legacy_requests else self.mav.mission_request_int_encode
        return enc(*self.gcs, seq, self.upload_type)

    def on_message(self, msg: Message, now: float) -> list[Message]:
        kind = msg.get_type()
        mtype = int(getattr(msg, "mission_type", 0))
        self.gcs = (msg.get_srcSystem(), msg.get_srcComponent())
        if kind == "MISSION_COUNT":
            if self.reject_count_with is not None:
                return [self.mav.mission_ack_encode(*self.gcs, self.reject_count_with, mtype)]
            if self.upload_count is not None and self.upload_count == msg.count and self.upload_type == mtype \
                    and not self.incoming:
                return [self._req(0)]  # duplicate count: ask again
            self.upload_count, self.upload_type, self.incoming, self.next_seq = int(msg.count), mtype, {}, 0
            if msg.count == 0:
                self.lists[mtype] = []
                self.upload_count = None
                return [self.mav.mission_ack_encode(*self.gcs, 0, mtype)]
            self.deadline = now + self.request_timeout_s
            return [self._req(0)]
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            if self.upload_count is None:
                # Not uploading: a duplicate last item of a finished upload is re-acknowledged.
                lst = self.lists.get(mtype, [])
                if lst and msg.seq == len(lst) - 1:
                    return [self.mav.mission_ack_encode(*self.gcs, 0, mtype)]
                return []
            if msg.seq != self.next_seq:
                return []
            self.incoming[msg.seq] = codec.item_from_wire(msg)
            self.next_seq += 1
            if self.next_seq == self.upload_count:
                self.lists[self.upload_type] = [self.incoming[s] for s in range(self.upload_count)]
                self.upload_count, self.deadline = None, None
                self.accepted_uploads += 1
                return [self.mav.mission_ack_encode(*self.gcs, 0, self.upload_type)]
            self.deadline = now + self.request_timeout_s
            return [self._req(self.next_seq)]
        if kind == "MISSION_REQUEST_LIST":
            return [self.mav.mission_count_encode(*self.gcs, len(self.lists.get(mtype, [])), mtype)]
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            lst = self.lists.get(mtype, [])
            if not 0 <= msg.seq < len(lst):
                return [self.mav.mission_ack_encode(*self.gcs, 13, mtype)]
            return [codec.item_to_int(self.mav, lst[msg.seq], target_system=self.gcs[0],
                                      target_component=self.gcs[1])]
        if kind == "MISSION_CLEAR_ALL":
            for t in ((0, 1, 2) if mtype == 255 else (mtype,)):
                self.lists[t] = []
            return [self.mav.mission_ack_encode(*self.gcs, 0, mtype)]
        return []

    def on_timeout(self, now: float) -> list[Message]:
        if self.deadline is None or now < self.deadline or self.upload_count is None:
            return []
        self.deadline = now + self.request_timeout_s
        return [self._req(self.next_seq)]


@dataclass(order=True)
class _Packet:
    at: float
    order: int
    to: str = field(compare=False)
    data: bytes = field(compare=False)


class MemNet:
    """Runs a ground-station machine against a peer; both see messages only as packed bytes."""

    def __init__(self, peer: Any, *, faults: Faults | None = None, rng: np.random.Generator | int | None = None,
                 gcs: Codec | None = None) -> None:
        self.peer = peer
        self.faults = faults or Faults()
        self.rng = np.random.default_rng(rng)
        self.gcs = gcs or Codec(250, 190)
        self.now = 0.0
        self._queue: list[_Packet] = []
        self._n = 0
        self.sent = {"gcs": 0, "peer": 0}
        self.log: list[tuple[float, str, str]] = []

    def _send(self, to: str, msgs: list[Message], codec_: Codec) -> None:
        for msg in msgs:
            self.sent["peer" if to == "gcs" else "gcs"] += 1
            data = codec_.pack(msg)
            copies = 0 if self.rng.random() < self.faults.loss else 1
            if copies and self.rng.random() < self.faults.duplicate:
                copies = 2
            for _ in range(copies):
                delay = self.faults.delay_s
                if self.rng.random() < self.faults.reorder:
                    delay += float(self.rng.uniform(0.002, 0.05))
                self._n += 1
                heapq.heappush(self._queue, _Packet(self.now + delay, self._n, to, data))

    def run(self, machine: Any, *, limit_s: float = 600.0) -> Any:
        self._send("peer", machine.start(self.now), self.gcs)
        return self.run_more(machine, limit_s=limit_s)

    def run_more(self, machine: Any, *, limit_s: float = 600.0) -> Any:
        """Continue a machine that has already been started."""
        while not machine.done:
            deadlines = [d for d in (machine.deadline, getattr(self.peer, "deadline", None)) if d is not None]
            next_packet = self._queue[0].at if self._queue else None
            candidates = deadlines + ([next_packet] if next_packet is not None else [])
            if not candidates:
                raise AssertionError("deadlock: nothing in flight and no deadline")
            self.now = max(self.now, min(candidates))
            if self.now > limit_s:
                raise AssertionError(f"virtual time limit {limit_s} s exceeded")
            if next_packet is not None and next_packet <= self.now:
                pkt = heapq.heappop(self._queue)
                for msg in Codec.parse(pkt.data):
                    self.log.append((self.now, pkt.to, msg.get_type()))
                    if pkt.to == "peer":
                        self._send("gcs", self.peer.on_message(msg, self.now), self.peer.codec)
                    else:
                        self._send("peer", machine.on_message(msg, self.now), self.gcs)
                continue
            self._send("gcs", self.peer.on_timeout(self.now), self.peer.codec)
            self._send("peer", machine.on_timeout(self.now), self.gcs)
        return machine.result

    def drain(self) -> None:
        """Deliver what is still in flight to the peer (e.g. the final ACK of a download)."""
        while self._queue:
            pkt = heapq.heappop(self._queue)
            if pkt.to == "peer":
                for msg in Codec.parse(pkt.data):
                    self.peer.on_message(msg, pkt.at)


class StrictSequentialPeer(VehiclePeer):
    """Serves downloads the way MAVSDK's MissionRawServer does: a request for a seq beyond the one after the
    last item sent is ignored, and a request for an earlier one rewinds to it. ``give_up_after`` unanswered
    requests in a row (or a fresh MISSION_REQUEST_LIST) end/restart its transfer."""

    def __init__(self, **kw: Any) -> None:
        super().__init__(**kw)
        self.next_out: int | None = None
        self.ignored = 0

    def on_message(self, msg: Message, now: float) -> list[Message]:
        kind = msg.get_type()
        if kind == "MISSION_REQUEST_LIST":
            self.next_out = 0
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            if self.next_out is None or msg.seq > self.next_out:
                self.ignored += 1
                return []
            self.next_out = int(msg.seq) + 1
        return super().on_message(msg, now)
