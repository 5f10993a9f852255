"""The vehicle adapter's turn and leg controller, sans-IO: observations in, commands out.

No asyncio, no sockets, no clock: every input carries its time. :class:`TurnControl` is one mission's turns and
legs; :class:`Leg` one drone's leg with its lifecycle :class:`LegState`. The states, inputs and commands are
described in docs/architecture.md ("The vehicle adapter"); :mod:`api.vehicle_pilot` executes ``FlyLeg``,
:mod:`api.vehicles` the rest.
"""

from __future__ import annotations

import enum
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

from mission.config import Pacing
from mission.events import DroneMoved, Event, ItemReached
from mission.scenario import Cell
from planner.turns import PlanKind

Phase = Literal["person", "drones"]


class LegState(enum.Enum):
    PENDING = "pending"  # owed: waiting for its vehicle (heard, back after a loss, airborne) or for an upload
    UPLOADING = "uploading"  # its items are being uploaded and verified: nothing the vehicle says is about it yet
    STARTING = "starting"  # verified and MISSION_START sent; the vehicle has not shown that it flies it
    FLYING = "flying"  # the vehicle reports progress on this upload
    DONE = "done"  # its last cell reached
    TIMED_OUT = "timed_out"  # the turn went on without it (``leg_timeout_s``)
    RELEASED = "released"  # its vehicle cannot fly (e.g. refuses to arm): it ends unflown


OPEN = frozenset({LegState.PENDING, LegState.UPLOADING, LegState.STARTING, LegState.FLYING})


class LegStateError(RuntimeError):
    """An illegal leg transition: a bug in the caller, never a vehicle's doing (wire input is never an error)."""

    def __init__(self, drone_id: int, action: str, expected: Iterable[LegState], got: LegState) -> None:
        names = "/".join(sorted(s.name for s in expected))
        super().__init__(f"drone {drone_id}: cannot {action} a leg: expected {names}, got {got.name}")
        self.drone_id = drone_id
        self.expected = frozenset(expected)
        self.got = got


@dataclass(eq=False)
class Leg:
    """One drone's leg: ``cells`` in flight order. ``reached`` indexes the last cell the vehicle reached; the
    vehicle holds ``cells[offset:]`` as mission items ``first_seq ...`` (upload number ``generation``) of a
    mission of ``n_items`` items. ``events``: the ``ItemReached`` held until the leg (turn) is over."""

    drone_id: int
    cells: tuple[Cell, ...]
    resumed: bool = False  # picked up from the log after a restart: where the vehicle is tells how far it got
    state: LegState = LegState.PENDING
    reached: int = -1
    offset: int = 0
    first_seq: int = 0
    n_items: int = 0
    generation: int = 0
    uploads: int = 0
    events: list[Event] = field(default_factory=list)
    _reported: set[tuple[int, int]] = field(default_factory=set)
    _flown: int = 0  # the last upload (generation) the vehicle was seen flying (a waypoint reached, or active at one)
    _complete: int = 0  # the last upload it reported complete while its position did not show it over the end yet

    @property
    def open(self) -> bool:
        return self.state in OPEN

    @property
    def done(self) -> bool:
        """The turn need not wait for it: flown, or released."""
        return self.state in (LegState.DONE, LegState.RELEASED)

    @property
    def timed_out(self) -> bool:
        return self.state in (LegState.TIMED_OUT, LegState.RELEASED)

    @property
    def started(self) -> bool:
        """An upload of it is verified and started: what the vehicle reports is about it."""
        return self.state in (LegState.STARTING, LegState.FLYING)

    @property
    def rest(self) -> tuple[Cell, ...]:
        return self.cells[self.reached + 1:]

    @property
    def last_seq(self) -> int:
        return self.first_seq + len(self.cells) - self.offset - 1

    def _move(self, action: str, expected: frozenset[LegState], to: LegState) -> None:
        if self.state not in expected:
            raise LegStateError(self.drone_id, action, expected, self.state)
        self.state = to

    # -- the pilot's steps ------------------------------------------------------------------------------------
    def retry(self) -> None:
        """A new attempt (first, or after a loss, reboot or error): until its upload is verified, nothing the
        vehicle says is about this leg."""
        self._move("retry", OPEN, LegState.PENDING)

    def begin_upload(self, first_seq: int, n_items: int) -> None:
        """The rest of the leg (``rest``) becomes the next upload: waypoint ``first_seq`` is ``rest[0]``."""
        self._move("upload", frozenset({LegState.PENDING}), LegState.UPLOADING)
        self.generation += 1
        self.offset, self.n_items, self.first_seq = self.reached + 1, n_items, first_seq

    def uploaded(self) -> None:
        self._move("start", frozenset({LegState.UPLOADING}), LegState.STARTING)
        self.uploads += 1

    def index_of(self, seq: int) -> int | None:
        """The cell index of mission item ``seq`` of the current upload (``None``: not a waypoint of it)."""
        i = seq - self.first_seq
        if 0 <= i < len(self.cells) - self.offset:
            return self.offset + i
        return None

    # -- what the vehicle says --------------------------------------------------------------------------------
    def note_reached(self, seq: int, t_s: float) -> None:
        if not self.started:
            return
        index = self.index_of(seq)
        if index is None or (self.generation, seq) in self._reported:
            return
        self._reported.add((self.generation, seq))
        self.state, self._flown = LegState.FLYING, self.generation
        self.reached = max(self.reached, index)
        self.events.append(ItemReached(t_s, self.drone_id, seq))
        if self.reached >= len(self.cells) - 1:
            self.state = LegState.DONE

    def note_progress(self, seq: int, total: int, *, active: bool, complete: bool, here: Cell | None,
                      t_s: float) -> None:
        """``MISSION_CURRENT``: active at item ``seq`` of ``total``, or complete with the vehicle over ``here``."""
        if not self.started or total != self.n_items:
            return
        if active or complete:
            self.state = LegState.FLYING
        if active:
            if self.index_of(seq) is not None:
                self._flown = self.generation
            for s in range(self.first_seq, seq):  # the vehicle is past these: their reached messages were lost
                self.note_reached(s, t_s)
        elif complete and self.cells and here == self.cells[-1]:
            self._reach_end(t_s)
        elif complete and self._flown == self.generation:
            # it flew this upload and says it is complete, but the newest position (its messages may come in any
            # order, e.g. after a link loss) does not show it over the end yet: the position will tell
            self._complete = self.generation

    def note_position(self, here: Cell | None, t_s: float) -> None:
        """The vehicle is over ``here``: over the end of an upload it reported complete, the leg is flown."""
        if self.started and self._complete == self.generation > 0 and self.cells and here == self.cells[-1]:
            self._reach_end(t_s)

    def _reach_end(self, t_s: float) -> None:
        for s in range(self.first_seq, self.last_seq + 1):
            self.note_reached(s, t_s)

    def skip_to(self, here: Cell | None, current_seq: int | None, t_s: float) -> bool:
        """A leg picked up after a restart: the vehicle flew on while the service was down; if it is over a cell
        of the rest, the cells up to that one are flown. Whether it skipped."""
        if here not in self.rest:
            return False
        self.reached = max(i for i, c in enumerate(self.cells) if c == here)
        if self.reached == len(self.cells) - 1 and current_seq is not None:
            self.events.append(ItemReached(t_s, self.drone_id, current_seq))  # as the vehicle reports it
        return True

    def finish(self) -> None:
        """Nothing of it is left to fly."""
        self._move("finish", OPEN, LegState.DONE)

    def to_dict(self) -> dict[str, Any]:
        return {"cells": [list(c) for c in self.cells], "reached": self.reached, "done": self.done,
                "timed_out": self.timed_out, "uploads": self.uploads}


# -- commands -----------------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class FlyLeg:
    """Fly ``leg`` with drone ``drone_id``'s vehicle (from now on; one in progress is abandoned)."""

    drone_id: int
    leg: Leg


@dataclass(frozen=True, slots=True)
class Release:
    """Drone ``drone_id``'s vehicle cannot fly (``reason``): record and show it; it flies no legs until it
    reboots or reconnects."""

    drone_id: int
    reason: str


@dataclass(frozen=True, slots=True)
class SubmitBatch:
    """Store what ``legs`` hold (:func:`leg_events`) with a ``plan`` of that kind. ``turn_over``: the turn's
    batch (turns pacing; the phase is the person's once it is stored); ``next_leg``: a live leg's end (then fly
    that drone's leg of the newest plan); ``timed_out``: the drones whose legs the turn did not wait for."""

    legs: tuple[Leg, ...]
    plan: PlanKind
    turn_over: bool = False
    next_leg: int | None = None
    timed_out: tuple[int, ...] = ()


Command = FlyLeg | Release | SubmitBatch


def leg_events(legs: Sequence[Leg], cells: Mapping[int, Cell], t_s: float) -> list[Event]:
    """The reached items held for ``legs`` (taken from them), and each flown leg's last cell if the drone's cell
    in the mission (``cells``) is not that one yet (its position did not say so)."""
    out: list[Event] = []
    for leg in legs:
        if leg.state is LegState.DONE and leg.cells and cells.get(leg.drone_id) != leg.cells[-1]:
            out.append(DroneMoved(t_s, leg.drone_id, *leg.cells[-1]))
        out.extend(leg.events)
        leg.events.clear()
    return out


class TurnControl:
    """One mission's turns (``pacing`` "turns": the person acts, every drone flies its leg of that action's legs
    plan, the turn ends when all legs are over or ``leg_timeout_s`` after it began) or live legs (``"live"``:
    each drone flies its leg, then its leg of the newest plan). ``stats``: counters this adds to."""

    def __init__(self, pacing: Pacing, drones: Iterable[int], *, leg_timeout_s: float,
                 stats: dict[str, int] | None = None) -> None:
        self.pacing = pacing
        self.drones = tuple(sorted(drones))
        self.leg_timeout_s = leg_timeout_s
        self.stats = stats if stats is not None else {}
        self.phase: Phase = "person"
        self.turns = 0
        self.legs: dict[int, Leg] = {}
        self.queued = False  # a legs plan came while the drones flew: fly it when this turn is over
        self._turn: tuple[Leg, ...] = ()
        self._deadline_s = 0.0

    def _count(self, name: str, n: int = 1) -> None:
        self.stats[name] = self.stats.get(name, 0) + n
    @property
    def deadline_s(self) -> float | None:
        """When the open turn stops waiting for its legs (``None``: no turn open)."""
        return self._deadline_s if self.phase == "drones" else None

    # -- plans ----------------------------------------------------------------------------------------------
    def plan(self, kind: PlanKind, legs: Mapping[int, Sequence[Cell]], *, unavailable: Iterable[int] = (),
             now_s: float) -> list[Command]:
        """A plan was stored (its robot legs by drone id); ``unavailable``: drones whose vehicles cannot fly."""
        if self.pacing == "turns":
            if kind != "legs":
                return []
            if self.phase == "drones":  # the person acted while the drones flew: that action's legs are flown next
                self.queued = True
                return []
            return self.start_turn(legs, unavailable=unavailable, now_s=now_s)
        return [c for did in self.drones if did not in self.legs and legs.get(did)  # a drone that never had a leg
                for c in self._start_leg(did, legs[did], unavailable=unavailable)]

    def start_turn(self, legs: Mapping[int, Sequence[Cell]], *, unavailable: Iterable[int] = (), now_s: float,
                   resumed: bool = False) -> list[Command]:
        self.phase = "drones"
        self.turns += 1
        self._count("turns")
        self._deadline_s = now_s + self.leg_timeout_s
        out = [c for did in self.drones
               for c in self._start_leg(did, legs.get(did, ()), unavailable=unavailable, resumed=resumed)]
        self._turn = tuple(self.legs[did] for did in self.drones)
        return out + self._turn_over_if_done()

    def resume_live(self, legs: Mapping[int, Sequence[Cell]]) -> list[Command]:
        """After a restart: each drone's leg of the last plan, picked up where its vehicle is."""
        return [c for did in self.drones if legs.get(did) for c in self._start_leg(did, legs[did], resumed=True)]

    def _start_leg(self, did: int, cells: Iterable[Cell], *, unavailable: Iterable[int] = (),
                   resumed: bool = False) -> list[Command]:
        leg = self.legs[did] = Leg(did, tuple(cells), resumed=resumed)
        self._count("legs")
        if not leg.cells:
            leg.state = LegState.DONE
            return self._closed(leg)
        if did in set(unavailable):
            leg.state = LegState.RELEASED  # the turn does not wait for it
            return self._closed(leg)
        return [FlyLeg(did, leg)]

    def next_leg(self, leg: Leg, cells: Sequence[Cell], *, ended: bool, unavailable: Iterable[int] = ()
                 ) -> list[Command]:
        """Live: ``leg``'s end is stored; its drone flies ``cells`` (its leg of the newest plan) unless the mission
        ``ended`` or another leg replaced this one. A drone with nothing to fly (no cells, or its vehicle cannot
        fly) has no leg until a plan gives it one."""
        did = leg.drone_id
        if ended or self.legs.get(did) is not leg:
            return []
        if not cells or did in set(unavailable):
            del self.legs[did]
            return []
        return self._start_leg(did, cells)

    # -- what the vehicles report -----------------------------------------------------------------------------
    def current(self, did: int) -> Leg | None:
        """Drone ``did``'s leg if it is still to fly."""
        leg = self.legs.get(did)
        return leg if leg is not None and leg.open else None

    def vehicle_back(self, did: int) -> list[Command]:
        """Drone ``did``'s vehicle is connected (again): it flies its open leg. (A loss, reboot or disarm needs no
        input here: the pilot starts the leg over once the vehicle is back, and the leg keeps its state meanwhile,
        so what the vehicle reports on its return may still finish it.)"""
        leg = self.current(did)
        return [FlyLeg(did, leg)] if leg is not None else []

    def reached(self, did: int, seq: int, t_s: float) -> list[Command]:
        leg = self.current(did)
        if leg is not None:
            leg.note_reached(seq, t_s)
        return self._closed(leg) if leg is not None and not leg.open else []

    def progress(self, did: int, seq: int, total: int, *, active: bool, complete: bool, here: Cell | None,
                 t_s: float) -> list[Command]:
        leg = self.current(did)
        if leg is not None:
            leg.note_progress(seq, total, active=active, complete=complete, here=here, t_s=t_s)
        return self._closed(leg) if leg is not None and not leg.open else []

    def position(self, did: int, here: Cell | None, t_s: float) -> list[Command]:
        """Drone ``did``'s vehicle is over ``here`` (a new cell)."""
        leg = self.current(did)
        if leg is not None:
            leg.note_position(here, t_s)
        return self._closed(leg) if leg is not None and not leg.open else []

    def flown(self, leg: Leg) -> list[Command]:
        """The pilot found nothing of ``leg`` left to fly."""
        if not leg.open:
            return []
        leg.finish()
        return self._closed(leg)

    def cannot_fly(self, leg: Leg, reason: str) -> list[Command]:
        """``leg``'s vehicle cannot fly: the leg ends unflown (the turn goes on) and the vehicle is released."""
        if not leg.open:
            return []
        leg.state = LegState.RELEASED
        self._count("released")
        return [Release(leg.drone_id, reason), *self._closed(leg)]

    def tick(self, now_s: float) -> list[Command]:
        """The clock: at the open turn's deadline, its open legs time out and the turn ends without them."""
        if self.phase != "drones" or now_s < self._deadline_s or not any(leg.open for leg in self._turn):
            return []
        late = tuple(leg.drone_id for leg in self._turn if leg.open)
        for leg in self._turn:
            if leg.open:
                leg.state = LegState.TIMED_OUT
        self._count("leg_timeouts", len(late))
        return self._turn_over(timed_out=late)

    # -- ends -----------------------------------------------------------------------------------------------
    def _closed(self, leg: Leg) -> list[Command]:
        if self.pacing == "live":
            return [SubmitBatch((leg,), "legs", next_leg=leg.drone_id)] if self.legs.get(leg.drone_id) is leg else []
        return self._turn_over_if_done() if leg in self._turn else []

    def _turn_over_if_done(self) -> list[Command]:
        if self.phase != "drones" or any(leg.open for leg in self._turn):
            return []
        return self._turn_over()

    def _turn_over(self, timed_out: tuple[int, ...] = ()) -> list[Command]:
        """Algorithm 1 lines 7-9: the guidance is planned on the PMF the turn's readings left (the person's turn
        once it is stored); if the person acted during the flight, that action's legs are planned instead."""
        legs, self._turn = self._turn, ()
        if self.queued:
            self.queued = False
            self.phase = "person"  # the listener flies that plan's legs: a new turn
            return [SubmitBatch(legs, "legs", turn_over=True, timed_out=timed_out)]
        return [SubmitBatch(legs, "guidance", turn_over=True, timed_out=timed_out)]

    def turn_stored(self) -> None:
        """The turn's batch is stored (or failed to be: the person must never wait for a turn that cannot end)."""
        self.phase = "person"
