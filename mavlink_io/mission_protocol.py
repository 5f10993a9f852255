"""The MAVLink mission protocol, ground-station side, as socket-free state machines.

A transfer is fed what the vehicle sent (:meth:`Transfer.on_message`) and the passing of time
(:meth:`Transfer.on_timeout`, called when ``now >= transfer.deadline``); each call returns the messages to send.
When :attr:`Transfer.done` is true, :attr:`Transfer.result` holds the outcome; failures raise
:class:`MissionRejectedError` or :class:`MissionTimeoutError` from the call that detects them. The driver is
:func:`mavlink_io.driver.run`. This module holds :class:`Transfer`, :class:`Upload` and :class:`Clear`;
:mod:`mavlink_io.mission_download` the download. How each behaves on a lossy link: docs/mavlink.md ("Mission
protocol").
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


class TransferPhase(Enum):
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
        self.phase = TransferPhase.IDLE
        self.deadline: float | None = None
        self.attempts = 0
        self.result: Any = None
        self.resends = 0
        self._last: list[Message] = []

    @property
    def done(self) -> bool:
        return self.phase is TransferPhase.DONE

    def _expect(self, *phases: TransferPhase) -> None:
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
        self.phase = TransferPhase.DONE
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
        self._expect(TransferPhase.IDLE)
        return self._count(now)

    def _count(self, now: float) -> list[Message]:
        self.phase = TransferPhase.AWAIT_REQUEST if self.items else TransferPhase.AWAIT_ACK
        self.sent.clear()
        self.last_seq = None
        count = self.mav.mission_count_encode(self.target_system, self.target_component, len(self.items),
                                              self.mission_type)
        return self._arm(now, self.timeouts.step_s, [count])

    def on_timeout(self, now: float) -> list[Message]:
        """As :meth:`Transfer.on_timeout`; but when the vehicle stops requesting mid-transfer (it gave up on
        its side), the upload starts over with ``MISSION_COUNT``, up to ``restarts`` times (so it does when the
        vehicle says so, cancelling mid-transfer: :meth:`on_message`)."""
        if (not self.done and self.deadline is not None and now >= self.deadline and self.restarts_left
                and self.attempts > self.timeouts.retries and self.last_seq is not None
                and self.phase is TransferPhase.AWAIT_REQUEST):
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
        if self.phase is TransferPhase.AWAIT_ACK:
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
            self.phase = TransferPhase.AWAIT_ACK if final else TransferPhase.AWAIT_REQUEST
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
            if (result == MissionResult.OPERATION_CANCELLED and self.restarts_left and self.last_seq is not None
                    and self.phase is TransferPhase.AWAIT_REQUEST):
                # mid-transfer: the vehicle gave up waiting for an item (a slow or lossy radio), as a timeout
                # on this side does when its requests stop coming; start over, as on_timeout does then
                self.restarts_left -= 1
                self.restarts += 1
                log.info("upload: the vehicle cancelled after item %d (it timed out waiting); starting over",
                         self.last_seq)
                return self._count(now)
            self._reject(msg, self.last_seq)
        return []


class Clear(Transfer):
    """``MISSION_CLEAR_ALL`` for one mission type or all (255). Result: ``None``."""

    operation = "clear"

    def start(self, now: float) -> list[Message]:
        self._expect(TransferPhase.IDLE)
        self.phase = TransferPhase.AWAIT_ACK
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
