"""The closed set of domain events. Every input to a mission becomes exactly one of these.

Each event is a frozen, slotted dataclass with ``t_s`` (seconds, UNIX time or simulation time) first. Events
are serialized to JSON objects ``{"type": <class name>, ...fields}`` by :func:`event_to_dict`; floats survive
the round trip exactly, so replaying a store rebuilds a bit-identical state.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal

from mission.config import MissionConfig
from mission.errors import EventError

Direction = Literal["N", "S", "E", "W"]
DIRECTIONS: dict[str, tuple[int, int]] = {"N": (-1, 0), "S": (1, 0), "E": (0, 1), "W": (0, -1)}
Outcome = Literal["target", "empty"]
ReadingSource = Literal["mavlink", "http", "sim", "tak"]


@dataclass(frozen=True, slots=True)
class MissionCreated:
    """First event of every mission."""

    t_s: float
    config: MissionConfig


@dataclass(frozen=True, slots=True)
class Reading:
    """One target-sensor reading of cell ``(row, col)``. ``seq`` is the sender's detection sequence number
    (MAVLink) or ``None``; ``system_id`` is the reporting drone (0 for another detector). ``contradicts``: with a
    perfect sensor (fp = fn = 0) this reading says the opposite of what earlier readings proved about the cell
    (see :meth:`mission.Belief.contradicts`); it is kept in the log but does not move the belief."""

    t_s: float
    row: int
    col: int
    present: bool
    source: ReadingSource = "mavlink"
    system_id: int = 0
    seq: int | None = None
    confidence: float = 1.0
    contradicts: bool = False


@dataclass(frozen=True, slots=True)
class DroneMoved:
    """A drone is now over cell ``(row, col)`` (recorded when its cell changes, not at telemetry rate)."""

    t_s: float
    system_id: int
    row: int
    col: int


@dataclass(frozen=True, slots=True)
class PersonMoved:
    """The person stepped one cell ``direction`` to ``(row, col)``; ``recommended`` is the action the guidance
    recommended at that moment ("N", "S", "E", "W", "act" or ``None`` when none was shown)."""

    t_s: float
    direction: Direction
    row: int
    col: int
    recommended: str | None = None


@dataclass(frozen=True, slots=True)
class PersonActed:
    """The person acted on ("defused") the cell they stand on and reports the ``outcome``."""

    t_s: float
    row: int
    col: int
    outcome: Outcome
    recommended: str | None = None


@dataclass(frozen=True, slots=True)
class Detonation:
    """A target the person walked past without acting went off (study rule): the cell is resolved."""

    t_s: float
    row: int
    col: int


@dataclass(frozen=True, slots=True)
class LegAssigned:
    """The planner gave drone ``system_id`` its next leg of cells (recorded for the audit trail)."""

    t_s: float
    system_id: int
    cells: tuple[tuple[int, int], ...]


@dataclass(frozen=True, slots=True)
class GuidancePlanned:
    """The person's guidance was planned on the PMF the drones' readings left (Algorithm 1, lines 7-9). A marker
    of where a plan was made, as ``LegAssigned`` marks the plan that gave the drones their legs."""

    t_s: float


@dataclass(frozen=True, slots=True)
class ItemReached:
    t_s: float
    system_id: int
    seq: int


@dataclass(frozen=True, slots=True)
class BatteryStatus:
    """A vehicle's battery; ``None`` where the vehicle reports the value as unknown."""

    t_s: float
    system_id: int
    remaining_pct: float | None
    voltage_v: float | None


@dataclass(frozen=True, slots=True)
class LinkStateChanged:
    """A vehicle's link changed state: "connecting", "connected", "lost" or "reconnected"."""

    t_s: float
    system_id: int
    state: str


@dataclass(frozen=True, slots=True)
class OperatorCommand:
    """An operator's command: "pause", "resume", or "set_condition" (``value`` = arrow/heatmap/combined)."""

    t_s: float
    command: str
    value: str | None = None


@dataclass(frozen=True, slots=True)
class MissionEnded:
    t_s: float
    reason: str = "operator"


Event = (
    MissionCreated | Reading | DroneMoved | PersonMoved | PersonActed | Detonation | LegAssigned | GuidancePlanned
    | ItemReached | BatteryStatus | LinkStateChanged | OperatorCommand | MissionEnded
)
EVENT_TYPES: dict[str, type[Any]] = {
    cls.__name__: cls
    for cls in (MissionCreated, Reading, DroneMoved, PersonMoved, PersonActed, Detonation, LegAssigned,
                GuidancePlanned, ItemReached, BatteryStatus, LinkStateChanged, OperatorCommand, MissionEnded)
}


def event_to_dict(event: Event) -> dict[str, Any]:
    """``{"type": name, **fields}``, JSON-ready."""
    out: dict[str, Any] = {"type": type(event).__name__}
    for f in dataclasses.fields(event):
        value = getattr(event, f.name)
        if isinstance(value, MissionConfig):
            value = value.to_dict()
        elif isinstance(value, tuple):
            value = [list(v) if isinstance(v, tuple) else v for v in value]
        elif isinstance(value, float) and not math.isfinite(value):
            raise EventError(f"{type(event).__name__}.{f.name} is not finite: {value!r}")
        out[f.name] = value
    return out


def event_from_dict(data: dict[str, Any]) -> Event:
    """Inverse of :func:`event_to_dict`; raises :class:`EventError` on unknown types or missing fields."""
    try:
        cls = EVENT_TYPES[data["type"]]
    except (KeyError, TypeError):
        raise EventError(f"unknown event type {data.get('type') if isinstance(data, dict) else data!r}") from None
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.name not in data:
            if f.default is dataclasses.MISSING:
                raise EventError(f"{cls.__name__} lacks field {f.name!r}")
            continue
        value = data[f.name]
        if f.name == "config":
            value = MissionConfig.from_dict(value)
        elif f.name == "cells":
            value = tuple((int(r), int(c)) for r, c in value)
        kwargs[f.name] = value
    return cls(**kwargs)  # type: ignore[no-any-return]
