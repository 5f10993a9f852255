"""The vehicle adapter: a :class:`~api.service.MissionService`'s missions flown by MAVLink vehicles.

:class:`VehicleAdapter` is the wiring: one :class:`~mavlink_io.link.Link` per connection URL, every vehicle heard
joined to the running mission that lists it (MAVLink system id ``s`` flies mission drone ``id_map.get(s, s)``),
the reader that feeds each vehicle's observations to its mission's :class:`~api.vehicle_control.TurnControl`,
the plan listener, the store (detections acknowledged only once durable) and the health counters. The commands
the controller returns are executed here and by :class:`~api.vehicle_pilot.Pilot`. How it plays the study's
turn, recovers from a loss, a reboot or a restart: docs/architecture.md ("The vehicle adapter").
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import logging
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal, Self

from api.errors import MissionOverError
from api.hub import ALL_CONDITIONS
from api.plan_view import PlanView
from api.service import MissionRuntime, MissionService
from api.vehicle_control import Command, FlyLeg, Release, SubmitBatch, leg_events
from api.vehicle_intake import DetectionIntake
from api.vehicle_mission import MissionLink
from api.vehicle_pilot import Drone, Pilot, VehicleUnavailable, now_s
from api.views import turn_view
from mavlink_io.link import Link, LinkState
from mavlink_io.mission_protocol import Timeouts
from mavlink_io.telemetry import DetectionIn, ItemReachedIn, MissionStatusIn, Observation, RebootIn
from mavlink_io.waypoints import DEFAULT_HOLD_S
from mission import BatteryStatus, DroneMoved, Event, EventError, LinkStateChanged, StoreError
from planner.turns import PlanKind, owed_legs

__all__ = ["Drone", "MissionLink", "VehicleAdapter", "VehicleUnavailable"]

log = logging.getLogger(__name__)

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
        #: (vehicle, what it said) or (link, None, (system id, link state)), in arrival order
        self._queue: asyncio.Queue[tuple[Drone | Link, Observation | None, tuple[int, LinkState] | None]] = \
            asyncio.Queue()
        self.pilot = Pilot(self)
        self._tasks: list[asyncio.Task[None]] = []
        self.intake = DetectionIntake(self)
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
            link.on_state_change(self._state_sink(link))
        self.service.add_plan_listener(self._on_plan)
        self.service.writer_listeners.append(self._on_writer)
        for runtime in self.service.missions():
            if not runtime.state.ended and runtime.drone_source == "vehicles" and runtime.owned_by is None:
                self._resume(runtime)
        self._tasks.append(asyncio.create_task(self._reader(), name="mars-vehicle-reader"))

    def _state_sink(self, link: Link) -> Callable[[int, LinkState, float], None]:
        def put(system_id: int, state: LinkState, _t: float) -> None:
            self._queue.put_nowait((link, None, (system_id, state)))
        return put

    async def close(self) -> None:
        self._closed = True
        tasks = [*self._tasks, *(d.task for d in self.drones.values() if d.task is not None),
                 *(m.timer for m in self.missions.values() if m.timer is not None)]
        for task in tasks:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        for d in self.drones.values():
            d.sub.close()
            await d.client.close()
        for link in self.links:
            await link.close()
        self.links.clear()

    # -- missions ---------------------------------------------------------------------------------------------
    def drone_id(self, system_id: int) -> int:
        return self.id_map.get(system_id, system_id)

    @property
    def unstorable(self) -> dict[str, int]:
        """Detections that can never be stored, by reason (acknowledged, counted, shown in GET /health)."""
        return self.intake.unstorable

    def mission_of(self, runtime: MissionRuntime) -> MissionLink:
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
                event = LinkStateChanged(now_s(), d.drone_id, d.link_state.value)
                self._spawn(self.submit(best, [event], plan=None), f"mars-link-{d.system_id}")
            if d.online:
                self.apply(best, best.control.vehicle_back(d.drone_id))

    def _resume(self, runtime: MissionRuntime) -> None:
        """Pick a mission up after a restart: the legs of the current turn not flown yet are owed."""
        m = self.mission_of(runtime)
        state = runtime.state
        if m.pacing != "turns":
            self.apply(m, m.control.resume_live({did: v.leg for did, v in state.vehicles.items()}))
            return
        events = [e for _, e in self.service.store.events(runtime.mission_id)]
        owed = owed_legs(events, state.drones)
        if owed is not None:
            log.info("mission %s: resuming the open turn, legs owed: %s", runtime.mission_id, owed)
            self.apply(m, m.control.start_turn(owed, now_s=asyncio.get_running_loop().time(), resumed=True))

    def _on_writer(self, runtime: MissionRuntime) -> None:
        """The server that writes ``runtime`` changed (a shared store). Taken over here: this server's vehicles
        pick it up where it is. Taken over by another server: they leave it (that server flies it now; a reading
        they still send for it is left for that server to store and acknowledge)."""
        if self._closed or runtime.drone_source != "vehicles":
            return
        if runtime.owned_by is None:
            if not runtime.state.ended:
                self._resume(runtime)
            return
        m = self.missions.pop(runtime.mission_id, None)
        if m is None:
            return
        if m.timer is not None:
            m.timer.cancel()
        for d in self.drones.values():
            if d.mission is m:
                self._bind(d, announce=False)

    def _on_plan(self, runtime: MissionRuntime, plan: PlanView, changed: frozenset[int]) -> None:
        if self._closed or runtime.drone_source != "vehicles" or runtime.state.ended or runtime.owned_by is not None:
            return
        m = self.mission_of(runtime)
        self.apply(m, m.control.plan(plan.kind, plan.robot_legs, unavailable=self._unavailable(m),
                                     now_s=asyncio.get_running_loop().time()))

    def _unavailable(self, m: MissionLink) -> set[int]:
        return {d.drone_id for d in m.drones() if d.status.unavailable is not None}

    def _spawn(self, coro: Any, name: str) -> None:
        self._tasks = [t for t in self._tasks if not t.done()]
        self._tasks.append(asyncio.create_task(coro, name=name))

    # -- the controller's commands ----------------------------------------------------------------------------
    def apply(self, m: MissionLink, commands: Sequence[Command]) -> None:
        """Execute ``commands`` of ``m``'s controller: flights and releases now, stores in order in one task."""
        stores: list[Command] = []
        for cmd in commands:
            if isinstance(cmd, FlyLeg):
                d = next((d for d in m.drones() if d.drone_id == cmd.drone_id), None)
                if d is not None and not d.flying(cmd.leg):  # an offline vehicle's leg waits for it to be back
                    d.fly(cmd.leg, self.pilot)
            else:
                if isinstance(cmd, Release):
                    for d in m.drones():
                        if d.drone_id == cmd.drone_id:
                            d.status.release(cmd.reason)
                stores.append(cmd)
        for d in m.drones():
            d.poke()
        if stores:
            self._spawn(self._store(m, stores), f"mars-turn-{m.mission_id}")
        if m.control.deadline_s is not None and m.turns != m._timed_turn:
            m._timed_turn = m.turns
            if m.timer is not None:
                m.timer.cancel()
            m.timer = asyncio.create_task(self._turn_timer(m, m.control.deadline_s), name=f"mars-timer-{m.mission_id}")

    async def _turn_timer(self, m: MissionLink, deadline_s: float) -> None:
        await asyncio.sleep(max(0.0, deadline_s - asyncio.get_running_loop().time()))
        self.apply(m, m.control.tick(asyncio.get_running_loop().time()))

    async def _store(self, m: MissionLink, commands: Sequence[Command]) -> None:
        for cmd in commands:
            try:
                if isinstance(cmd, Release):
                    cell = m.runtime.state.drones.get(cmd.drone_id, (0, 0))
                    m.runtime.hub.publish("alert", {"kind": "vehicle-unavailable", "cell": list(cell),
                                                    "probability": 0.0, "cause": f"drone {cmd.drone_id}: {cmd.reason}"},
                                          ALL_CONDITIONS)
                    await self.submit(m, [LinkStateChanged(now_s(), cmd.drone_id, "unavailable")], plan=None)
                elif isinstance(cmd, SubmitBatch):
                    await self._submit_batch(m, cmd)
            except asyncio.CancelledError:
                raise
            except Exception:  # the person must never wait for a turn that cannot end
                log.exception("mission %s: %s failed", m.mission_id, cmd)
                if isinstance(cmd, SubmitBatch) and cmd.turn_over:
                    m.control.turn_stored()

    async def _submit_batch(self, m: MissionLink, cmd: SubmitBatch) -> None:
        for did in cmd.timed_out:
            log.warning("mission %s: drone %d did not finish its leg in %.0f s; the turn goes on",
                        m.mission_id, did, self.leg_timeout_s)
        batch = leg_events(cmd.legs, m.runtime.state.drones, now_s())
        if cmd.turn_over and cmd.plan == "guidance":
            try:  # Algorithm 1 lines 7-9: only once the guidance is stored is it the person's turn
                await self.submit(m, batch, plan="guidance")
            finally:
                m.control.turn_stored()
            return
        await self.submit(m, batch, plan=cmd.plan)
        if cmd.next_leg is not None:  # live: the drone flies its leg of the newest plan
            plan = m.runtime.plan
            leg = cmd.legs[0]
            self.apply(m, m.control.next_leg(leg, plan.robot_legs.get(leg.drone_id, ()) if plan else (),
                                             ended=m.runtime.state.ended or plan is None,
                                             unavailable=self._unavailable(m)))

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
            vehicles={str(did): {"system_id": d.system_id, "link": d.link_state.value, "reboots": d.status.reboots,
                                 "losses": d.status.losses, "unavailable": d.status.unavailable}
                      for did, d in sorted(drones.items())})

    # -- telemetry in -----------------------------------------------------------------------------------------
    def observed(self, d: Drone, obs: Observation | None) -> None:
        self._queue.put_nowait((d, obs, None))

    async def _reader(self) -> None:
        while True:
            source, obs, state = await self._queue.get()
            try:
                if isinstance(source, Link):
                    assert state is not None
                    await self._on_link_state(source, *state)
                elif self.drones.get(source.system_id) is source:
                    try:
                        await self._on_observation(source, obs)
                    finally:
                        source.processed += 1
            except asyncio.CancelledError:
                raise
            except Exception:  # one bad message must not stop the vehicles' telemetry
                log.exception("vehicle telemetry: failed on %s", obs if obs is not None else state)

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
        d.status.link(state.value, asyncio.get_running_loop().time())
        if state is LinkState.LOST:
            self.stats["losses"] += 1
        d.poke()
        if d.mission is not None:
            await self.submit(d.mission, [LinkStateChanged(now_s(), d.drone_id, state.value)], plan=None)
            if state in (LinkState.CONNECTED, LinkState.RECONNECTED):  # a task may still fly its leg: kept
                self.apply(d.mission, d.mission.control.vehicle_back(d.drone_id))

    async def _on_observation(self, d: Drone, obs: Observation | None) -> None:
        leg = d.leg
        if leg is not None and leg.started and not d.interrupted and not d.armed:
            log.warning("vehicle %d disarmed during its leg", d.system_id)
            d.status.disarmed(asyncio.get_running_loop().time())  # landed on its own (failsafe) or rebooted
            d.poke()
        if obs is None:
            return
        m = d.mission
        if isinstance(obs, RebootIn):
            await self._rebooted(d, obs)
        elif isinstance(obs, DetectionIn):
            await self.intake.take(d, obs)
        elif m is None:
            return
        elif isinstance(obs, ItemReachedIn):
            self.apply(m, m.control.reached(d.drone_id, obs.seq, obs.t_s))
        elif isinstance(obs, MissionStatusIn):
            d.current_at = asyncio.get_running_loop().time()
            d.current = obs
            self.apply(m, m.control.progress(d.drone_id, obs.seq, obs.total, active=obs.active,
                                             complete=obs.complete, here=d.tel.cell_of(d.system_id), t_s=obs.t_s))
        elif isinstance(obs, (DroneMoved, BatteryStatus)):
            if isinstance(obs, DroneMoved):
                self.apply(m, m.control.position(d.drone_id, (obs.row, obs.col), obs.t_s))
            if isinstance(obs, DroneMoved) and m.runtime.state.drones.get(d.drone_id) == (obs.row, obs.col):
                return
            await self.submit(m, [dataclasses.replace(obs, system_id=d.drone_id)], plan=None)

    async def _rebooted(self, d: Drone, obs: RebootIn) -> None:
        d.status.rebooted(asyncio.get_running_loop().time())
        d.poke()
        self.stats["reboots"] += 1
        log.warning("vehicle %d rebooted (boot time %d ms after %d ms)", d.system_id, obs.boot_ms, obs.last_boot_ms)
        if d.mission is not None:
            await self.submit(d.mission, [LinkStateChanged(now_s(), d.drone_id, "rebooted")], plan=None)

    async def submit(self, m: MissionLink, batch: list[Event], *, plan: PlanKind | Literal["input"] | None
                     ) -> list[int] | None:
        """Store ``batch``; ``[]`` when the mission does not take it (ended, or an event that does not fit),
        ``None`` when the store failed (nothing may be acknowledged then)."""
        if not batch:
            return []
        try:
            return await m.runtime.submit(batch, plan=plan)
        except MissionOverError:
            for d in m.drones():
                d.stop()
            return []
        except EventError as exc:
            log.warning("mission %s: vehicle events refused: %s", m.mission_id, exc)
            return []
        except StoreError:
            log.exception("mission %s: cannot store vehicle events", m.mission_id)
            return None
