"""The vehicle adapter: a :class:`~api.service.MissionService`'s missions flown by MAVLink vehicles.

:class:`VehicleAdapter` opens one :class:`~mavlink_io.link.Link` per connection URL and joins every vehicle it
hears to the running mission that lists it (MAVLink system id ``s`` flies mission drone ``id_map.get(s, s)``):

* **Legs out.** On each plan (a plan listener of the service) a drone's robot leg becomes a leg mission
  (:func:`mavlink_io.waypoints.leg_mission`, no takeoff item, holding at the last cell) that is uploaded, verified
  by download and started; the first time (and after a reboot) the vehicle is armed and taken off to the
  mission's survey altitude first.
* **Telemetry in.** ``DroneMoved`` (only when the cell changes), ``BatteryStatus``, ``LinkStateChanged`` and
  ``Reading`` (from ``MARS_DETECTION``) go to :meth:`~api.service.MissionRuntime.submit`. A detection is
  acknowledged only after it is stored, and a detection (drone, seq) already in the store is acknowledged but not
  stored again, also across a restart of the service (the filter is seeded from the store). Readings are
  submitted with a re-plan, so the stored log always ends at a plan and a restart rebuilds the same guidance.
* **Turns pacing** (the study): the person acts; the adapter sees the plan that follows a new action and flies
  every drone's leg of that plan; when all legs are complete (or ``leg_timeout_s`` has passed) it submits the
  legs' ``ItemReached`` events in one batch with a re-plan: that plan is the next turn's guidance. While the
  drones fly, :meth:`VehicleAdapter.turn_view` says ``phase: "drones"`` (``GET /api/v1/missions/{id}/turn``).
* **Live pacing**: each drone flies its leg; at its end its ``ItemReached`` events are submitted with a re-plan
  and the drone flies its leg of the newest plan.
* **Loss and reboot.** A vehicle whose heartbeat stops (``LinkStateChanged`` "lost") or whose boot time runs
  backwards (a reboot: ``LinkStateChanged`` "rebooted") is waited for; when it is back, the rest of its current
  leg is uploaded again and verified (after arming and taking off again if it is on the ground) and the mission
  goes on. After a restart of the service, the adapter finds from the log which legs of the current turn are not
  flown yet and flies them when the vehicles are heard again.

Planning never runs here: the service plans off the event loop; plan listeners only record and start tasks.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import logging
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, Self

from api.errors import MissionEnded
from api.hub import ALL_CONDITIONS
from api.plan_view import PlanView
from api.service import MissionRuntime, MissionService
from api.views import turn_view
from mavlink_io.client import MavlinkClient
from mavlink_io.codec import Message
from mavlink_io.command import ArduCopterMode, Px4Mode
from mavlink_io.enums import MissionState
from mavlink_io.errors import CommandRejectedError, MavlinkIoError
from mavlink_io.geofence import area_fence_items
from mavlink_io.items import Cmd, Frame
from mavlink_io.link import Link, LinkState
from mavlink_io.mission_protocol import Timeouts
from mavlink_io.telemetry import TELEMETRY_TYPES, DetectionIn, TelemetryIn
from mavlink_io.waypoints import DEFAULT_HOLD_S, Flavour, Home, leg_mission
from mission import (
    BatteryStatus,
    DroneMoved,
    Event,
    EventError,
    Grid,
    ItemReached,
    LinkStateChanged,
    Reading,
    StoreError,
)
from mission.config import MissionConfig
from mission.scenario import Cell
from planner.turns import PlanKind, owed_legs

log = logging.getLogger(__name__)

Phase = Literal["person", "drones"]
_BOOT_TYPES = frozenset({"ATTITUDE", "SYSTEM_TIME"})
_WANTED = TELEMETRY_TYPES | _BOOT_TYPES
_REBOOT_MARGIN_MS = 2000
#: Unstorable detections closer together than this form one burst, logged once per reason.
_BURST_QUIET_S = 10.0


def _now() -> float:
    return time.time()


def _field(msg: Message, name: str) -> Any:
    """A message field (pymavlink's message classes are not typed); 0 when this version of it lacks one."""
    return getattr(msg, name, 0)


class VehicleUnavailable(Exception):
    """A vehicle that cannot fly legs now (it refuses to arm, e.g. on a low battery): it is released from the
    mission's turns until it reboots or reconnects."""

    def __init__(self, system_id: int, reason: str) -> None:
        super().__init__(f"vehicle {system_id} cannot fly: {reason}")
        self.system_id = system_id
        self.reason = reason


@dataclass(eq=False)
class Leg:
    """One drone's leg: ``cells`` in flight order. ``reached`` indexes the last cell the vehicle reached; the
    vehicle holds ``cells[offset:]`` as mission items ``first_seq ...`` (one upload, ``generation``)."""

    drone_id: int
    cells: tuple[Cell, ...]
    done: asyncio.Event = field(default_factory=asyncio.Event)
    running: asyncio.Event = field(default_factory=asyncio.Event)  # the vehicle flies the current upload
    reached: int = -1
    offset: int = 0
    first_seq: int = 0
    n_items: int = 0
    generation: int = 0
    started: bool = False
    uploads: int = 0
    timed_out: bool = False
    resumed: bool = False  # picked up from the log after a restart: where the vehicle is tells how far it got
    events: list[Event] = field(default_factory=list)  # ItemReached held until the leg (turn) is over
    _reported: set[tuple[int, int]] = field(default_factory=set)

    @property
    def last_seq(self) -> int:
        return self.first_seq + len(self.cells) - self.offset - 1

    def index_of(self, seq: int) -> int | None:
        """The cell index of mission item ``seq`` of the current upload (``None``: not a waypoint of it)."""
        i = seq - self.first_seq
        if 0 <= i < len(self.cells) - self.offset:
            return self.offset + i
        return None

    def note_reached(self, seq: int, t_s: float) -> None:
        index = self.index_of(seq)
        if index is None or (self.generation, seq) in self._reported:
            return
        self._reported.add((self.generation, seq))
        self.running.set()
        self.reached = max(self.reached, index)
        self.events.append(ItemReached(t_s, self.drone_id, seq))
        if self.reached >= len(self.cells) - 1:
            self.done.set()

    def to_dict(self) -> dict[str, Any]:
        return {"cells": [list(c) for c in self.cells], "reached": self.reached, "done": self.done.is_set(),
                "timed_out": self.timed_out, "uploads": self.uploads}


class Drone:
    """One vehicle on one link, flying for mission drone ``drone_id``."""

    def __init__(self, adapter: VehicleAdapter, link: Link, system_id: int, drone_id: int) -> None:
        self.adapter = adapter
        self.link = link
        self.system_id = system_id
        self.drone_id = drone_id
        self.client = MavlinkClient(link, link.vehicles[system_id], owns_link=False, timeouts=adapter.timeouts,
                                    command_timeout_s=adapter.command_timeout_s)
        self.tel = TelemetryIn(link.codec.mav)
        self.mission: MissionLink | None = None
        self.leg: Leg | None = None
        self.task: asyncio.Task[None] | None = None
        self.interrupted = asyncio.Event()
        self.interrupted_at = 0.0
        self.boot_ms: int | None = None
        self.current_at = 0.0  # loop time of the last MISSION_CURRENT
        self.current: tuple[int, int, int] | None = None  # its (seq, total, mission_state)
        self.reboots = 0
        self.losses = 0
        self.unavailable: str | None = None  # why the vehicle cannot fly legs now

    @property
    def link_state(self) -> LinkState:
        return self.link.vehicles[self.system_id].state

    @property
    def online(self) -> bool:
        return self.link_state in (LinkState.CONNECTED, LinkState.RECONNECTED)

    def airborne(self, alt_m: float) -> bool:
        pos = self.tel.positions.get(self.system_id)
        vehicle = self.link.vehicles[self.system_id]
        return bool(vehicle.armed and pos is not None and pos.relative_alt_m > min(2.0, alt_m / 2))

    def fly(self, leg: Leg) -> None:
        """Fly ``leg`` from now on (a leg in progress is abandoned)."""
        self.stop()
        self.leg = leg
        self.task = asyncio.create_task(self.adapter._fly(self, leg), name=f"mars-fly-{self.system_id}")

    def stop(self) -> None:
        if self.task is not None and not self.task.done():
            self.task.cancel()
        self.task = None

    def interrupt(self) -> None:
        self.interrupted_at = asyncio.get_running_loop().time()
        self.interrupted.set()


class MissionLink:
    """The adapter's view of one running mission: its drones, the turn phase and the legs being flown."""

    def __init__(self, adapter: VehicleAdapter, runtime: MissionRuntime) -> None:
        self.adapter = adapter
        self.runtime = runtime
        self.mission_id = runtime.mission_id
        self.grid = Grid(runtime.config.grid)
        self.phase: Phase = "person"
        self.turns = 0
        self.legs: dict[int, Leg] = {}
        self.turn_task: asyncio.Task[None] | None = None
        #: drone id -> the detection seqs of that drone this mission's store holds (the one de-duplication)
        self.stored: dict[int, set[int]] = {}
        for _, event in runtime.service.store.events(runtime.mission_id):
            if isinstance(event, Reading) and event.source == "mavlink" and event.seq is not None:
                self.stored.setdefault(event.system_id, set()).add(event.seq)
        self.queued = False  # a legs plan came while the drones flew: fly it when this turn is over

    @property
    def pacing(self) -> str:
        return self.runtime.config.pacing

    def drones(self) -> list[Drone]:
        return [d for d in self.adapter.drones.values() if d.mission is self]



class VehicleAdapter:
    """Flies the missions of ``service`` with the vehicles on ``urls``. Use ``async with``.

    ``id_map`` maps a vehicle's MAVLink system id to the mission's drone id (default: the same number).
    ``leg_timeout_s``: in turns pacing, the longest wait for a turn's legs before the turn goes on without them.
    ``hold_s``: hover time at each cell. ``timeouts``/``command_timeout_s``: mission-transfer and command
    timeouts (the MAVLink spec's by default; shorter ones suit a loopback link). ``start_check_s``: how long a
    started mission may show no progress before ``MISSION_START`` is sent again. Counters: :attr:`stats`.
    """

    def __init__(self, service: MissionService, urls: Sequence[str], *, id_map: Mapping[int, int] | None = None,
                 leg_timeout_s: float = 120.0, takeoff_timeout_s: float = 60.0, hold_s: float = DEFAULT_HOLD_S,
                 command_timeout_s: float = 1.0, lost_after_s: float = 3.0, start_check_s: float = 2.5,
                 timeouts: Timeouts | None = None, arm_timeout_s: float = 10.0,
                 signing_key: bytes | None = None) -> None:
        if not urls:
            raise ValueError("a vehicle adapter needs at least one connection URL")
        self.service = service
        self.urls = list(urls)
        self.id_map = dict(id_map or {})
        self.leg_timeout_s = leg_timeout_s
        self.takeoff_timeout_s = takeoff_timeout_s
        self.hold_s = hold_s
        self.command_timeout_s = command_timeout_s
        self.lost_after_s = lost_after_s
        self.start_check_s = start_check_s
        self.timeouts = timeouts
        self.arm_timeout_s = arm_timeout_s
        self.signing_key = signing_key  # MAVLink 2 signing on every link (None: unsigned, system ids pinned)
        self.links: list[Link] = []
        self.drones: dict[int, Drone] = {}  # by MAVLink system id
        self.missions: dict[str, MissionLink] = {}
        self._queue: asyncio.Queue[tuple[Link, Message | None, int, LinkState | None]] = asyncio.Queue()
        self._tasks: list[asyncio.Task[None]] = []
        #: detections that can never be stored, by reason (acknowledged, counted, shown in GET /health)
        self.unstorable: dict[str, int] = {}
        self._unstorable_at: dict[str, float] = {}
        self._closed = False
        self.stats = {"readings": 0, "duplicates": 0, "dropped_readings": 0, "uploads": 0, "upload_errors": 0,
                      "reboots": 0, "losses": 0, "legs": 0, "turns": 0, "leg_timeouts": 0, "restarts": 0, "released": 0}

    # -- lifecycle --------------------------------------------------------------------------------------------
    async def __aenter__(self) -> Self:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    async def start(self) -> None:
        for url in self.urls:
            link = await Link.open(url, lost_after_s=self.lost_after_s, signing_key=self.signing_key)
            self.links.append(link)
            link.add_handler(self._message_sink(link), types=_WANTED)
            link.on_state_change(self._state_sink(link))
        self.service.add_plan_listener(self._on_plan)
        for runtime in self.service.missions():
            if not runtime.state.ended and runtime.drone_source == "vehicles":
                self._resume(runtime)
        self._tasks.append(asyncio.create_task(self._reader(), name="mars-vehicle-reader"))

    def _message_sink(self, link: Link) -> Callable[[Message], None]:
        def put(msg: Message) -> None:
            self._queue.put_nowait((link, msg, 0, None))
        return put

    def _state_sink(self, link: Link) -> Callable[[int, LinkState, float], None]:
        def put(system_id: int, state: LinkState, _t: float) -> None:
            self._queue.put_nowait((link, None, system_id, state))
        return put

    async def close(self) -> None:
        self._closed = True
        tasks = [*self._tasks, *(d.task for d in self.drones.values() if d.task is not None),
                 *(m.turn_task for m in self.missions.values() if m.turn_task is not None)]
        for task in tasks:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        for d in self.drones.values():
            await d.client.close()
        for link in self.links:
            await link.close()
        self.links.clear()

    # -- missions ---------------------------------------------------------------------------------------------
    def drone_id(self, system_id: int) -> int:
        return self.id_map.get(system_id, system_id)

    def _mission(self, runtime: MissionRuntime) -> MissionLink:
        m = self.missions.get(runtime.mission_id)
        if m is None or m.runtime is not runtime:
            m = self.missions[runtime.mission_id] = MissionLink(self, runtime)
            for d in self.drones.values():
                self._bind(d)
        return m

    def _bind(self, d: Drone, *, announce: bool = True) -> None:
        """Join ``d`` to the newest running mission that has its drone id (``announce``: record its link state
        in that mission)."""
        best: MissionLink | None = None
        for m in self.missions.values():
            if m.runtime.state.ended or d.drone_id not in m.runtime.state.drones:
                continue
            if best is None or m.runtime.state.t_start_s >= best.runtime.state.t_start_s:
                best = m
        if best is d.mission:
            return
        if d.mission is not None:
            log.info("vehicle %d leaves mission %s for %s", d.system_id, d.mission.mission_id,
                     best.mission_id if best else "none")
            d.stop()
        d.mission = best
        if best is not None:
            d.tel.grid = best.grid
            if announce:
                event = LinkStateChanged(_now(), d.drone_id, d.link_state.value)
                self._spawn(self._submit(best, [event], plan=None), f"mars-link-{d.system_id}")
            owed = best.legs.get(d.drone_id)
            if owed is not None and not owed.done.is_set() and d.online:
                d.fly(owed)

    def _resume(self, runtime: MissionRuntime) -> None:
        """Pick a mission up after a restart: the legs of the current turn not flown yet are owed."""
        m = self._mission(runtime)
        state = runtime.state
        if m.pacing != "turns":
            for did in sorted(state.drones):
                if state.vehicles[did].leg:
                    self._start_leg(m, did, state.vehicles[did].leg, resumed=True)
            return
        events = [e for _, e in self.service.store.events(runtime.mission_id)]
        owed = owed_legs(events, state.drones)
        if owed is not None:
            log.info("mission %s: resuming the open turn, legs owed: %s", runtime.mission_id, owed)
            self._start_turn(m, owed, resumed=True)

    def _on_plan(self, runtime: MissionRuntime, plan: PlanView, changed: frozenset[int]) -> None:
        if self._closed or runtime.drone_source != "vehicles" or runtime.state.ended:
            return
        m = self._mission(runtime)
        if m.pacing == "turns":
            if plan.kind != "legs":
                return
            if m.phase == "person":
                self._start_turn(m, plan.robot_legs)
            else:  # the person acted while the drones flew: that action's legs are flown next
                m.queued = True
            return
        for did in runtime.state.drones:  # live: a drone that never had a leg starts now
            if did not in m.legs and plan.robot_legs.get(did):
                self._start_leg(m, did, plan.robot_legs[did])

    def _start_leg(self, m: MissionLink, did: int, cells: Iterable[Cell], *, resumed: bool = False) -> Leg:
        leg = Leg(did, tuple(cells), resumed=resumed)
        m.legs[did] = leg
        self.stats["legs"] += 1
        if not leg.cells:
            leg.done.set()
            return leg
        d = next((d for d in m.drones() if d.drone_id == did), None)
        if d is not None and d.unavailable is not None:
            leg.timed_out = True  # released: the turn does not wait for it
            leg.done.set()
            return leg
        if d is not None:  # an offline vehicle's leg waits for it to be back (a task flying its last leg ends)
            d.fly(leg)
        if m.pacing == "live":
            self._spawn(self._live_leg_end(m, leg), f"mars-leg-end-{did}")
        return leg

    def _spawn(self, coro: Any, name: str) -> None:
        self._tasks = [t for t in self._tasks if not t.done()]
        self._tasks.append(asyncio.create_task(coro, name=name))

    def _start_turn(self, m: MissionLink, legs: Mapping[int, Iterable[Cell]], *, resumed: bool = False) -> None:
        m.phase = "drones"
        m.turns += 1
        self.stats["turns"] += 1
        started = [self._start_leg(m, did, legs.get(did, ()), resumed=resumed) for did in sorted(m.runtime.state.drones)]
        m.turn_task = asyncio.create_task(self._turn_end(m, started), name=f"mars-turn-{m.mission_id}")

    async def _turn_end(self, m: MissionLink, legs: list[Leg]) -> None:
        try:
            await self._finish_turn(m, legs)
        except asyncio.CancelledError:
            raise
        except Exception:  # the person must never wait for a turn that cannot end
            log.exception("mission %s: ending the turn failed", m.mission_id)
            m.phase = "person"

    async def _finish_turn(self, m: MissionLink, legs: list[Leg]) -> None:
        """Wait for the turn's legs, then submit their reached items with a re-plan (the next guidance)."""
        waits = [asyncio.ensure_future(leg.done.wait()) for leg in legs]
        try:
            if waits:
                await asyncio.wait(waits, timeout=self.leg_timeout_s)
        finally:
            for w in waits:
                w.cancel()
        for leg in legs:
            if not leg.done.is_set():
                leg.timed_out = True
                self.stats["leg_timeouts"] += 1
                log.warning("mission %s: drone %d did not finish its leg in %.0f s; the turn goes on",
                            m.mission_id, leg.drone_id, self.leg_timeout_s)
        batch: list[Event] = []
        for leg in legs:
            batch.extend(self._leg_events(m, leg))
        if m.queued:  # the person acted during the flight: plan that action's legs now, the listener flies them
            m.queued = False
            m.phase = "person"
            await self._submit(m, batch, plan="legs")
            return
        # Algorithm 1 lines 7-9: the guidance on the PMF the turn's readings left; only then is it the person's turn
        try:
            await self._submit(m, batch, plan="guidance")
        finally:
            m.phase = "person"

    async def _live_leg_end(self, m: MissionLink, leg: Leg) -> None:
        await leg.done.wait()
        if m.legs.get(leg.drone_id) is not leg:
            return
        await self._submit(m, self._leg_events(m, leg), plan="legs")
        plan = m.runtime.plan
        if not m.runtime.state.ended and plan is not None and m.legs.get(leg.drone_id) is leg:
            self._start_leg(m, leg.drone_id, plan.robot_legs.get(leg.drone_id, ()))

    def _leg_events(self, m: MissionLink, leg: Leg) -> list[Event]:
        """The reached items held for ``leg``, and the drone's last cell if its position did not say so yet."""
        out = list(leg.events)
        leg.events.clear()
        if leg.done.is_set() and leg.cells and not leg.timed_out:
            last = leg.cells[-1]
            if m.runtime.state.drones.get(leg.drone_id) != last:
                out.insert(0, DroneMoved(_now(), leg.drone_id, last[0], last[1]))
        return out

    # -- the HTTP view ----------------------------------------------------------------------------------------
    def flies(self, mission_id: str) -> bool:
        """Whether this adapter flies mission ``mission_id`` (its drones are vehicles)."""
        return mission_id in self.missions and not self._closed

    def turn_view(self, mission_id: str) -> dict[str, Any]:
        m = self.missions[mission_id]
        drones = {d.drone_id: d for d in self.drones.values() if d.mission is m}
        return turn_view(
            m.runtime.state, phase=m.phase, turns_flown=m.turns,
            legs={str(did): leg.to_dict() for did, leg in sorted(m.legs.items())},
            vehicles={str(did): {"system_id": d.system_id, "link": d.link_state.value, "reboots": d.reboots,
                                 "losses": d.losses, "unavailable": d.unavailable}
                      for did, d in sorted(drones.items())})

    # -- telemetry in -----------------------------------------------------------------------------------------
    async def _reader(self) -> None:
        while True:
            link, msg, sid, state = await self._queue.get()
            try:
                if msg is None:
                    assert state is not None
                    await self._on_link_state(link, sid, state)
                else:
                    await self._on_message(link, msg)
            except asyncio.CancelledError:
                raise
            except Exception:  # one bad message must not stop the vehicles' telemetry
                log.exception("vehicle telemetry: failed on %s", msg.get_type() if msg is not None else state)

    async def _on_link_state(self, link: Link, sid: int, state: LinkState) -> None:
        d = self.drones.get(sid)
        if d is None:
            if state is not LinkState.CONNECTED:
                return
            d = self.drones[sid] = Drone(self, link, sid, self.drone_id(sid))
            log.info("vehicle %d (drone %d) is on %s", sid, d.drone_id, link.url)
            self._bind(d, announce=False)
        elif d.link is not link:
            return
        if state is LinkState.RECONNECTED:
            d.unavailable = None
        if state is LinkState.LOST:
            d.losses += 1
            self.stats["losses"] += 1
            d.interrupt()
        if d.mission is not None:
            await self._submit(d.mission, [LinkStateChanged(_now(), d.drone_id, state.value)], plan=None)
            if state in (LinkState.CONNECTED, LinkState.RECONNECTED):
                owed = d.mission.legs.get(d.drone_id)
                idle = d.task is None or d.task.done() or d.leg is not owed  # a task may still fly its last leg
                if owed is not None and not owed.done.is_set() and idle:
                    d.fly(owed)

    async def _on_message(self, link: Link, msg: Message) -> None:
        sid = msg.get_srcSystem()
        d = self.drones.get(sid)
        kind = msg.get_type()
        if d is None or d.link is not link:
            if kind == "MARS_DETECTION":  # not a vehicle of ours (yet): nobody can store it, it is resent
                return
            return
        t_s = _now()
        leg = d.leg
        if (leg is not None and leg.started and not leg.done.is_set() and not d.interrupted.is_set()
                and not link.vehicles[sid].armed):
            log.warning("vehicle %d disarmed during its leg", sid)
            d.interrupt()  # landed on its own (failsafe) or rebooted: its flight starts over
        if kind in _BOOT_TYPES:
            await self._check_boot(d, int(_field(msg, "time_boot_ms")))
            return
        m = d.mission
        if kind == "MISSION_ITEM_REACHED":
            if d.leg is not None and d.leg.started:
                d.leg.note_reached(int(_field(msg, "seq")), t_s)
            return
        if kind == "MISSION_CURRENT":
            d.current_at = asyncio.get_running_loop().time()
            d.current = (int(_field(msg, "seq")), int(_field(msg, "total")), int(_field(msg, "mission_state")))
            self._mission_current(d, msg, t_s)
            return
        if kind == "MARS_DETECTION":
            await self._on_detection(d, link, d.tel.detection(msg, t_s))
            return
        events, _ = d.tel.handle(msg, t_s)  # telemetry: no replies
        batch: list[Event] = []
        for e in events:
            if isinstance(e, DroneMoved):
                if m is not None and m.runtime.state.drones.get(d.drone_id) != (e.row, e.col):
                    batch.append(dataclasses.replace(e, system_id=d.drone_id))
            elif isinstance(e, BatteryStatus):
                batch.append(dataclasses.replace(e, system_id=d.drone_id))
        if batch and m is not None:
            await self._submit(m, batch, plan=None)

    async def _on_detection(self, d: Drone, link: Link, det: DetectionIn) -> None:
        """The one place a detection is acknowledged: once its reading is durable in the store (or was already),
        or at once when it can never be stored. A reading refused for a passing reason (no vehicle binding yet,
        the store failing) gets no acknowledgement, so the vehicle resends it until it is stored."""
        if det.reading is None:
            self._unstorable(d, det.seq, det.unstorable or "unplaceable")
        else:
            m = d.mission
            if m is None:
                if self._listed(d):
                    return  # listed by a mission not bound yet: not acknowledged, the vehicle resends it
                m = self._ended_home(d)  # a reading resent after its mission ended (a restart between)
                if m is None:
                    self._unstorable(d, det.seq, "no_mission")
                    self._ack(link, det)
                    return
            stored = m.stored.setdefault(d.drone_id, set())
            if det.seq in stored:
                self.stats["duplicates"] += 1  # stored before (perhaps before a restart): acknowledge again
            else:
                # live: a reading re-plans now; turns: the turn's end plans the guidance on all its readings, and a
                # reading resent after that end re-plans the guidance (planner.turns.input_plan, as a replay does)
                seqs = await self._submit(m, [dataclasses.replace(det.reading, system_id=d.drone_id)], plan="input")
                if seqs is None:
                    return  # the store failed: no acknowledgement, the vehicle resends
                if not seqs:
                    self._unstorable(d, det.seq, "refused")
                else:
                    stored.add(det.seq)
                    self.stats["readings"] += 1
        self._ack(link, det)

    def _listed(self, d: Drone) -> bool:
        """Whether a running mission of the service flies drone ``d`` (it may not have been bound to it yet)."""
        return any(not r.state.ended and r.drone_source == "vehicles" and d.drone_id in r.state.drones
                   for r in self.service.missions())

    def _ended_home(self, d: Drone) -> MissionLink | None:
        """The newest ended mission that flew drone ``d``: a reading it still resends belongs there (stored as a
        late reading, so that what is acknowledged is stored even across a restart after the end)."""
        runtimes = [r for r in self.service.missions()
                    if r.state.ended and r.drone_source == "vehicles" and d.drone_id in r.state.drones]
        if not runtimes:
            return None
        return self._mission(max(runtimes, key=lambda r: r.state.t_start_s))

    def _unstorable(self, d: Drone, seq: int, reason: str) -> None:
        """Count a detection that can never be stored (it is acknowledged so it is not resent forever); the
        first of each burst per reason is logged."""
        self.unstorable[reason] = self.unstorable.get(reason, 0) + 1
        self.stats["dropped_readings"] += 1
        now = asyncio.get_running_loop().time()
        last = self._unstorable_at.get(reason)
        self._unstorable_at[reason] = now
        if last is None or now - last > _BURST_QUIET_S:
            log.warning("vehicle %d: detection %d can never be stored (%s): acknowledged and dropped; further ones "
                        "in this burst are only counted (GET /api/v1/health)", d.system_id, seq, reason)

    @staticmethod
    def _ack(link: Link, det: DetectionIn) -> None:
        with contextlib.suppress(MavlinkIoError):
            link.send(det.ack)

    async def _check_boot(self, d: Drone, boot_ms: int) -> None:
        last, d.boot_ms = d.boot_ms, boot_ms
        if last is None or not (boot_ms + _REBOOT_MARGIN_MS < last and boot_ms < last // 2):
            return
        d.reboots += 1
        d.unavailable = None
        self.stats["reboots"] += 1
        log.warning("vehicle %d rebooted (boot time %d ms after %d ms)", d.system_id, boot_ms, last)
        d.interrupt()
        if d.mission is not None:
            await self._submit(d.mission, [LinkStateChanged(_now(), d.drone_id, "rebooted")], plan=None)

    def _mission_current(self, d: Drone, msg: Message, t_s: float) -> None:
        leg = d.leg
        if leg is None or not leg.started or leg.done.is_set() or int(_field(msg, "total")) != leg.n_items:
            return
        seq, state = int(_field(msg, "seq")), int(_field(msg, "mission_state"))
        if state in (MissionState.ACTIVE, MissionState.COMPLETE):
            leg.running.set()
        if state == MissionState.ACTIVE:
            for s in range(leg.first_seq, seq):  # the vehicle is past these: their reached messages were lost
                leg.note_reached(s, t_s)
        elif state == MissionState.COMPLETE and leg.cells:
            pos = d.tel.positions.get(d.system_id)
            here = d.tel.grid.cell_of(pos.lat_deg, pos.lon_deg) if pos is not None and d.tel.grid else None
            if here == leg.cells[-1]:
                for s in range(leg.first_seq, leg.last_seq + 1):
                    leg.note_reached(s, t_s)

    async def _submit(self, m: MissionLink, batch: list[Event], *, plan: PlanKind | Literal["input"] | None
                      ) -> list[int] | None:
        """Store ``batch``; ``[]`` when the mission does not take it (ended, or an event that does not fit),
        ``None`` when the store failed (nothing may be acknowledged then)."""
        if not batch:
            return []
        try:
            return await m.runtime.submit(batch, plan=plan)
        except MissionEnded:
            for d in m.drones():
                d.stop()
            return []
        except EventError as exc:
            log.warning("mission %s: vehicle events refused: %s", m.mission_id, exc)
            return []
        except StoreError:
            log.exception("mission %s: cannot store vehicle events", m.mission_id)
            return None

    # -- legs out ---------------------------------------------------------------------------------------------
    async def _fly(self, d: Drone, leg: Leg) -> None:
        """Upload, verify and start the rest of ``leg`` until the vehicle has reached its last cell; after a
        loss or a reboot, wait for the vehicle and do it again."""
        m = d.mission
        assert m is not None
        cfg = m.runtime.config
        while not leg.done.is_set():
            try:
                if d.interrupted.is_set() or not d.online:
                    await self._wait_back(d)
                    if leg.done.is_set():  # finished while out of contact
                        break
                d.interrupted.clear()
                leg.started = False  # until the next upload is verified, nothing the vehicle says is about it
                await self._ensure_airborne(d, cfg.survey_alt_m)
                if leg.resumed and leg.uploads == 0:
                    await self._settle(d, since=0.0)
                    self._skip_to_vehicle(d, leg)
                rest = leg.cells[leg.reached + 1:]
                if not rest:
                    leg.done.set()
                    break
                items = self._leg_items(d, m, rest)
                leg.generation += 1
                leg.offset, leg.n_items, leg.started = leg.reached + 1, len(items), False
                leg.running.clear()
                leg.first_seq = next(i for i, it in enumerate(items)
                                     if it.command == Cmd.NAV_WAYPOINT and it.frame == Frame.GLOBAL_RELATIVE_ALT)
                t0 = asyncio.get_running_loop().time()
                await d.client.upload([*items, *_fence(cfg)], verify=True)  # the fence goes first
                t1 = asyncio.get_running_loop().time()
                leg.uploads += 1
                self.stats["uploads"] += 1
                leg.started = True
                await self._start(d, leg)
                log.debug("vehicle %d: leg %s uploaded and verified in %.3f s, started in %.3f s", d.system_id,
                          rest, t1 - t0, asyncio.get_running_loop().time() - t1)
                if leg.uploads > 1 and m is d.mission:
                    await self._submit(m, [LinkStateChanged(_now(), d.drone_id, "connected")], plan=None)
                await _first(leg.done.wait(), d.interrupted.wait())
            except asyncio.CancelledError:
                raise
            except VehicleUnavailable as exc:
                await self._release(d, leg, exc.reason)
                return
            except (MavlinkIoError, TimeoutError) as exc:
                self.stats["upload_errors"] += 1
                log.warning("vehicle %d: leg %s: %s; trying again", d.system_id, leg.cells, exc)
                await asyncio.sleep(0.3)

    async def _release(self, d: Drone, leg: Leg, reason: str) -> None:
        """``d`` cannot fly: its leg ends unflown (the turn goes on), the mission records and shows why."""
        log.warning("vehicle %d cannot fly (%s): released from its legs until it reboots or reconnects",
                    d.system_id, reason)
        d.unavailable = reason
        self.stats["released"] += 1
        leg.timed_out = True
        leg.done.set()
        m = d.mission
        if m is not None:
            cell = m.runtime.state.drones.get(d.drone_id, (0, 0))
            m.runtime.hub.publish("alert", {"kind": "vehicle-unavailable", "cell": list(cell), "probability": 0.0,
                                            "cause": f"drone {d.drone_id}: {reason}"}, ALL_CONDITIONS)
            await self._submit(m, [LinkStateChanged(_now(), d.drone_id, "unavailable")], plan=None)

    @staticmethod
    def _skip_to_vehicle(d: Drone, leg: Leg) -> None:
        """A leg picked up after a restart: the vehicle flew on while the service was down; if it is over a cell
        of the leg, the cells up to that one are flown."""
        pos = d.tel.positions.get(d.system_id)
        here = d.tel.grid.cell_of(pos.lat_deg, pos.lon_deg) if pos is not None and d.tel.grid is not None else None
        if here in leg.cells[leg.reached + 1:]:
            leg.reached = max(i for i, c in enumerate(leg.cells) if c == here)
            log.info("vehicle %d is over %s: resuming its leg after it", d.system_id, here)
            if leg.reached == len(leg.cells) - 1 and d.current is not None:
                leg.events.append(ItemReached(_now(), leg.drone_id, d.current[0]))  # as the vehicle reports it

    async def _start(self, d: Drone, leg: Leg) -> None:
        """``MISSION_START`` until the vehicle shows it flies the mission (an acknowledged start is not always a
        start: a vehicle may answer a resent command from its cache without acting on it)."""
        for attempt in range(1, 6):
            if attempt % 2:
                await d.client.start_mission()
            else:  # a different command, which no cache of the last MISSION_START can answer
                ardupilot = d.link.vehicles[d.system_id].is_ardupilot
                await d.client.set_mode(ArduCopterMode.AUTO if ardupilot else Px4Mode.AUTO_MISSION)
            try:
                await asyncio.wait_for(_first(leg.running.wait(), leg.done.wait(), d.interrupted.wait()),
                                       self.start_check_s)
                return
            except TimeoutError:
                log.warning("vehicle %d acknowledged MISSION_START but does not fly the leg (attempt %d)",
                            d.system_id, attempt)
                self.stats["restarts"] += 1
        raise TimeoutError(f"vehicle {d.system_id} does not start its mission")

    def _leg_items(self, d: Drone, m: MissionLink, cells: Sequence[Cell]) -> list[Any]:
        cfg = m.runtime.config
        pos = d.tel.positions.get(d.system_id)
        if pos is not None:
            home = Home(pos.lat_deg, pos.lon_deg, cfg.grid.origin_alt_m)
        else:
            lat, lon = m.grid.cell_center(*m.runtime.state.drones[d.drone_id])
            home = Home(float(lat), float(lon), cfg.grid.origin_alt_m)
        flavour = Flavour.ARDUPILOT if d.link.vehicles[d.system_id].is_ardupilot else Flavour.PX4
        return leg_mission(m.grid, cells, alt_m=cfg.survey_alt_m, speed_m_s=cfg.cruise_speed_m_s, home=home,
                           flavour=flavour, takeoff=False, end=None, hold_s=self.hold_s)

    async def _ensure_airborne(self, d: Drone, alt_m: float) -> None:
        if d.airborne(alt_m):
            return
        loop = asyncio.get_running_loop()
        give_up = loop.time() + self.arm_timeout_s
        while True:
            try:
                await d.client.arm()
                break
            except CommandRejectedError as exc:  # e.g. still booting; "battery too low" does not pass
                if loop.time() > give_up:
                    raise VehicleUnavailable(d.system_id, f"it refuses to arm ({exc})") from exc
                await asyncio.sleep(0.3)
        await d.client.takeoff(alt_m)
        deadline = loop.time() + self.takeoff_timeout_s
        while True:
            pos = d.tel.positions.get(d.system_id)
            if pos is not None and pos.relative_alt_m >= alt_m - 1.0:
                return
            if loop.time() > deadline:
                raise TimeoutError(f"vehicle {d.system_id} did not reach {alt_m:g} m in {self.takeoff_timeout_s:g} s")
            if d.interrupted.is_set():
                raise TimeoutError(f"vehicle {d.system_id} was interrupted during takeoff")
            await asyncio.sleep(0.05)

    async def _wait_back(self, d: Drone) -> None:
        """Until the vehicle has sent a heartbeat after the interruption and is connected again."""
        loop = asyncio.get_running_loop()
        since = d.interrupted_at
        while True:
            vehicle = d.link.vehicles[d.system_id]
            if d.online and vehicle.last_heartbeat_s > since:
                break
            await asyncio.sleep(0.05)
        await self._settle(d, since)
        log.info("vehicle %d is back after %.1f s", d.system_id, loop.time() - since)


    @staticmethod
    async def _settle(d: Drone, since: float) -> None:
        """Let the vehicle's position and mission status (sent after loop time ``since``) arrive: what the vehicle
        did while out of contact may have finished the leg."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + 2.5
        while (d.current_at <= since or d.system_id not in d.tel.positions) and loop.time() < deadline:
            await asyncio.sleep(0.05)
        await asyncio.sleep(0.1)


async def _first(*aws: Any) -> None:
    tasks = [asyncio.ensure_future(a) for a in aws]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for t in tasks:
            t.cancel()


def _fence(cfg: MissionConfig) -> tuple[Any, ...]:
    """A search area's geofence (inclusion polygon, no-go exclusions), uploaded with every leg (after a reboot
    the vehicle has lost it); none without an area."""
    return area_fence_items(cfg.area) if cfg.area is not None else ()
