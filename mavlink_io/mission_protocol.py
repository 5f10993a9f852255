"""The MAVLink mission protocol, ground-station side, as socket-free state machines.

A transfer is fed what the vehicle sent (:meth:`Transfer.on_message`) and the passing of time
(:meth:`Transfer.on_timeout`, called when ``now >= transfer.deadline``); each call returns the messages to send.
When :attr:`Transfer.done` is true, :attr:`Transfer.result` holds the outcome. Failures raise from the call that
detects them: :class:`MissionRejectedError` (the vehicle's ``MAV_MISSION_RESULT``) or :class:`MissionTimeoutError`
(a step ran out of retries). The thin asyncio driver is :func:`mavlink_io.mission_client.run_transfer`.

Behaviour that survives lossy links (see docs/mavlink.md):

* every request is answered, however often it comes and in whatever order (idempotent); requests for a seq
  outside the mission are ignored, not fatal;
* legacy ``MISSION_REQUEST`` is answered like ``MISSION_REQUEST_INT`` (with ``MISSION_ITEM_INT`` unless
  ``legacy_items`` is set), and a legacy ``MISSION_ITEM`` is accepted in a download;
* a stray ``MISSION_ACK(INVALID_SEQUENCE)`` does not end a transfer, and an ``ACCEPTED`` ack counts only once the
  last item has been sent (a late ack of an earlier transfer cannot end this one);
* on a timeout the last message is sent again, up to ``retries`` times per step.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from enum import Enum
from typing import Any

from mavlink_io import codec
from mavlink_io.codec import Message
from mavlink_io.dialect import mars as mavlink
from mavlink_io.errors import MissionRejectedError, MissionResult, MissionTimeoutError
from mavlink_io.items import MissionItem, MissionType

log = logging.getLogger(__name__)
_ROUND_MIN = 4  # resent requests needed to judge whether the vehicle serves out of order


@dataclass(frozen=True, slots=True)
class Timeouts:
    """Per-step timeouts and retries. Spec defaults: 1.5 s per step and 5 retries; 250 ms is allowed for item
    requests, and a download re-requests an item up to ``item_retries`` times (10 x 0.25 s waits less in total
    than 5 x 1.5 s, and survives 10% loss on a 500-item mission). Retries count consecutive timeouts of one
    step: any progress resets them. ``window`` is how many item requests a download keeps in flight (1 =
    strictly one at a time, as the spec describes; more pipelines like MAVProxy does)."""

    step_s: float = 1.5
    item_s: float = 0.25
    retries: int = 5
    item_retries: int = 10
    window: int = 32

    def __post_init__(self) -> None:
        if self.step_s <= 0 or self.item_s <= 0:
            raise ValueError(f"timeouts must be positive, got step_s={self.step_s}, item_s={self.item_s}")
        if self.retries < 0 or self.item_retries < 0:
            raise ValueError(f"retries must be >= 0, got {self.retries}, {self.item_retries}")
        if self.window < 1:
            raise ValueError(f"window must be >= 1, got {self.window}")


class Phase(Enum):
    IDLE = "idle"
    AWAIT_COUNT = "await_count"        # download: MISSION_REQUEST_LIST sent
    AWAIT_REQUEST = "await_request"    # upload: MISSION_COUNT or an item sent, waiting for the next request
    AWAIT_ITEMS = "await_items"        # download: item requests in flight
    AWAIT_ACK = "await_ack"            # upload: last item sent / clear: MISSION_CLEAR_ALL sent
    DONE = "done"


class Transfer:
    """Common machinery: target, identity, phase, deadline and retries."""

    operation = "transfer"

    def __init__(self, mav: mavlink.MAVLink, *, target_system: int, target_component: int = 1,
                 mission_type: int = MissionType.MISSION, timeouts: Timeouts | None = None) -> None:
        self.mav = mav
        self.target_system = target_system
        self.target_component = target_component
        self.mission_type = int(mission_type)
        self.timeouts = timeouts or Timeouts()
        self.phase = Phase.IDLE
        self.deadline: float | None = None
        self.attempts = 0
        self.result: Any = None
        self.resends = 0
        self._last: list[Message] = []

    @property
    def done(self) -> bool:
        return self.phase is Phase.DONE

    def _expect(self, *phases: Phase) -> None:
        if self.phase not in phases:
            raise RuntimeError(f"{self.operation}: expected phase {'/'.join(p.value for p in phases)}, "
                               f"got {self.phase.value}")

    def _arm(self, now: float, timeout_s: float, msgs: list[Message]) -> list[Message]:
        """Remember ``msgs`` as what to resend, reset the retry count and set the deadline."""
        self._last = msgs
        self.attempts = 1
        self.deadline = now + timeout_s
        return msgs

    def _finish(self, result: Any) -> None:
        self.phase = Phase.DONE
        self.deadline = None
        self.result = result

    def _ours(self, msg: Message) -> bool:
        """From our target and about our mission type (MAVLink 1 frames have no mission_type: 0)."""
        if msg.get_srcSystem() != self.target_system:
            return False
        return int(getattr(msg, "mission_type", 0)) == self.mission_type

    def _stage(self) -> tuple[str, int | None]:
        return self.phase.value, None

    def on_timeout(self, now: float) -> list[Message]:
        """Resend the last step, or raise :class:`MissionTimeoutError` once ``retries`` resends are used up."""
        if self.done or self.deadline is None or now < self.deadline:
            return []
        if self.attempts > self._retries_now():
            stage, seq = self._stage()
            raise MissionTimeoutError(operation=self.operation, stage=stage, attempts=self.attempts,
                                      mission_type=self.mission_type, seq=seq)
        self.attempts += 1
        self.resends += 1
        self.deadline = now + self._timeout_now()
        return self._resend()

    def _resend(self) -> list[Message]:
        return list(self._last)

    def _timeout_now(self) -> float:
        return self.timeouts.step_s

    def _retries_now(self) -> int:
        return self.timeouts.retries

    def _ack(self, result: int) -> Message:
        return self.mav.mission_ack_encode(self.target_system, self.target_component, result, self.mission_type)

    def _reject(self, msg: Message, seq: int | None = None) -> None:
        raise MissionRejectedError(MissionResult.of(int(msg.type)), operation=self.operation,
                                   mission_type=self.mission_type, seq=seq)


#: ``MISSION_COUNT.count`` and every item ``seq`` are uint16.
MAX_MISSION_ITEMS = 65535


class Upload(Transfer):
    """Upload ``items`` (seq 0..n-1, in order). Result: the number of items accepted."""

    operation = "upload"

    def __init__(self, mav: mavlink.MAVLink, items: list[MissionItem], *, target_system: int,
                 target_component: int = 1, mission_type: int = MissionType.MISSION,
                 timeouts: Timeouts | None = None, legacy_items: bool = False, restarts: int = 2) -> None:
        super().__init__(mav, target_system=target_system, target_component=target_component,
                         mission_type=mission_type, timeouts=timeouts)
        self.restarts_left = restarts
        self.restarts = 0
        if self.mission_type == MissionType.ALL:
            raise ValueError("upload needs one mission type (mission, fence or rally), not ALL")
        if len(items) > MAX_MISSION_ITEMS:  # MISSION_COUNT is a uint16: packing more would fail mid-transfer
            raise ValueError(f"a MAVLink mission holds at most {MAX_MISSION_ITEMS} items, got {len(items)}")
        self.items = [it if it.seq == i else it.with_seq(i) for i, it in enumerate(items)]
        for it in self.items:
            if int(it.mission_type) != self.mission_type:
                raise ValueError(f"item {it.seq} has mission_type {it.mission_type}, upload is {self.mission_type}")
        self.legacy_items = legacy_items
        self._encoded: dict[int, Message] = {}
        self.sent: set[int] = set()
        self.last_seq: int | None = None

    def start(self, now: float) -> list[Message]:
        self._expect(Phase.IDLE)
        return self._count(now)

    def _count(self, now: float) -> list[Message]:
        self.phase = Phase.AWAIT_REQUEST if self.items else Phase.AWAIT_ACK
        self.sent.clear()
        self.last_seq = None
        count = self.mav.mission_count_encode(self.target_system, self.target_component, len(self.items),
                                              self.mission_type)
        return self._arm(now, self.timeouts.step_s, [count])

    def on_timeout(self, now: float) -> list[Message]:
        """As :meth:`Transfer.on_timeout`; but when the vehicle stops requesting mid-transfer (it gave up on
        its side), the upload starts over with ``MISSION_COUNT``, up to ``restarts`` times."""
        if (not self.done and self.deadline is not None and now >= self.deadline and self.restarts_left
                and self.attempts > self.timeouts.retries and self.last_seq is not None
                and self.phase is Phase.AWAIT_REQUEST):
            self.restarts_left -= 1
            self.restarts += 1
            log.info("upload: vehicle stopped requesting after item %d; starting over", self.last_seq)
            return self._count(now)
        return super().on_timeout(now)

    def _item(self, seq: int, legacy: bool) -> Message:
        if legacy:
            return codec.item_to_legacy(self.mav, self.items[seq], target_system=self.target_system,
                                        target_component=self.target_component)
        msg = self._encoded.get(seq)
        if msg is None:  # encoded once: the same message answers every repeat of a request
            msg = self._encoded[seq] = codec.item_to_int(self.mav, self.items[seq], target_system=self.target_system,
                                                         target_component=self.target_component)
        return msg

    def _stage(self) -> tuple[str, int | None]:
        if self.phase is Phase.AWAIT_ACK:
            return "MISSION_ACK", self.last_seq
        return "MISSION_REQUEST", None if self.last_seq is None else self.last_seq + 1

    def on_message(self, msg: Message, now: float) -> list[Message]:
        if self.done or not self._ours(msg):
            return []
        kind = msg.get_type()
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            seq = int(msg.seq)
            if not 0 <= seq < len(self.items):
                log.debug("upload: ignoring request for seq %d of %d", seq, len(self.items))
                return []
            self.sent.add(seq)
            legacy = self.legacy_items and kind == "MISSION_REQUEST"
            reply = self._item(seq, legacy)
            if self.last_seq is not None and seq < self.last_seq:
                # A late or repeated request: answer it, but keep waiting on (and resending) the furthest item,
                # so a stale request cannot pull the transfer back once the vehicle has moved on.
                self.deadline = now + self.timeouts.step_s
                return [reply]
            self.last_seq = seq
            final = seq == len(self.items) - 1
            self.phase = Phase.AWAIT_ACK if final else Phase.AWAIT_REQUEST
            # Mid-transfer the vehicle re-requests what it misses; a resent item would only be a duplicate
            # (some vehicles, MAVSDK's MissionRawServer among them, store duplicates). After the last item the
            # ack may be lost: resending that item makes the vehicle acknowledge again.
            self._arm(now, self.timeouts.step_s, [reply] if final else [])
            return [reply]
        if kind == "MISSION_ACK":
            result = int(msg.type)
            if result == MissionResult.ACCEPTED:
                # Only an ack after the last item (or of an empty mission) ends the upload.
                if not self.items or (len(self.items) - 1) in self.sent:
                    self._finish(len(self.items))
                return []
            if result == MissionResult.INVALID_SEQUENCE:
                log.debug("upload: ignoring MISSION_ACK(INVALID_SEQUENCE)")
                return []
            self._reject(msg, self.last_seq)
        return []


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
        self._expect(Phase.IDLE)
        return self._list(now)

    def _list(self, now: float) -> list[Message]:
        self.phase = Phase.AWAIT_COUNT
        req = self.mav.mission_request_list_encode(self.target_system, self.target_component, self.mission_type)
        return self._arm(now, self.timeouts.step_s, [req])

    def _stage(self) -> tuple[str, int | None]:
        if self.phase is Phase.AWAIT_COUNT:
            return "MISSION_COUNT", None
        return "MISSION_ITEM_INT", min(self.inflight) if self.inflight else None

    def _timeout_now(self) -> float:
        return self.timeouts.item_s if self.phase is Phase.AWAIT_ITEMS else self.timeouts.step_s

    def _retries_now(self) -> int:
        return self.timeouts.item_retries if self.phase is Phase.AWAIT_ITEMS else self.timeouts.retries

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
        if (self.phase is Phase.AWAIT_ITEMS and self.max_window > 1 and len(self._round) >= _ROUND_MIN
                and self._round_answered * 4 < len(self._round)):
            log.info("download: vehicle %d serves requests strictly in order; one at a time from now on",
                     self.target_system)
            self.max_window = 1
        if self.phase is Phase.AWAIT_ITEMS and self.attempts > self.timeouts.item_retries and self.restarts_left:
            self.restarts_left -= 1
            self.restarts += 1
            self.inflight.clear()
            self._walk = None
            log.info("download: item %s unanswered, starting over (keeping %d items)", self._stage()[1],
                     len(self.items))
            return self._list(now)
        if self.phase is Phase.AWAIT_ITEMS and self.inflight and self.max_window == 1:
            # Strictly in order: ask again for the lowest missing item only. (Such a vehicle ignores the others,
            # and counts each repeat of an item it already sent against its retries.)
            self.cwnd = 1
            self.inflight = {min(self.inflight)}
        if self.phase is Phase.AWAIT_ITEMS:
            self._round = set(self.inflight)
            self._round_answered = 0
        if self.phase is Phase.AWAIT_ITEMS and self.attempts >= 1 and self._walk is None \
                and self._last_arrival is not None:
            nxt = self._last_arrival + 1
            if self.count is not None and nxt < self.count and nxt in self.items:
                self._walk = nxt  # the vehicle may be serving strictly after the last item it sent
        return super().on_timeout(now)

    def _resend(self) -> list[Message]:
        # Built only when needed: the in-flight set changes with every item.
        return self._pending() if self.phase is Phase.AWAIT_ITEMS else list(self._last)

    def on_message(self, msg: Message, now: float) -> list[Message]:
        if self.done or not self._ours(msg):
            return []
        self._now = now
        kind = msg.get_type()
        if kind == "MISSION_COUNT":
            if self.phase is not Phase.AWAIT_COUNT:
                return []  # a duplicate count
            count = int(msg.count)
            if count != self.count:
                self.items.clear()
                self._low = 0
            self.count = count
            if count == 0:
                self._finish([])
                return [self._ack(MissionResult.ACCEPTED)]
            self.phase = Phase.AWAIT_ITEMS
            self._last_arrival = None
            if 0 in self.items:  # resuming: a strictly sequential vehicle serves 0 first
                self._walk = 0
            self._fill()
            self._arm(now, self.timeouts.item_s, [])
            return self._pending()
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            if self.phase is not Phase.AWAIT_ITEMS:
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


class Clear(Transfer):
    """``MISSION_CLEAR_ALL`` for one mission type or all (255). Result: ``None``."""

    operation = "clear"

    def start(self, now: float) -> list[Message]:
        self._expect(Phase.IDLE)
        self.phase = Phase.AWAIT_ACK
        msg = self.mav.mission_clear_all_encode(self.target_system, self.target_component, self.mission_type)
        return self._arm(now, self.timeouts.step_s, [msg])

    def _stage(self) -> tuple[str, int | None]:
        return "MISSION_ACK", None

    def on_message(self, msg: Message, now: float) -> list[Message]:
        if self.done or not self._ours(msg) or msg.get_type() != "MISSION_ACK":
            return []
        if int(msg.type) == MissionResult.ACCEPTED:
            self._finish(None)
            return []
        if int(msg.type) == MissionResult.INVALID_SEQUENCE:
            return []
        self._reject(msg)
        return []
