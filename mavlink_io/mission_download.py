"""Downloading a mission list from the vehicle (ground-station side), a socket-free
:class:`~mavlink_io.mission_protocol.Transfer` like the upload and the clear of :mod:`mavlink_io.mission_protocol`
(whose docstring gives the rules every transfer keeps on a lossy link).
"""

from __future__ import annotations

import logging

from mavlink_io import codec
from mavlink_io.codec import Message
from mavlink_io.dialect import mars as mavlink
from mavlink_io.errors import MissionResult
from mavlink_io.items import MissionItem, MissionType
from mavlink_io.mission_protocol import Timeouts, Transfer, TransferPhase

log = logging.getLogger(__name__)
_ROUND_MIN = 4  # resent requests needed to judge whether the vehicle serves out of order


class Download(Transfer):
    """Download the vehicle's list of ``mission_type``. Result: ``list[MissionItem]`` ordered by seq.

    Up to ``window`` requests are in flight for the lowest missing items. Two recoveries cover vehicles that
    serve downloads strictly in sequence (MAVSDK's MissionRawServer ignores a request beyond the item after
    the last one it sent): when a request goes unanswered, the download also re-requests the item after the
    last one that arrived and walks forward from there; and when an item's retries run out it starts over
    with ``MISSION_REQUEST_LIST`` (up to ``restarts`` times), keeping the items it already has.
    """

    operation = "download"

    def __init__(self, mav: mavlink.MAVLink, *, target_system: int, target_component: int = 1,
                 mission_type: int = MissionType.MISSION, timeouts: Timeouts | None = None,
                 restarts: int = 2) -> None:
        super().__init__(mav, target_system=target_system, target_component=target_component,
                         mission_type=mission_type, timeouts=timeouts)
        if self.mission_type == MissionType.ALL:
            raise ValueError("download needs one mission type (mission, fence or rally), not ALL")
        self.count: int | None = None
        self.items: dict[int, MissionItem] = {}
        self.inflight: set[int] = set()  # requested, not yet received
        self.restarts_left = restarts
        self.restarts = 0
        self._low = 0  # every seq below it has been received
        self.cwnd = self.timeouts.window  # requests allowed in flight now (shrinks to 1 on a stall)
        self.max_window = self.timeouts.window  # drops to 1 for a vehicle that ignores pipelined requests
        self._round: set[int] = set()  # the requests resent at the last stall
        self._round_answered = 0
        self.sent_at: dict[int, float] = {}
        self._now = 0.0
        self._last_arrival: int | None = None
        self._walk: int | None = None  # walking: the already-held seq last requested to resync the vehicle

    def start(self, now: float) -> list[Message]:
        self._expect(TransferPhase.IDLE)
        return self._list(now)

    def _list(self, now: float) -> list[Message]:
        self.phase = TransferPhase.AWAIT_COUNT
        req = self.mav.mission_request_list_encode(self.target_system, self.target_component, self.mission_type)
        return self._arm(now, self.timeouts.step_s, [req])

    def _stage(self) -> tuple[str, int | None]:
        if self.phase is TransferPhase.AWAIT_COUNT:
            return "MISSION_COUNT", None
        return "MISSION_ITEM_INT", min(self.inflight) if self.inflight else None

    def _timeout_now(self) -> float:
        return self.timeouts.item_s if self.phase is TransferPhase.AWAIT_ITEMS else self.timeouts.step_s

    def _retries_now(self) -> int:
        items = self.phase is TransferPhase.AWAIT_ITEMS
        return self.timeouts.item_retries if items else self.timeouts.retries

    def _request(self, seq: int) -> Message:
        self.sent_at[seq] = self._now
        return self.mav.mission_request_int_encode(self.target_system, self.target_component, seq,
                                                   self.mission_type)

    def _stale(self) -> list[int]:
        """In-flight requests unanswered for ``item_s``: asked again while the others keep flowing."""
        return sorted(s for s in self.inflight if self._now - self.sent_at.get(s, self._now) >= self.timeouts.item_s)

    def _fill(self) -> list[int]:
        """Add the lowest missing seqs to the in-flight set until it holds ``window``; return those added."""
        assert self.count is not None
        added: list[int] = []
        while self._low < self.count and self._low in self.items:
            self._low += 1
        seq = self._low
        while len(self.inflight) < self.cwnd and seq < self.count:
            if seq not in self.items and seq not in self.inflight:
                self.inflight.add(seq)
                added.append(seq)
            seq += 1
        return added

    def _pending(self) -> list[Message]:
        seqs = sorted(self.inflight)
        if self._walk is not None:
            seqs.insert(0, self._walk)
        return [self._request(s) for s in seqs]

    def on_timeout(self, now: float) -> list[Message]:
        if self.done or self.deadline is None or now < self.deadline:
            return []
        self._now = now
        # Judge the previous resend round: a vehicle that answers requests in any order answers most of them
        # (81% at 10% loss each way); one that serves strictly in sequence answers the first only.
        if (self.phase is TransferPhase.AWAIT_ITEMS and self.max_window > 1 and len(self._round) >= _ROUND_MIN
                and self._round_answered * 4 < len(self._round)):
            log.info("download: vehicle %d serves requests strictly in order; one at a time from now on",
                     self.target_system)
            self.max_window = 1
        if (self.phase is TransferPhase.AWAIT_ITEMS and self.attempts > self.timeouts.item_retries
                and self.restarts_left):
            self.restarts_left -= 1
            self.restarts += 1
            self.inflight.clear()
            self._walk = None
            log.info("download: item %s unanswered, starting over (keeping %d items)", self._stage()[1],
                     len(self.items))
            return self._list(now)
        if self.phase is TransferPhase.AWAIT_ITEMS and self.inflight and self.max_window == 1:
            # Strictly in order: ask again for the lowest missing item only. (Such a vehicle ignores the others,
            # and counts each repeat of an item it already sent against its retries.)
            self.cwnd = 1
            self.inflight = {min(self.inflight)}
        if self.phase is TransferPhase.AWAIT_ITEMS:
            self._round = set(self.inflight)
            self._round_answered = 0
        if self.phase is TransferPhase.AWAIT_ITEMS and self.attempts >= 1 and self._walk is None \
                and self._last_arrival is not None:
            nxt = self._last_arrival + 1
            if self.count is not None and nxt < self.count and nxt in self.items:
                self._walk = nxt  # the vehicle may be serving strictly after the last item it sent
        return super().on_timeout(now)

    def _resend(self) -> list[Message]:
        # Built only when needed: the in-flight set changes with every item.
        return self._pending() if self.phase is TransferPhase.AWAIT_ITEMS else list(self._last)

    def on_message(self, msg: Message, now: float) -> list[Message]:
        if self.done or not self._ours(msg):
            return []
        self._now = now
        kind = msg.get_type()
        if kind == "MISSION_COUNT":
            if self.phase is not TransferPhase.AWAIT_COUNT:
                return []  # a duplicate count
            count = int(msg.count)
            if count != self.count:
                self.items.clear()
                self._low = 0
            self.count = count
            if count == 0:
                self._finish([])
                return [self._ack(MissionResult.ACCEPTED)]
            self.phase = TransferPhase.AWAIT_ITEMS
            self._last_arrival = None
            if 0 in self.items:  # resuming: a strictly sequential vehicle serves 0 first
                self._walk = 0
            self._fill()
            self._arm(now, self.timeouts.item_s, [])
            return self._pending()
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            if self.phase is not TransferPhase.AWAIT_ITEMS:
                return []
            assert self.count is not None
            seq = int(msg.seq)
            if not 0 <= seq < self.count:
                return []
            self._last_arrival = seq
            out: list[Message] = []
            if self._walk is not None and seq == self._walk:
                nxt = seq + 1
                if nxt < self.count and nxt in self.items:
                    self._walk = nxt
                else:
                    self._walk = None
                    if nxt < self.count:
                        self.inflight.add(nxt)
                if nxt < self.count:
                    out.append(self._request(nxt))
            if seq in self.items:
                if out:
                    self._arm(now, self.timeouts.item_s, [])
                return out  # a duplicate: already have it
            self.items[seq] = codec.item_from_wire(msg)
            self.inflight.discard(seq)
            if seq in self._round:
                self._round_answered += 1
            self.cwnd = min(self.max_window, self.cwnd + 1)
            if len(self.items) == self.count:
                self._finish([self.items[s] for s in range(self.count)])
                return [self._ack(MissionResult.ACCEPTED)]
            sent = {int(m.seq) for m in out}
            fresh = self._fill()
            out += [self._request(s) for s in self._stale() + fresh if s not in sent]
            self._arm(now, self.timeouts.item_s, [])
            return out
        if kind == "MISSION_ACK":
            result = int(msg.type)
            if result in (MissionResult.ACCEPTED, MissionResult.INVALID_SEQUENCE):
                return []
            self._reject(msg)
        return []
