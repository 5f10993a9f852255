"""The mission service: one :class:`MissionRuntime` per running mission, joined to the store, planner and hub.

Every input goes through :meth:`MissionRuntime.submit`: the events are checked against the state (a bad one
changes nothing), appended to the store (durable before anything is acknowledged), folded into the state, then
the mission is re-planned off the event loop and the changes are broadcast on the mission's :class:`Hub`.

*Where plans were made is in the log.* Each re-plan appends one ``LegAssigned`` per drone. Rebuilding a mission
after a restart folds its log and re-runs the planner at the start of every ``LegAssigned`` group, with the same
planner memory and the same events since the previous plan, so the PMF, the guidance and its hysteresis come out
exactly as before the crash.

Drones. ``drone_source="simulated"`` (no vehicles): in ``turns`` pacing each person action is followed, in the
same durable batch, by every drone flying its leg, one ``DroneMoved`` and one ``Reading`` per cell, the reading
drawn from the scenario's noisy sensor with a generator seeded by (mission id, event seq), so a replayed or
resumed mission draws the same noise. ``drone_source="vehicles"``: a vehicle adapter flies the legs. It listens
with :meth:`MissionService.add_plan_listener` (called with the runtime, the plan and the drones whose legs
changed) and reports positions and readings through :meth:`MissionRuntime.submit`.
"""

from __future__ import annotations

import asyncio
import inspect
import logging
import time
import zlib
from collections import deque
from collections.abc import Awaitable, Callable, Sequence
from typing import Any, Literal

import anyio
import numpy as np

from api.errors import InvalidRequest, MissionEnded, MissionNotFound
from api.hub import ALL_CONDITIONS, Client, Hub, encode
from api.planning import AlertView, PlanView, default_config, make_plan
from api.snapshots import capture, newest_image, restore
from api.views import (
    PATH_CONDITIONS,
    PMF_CONDITIONS,
    CellCentres,
    guidance_view,
    mission_view,
    pmf_view,
    snapshot_view,
    vehicle_view,
)
from mission import (
    DIRECTIONS,
    BatteryStatus,
    Detonation,
    DroneMoved,
    Event,
    Grid,
    ItemReached,
    LegAssigned,
    LinkStateChanged,
    MissionConfig,
    MissionCreated,
    MissionState,
    OperatorCommand,
    PersonActed,
    PersonMoved,
    Reading,
    Store,
    StoreError,
    accepted_after_end,
    apply,
    fold_flagging,
    initial_state,
)
from mission.scenario import Cell

log = logging.getLogger(__name__)

DroneSource = Literal["simulated", "vehicles"]
PlanListener = Callable[["MissionRuntime", PlanView, frozenset[int]], Awaitable[None] | None]
#: Stream seq = SEQ_PER_EVENT * (store seq of the last event folded) + a counter: strictly increasing, and it
#: stays so across restarts because the store's seq does.
SEQ_PER_EVENT = 1000
_VEHICLE_EVENTS = (DroneMoved, LegAssigned, ItemReached, BatteryStatus, LinkStateChanged)
#: What a vehicle may still report after the mission ended (it is still flying home).
#: Inputs that are always followed by a plan; a restart that finds one of them after the last plan re-plans.
_PLANNED_INPUTS = (Reading, PersonMoved, PersonActed, Detonation)
#: Events between snapshots: a restart replays at most about this many (~1 ms each) after loading the newest.
SNAPSHOT_EVERY = 500


def _fold(state: MissionState, events: Sequence[Event]) -> MissionState:
    for event in events:
        state = apply(state, event)
    return state


class MissionRuntime:
    """One running mission. Use :meth:`MissionService.create` or :meth:`MissionService.start` to get one."""

    def __init__(self, service: MissionService, state: MissionState, *, last_event_seq: int,
                 drone_source: DroneSource) -> None:
        self.service = service
        self.state = state
        self.config: MissionConfig = state.config
        self.mission_id = state.config.mission_id
        self.grid = Grid(state.config.grid)
        self.centres = CellCentres.of(self.grid)
        self.planner_config = default_config(state)
        self.drone_source: DroneSource = drone_source
        self.plan: PlanView | None = None
        self.memory: Any = None
        self.pending: list[Event] = []  # folded since the last plan
        self.last_event_seq = last_event_seq
        self.found: list[Cell] = []
        self.detonated: list[Cell] = []
        self.alerts: deque[AlertView] = deque(maxlen=20)
        self.hub = Hub(self.mission_id, queue_size=service.queue_size, history=service.history)
        self.hub.reset(last_event_seq * SEQ_PER_EVENT)
        self.lock = asyncio.Lock()
        self._listeners: list[PlanListener] = []
        self.snapshot_seq = last_event_seq  # the event of the newest snapshot (or the start)

    # -- views ------------------------------------------------------------------------------------------------
    def mission_view(self) -> dict[str, Any]:
        return mission_view(self.state, self.centres, found=self.found, detonated=self.detonated,
                            last_event_seq=self.last_event_seq, planner=self.plan.planner if self.plan else "none",
                            drone_source=self.drone_source)

    def guidance_view(self) -> dict[str, Any]:
        return guidance_view(self.state, self.plan, self.centres)

    def pmf_view(self) -> dict[str, Any]:
        return pmf_view(self.state)

    def vehicles_view(self) -> list[dict[str, Any]]:
        src = "simulated" if self.drone_source == "simulated" else "vehicle"
        return [vehicle_view(self.state, sid, self.centres, source=src) for sid in sorted(self.state.drones)]

    def snapshot(self, condition: str) -> dict[str, Any]:
        return snapshot_view(condition, self.mission_view(), self.vehicles_view(),
                             self.pmf_view() if condition in PMF_CONDITIONS else None,
                             self.guidance_view(), self.alerts)

    def snapshot_text(self, client: Client, reason: str = "resync") -> str:
        """The wire text of a snapshot for ``client``; marks the client as up to date (no await inside).

        ``reason``: "connect" (a new client), "resume-gap" (``?since=`` could not be served from the history),
        "resync" (the client fell behind, asked for one, or the mission's condition changed).
        """
        client.last_seq = self.hub.last_seq
        data = {"reason": reason, **self.snapshot(client.condition)}
        return encode(self.hub.last_seq, "snapshot", self.mission_id, data)

    def add_plan_listener(self, listener: PlanListener) -> None:
        self._listeners.append(listener)

    # -- input ------------------------------------------------------------------------------------------------
    async def submit(self, events: Event | Sequence[Event], *, replan: bool = True) -> list[int]:
        """Check, store, fold, re-plan and broadcast ``events``; returns their store seqs.

        Raises :class:`MissionEnded` after the end, ``mission.EventError`` for an event that does not fit (then
        nothing is stored).
        """
        batch = [events] if not isinstance(events, Sequence) else list(events)
        async with self.lock:
            seqs, planned = await self._submit_locked(batch, replan=replan)
        await self._notify(planned)  # outside the lock: a listener may submit in turn
        return seqs

    async def _submit_locked(self, batch: list[Event], *, replan: bool
                             ) -> tuple[list[int], tuple[PlanView, frozenset[int]] | None]:
        if self.state.ended and not all(accepted_after_end(e) for e in batch):
            raise MissionEnded(self.mission_id, self.state.end_reason or "")
        before = self.state
        after, batch = fold_flagging(before, batch)  # raises EventError before anything is stored
        seqs = await anyio.to_thread.run_sync(self.service.store.append_many, self.mission_id, batch)
        self._folded(batch, after, seqs[-1] if seqs else self.last_event_seq)
        planned: tuple[PlanView, frozenset[int]] | None = None
        if replan and not after.ended and batch:
            try:
                changed_legs = await self._replan()
            except Exception:  # the input is stored and applied; the next input (or a restart) plans again
                log.exception("mission %s: planning failed; the guidance stays as it was", self.mission_id)
            else:
                assert self.plan is not None
                planned = (self.plan, changed_legs)
        elif after.ended and not before.ended:
            self.plan = self.plan and PlanView(robot_legs={}, planner=self.plan.planner, memory=self.plan.memory)
        self._broadcast(before, batch, planned is not None)
        return seqs, planned

    def _folded(self, batch: Sequence[Event], state: MissionState, last_seq: int) -> None:
        for event in batch:
            if isinstance(event, PersonActed) and event.outcome == "target":
                self.found.append((event.row, event.col))
            elif isinstance(event, Detonation):
                self.detonated.append((event.row, event.col))
        self.state = state
        self.last_event_seq = last_seq
        self.pending.extend(e for e in batch if not isinstance(e, LegAssigned))

    async def _replan(self) -> frozenset[int]:
        """Plan off the loop, record the legs (the plan's marker in the log); returns drones whose leg changed."""
        state, memory, pending = self.state, self.memory, tuple(self.pending)
        plan = await anyio.to_thread.run_sync(make_plan, state, memory, self.planner_config, pending)
        old = {sid: st.leg for sid, st in state.vehicles.items()}
        t_s = time.time()
        marks = [LegAssigned(t_s, sid, tuple(plan.robot_legs.get(sid, ()))) for sid in sorted(state.drones)]
        after = _fold(state, marks)
        seqs = await anyio.to_thread.run_sync(self.service.store.append_many, self.mission_id, marks)
        self.state = after
        self.last_event_seq = seqs[-1] if seqs else self.last_event_seq
        self._adopt(plan)
        await self._snapshot_if_due(in_marks=bool(marks))
        return frozenset(sid for sid in state.drones if old.get(sid) != after.vehicles[sid].leg)

    async def _snapshot_if_due(self, *, in_marks: bool) -> None:
        """Right after a plan, every ``snapshot_every`` events: save the runtime (a failure only costs restart time)."""
        every = self.service.snapshot_every
        if not every or self.last_event_seq - self.snapshot_seq < every:
            return
        seq = self.last_event_seq
        try:
            await anyio.to_thread.run_sync(lambda: self.service.store.save_snapshot(capture(self, in_marks=in_marks)))
        except StoreError as exc:
            log.warning("mission %s: no snapshot at event %d: %s", self.mission_id, seq, exc)
        else:
            self.snapshot_seq = seq

    def _adopt(self, plan: PlanView) -> None:
        self.plan = plan
        self.memory = plan.memory
        self.pending.clear()
        self.alerts.extendleft(plan.alerts)

    def _broadcast(self, before: MissionState, batch: Sequence[Event], replanned: bool) -> None:
        hub = self.hub
        hub.advance(self.last_event_seq * SEQ_PER_EVENT)
        if self.state.condition != before.condition:
            hub.set_condition(self.state.condition)
        # the recommendation first: it is what a headset waits for (arrow and combined)
        if replanned or self.state.ended != before.ended:
            hub.publish("guidance", self.guidance_view(), PATH_CONDITIONS)
        if replanned and self.plan is not None:
            for alert in self.plan.alerts:
                hub.publish("alert", alert.to_dict(), ALL_CONDITIONS)
        if self.state.belief is not before.belief:
            hub.publish("pmf", self.pmf_view(), PMF_CONDITIONS)
        moved = {e.system_id for e in batch if isinstance(e, _VEHICLE_EVENTS)}
        moved |= {sid for sid, status in self.state.vehicles.items() if before.vehicles.get(sid) != status}
        src = "simulated" if self.drone_source == "simulated" else "vehicle"
        for sid in sorted(moved):
            hub.publish("vehicle", vehicle_view(self.state, sid, self.centres, source=src))
        # readings alone change only counters: the pmf message carries them, no mission message is needed
        if (any(not isinstance(e, (*_VEHICLE_EVENTS, Reading)) for e in batch) or self.state.ended != before.ended
                or self.state.paused != before.paused):
            hub.publish("mission", self.mission_view(), ALL_CONDITIONS)

    async def _notify(self, planned: tuple[PlanView, frozenset[int]] | None) -> None:
        if planned is None:
            return
        plan, changed = planned
        for listener in [*self.service.plan_listeners, *self._listeners]:
            try:
                result = listener(self, plan, changed)
                if inspect.isawaitable(result):
                    await result
            except Exception:  # a broken adapter must not break the mission
                log.exception("mission %s: plan listener %r failed", self.mission_id, listener)

    # -- the person's actions -----------------------------------------------------------------------------------
    def recommended(self) -> str | None:
        """The action the guidance shows right now (``None`` in the heatmap condition: no path is shown)."""
        if self.plan is None or self.state.condition not in PATH_CONDITIONS:
            return None
        return self.plan.next_action

    async def person_action(self, action: str, *, outcome: str | None = None) -> list[int]:
        """A move ("N", "S", "E", "W") or "act" by the person, and in simulated turns the drones' flight after it."""
        async with self.lock:
            state = self.state
            if state.ended:
                raise MissionEnded(self.mission_id, state.end_reason or "")
            if state.paused:
                raise InvalidRequest("action", "the mission is paused; resume it first")
            if state.person is None:
                raise InvalidRequest("action", "this mission has no person on the grid")
            scenario = self.config.scenario
            t_s = time.time()
            rec = self.recommended()
            here = state.person
            batch: list[Event] = []
            if action in DIRECTIONS:
                if outcome is not None:
                    raise InvalidRequest("outcome", "only an 'act' has an outcome")
                dr, dc = DIRECTIONS[action]
                to = (here[0] + dr, here[1] + dc)
                if not self.grid.contains(*to):
                    raise InvalidRequest("action", f"moving {action} from {here} would leave the "
                                                   f"{self.grid.rows}x{self.grid.cols} grid")
                batch.append(PersonMoved(t_s, action, to[0], to[1], recommended=rec))  # type: ignore[arg-type]
                if scenario is not None and scenario.has_target(*here) and not state.belief.resolved[here]:
                    batch.append(Detonation(t_s, here[0], here[1]))
            elif action == "act":
                if state.belief.resolved[here]:
                    raise InvalidRequest("action", f"cell {here} is already resolved; acting on it again does nothing")
                if scenario is not None:
                    if outcome is not None:
                        raise InvalidRequest("outcome", "this mission is simulated: its scenario decides the outcome")
                    outcome = "target" if scenario.has_target(*here) else "empty"
                elif outcome not in ("target", "empty"):
                    raise InvalidRequest("outcome", "an 'act' in a field mission needs the outcome: 'target' or 'empty'")
                batch.append(PersonActed(t_s, here[0], here[1], outcome, recommended=rec))  # type: ignore[arg-type]
            else:
                raise InvalidRequest("action", f"must be N, S, E, W or act, got {action!r}")
            batch.extend(self._simulated_flight(_fold(state, batch), t_s))
            seqs, planned = await self._submit_locked(batch, replan=True)
        await self._notify(planned)
        return seqs

    def _simulated_flight(self, state: MissionState, t_s: float) -> list[Event]:
        """The turn model: every drone flies its leg and reads each cell (turns pacing, simulated drones only)."""
        scenario = self.config.scenario
        if (self.drone_source != "simulated" or self.config.pacing != "turns" or scenario is None or state.ended
                or self.plan is None):
            return []
        rng = np.random.default_rng([zlib.crc32(self.mission_id.encode()), self.last_event_seq + 1])
        out: list[Event] = []
        for sid in sorted(state.drones):
            for r, c in self.plan.robot_legs.get(sid, ()):
                out.append(DroneMoved(t_s, sid, r, c))
                out.append(Reading(t_s, r, c, scenario.read(r, c, rng), source="sim", system_id=sid))
        return out

    async def command(self, command: str, value: str | None = None) -> list[int]:
        replan = command == "resume"
        return await self.submit([OperatorCommand(time.time(), command, value)], replan=replan)


class MissionService:
    """All missions of one store. ``start()`` rebuilds them; ``create()`` adds one."""

    def __init__(self, store: Store, *, queue_size: int = 64, history: int = 1024,
                 drone_source: DroneSource = "simulated", live_speedup: float = 1.0,
                 snapshot_every: int = SNAPSHOT_EVERY) -> None:
        self.store = store
        #: events between snapshots of a mission (0: none, every restart replays the whole log)
        self.snapshot_every = snapshot_every
        self.queue_size = queue_size
        self.history = history
        self.drone_source: DroneSource = drone_source
        self.live_speedup = live_speedup
        self._flights: dict[str, asyncio.Task[None]] = {}
        self.plan_listeners: list[PlanListener] = []
        #: status of each attached adapter by name (e.g. "tak"), shown in ``GET /api/v1/health``
        self.adapter_status: dict[str, Callable[[], dict[str, Any]]] = {}
        self.unreadable: list[str] = []  # missions whose log could not be replayed at start-up
        self._missions: dict[str, MissionRuntime] = {}

    def add_plan_listener(self, listener: PlanListener) -> None:
        """``listener(runtime, plan, changed_drone_ids)`` after every plan of every mission (sync or async)."""
        self.plan_listeners.append(listener)

    async def start(self) -> None:
        """Rebuild every mission in the store by replaying its log (planning where the log says it planned)."""
        for mission_id in self.store.missions():
            try:
                runtime = await anyio.to_thread.run_sync(self._rebuild, mission_id)
            except Exception:  # one unreadable mission must not keep the others (and the server) down
                log.exception("mission %s cannot be rebuilt from the store; it is not served", mission_id)
                self.unreadable.append(mission_id)
                continue
            self._missions[mission_id] = runtime
            self._start_flight(runtime)
            if not runtime.state.ended and any(isinstance(e, _PLANNED_INPUTS) for e in runtime.pending):
                # a crash between an input and its plan: finish the plan now
                async with runtime.lock:
                    try:
                        await runtime._replan()
                    except Exception:
                        log.exception("mission %s: planning after the rebuild failed", mission_id)
            log.info("rebuilt mission %s at event %d", mission_id, runtime.last_event_seq)

    def _rebuild(self, mission_id: str) -> MissionRuntime:
        """Replay a mission's log from its newest usable snapshot (or from the start), re-planning where it planned."""
        pairs = self.store.events(mission_id, limit=1)
        first = pairs[0][1]
        if not isinstance(first, MissionCreated):
            raise InvalidRequest("mission_id", f"mission {mission_id!r} does not start with MissionCreated")
        runtime = MissionRuntime(self, initial_state(first), last_event_seq=pairs[0][0], drone_source=self.drone_source)
        in_marks = False
        image = None
        if self.snapshot_every:
            image = newest_image(self.store, mission_id, last_seq=self.store.last_seq(mission_id))
        if image is not None:
            restore(runtime, image)
            in_marks = image.in_marks
        for seq, event in self.store.iter_events(mission_id, since=runtime.last_event_seq):
            if isinstance(event, LegAssigned) and not in_marks:
                plan = make_plan(runtime.state, runtime.memory, runtime.planner_config, tuple(runtime.pending))
                if tuple(plan.robot_legs.get(event.system_id, ())) != event.cells:
                    log.warning("mission %s: re-planned legs differ from the log at event %d", mission_id, seq)
                runtime._adopt(plan)
            in_marks = isinstance(event, LegAssigned)
            runtime._folded([event], apply(runtime.state, event), seq)
        if runtime.state.ended and runtime.plan is not None:
            runtime.plan = PlanView(robot_legs={}, planner=runtime.plan.planner, memory=runtime.plan.memory)
        runtime.hub.reset(runtime.last_event_seq * SEQ_PER_EVENT)
        return runtime

    async def create(self, config: MissionConfig) -> MissionRuntime:
        event = MissionCreated(time.time(), config)
        seq = await anyio.to_thread.run_sync(self.store.create_mission, event)
        runtime = MissionRuntime(self, initial_state(event), last_event_seq=seq, drone_source=self.drone_source)
        self._missions[config.mission_id] = runtime
        async with runtime.lock:
            changed = await runtime._replan()
            assert runtime.plan is not None
            planned = (runtime.plan, changed)
        await runtime._notify(planned)
        self._start_flight(runtime)
        return runtime

    def _start_flight(self, runtime: MissionRuntime) -> None:
        """Live pacing, simulated drones, a scenario: fly the drones in real time (see :mod:`api.liveflight`)."""
        cfg = runtime.config
        if (cfg.pacing != "live" or self.drone_source != "simulated" or cfg.scenario is None or runtime.state.ended
                or runtime.mission_id in self._flights):
            return
        from api.liveflight import fly

        task = asyncio.create_task(fly(runtime, speedup=self.live_speedup), name=f"flight-{runtime.mission_id}")
        self._flights[runtime.mission_id] = task
        task.add_done_callback(lambda t: self._flight_done(runtime.mission_id, t))

    def _flight_done(self, mission_id: str, task: asyncio.Task[None]) -> None:
        self._flights.pop(mission_id, None)
        if not task.cancelled() and task.exception() is not None:
            log.error("mission %s: simulated flight stopped: %r", mission_id, task.exception())

    async def stop(self) -> None:
        """Stop the background flights (the lifespan calls this at shut-down)."""
        tasks = list(self._flights.values())
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)

    def get(self, mission_id: str) -> MissionRuntime:
        try:
            return self._missions[mission_id]
        except KeyError:
            raise MissionNotFound(mission_id) from None

    def __contains__(self, mission_id: str) -> bool:
        return mission_id in self._missions

    def missions(self) -> list[MissionRuntime]:
        return list(self._missions.values())
