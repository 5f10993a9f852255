"""One running mission (:class:`MissionRuntime`): its state joined to the store, the planner and its hub.

Every input goes through :meth:`MissionRuntime.submit`: the events are checked against the state (a bad one
changes nothing), appended to the store (durable before anything is acknowledged), folded into the state, then
the mission is planned off the event loop and the changes are broadcast on the mission's :class:`Hub`. The turn
(Algorithm 1) and the rules of an action are :mod:`planner.turns` and :mod:`mission.rules`, the functions the
evaluator plays; docs/architecture.md describes the order. :class:`api.service.MissionService` holds the runtimes.
"""

from __future__ import annotations

import asyncio
import functools
import inspect
import logging
import time
from collections import deque
from collections.abc import Awaitable, Callable, Iterable, Sequence
from typing import TYPE_CHECKING, Any, Literal

import anyio

from api.errors import MissionOverError
from api.hub import Hub
from api.plan_view import AlertView, PlanView, default_config, make_plan, view_plan_of
from api.runtime_views import SEQ_PER_EVENT, DroneSource, RuntimeViews
from api.snapshots import save_if_due
from api.views import (
    PATH_CONDITIONS,
    CellCentres,
)
from mission import (
    Environment,
    Event,
    Grid,
    GuidancePlanned,
    LegAssigned,
    MissionConfig,
    MissionState,
    NotOwnerError,
    OperatorCommand,
    accepted_after_end,
    apply,
    fold_flagging,
)
from mission.rules import person_action
from planner.turns import MARKERS, DroneTurn, PlanKind, drone_turn, fold, input_plan, markers

if TYPE_CHECKING:
    from api.service import MissionService

log = logging.getLogger(__name__)

PlanListener = Callable[["MissionRuntime", PlanView, frozenset[int]], Awaitable[None] | None]


class MissionRuntime(RuntimeViews):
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
        scenario = state.config.scenario
        #: a simulated mission's truth and sensor (``None`` in the field)
        self.environment = Environment.of_mission(self.mission_id, scenario) if scenario is not None else None
        self.plan: PlanView | None = None
        self.memory: Any = None
        self.pending: list[Event] = []  # folded since the last plan, markers left out
        self.last_event_seq = last_event_seq
        self.turns_flown = 0  # legs plans so far (turns pacing: the drone turns)
        self.alerts: deque[AlertView] = deque(maxlen=20)
        self.hub = Hub(self.mission_id, queue_size=service.queue_size, history=service.history)
        self.hub.reset(last_event_seq * SEQ_PER_EVENT)
        self.lock = asyncio.Lock()
        self._listeners: list[PlanListener] = []
        self.snapshot_seq = last_event_seq  # the event of the newest snapshot (or the start)
        #: the server that owns this mission when it is another one (a shared PostgreSQL store, see
        #: :mod:`api.followers`): this server then serves it read-only, following the store
        self.owned_by: str | None = None

    @property
    def simulated_turns(self) -> bool:
        """Turns pacing played here: simulated drones read the environment within the person's request."""
        return self.drone_source == "simulated" and self.config.pacing == "turns" and self.environment is not None

    def add_plan_listener(self, listener: PlanListener) -> None:
        self._listeners.append(listener)

    def check_writable(self) -> None:
        """Raise :class:`NotOwnerError` (409) when another server owns this mission."""
        if self.owned_by is not None:
            raise NotOwnerError(self.mission_id, self.owned_by)

    def replay(self, pairs: Iterable[tuple[int, Event]], previous: Event) -> Event:
        """Fold stored ``(seq, event)`` pairs, re-planning where the log planned (as a restart does); ``previous``
        is the event before the first (plan markers come in groups). Returns the last event folded."""
        for seq, event in pairs:
            kind: PlanKind | None = None
            if isinstance(event, LegAssigned) and not isinstance(previous, LegAssigned):
                kind = "legs"
            elif isinstance(event, GuidancePlanned):
                kind = "guidance"
            if kind is not None:
                plan = make_plan(kind, self.state, self.memory, self.planner_config, tuple(self.pending))
                if isinstance(event, LegAssigned) and tuple(plan.robot_legs.get(event.system_id, ())) != event.cells:
                    log.warning("mission %s: re-planned legs differ from the log at event %d", self.mission_id, seq)
                self._adopt(plan)
            previous = event
            self._folded([event], apply(self.state, event), seq)
        return previous

    def followed(self, before: MissionState, batch: Sequence[Event]) -> None:
        """After :meth:`replay` of events another server committed (``before``: the state they were folded on):
        an ended mission's plan loses its legs, and this server's clients get the change (on the event loop)."""
        if self.state.ended and not before.ended:
            self._ended_plan()
        self._broadcast(before, batch, any(isinstance(e, (LegAssigned, GuidancePlanned)) for e in batch))

    # -- input ------------------------------------------------------------------------------------------------
    async def submit(self, events: Event | Sequence[Event], *, plan: PlanKind | Literal["input"] | None = "input"
                     ) -> list[int]:
        """Check, store, fold, plan (a ``plan`` plan; ``"input"``: the plan the pacing asks for after these inputs,
        :func:`planner.turns.input_plan`, decided under the lock; ``None``: none) and broadcast ``events``;
        returns their store seqs.

        Raises :class:`MissionOverError` after the end, ``mission.EventError`` for an event that does not fit (then
        nothing is stored).
        """
        batch = [events] if not isinstance(events, Sequence) else list(events)
        self.check_writable()
        async with self.lock:
            seqs, planned = await self._submit_locked(batch, plan=plan)
        await self._notify(planned)  # outside the lock: a listener may submit in turn
        return seqs

    async def _submit_locked(self, batch: list[Event], *, plan: PlanKind | Literal["input"] | None
                             ) -> tuple[list[int], tuple[PlanView, frozenset[int]] | None]:
        if plan == "input":
            plan = input_plan(self.config.pacing, self.plan.kind if self.plan is not None else None, batch,
                              vehicles=self.drone_source == "vehicles")
        if self.state.ended and not all(accepted_after_end(e) for e in batch):
            raise MissionOverError(self.mission_id, self.state.end_reason or "")
        before = self.state
        after, batch = fold_flagging(before, batch)  # raises EventError before anything is stored
        seqs = await self._append(batch)
        self._folded(batch, after, seqs[-1] if seqs else self.last_event_seq)
        planned: tuple[PlanView, frozenset[int]] | None = None
        if plan is not None and not after.ended and batch:
            try:
                changed_legs = await self._replan(plan)
            except Exception:  # the input is stored and applied; the next input (or a restart) plans again
                log.exception("mission %s: planning failed; the guidance stays as it was", self.mission_id)
            else:
                assert self.plan is not None
                planned = (self.plan, changed_legs)
        elif after.ended and not before.ended:
            self._ended_plan()
        self._broadcast(before, batch, planned is not None)
        return seqs, planned

    async def _append(self, batch: Sequence[Event]) -> list[int]:
        return await anyio.to_thread.run_sync(self.service.store.append_many, self.mission_id, list(batch))

    def _folded(self, batch: Sequence[Event], state: MissionState, last_seq: int) -> None:
        self.state = state
        self.last_event_seq = last_seq
        self.pending.extend(e for e in batch if not isinstance(e, MARKERS))

    def _ended_plan(self) -> None:
        """After the end nothing flies: the plan keeps its guidance (shown as ended) without legs."""
        if self.plan is not None:
            self.plan = PlanView(robot_legs={}, planner=self.plan.planner, memory=self.plan.memory, kind=self.plan.kind)

    async def _replan(self, kind: PlanKind) -> frozenset[int]:
        """Plan off the loop, record the plan's markers; returns the drones whose leg changed."""
        state, memory, pending = self.state, self.memory, tuple(self.pending)
        plan = await anyio.to_thread.run_sync(make_plan, kind, state, memory, self.planner_config, pending)
        marks = markers(kind, state, plan.robot_legs, time.time())
        after = fold(state, marks)
        seqs = await self._append(marks)
        self.state = after
        self.last_event_seq = seqs[-1] if seqs else self.last_event_seq
        self._adopt(plan)
        await save_if_due(self, self.service.snapshot_every, in_marks=kind == "legs")
        return _changed_legs(state, after)

    def _adopt(self, plan: PlanView) -> None:
        self.plan = plan
        self.memory = plan.memory
        self.pending.clear()
        self.alerts.extendleft(plan.alerts)
        if plan.kind == "legs":
            self.turns_flown += 1

    async def _play_drone_turn(self, state: MissionState, new_events: Sequence[Event], t_s: float) -> DroneTurn:
        """Algorithm 1 lines 1-9 with the simulated drones, off the loop."""
        assert self.environment is not None
        call = functools.partial(drone_turn, state, self.memory, self.planner_config, self.environment,
                                 new_events=tuple(new_events), t_s=t_s)
        return await anyio.to_thread.run_sync(call)

    async def _adopt_turn(self, turn: DroneTurn, new_events: Sequence[Event]) -> None:
        """Adopt a drone turn's two plans (``new_events``: what its legs plan saw), then snapshot when due."""
        flown = [e for e in turn.events if not isinstance(e, MARKERS)]
        variant = self.planner_config.variant
        self._adopt(view_plan_of(turn.legs, "legs", new_events, variant=variant))
        self.pending.extend(flown)
        self._adopt(view_plan_of(turn.guidance, "guidance", flown, variant=variant))
        await save_if_due(self, self.service.snapshot_every, in_marks=False)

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

    # -- the round ----------------------------------------------------------------------------------------------
    async def open(self) -> None:
        """The round's first plan: in simulated turns the first drone turn (the drones fly before the person's
        first action), else a legs plan (vehicles fly it)."""
        self.check_writable()
        async with self.lock:
            before = self.state
            if self.simulated_turns:
                opened = tuple(self.pending)
                turn = await self._play_drone_turn(before, opened, time.time())
                seqs = await self._append(turn.events)
                self._folded(turn.events, turn.state, seqs[-1])
                await self._adopt_turn(turn, opened)
                changed = _changed_legs(before, self.state)
            else:
                changed = await self._replan("legs")
            assert self.plan is not None
            self._broadcast(before, [], True)
            planned = (self.plan, changed)
        await self._notify(planned)

    def recommended(self) -> str | None:
        """The action the guidance shows right now (``None`` in the heatmap condition: no path is shown)."""
        if self.plan is None or self.state.condition not in PATH_CONDITIONS:
            return None
        return self.plan.next_action

    async def person_action(self, action: str, *, outcome: str | None = None) -> list[int]:
        """A move ("N", "S", "E", "W") or "act" by the person (:func:`mission.rules.person_action`), then the
        turn: in simulated turns the drones fly and read and the guidance is planned, in the same durable batch;
        otherwise a legs plan (vehicles fly it). Raises ``mission.ActionError`` for an action the rules refuse."""
        self.check_writable()
        async with self.lock:
            state = self.state
            if state.ended:
                raise MissionOverError(self.mission_id, state.end_reason or "")
            t_s = time.time()
            acted = person_action(state, action, t_s=t_s, recommended=self.recommended(), outcome=outcome,
                                  environment=self.environment)
            after = fold(state, acted)
            if not self.simulated_turns or after.ended:
                seqs, planned = await self._submit_locked(acted, plan="legs")
            else:
                seen = (*self.pending, *acted)
                turn = await self._play_drone_turn(after, seen, t_s)
                batch = [*acted, *turn.events]
                seqs = await self._append(batch)
                self._folded(acted, after, seqs[-1])
                self._folded(turn.events, turn.state, seqs[-1])
                await self._adopt_turn(turn, seen)
                self._broadcast(state, batch, True)
                assert self.plan is not None
                planned = (self.plan, _changed_legs(state, self.state))
        await self._notify(planned)
        return seqs

    async def command(self, command: str, value: str | None = None) -> list[int]:
        return await self.submit([OperatorCommand(time.time(), command, value)],
                                 plan="legs" if command == "resume" else None)


def _changed_legs(before: MissionState, after: MissionState) -> frozenset[int]:
    return frozenset(sid for sid in after.drones
                     if before.vehicles.get(sid, None) is None or before.vehicles[sid].leg != after.vehicles[sid].leg)
