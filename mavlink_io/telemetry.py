"""Telemetry in: vehicle messages become :mod:`mission.events`.

:class:`TelemetryIn` is the socket-free part. ``handle(msg, t_s)`` returns ``(events, replies)``:

* ``GLOBAL_POSITION_INT`` -> :class:`~mission.events.DroneMoved` when the vehicle's grid cell changes (positions
  outside the grid produce nothing); the latest :class:`~mavlink_io.codec.Position` is kept in ``positions``;
* ``MISSION_ITEM_REACHED`` -> :class:`~mission.events.ItemReached` (a repeat of the same seq is dropped);
* ``SYS_STATUS``/``BATTERY_STATUS`` -> :class:`~mission.events.BatteryStatus` when the rounded percentage or the
  voltage (by 0.1 V) changes;
* ``MARS_DETECTION`` -> :class:`~mission.events.Reading`, and its ``MARS_DETECTION_ACK`` in ``replies``, for
  every copy: :meth:`TelemetryIn.detection` says what a detection is (a reading to store, or one that can never be
  stored, with the reason) and leaves de-duplication to whoever stores readings, because only the store knows
  whether a copy was kept (a copy seen but not stored must not make its resend look like a duplicate).
  A detection with row/col -1 is placed with the grid; one that cannot be placed can never be stored.

Send an acknowledgement only after its reading is stored: an acknowledged detection must survive a restart.
:func:`events` does exactly that over a :class:`~mavlink_io.link.Link` for a consumer that keeps what it is given
(link states become :class:`~mission.events.LinkStateChanged` too).
"""

from __future__ import annotations

import asyncio
import logging
import math
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass

from mavlink_io import codec
from mavlink_io.codec import Message
from mavlink_io.dialect import mars as mavlink
from mavlink_io.link import Link, LinkState
from mission.events import BatteryStatus, DroneMoved, Event, ItemReached, LinkStateChanged, Reading
from mission.grid import Grid

log = logging.getLogger(__name__)

TELEMETRY_TYPES = frozenset({"GLOBAL_POSITION_INT", "MISSION_ITEM_REACHED", "SYS_STATUS", "BATTERY_STATUS",
                             "MARS_DETECTION", "MISSION_CURRENT"})


def _on_earth(lat_deg: float, lon_deg: float) -> bool:
    """Whether a wire position is a place at all (degE7 fields can say 214 degrees north)."""
    return -90.0 <= lat_deg <= 90.0 and -180.0 <= lon_deg <= 180.0


@dataclass(frozen=True, slots=True)
class MissionProgress:
    """From ``MISSION_CURRENT``: the active item, the mission size (0 if the vehicle does not say) and whether
    the mission is complete (``mission_state`` 5)."""

    seq: int
    total: int
    complete: bool


@dataclass(frozen=True, slots=True)
class DetectionIn:
    """One received ``MARS_DETECTION``: ``reading`` to store (then send ``ack``), or ``None`` with ``unstorable``
    naming why it can never be stored (then send ``ack`` at once, so the vehicle stops resending it)."""

    seq: int
    reading: Reading | None
    ack: Message
    unstorable: str | None = None


class TelemetryIn:
    def __init__(self, mav: mavlink.MAVLink, *, grid: Grid | None = None) -> None:
        self.mav = mav
        self.grid = grid
        self.positions: dict[int, codec.Position] = {}
        self.progress: dict[int, MissionProgress] = {}
        self.reached: dict[int, int] = {}
        self._cells: dict[int, tuple[int, int] | None] = {}
        self._battery: dict[int, tuple[int, float]] = {}

    def handle(self, msg: Message, t_s: float) -> tuple[list[Event], list[Message]]:
        sysid = msg.get_srcSystem()
        kind = msg.get_type()
        if kind == "GLOBAL_POSITION_INT":
            pos = codec.position_from_wire(msg)
            if not _on_earth(pos.lat_deg, pos.lon_deg):
                return [], []  # a corrupt or hostile position: not a place, not kept
            self.positions[sysid] = pos
            if self.grid is None:
                return [], []
            cell = self.grid.cell_of(pos.lat_deg, pos.lon_deg)
            if cell is None or cell == self._cells.get(sysid):
                self._cells[sysid] = cell
                return [], []
            self._cells[sysid] = cell
            return [DroneMoved(t_s, sysid, cell[0], cell[1])], []
        if kind == "MISSION_ITEM_REACHED":
            seq = int(msg.seq)
            if self.reached.get(sysid) == seq:
                return [], []
            self.reached[sysid] = seq
            return [ItemReached(t_s, sysid, seq)], []
        if kind == "MISSION_CURRENT":
            self.progress[sysid] = MissionProgress(int(msg.seq), int(getattr(msg, "total", 0)),
                                                   int(getattr(msg, "mission_state", 0)) == 5)
            return [], []
        if kind in ("SYS_STATUS", "BATTERY_STATUS"):
            bat = codec.battery_from_wire(msg)
            key = (-1 if math.isnan(bat.remaining_pct) else round(bat.remaining_pct), bat.voltage_v)
            last = self._battery.get(sysid)
            if last is not None and last[0] == key[0] and (
                    (math.isnan(last[1]) and math.isnan(key[1])) or abs(last[1] - key[1]) < 0.1):
                return [], []
            self._battery[sysid] = key
            pct = None if math.isnan(bat.remaining_pct) else bat.remaining_pct  # unknown is None in the log
            volt = None if math.isnan(bat.voltage_v) else bat.voltage_v
            return [BatteryStatus(t_s, sysid, pct, volt)], []
        if kind == "MARS_DETECTION":
            det = self.detection(msg, t_s)
            return ([det.reading] if det.reading is not None else []), [det.ack]
        return [], []

    def detection(self, msg: Message, t_s: float) -> DetectionIn:
        """What one copy of a ``MARS_DETECTION`` is (no de-duplication here: see the module's docstring)."""
        sysid = msg.get_srcSystem()
        det = codec.detection_from_wire(msg)
        ack = codec.detection_ack_to_wire(self.mav, det.seq, target_system=sysid,
                                          target_component=msg.get_srcComponent())
        row, col = det.row, det.col
        if row < 0 or col < 0 or (self.grid is not None and not self.grid.contains(row, col)):
            cell = self.grid.cell_of(det.lat_deg, det.lon_deg) \
                if self.grid is not None and _on_earth(det.lat_deg, det.lon_deg) else None
            if cell is None:
                return DetectionIn(det.seq, None, ack, unstorable="off_grid")
            row, col = cell
        reading = Reading(t_s, row, col, det.present, source="mavlink", system_id=sysid, seq=det.seq,
                          confidence=det.confidence)
        return DetectionIn(det.seq, reading, ack)

    @staticmethod
    def link_event(system_id: int, state: LinkState, t_s: float) -> LinkStateChanged:
        return LinkStateChanged(t_s, system_id, state.value)


async def events(link: Link, telemetry: TelemetryIn, *, system_id: int | None = None,
                 clock: Callable[[], float] | None = None) -> AsyncIterator[Event]:
    """Events from ``link`` (one vehicle or all). Acks are sent when the consumer asks for the next event,
    i.e. after it has stored the ones before. ``clock`` gives ``t_s`` (default: the event loop's clock)."""
    loop = asyncio.get_running_loop()
    now = clock or loop.time
    pending: asyncio.Queue[Event] = asyncio.Queue()
    delivered: set[tuple[int, int | None]] = set()  # readings already given to the consumer, which keeps them

    def on_state(sysid: int, state: LinkState, _t: float) -> None:
        if system_id is None or sysid == system_id:
            pending.put_nowait(TelemetryIn.link_event(sysid, state, now()))

    unsubscribe = link.on_state_change(on_state)
    sub = link.subscribe(system_id, TELEMETRY_TYPES)
    try:
        while True:
            while not pending.empty():
                yield pending.get_nowait()
            getter = asyncio.ensure_future(sub.get())
            waiter = asyncio.ensure_future(pending.get())
            done, _ = await asyncio.wait({getter, waiter}, return_when=asyncio.FIRST_COMPLETED)
            for fut in (getter, waiter):
                if fut not in done:
                    fut.cancel()
            if waiter in done:
                yield waiter.result()
            if getter in done:
                evs, replies = telemetry.handle(getter.result(), now())
                for ev in evs:
                    if isinstance(ev, Reading):
                        key = (ev.system_id, ev.seq)
                        if key in delivered:
                            continue  # the consumer has it: only the ack is sent again
                        delivered.add(key)
                    yield ev
                for reply in replies:
                    link.send(reply)
    finally:
        unsubscribe()
        sub.close()
