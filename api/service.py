"""The mission service: every running mission of one store, one :class:`~api.runtime.MissionRuntime` each.

``start()`` rebuilds them from the store (from the newest snapshot, then the events after it), ``create()`` adds
one; a shared store's followers and takeovers (:mod:`api.followers`) go through ``follow``, ``serve_here`` and
``stop_serving``. What a runtime shows and publishes is :class:`api.runtime_views.RuntimeViews`, the live simulated
flights :class:`api.liveflight.LiveFlights`, its snapshots :mod:`api.snapshots`.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import Any

import anyio

from api.errors import InvalidRequest, MissionNotFound
from api.liveflight import LiveFlights
from api.runtime import MissionRuntime, PlanListener
from api.runtime_views import SEQ_PER_EVENT, DroneSource
from api.snapshots import newest_image, restore
from mission import (
    Detonation,
    Event,
    LegAssigned,
    MissionConfig,
    MissionCreated,
    PersonActed,
    PersonMoved,
    Reading,
    Store,
    initial_state,
)
from planner.turns import input_plan

__all__ = ["SNAPSHOT_EVERY", "MissionRuntime", "MissionService", "PlanListener"]

log = logging.getLogger(__name__)

#: Inputs that are always followed by a plan; a restart that finds one of them after the last plan re-plans.
_PLANNED_INPUTS = (Reading, PersonMoved, PersonActed, Detonation)
#: Events between snapshots: a restart replays at most about this many (~1 ms each) after loading the newest.
SNAPSHOT_EVERY = 500


class MissionService(LiveFlights):
    """All missions of one store. ``start()`` rebuilds them; ``create()`` adds one."""

    def __init__(self, store: Store, *, queue_size: int = 64, history: int = 1024,
                 drone_source: DroneSource = "simulated", live_speedup: float = 1.0,
                 snapshot_every: int = SNAPSHOT_EVERY) -> None:
        super().__init__()
        self.store = store
        #: events between snapshots of a mission (0: none, every restart replays the whole log)
        self.snapshot_every = snapshot_every
        self.queue_size = queue_size
        self.history = history
        self.drone_source: DroneSource = drone_source
        self.live_speedup = live_speedup
        self.plan_listeners: list[PlanListener] = []
        #: ``listener(runtime)`` when the server that writes a mission changes (a shared PostgreSQL store)
        self.writer_listeners: list[Callable[[MissionRuntime], None]] = []
        #: status of each attached adapter by name (e.g. "tak"), shown in ``GET /api/v1/health``
        self.adapter_status: dict[str, Callable[[], dict[str, Any]]] = {}
        self.unreadable: list[str] = []  # missions whose log could not be replayed at start-up
        self._missions: dict[str, MissionRuntime] = {}

    def add_plan_listener(self, listener: PlanListener) -> None:
        """``listener(runtime, plan, changed_drone_ids)`` after every plan of every mission (sync or async)."""
        self.plan_listeners.append(listener)

    async def start(self) -> None:
        """Rebuild every mission in the store by replaying its log (planning where the log says it planned).
        On a shared PostgreSQL store, only the missions this server owns (:mod:`api.followers` serves the others)."""
        owns: Callable[[str], bool] | None = getattr(self.store, "owns", None)
        for mission_id in self.store.missions():
            if owns is not None and not owns(mission_id):
                continue
            try:
                runtime = await anyio.to_thread.run_sync(self.rebuild, mission_id)
            except Exception:  # one unreadable mission must not keep the others (and the server) down
                log.exception("mission %s cannot be rebuilt from the store; it is not served", mission_id)
                self.unreadable.append(mission_id)
                continue
            self._missions[mission_id] = runtime
            try:
                await self.serve_here(runtime)
            except Exception:
                log.exception("mission %s: planning after the rebuild failed", mission_id)
            log.info("rebuilt mission %s at event %d", mission_id, runtime.last_event_seq)

    async def serve_here(self, runtime: MissionRuntime) -> None:
        """This server writes ``runtime`` from now on (rebuilt at start-up, or taken over from another server):
        its simulated flight starts, and the plan a crash left unmade is made."""
        runtime.owned_by = None
        self._start_flight(runtime)
        for listener in self.writer_listeners:
            listener(runtime)
        if not runtime.state.ended:
            await self._finish_plan(runtime)

    def follow(self, runtime: MissionRuntime, owner: str) -> None:
        """Serve ``runtime`` read-only, written by server ``owner`` (:mod:`api.followers` folds its new events)."""
        runtime.owned_by = owner
        self._missions[runtime.mission_id] = runtime

    def stop_serving(self, runtime: MissionRuntime, owner: str) -> None:
        """Server ``owner`` writes ``runtime`` from now on (it took the mission over): this server's simulated
        flight of it stops, its vehicles leave it, and it is served read-only (the caller holds its lock)."""
        runtime.owned_by = owner
        self._stop_flight(runtime.mission_id)
        for listener in self.writer_listeners:
            listener(runtime)

    @staticmethod
    async def _finish_plan(runtime: MissionRuntime) -> None:
        """A crash before a plan was stored: the round's first plan, or the plan an input asked for."""
        if runtime.plan is None:
            await runtime.open()
            return
        if not any(isinstance(e, _PLANNED_INPUTS) for e in runtime.pending):
            return
        kind = input_plan(runtime.config.pacing, runtime.plan.kind, runtime.pending,  # as the live input would have
                          vehicles=runtime.drone_source == "vehicles")
        if kind is not None:
            async with runtime.lock:
                await runtime._replan(kind)

    def rebuild(self, mission_id: str) -> MissionRuntime:
        """Replay a mission's log from its newest usable snapshot (or from the start), re-planning where it planned."""
        pairs = self.store.events(mission_id, limit=1)
        first = pairs[0][1]
        if not isinstance(first, MissionCreated):
            raise InvalidRequest("mission_id", f"mission {mission_id!r} does not start with MissionCreated")
        runtime = MissionRuntime(self, initial_state(first), last_event_seq=pairs[0][0], drone_source=self.drone_source)
        previous: Event = first
        image = None
        if self.snapshot_every:
            image = newest_image(self.store, mission_id, last_seq=self.store.last_seq(mission_id))
        if image is not None:
            restore(runtime, image)
            if image.in_marks:  # the snapshot was taken inside a group of LegAssigned
                previous = LegAssigned(0.0, 0, ())
        runtime.replay(self.store.iter_events(mission_id, since=runtime.last_event_seq), previous)
        if runtime.state.ended:
            runtime._ended_plan()
        runtime.hub.reset(runtime.last_event_seq * SEQ_PER_EVENT)
        return runtime

    async def create(self, config: MissionConfig) -> MissionRuntime:
        event = MissionCreated(time.time(), config)
        seq = await anyio.to_thread.run_sync(self.store.create_mission, event)
        runtime = MissionRuntime(self, initial_state(event), last_event_seq=seq, drone_source=self.drone_source)
        self._missions[config.mission_id] = runtime
        await runtime.open()
        self._start_flight(runtime)
        return runtime

    def get(self, mission_id: str) -> MissionRuntime:
        try:
            return self._missions[mission_id]
        except KeyError:
            raise MissionNotFound(mission_id) from None

    def __contains__(self, mission_id: str) -> bool:
        return mission_id in self._missions

    def missions(self) -> list[MissionRuntime]:
        return list(self._missions.values())
