"""The study's turn (paper 5.3, Algorithm 1), written once for the evaluator, the service and the vehicles.

At the start of a round and after every person action: plan the drones' legs (lines 1-2), the drones fly them
and read every cell they enter (3-6), the person's guidance is planned on the new PMF (7-9); then the person
acts. Each plan leaves a marker in the log: one ``LegAssigned`` per drone for a legs plan, a
``GuidancePlanned`` for a guidance plan, so a replay re-plans exactly where the round did.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

from mission.environment import Environment
from mission.events import DroneMoved, Event, GuidancePlanned, LegAssigned, PersonActed, PersonMoved, Reading
from mission.state import MissionState, apply, fold_flagging
from planner.config import PlannerConfig
from planner.guidance import GuidanceMemory
from planner.step import Plan, plan_step

Cell = tuple[int, int]
PlanKind = Literal["legs", "guidance"]
MARKERS = (LegAssigned, GuidancePlanned)


def plan(kind: PlanKind, state: MissionState, memory: GuidanceMemory | None, config: PlannerConfig,
         new_events: Sequence[Event] = ()) -> Plan:
    """A ``"legs"`` plan (the drones' next legs and the person's guidance) or a ``"guidance"`` plan (the person's
    guidance only: ``robot_legs`` is empty). ``new_events``: folded since the previous plan, markers left out."""
    return plan_step(state, memory, config, new_events=new_events, robots=kind == "legs")


def markers(kind: PlanKind, state: MissionState, legs: Mapping[int, Sequence[Cell]], t_s: float) -> list[Event]:
    """The log's record of a plan: one ``LegAssigned`` per drone (in id order) with its leg in ``legs``, or one
    ``GuidancePlanned``."""
    if kind == "guidance":
        return [GuidancePlanned(t_s)]
    return [LegAssigned(t_s, sid, tuple(legs.get(sid, ()))) for sid in sorted(state.drones)]


def flight(state: MissionState, legs: Mapping[int, Sequence[Cell]], environment: Environment,
           t_s: float) -> list[Event]:
    """Lines 3-6 with simulated drones: each drone in id order flies its leg, one ``DroneMoved`` and one
    ``Reading`` per cell; the ``k``-th reading of the mission is the environment's reading number ``k``."""
    out: list[Event] = []
    index = state.readings
    for sid in sorted(state.drones):
        for r, c in legs.get(sid, ()):
            out.append(DroneMoved(t_s, sid, r, c))
            out.append(Reading(t_s, r, c, environment.read(r, c, index), source="sim", system_id=sid))
            index += 1
    return out


def input_plan(pacing: str, current: PlanKind | None, inputs: Sequence[Event], *, vehicles: bool) -> PlanKind | None:
    """The plan that stored ``inputs`` (readings, person actions, detonations) ask for, given the ``current``
    plan's kind; the one rule for a live input and for a replay that finds inputs stored after the last plan.

    An input re-plans the legs, except in turns pacing with ``vehicles`` flying the turns (the drones' legs are
    real flights there): a person's action starts the drones' turn (a legs plan); other inputs while the drones
    fly (the current plan is a legs plan) wait for the turn's end, which plans the guidance on all of them; an
    input after the turn's end (a reading resent late, a detector over HTTP) re-plans the person's guidance only:
    it never starts a drone turn the person did not ask for.
    """
    if not vehicles or pacing != "turns" or current is None or any(isinstance(e, (PersonMoved, PersonActed))
                                                                   for e in inputs):
        return "legs"
    return None if current == "legs" else "guidance"


def fold(state: MissionState, events: Sequence[Event]) -> MissionState:
    for event in events:
        state = apply(state, event)
    return state


@dataclass(frozen=True, eq=False)
class DroneTurn:
    """One drone turn: ``events`` are the legs plan's markers, the flight and the guidance plan's marker, in
    log order; ``state`` is the state after them; ``guidance`` is the plan the person acts on."""

    events: tuple[Event, ...]
    legs: Plan
    guidance: Plan
    state: MissionState


def drone_turn(state: MissionState, memory: GuidanceMemory | None, config: PlannerConfig,
               environment: Environment, *, new_events: Sequence[Event] = (), t_s: float) -> DroneTurn:
    """Lines 1-9 with simulated drones, from ``state`` (a round's start or right after a person action)."""
    legs = plan("legs", state, memory, config, new_events)
    marks = markers("legs", state, legs.robot_legs, t_s)
    state = fold(state, marks)
    state, flown = fold_flagging(state, flight(state, legs.robot_legs, environment, t_s))
    guidance = plan("guidance", state, legs.memory, config, flown)
    done = markers("guidance", state, {}, t_s)
    return DroneTurn(events=(*marks, *flown, *done), legs=legs, guidance=guidance, state=fold(state, done))


def owed_legs(events: Sequence[Event], drones: Mapping[int, Cell]) -> dict[int, tuple[Cell, ...]] | None:
    """The cells of the open turn's legs not flown yet, by drone: after a restart, what the vehicles owe.

    ``events`` is a turns-paced mission's log; ``drones`` where each drone is now. The open turn is the last
    group of ``LegAssigned`` when no ``GuidancePlanned`` and no person action follows it (``None``: no turn is
    open). A drone owes the cells of its leg after the last one it is over (all of them if it is over none); an
    open turn may owe nothing (all flown) and still need its end, the guidance plan.
    """
    start = None
    for i in range(len(events) - 1, -1, -1):
        e = events[i]
        if isinstance(e, (GuidancePlanned, PersonMoved, PersonActed)):
            return None
        if isinstance(e, LegAssigned):
            start = i
            while start > 0 and isinstance(events[start - 1], LegAssigned):
                start -= 1
            break
    if start is None:
        return None
    owed: dict[int, tuple[Cell, ...]] = {}
    for e in events[start:]:
        if not isinstance(e, LegAssigned):
            break
        cells = tuple(e.cells)
        here = drones.get(e.system_id)
        index = max((i for i, c in enumerate(cells) if c == here), default=-1)
        if cells[index + 1:]:
            owed[e.system_id] = cells[index + 1:]
    return owed
