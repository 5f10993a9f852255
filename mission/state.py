"""Mission state and the pure reducer that folds events into it.

``apply(state, event)`` never mutates ``state``; it returns the next state or raises :class:`EventError`
("expected X, got Y") for an event that does not fit, in which case nothing changed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from mission.belief import Belief
from mission.config import MissionConfig
from mission.errors import EventError
from mission.events import (
    DIRECTIONS,
    BatteryStatus,
    Detonation,
    DroneMoved,
    Event,
    GuidancePlanned,
    ItemReached,
    LegAssigned,
    LinkStateChanged,
    MissionCreated,
    MissionEnded,
    OperatorCommand,
    PersonActed,
    PersonMoved,
    Reading,
)
from mission.grid import GridSpec
from mission.prior import prior_pmf
from mission.scenario import Cell
from mission.sensor import SensorModel

#: What an ended mission still records (and the other side of :func:`accepted_after_end`).
_AFTER_END = (DroneMoved, ItemReached, BatteryStatus, LinkStateChanged)


@dataclass(frozen=True)
class VehicleStatus:
    """What the mission knows of one drone besides its cell."""

    link: str = "connecting"
    battery_pct: float | None = None
    last_item_reached: int | None = None
    leg: tuple[Cell, ...] = ()


@dataclass(frozen=True)
class MissionState:
    """Everything a mission knows, derived from its events only.

    ``drones`` maps system id to the cell the drone is over; ``goals_left`` is the expected number of targets
    not yet found or detonated; ``found`` and ``detonated`` the cells where targets were found and went off, in
    order. Counters: ``moves`` (person steps), ``acts`` (person act actions), ``targets_found``, ``false_acts``
    (acts on an empty cell), ``detonations``, ``readings`` (every stored reading), ``contradictions`` (readings
    flagged as contradicting a proof of a perfect sensor; counted in ``readings`` too), ``late_readings`` (vehicle
    readings stored after the end: kept, as every acknowledged reading is, but the game is over, so they do not
    change the belief; counted in ``readings`` too).
    """

    config: MissionConfig
    belief: Belief
    person: Cell | None
    drones: dict[int, Cell]
    vehicles: dict[int, VehicleStatus] = field(default_factory=dict)
    moves: int = 0
    acts: int = 0
    targets_found: int = 0
    false_acts: int = 0
    detonations: int = 0
    readings: int = 0
    contradictions: int = 0
    late_readings: int = 0
    found: tuple[Cell, ...] = ()
    detonated: tuple[Cell, ...] = ()
    ended: bool = False
    end_reason: str | None = None
    paused: bool = False
    condition: str = "combined"
    t_start_s: float = 0.0
    t_s: float = 0.0
    n_events: int = 0

    @property
    def grid(self) -> GridSpec:
        return self.config.grid

    @property
    def sensor(self) -> SensorModel:
        return self.config.sensor

    @property
    def goals_left(self) -> float:
        return max(0.0, self.config.expected_targets - self.targets_found - self.detonations)

    def pmf(self) -> np.ndarray:
        """``(rows, cols)`` float64 target probabilities."""
        return self.belief.pmf()


def initial_state(event: MissionCreated) -> MissionState:
    """The state right after a mission's first event."""
    cfg = event.config
    walls = cfg.walls if cfg.area is not None else None
    if cfg.prior is not None:
        belief = Belief.from_prior(np.array(cfg.prior, dtype=np.float64), cfg.sensor, walls=walls)
    elif cfg.prior_layer is not None and cfg.prior_layer.kind != "uniform":
        p = prior_pmf(cfg.prior_layer, cfg.grid, cfg.walkable, cfg.expected_targets)
        belief = Belief.from_prior(p, cfg.sensor, walls=cfg.walls)
    else:
        belief = Belief.uniform(cfg.grid.shape, cfg.expected_targets, cfg.sensor, walls=walls)
    drones = {sid: start for sid, start in zip(cfg.drone_ids, cfg.drone_starts)}
    return MissionState(
        config=cfg, belief=belief, person=cfg.person_start, drones=drones,
        vehicles={sid: VehicleStatus() for sid in cfg.drone_ids},
        condition=cfg.condition, t_start_s=event.t_s, t_s=event.t_s, n_events=1,
    )


def replay(events: list[Event]) -> MissionState:
    """Fold a whole event log, which must start with :class:`MissionCreated`."""
    if not events or not isinstance(events[0], MissionCreated):
        raise EventError("expected a log starting with MissionCreated, got "
                         f"{type(events[0]).__name__ if events else 'an empty log'}")
    state = initial_state(events[0])
    for event in events[1:]:
        state = apply(state, event)
    return state


def fold_flagging(state: MissionState, events: Sequence[Event]) -> tuple[MissionState, list[Event]]:
    """Fold ``events`` into ``state``, flagging each :class:`Reading` that contradicts its cell
    (:meth:`Belief.contradicts`); returns the state and the events as they are to be stored."""
    out: list[Event] = []
    for event in events:
        if (isinstance(event, Reading) and not event.contradicts and not state.ended
                and state.belief.contradicts(event.row, event.col, bool(event.present))):
            event = dataclasses.replace(event, contradicts=True)
        state = apply(state, event)
        out.append(event)
    return state, out


def accepted_after_end(event: Event) -> bool:
    """Whether a mission that ended still records ``event``: telemetry, and a vehicle's sensor readings (a
    vehicle resends a reading until it is acknowledged, and it is acknowledged only once it is stored, so a
    reading taken on the last leg is kept even when the person's last action ended the game meanwhile)."""
    return isinstance(event, _AFTER_END) or (isinstance(event, Reading) and event.source == "mavlink")


def _on_grid(state: MissionState, row: int, col: int, what: str) -> None:
    g = state.config.grid
    if not (isinstance(row, int) and isinstance(col, int)) or not (0 <= row < g.rows and 0 <= col < g.cols):
        raise EventError(f"{what}: expected a cell on the {g.rows}x{g.cols} grid, got ({row}, {col})")


def _require_running(state: MissionState, what: str) -> None:
    if state.ended:
        raise EventError(f"{what}: expected a running mission, got one that ended ({state.end_reason})")


def _ended_if_all_found(state: MissionState) -> MissionState:
    cfg = state.config
    if cfg.targets_known and state.targets_found + state.detonations >= round(cfg.expected_targets):
        return dataclasses.replace(state, ended=True, end_reason="all targets resolved")
    return state


def apply(state: MissionState, event: Event) -> MissionState:
    """The next state after ``event``."""
    s = _apply(state, event)
    return dataclasses.replace(s, t_s=max(state.t_s, float(event.t_s)), n_events=state.n_events + 1)


def _apply(state: MissionState, event: Event) -> MissionState:
    rep = dataclasses.replace
    if isinstance(event, Reading):
        _on_grid(state, event.row, event.col, "Reading")
        if state.ended and accepted_after_end(event):
            return rep(state, readings=state.readings + 1, late_readings=state.late_readings + 1)
        _require_running(state, "Reading")
        if event.contradicts:
            return rep(state, readings=state.readings + 1, contradictions=state.contradictions + 1)
        return rep(state, belief=state.belief.update([event.row], [event.col], [bool(event.present)]),
                   readings=state.readings + 1)
    if isinstance(event, PersonMoved):
        _require_running(state, "PersonMoved")
        if event.direction not in DIRECTIONS:
            raise EventError(f"PersonMoved: expected a direction N/S/E/W, got {event.direction!r}")
        if state.person is None:
            raise EventError("PersonMoved: expected a person on the grid, got none")
        dr, dc = DIRECTIONS[event.direction]
        target = (state.person[0] + dr, state.person[1] + dc)
        if target != (event.row, event.col):
            raise EventError(f"PersonMoved: expected {event.direction} from {state.person} to reach {target}, "
                             f"got ({event.row}, {event.col})")
        _on_grid(state, event.row, event.col, "PersonMoved")
        if state.config.walls[target]:
            raise EventError(f"PersonMoved: expected an open cell, got {target} "
                             f"({'in a no-go zone' if state.config.blocked[target] else 'outside the search area'})")
        return rep(state, person=target, moves=state.moves + 1)
    if isinstance(event, PersonActed):
        _require_running(state, "PersonActed")
        if state.person != (event.row, event.col):
            raise EventError(f"PersonActed: expected the person's cell {state.person}, got ({event.row}, {event.col})")
        if state.belief.resolved[event.row, event.col]:
            raise EventError(f"PersonActed: expected an unresolved cell, got ({event.row}, {event.col}) already resolved")
        if event.outcome not in ("target", "empty"):
            raise EventError(f"PersonActed: expected outcome 'target' or 'empty', got {event.outcome!r}")
        found = event.outcome == "target"
        nxt = rep(state, belief=state.belief.resolve(event.row, event.col), acts=state.acts + 1,
                  targets_found=state.targets_found + int(found), false_acts=state.false_acts + int(not found),
                  found=(*state.found, (event.row, event.col)) if found else state.found)
        return _ended_if_all_found(nxt)
    if isinstance(event, Detonation):
        _require_running(state, "Detonation")
        _on_grid(state, event.row, event.col, "Detonation")
        if state.belief.resolved[event.row, event.col]:
            raise EventError(f"Detonation: expected an unresolved cell, got ({event.row}, {event.col}) already resolved")
        return _ended_if_all_found(rep(state, belief=state.belief.resolve(event.row, event.col),
                                       detonations=state.detonations + 1,
                                       detonated=(*state.detonated, (event.row, event.col))))
    if isinstance(event, DroneMoved):
        if event.system_id not in state.drones:
            raise EventError(f"DroneMoved: expected one of drones {sorted(state.drones)}, got {event.system_id}")
        _on_grid(state, event.row, event.col, "DroneMoved")
        return rep(state, drones={**state.drones, event.system_id: (event.row, event.col)})
    if isinstance(event, LegAssigned):
        _require_running(state, "LegAssigned")
        status = state.vehicles.get(event.system_id)
        if status is None:
            raise EventError(f"LegAssigned: expected one of drones {sorted(state.drones)}, got {event.system_id}")
        for r, c in event.cells:
            _on_grid(state, r, c, "LegAssigned")
        return rep(state, vehicles={**state.vehicles, event.system_id: rep(status, leg=event.cells)})
    if isinstance(event, GuidancePlanned):
        _require_running(state, "GuidancePlanned")
        return state
    if isinstance(event, (ItemReached, BatteryStatus, LinkStateChanged)):
        status = state.vehicles.get(event.system_id)
        if status is None:
            raise EventError(f"{type(event).__name__}: expected one of drones {sorted(state.drones)}, got {event.system_id}")
        if isinstance(event, ItemReached):
            status = rep(status, last_item_reached=event.seq)
        elif isinstance(event, BatteryStatus):
            pct = event.remaining_pct
            status = rep(status, battery_pct=None if pct is None else float(pct))
        else:
            status = rep(status, link=event.state)
        return rep(state, vehicles={**state.vehicles, event.system_id: status})
    if isinstance(event, OperatorCommand):
        _require_running(state, "OperatorCommand")
        if event.command == "pause":
            return rep(state, paused=True)
        if event.command == "resume":
            return rep(state, paused=False)
        if event.command == "set_condition":
            if event.value not in ("arrow", "heatmap", "combined"):
                raise EventError(f"set_condition: expected arrow, heatmap or combined, got {event.value!r}")
            return rep(state, condition=event.value)
        raise EventError(f"OperatorCommand: expected pause, resume or set_condition, got {event.command!r}")
    if isinstance(event, MissionEnded):
        _require_running(state, "MissionEnded")
        return rep(state, ended=True, end_reason=event.reason)
    if isinstance(event, MissionCreated):
        raise EventError("MissionCreated: expected it only as the first event of a mission")
    raise EventError(f"expected a mission event, got {type(event).__name__}")
