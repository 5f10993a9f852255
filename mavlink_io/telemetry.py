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

``observe(msg, t_s)`` is the same parsing as one typed observation, for a consumer that keeps its own per-leg
state (the vehicle adapter): ``MISSION_ITEM_REACHED`` -> :class:`ItemReachedIn` (every copy: a leg uploaded again
reuses seqs), ``MISSION_CURRENT`` -> :class:`MissionStatusIn`, boot time (``ATTITUDE``/``SYSTEM_TIME``) running
backwards -> :class:`RebootIn`, ``MARS_DETECTION`` -> :class:`DetectionIn`; positions and battery as above.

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
from mavlink_io.enums import MavMissionState

#: A vehicle's latest position as telemetry keeps it (``TelemetryIn.positions``): the type the vehicle adapter
#: reads, without reaching into the codec (tests/test_architecture.py).
Position = codec.Position
from mavlink_io.link import Link, LinkState
from mission.events import BatteryStatus, DroneMoved, Event, ItemReached, LinkStateChanged, Reading
from mission.grid import Grid

log = logging.getLogger(__name__)

TELEMETRY_TYPES = frozenset({"GLOBAL_POSITION_INT", "MISSION_ITEM_REACHED", "SYS_STATUS", "BATTERY_STATUS",
                             "MARS_DETECTION", "MISSION_CURRENT"})
BOOT_TYPES = frozenset({"ATTITUDE", "SYSTEM_TIME"})
#: what :meth:`TelemetryIn.observe` reads (the boot time of these tells a reboot)
OBSERVED_TYPES = TELEMETRY_TYPES | BOOT_TYPES
#: a boot time this much (and at least half) below the last one is a reboot, not reordered datagrams
REBOOT_MARGIN_MS = 2000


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
    """One received ``MARS_DETECTION`` of vehicle ``system_id``: ``reading`` to store (then send ``ack``), or
    ``None`` with ``unstorable`` naming why it can never be stored (then send ``ack`` at once, so the vehicle stops
    resending it)."""

    seq: int
    reading: Reading | None
    ack: Message
    unstorable: str | None = None
    system_id: int = 0


@dataclass(frozen=True, slots=True)
class ItemReachedIn:
    """One ``MISSION_ITEM_REACHED`` copy: vehicle ``system_id`` reached mission item ``seq``."""

    t_s: float
    system_id: int
    seq: int


@dataclass(frozen=True, slots=True)
class MissionStatusIn:
    """One ``MISSION_CURRENT``: the active item ``seq``, the mission size ``total`` (0 if the vehicle does not say)
    and ``state`` (``MISSION_STATE``; UNKNOWN if the vehicle does not say)."""

    t_s: float
    system_id: int
    seq: int
    total: int
    state: MavMissionState

    @property
    def active(self) -> bool:
        return self.state is MavMissionState.ACTIVE

    @property
    def complete(self) -> bool:
        return self.state is MavMissionState.COMPLETE


@dataclass(frozen=True, slots=True)
class RebootIn:
    """Vehicle ``system_id`` rebooted: its boot time went back from ``last_boot_ms`` to ``boot_ms``."""

    t_s: float
    system_id: int
    boot_ms: int
    last_boot_ms: int


#: what :meth:`TelemetryIn.observe` makes of one message
Observation = DroneMoved | BatteryStatus | ItemReachedIn | MissionStatusIn | RebootIn | DetectionIn


def _mission_state(value: int) -> MavMissionState:
    try:
        return MavMissionState(value)
    except ValueError:
        return MavMissionState.UNKNOWN


class TelemetryIn:
    """``grid`` places positions and detections; ``grids`` overrides it per system id (vehicles of one link may
    fly missions on different grids)."""

    def __init__(self, mav: mavlink.MAVLink, *, grid: Grid | None = None) -> None:
        self.mav = mav
        self.grid = grid
        self.grids: dict[int, Grid] = {}
        self.positions: dict[int, codec.Position] = {}
        self.progress: dict[int, MissionProgress] = {}
        self.reached: dict[int, int] = {}
        self._cells: dict[int, tuple[int, int] | None] = {}
        self._battery: dict[int, tuple[int, float]] = {}
        self._boot_ms: dict[int, int] = {}

    def grid_of(self, system_id: int) -> Grid | None:
        return self.grids.get(system_id, self.grid)

    def cell_of(self, system_id: int) -> tuple[int, int] | None:
        """The grid cell vehicle ``system_id`` was last seen over (``None``: unknown or off the grid)."""
        pos, grid = self.positions.get(system_id), self.grid_of(system_id)
        return grid.cell_of(pos.lat_deg, pos.lon_deg) if pos is not None and grid is not None else None

    def handle(self, msg: Message, t_s: float) -> tuple[list[Event], list[Message]]:
        obs = self.observe(msg, t_s)
        if isinstance(obs, (DroneMoved, BatteryStatus)):
            return [obs], []
        if isinstance(obs, ItemReachedIn):
            if self.reached.get(obs.system_id) == obs.seq:
                return [], []
            self.reached[obs.system_id] = obs.seq
            return [ItemReached(t_s, obs.system_id, obs.seq)], []
        if isinstance(obs, MissionStatusIn):
            self.progress[obs.system_id] = MissionProgress(obs.seq, obs.total, obs.complete)
            return [], []
        if isinstance(obs, DetectionIn):
            return ([obs.reading] if obs.reading is not None else []), [obs.ack]
        return [], []

    def observe(self, msg: Message, t_s: float) -> Observation | None:
        """What one message says (``None``: nothing new, or not a telemetry message)."""
        sysid = msg.get_srcSystem()
        kind = msg.get_type()
        if kind == "GLOBAL_POSITION_INT":
            pos = codec.position_from_wire(msg)
            if not _on_earth(pos.lat_deg, pos.lon_deg):
                return None  # a corrupt or hostile position: not a place, not kept
            self.positions[sysid] = pos
            grid = self.grid_of(sysid)
            if grid is None:
                return None
            cell = grid.cell_of(pos.lat_deg, pos.lon_deg)
            if cell is None or cell == self._cells.get(sysid):
                self._cells[sysid] = cell
                return None
            self._cells[sysid] = cell
            return DroneMoved(t_s, sysid, cell[0], cell[1])
        if kind == "MISSION_ITEM_REACHED":
            return ItemReachedIn(t_s, sysid, int(msg.seq))
        if kind == "MISSION_CURRENT":
            return MissionStatusIn(t_s, sysid, int(msg.seq), int(getattr(msg, "total", 0)),
                                   _mission_state(int(getattr(msg, "mission_state", 0))))
        if kind in BOOT_TYPES:
            boot_ms = int(getattr(msg, "time_boot_ms", 0))
            last = self._boot_ms.get(sysid)
            self._boot_ms[sysid] = boot_ms
            if last is not None and boot_ms + REBOOT_MARGIN_MS < last and boot_ms < last // 2:
                return RebootIn(t_s, sysid, boot_ms, last)
            return None
        if kind in ("SYS_STATUS", "BATTERY_STATUS"):
            bat = codec.battery_from_wire(msg)
            key = (-1 if math.isnan(bat.remaining_pct) else round(bat.remaining_pct), bat.voltage_v)
            last_bat = self._battery.get(sysid)
            if last_bat is not None and last_bat[0] == key[0] and (
                    (math.isnan(last_bat[1]) and math.isnan(key[1])) or abs(last_bat[1] - key[1]) < 0.1):
                return None
            self._battery[sysid] = key
            pct = None if math.isnan(bat.remaining_pct) else bat.remaining_pct  # unknown is None in the log
            volt = None if math.isnan(bat.voltage_v) else bat.voltage_v
            return BatteryStatus(t_s, sysid, pct, volt)
        if kind == "MARS_DETECTION":
            return self.detection(msg, t_s)
        return None

    def detection(self, msg: Message, t_s: float) -> DetectionIn:
        """What one copy of a ``MARS_DETECTION`` is (no de-duplication here: see the module's docstring)."""
        sysid = msg.get_srcSystem()
        det = codec.detection_from_wire(msg)
        ack = codec.detection_ack_to_wire(self.mav, det.seq, target_system=sysid,
                                          target_component=msg.get_srcComponent())
        row, col = det.row, det.col
        grid = self.grid_of(sysid)
        if row < 0 or col < 0 or (grid is not None and not grid.contains(row, col)):
            cell = grid.cell_of(det.lat_deg, det.lon_deg) \
                if grid is not None and _on_earth(det.lat_deg, det.lon_deg) else None
            if cell is None:
                return DetectionIn(det.seq, None, ack, unstorable="off_grid", system_id=sysid)
            row, col = cell
        reading = Reading(t_s, row, col, det.present, source="mavlink", system_id=sysid, seq=det.seq,
                          confidence=det.confidence)
        return DetectionIn(det.seq, reading, ack, system_id=sysid)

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
