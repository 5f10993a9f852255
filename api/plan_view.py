"""The service's view of a plan (:class:`PlanView`, plain tuples, JSON-ready) and the call into the planner.

:func:`make_plan` makes a ``"legs"`` or ``"guidance"`` plan (:func:`planner.turns.plan`) and views it; it is
synchronous and pure: the service runs it off the event loop.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import planner
from mission import Event, MissionState, Reading
from mission.scenario import Cell
from planner.turns import PlanKind, plan


@dataclass(frozen=True, slots=True)
class AlertView:
    kind: str
    cell: Cell
    probability: float
    cause: str

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "cell": list(self.cell), "probability": self.probability, "cause": self.cause}


@dataclass(frozen=True, slots=True)
class PlanView:
    """One plan: drones' next legs and the person's guidance. Cells are ``(row, col)``. ``kind`` "legs" (the
    drones' legs and the guidance) or "guidance" (the person's guidance only; ``robot_legs`` is empty)."""

    robot_legs: dict[int, tuple[Cell, ...]]
    path: tuple[Cell, ...] = ()
    actions: tuple[str, ...] = ()
    act_cell: Cell | None = None
    explanation: tuple[str, ...] = ()
    changes: tuple[dict[str, Any], ...] = ()
    alerts: tuple[AlertView, ...] = ()
    changed: bool = False
    switchbacks: int = 0
    planner: str = "mars"
    memory: Any = field(default=None, compare=False, repr=False)
    kind: PlanKind = "legs"

    @property
    def next_action(self) -> str | None:
        return self.actions[0] if self.actions else None


def view_plan(made: planner.Plan, kind: PlanKind) -> PlanView:
    """``made`` as a :class:`PlanView`."""
    g = made.guidance
    return PlanView(
        robot_legs={int(sid): tuple((int(r), int(c)) for r, c in leg) for sid, leg in made.robot_legs.items()},
        path=tuple((int(r), int(c)) for r, c in g.path),
        actions=tuple(g.actions),
        act_cell=(int(g.act_cell[0]), int(g.act_cell[1])) if g.act_cell is not None else None,
        explanation=tuple(g.explanation),
        changes=tuple({"cell": [int(x.cell[0]), int(x.cell[1])], "before": float(x.before), "after": float(x.after),
                       "cause": x.cause} for x in g.changes),
        alerts=tuple(AlertView(a.kind, (int(a.cell[0]), int(a.cell[1])), float(a.probability), a.cause)
                     for a in g.alerts),
        changed=g.changed,
        switchbacks=g.switchbacks,
        planner="mars",
        memory=made.memory,
        kind=kind,
    )


def default_config(state: MissionState) -> planner.PlannerConfig:
    """The planner configuration of a mission."""
    cfg = state.config
    variant: Literal["mars", "mars-paper", "hindsight"] = \
        "mars-paper" if cfg.guidance == "mars-paper" else "hindsight" if cfg.guidance == "hindsight" else "mars"
    return planner.PlannerConfig(variant=variant, drone_planner=cfg.drone_planner, cells_per_leg=cfg.cells_per_leg)


def contradiction_lines(events: Sequence[Event]) -> tuple[str, ...]:
    """One explanation line per reading flagged as contradicting a perfect sensor's proof."""
    lines = []
    for e in events:
        if isinstance(e, Reading) and e.contradicts:
            who = f"drone {e.system_id}" if e.system_id else "a detector"
            lines.append(f"Cell ({e.row}, {e.col}): {who} read {'present' if e.present else 'absent'}, the opposite "
                         "of what the perfect sensor (fp = fn = 0) already proved there; the reading is logged, not "
                         "counted. Check the sensor or its rates.")
    return tuple(lines)


def view_plan_of(made: planner.Plan, kind: PlanKind, new_events: Sequence[Event], *, variant: str) -> PlanView:
    """:func:`view_plan` of a ``variant`` plan, its explanation led by the readings of ``new_events`` that
    contradict a proof."""
    view = dataclasses.replace(view_plan(made, kind), planner=variant)
    flagged = contradiction_lines(new_events)
    return dataclasses.replace(view, explanation=flagged + view.explanation) if flagged else view


def make_plan(kind: PlanKind, state: MissionState, memory: Any, config: planner.PlannerConfig,
              new_events: Sequence[Event] = ()) -> PlanView:
    """A ``kind`` plan of ``state`` (synchronous; call it off the event loop)."""
    return view_plan_of(plan(kind, state, memory, config, tuple(new_events)), kind, new_events,
                        variant=config.variant)
