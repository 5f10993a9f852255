"""The service's view of a plan, and the call into the planner.

:func:`make_plan` calls ``planner.plan_step(state, memory, config, new_events=...)`` and turns its ``Plan`` into a
:class:`PlanView` (plain tuples, JSON-ready). It is synchronous and pure: the service runs it off the event loop.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import planner
from mission import Event, MissionState, Reading
from mission.scenario import Cell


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
    """One plan: drones' next legs and the person's guidance. Cells are ``(row, col)``."""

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

    @property
    def next_action(self) -> str | None:
        return self.actions[0] if self.actions else None


def _cell(value: Any) -> Cell:
    r, c = value
    return (int(r), int(c))


def _change(change: Any) -> dict[str, Any]:
    """A planner ``CellChange`` (cell, before, after, cause) as JSON."""
    if isinstance(change, dict):
        return change
    return {"cell": list(_cell(change.cell)), "before": float(change.before), "after": float(change.after),
            "cause": str(change.cause)}


def _view(plan: Any) -> PlanView:
    g = plan.guidance
    alerts = []
    for a in getattr(g, "alerts", ()) or ():
        if isinstance(a, dict):
            kind, cell, prob, cause = a["kind"], a["cell"], a.get("probability", 0.0), a.get("cause", "")
        else:
            kind, cell = a.kind, a.cell
            prob, cause = getattr(a, "probability", 0.0), getattr(a, "cause", "")
        alerts.append(AlertView(str(kind), _cell(cell), float(prob), str(cause or "")))
    act = getattr(g, "act_cell", None)
    return PlanView(
        robot_legs={int(k): tuple(_cell(c) for c in v) for k, v in dict(plan.robot_legs).items()},
        path=tuple(_cell(c) for c in getattr(g, "path", ()) or ()),
        actions=tuple(str(a) for a in getattr(g, "actions", ()) or ()),
        act_cell=_cell(act) if act is not None else None,
        explanation=tuple(str(x) for x in getattr(g, "explanation", ()) or ()),
        changes=tuple(_change(x) for x in getattr(g, "changes", ()) or ()),
        alerts=tuple(alerts),
        changed=bool(getattr(g, "changed", False)),
        switchbacks=int(getattr(g, "switchbacks", 0) or 0),
        planner="mars",
        memory=getattr(plan, "memory", None),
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


def make_plan(state: MissionState, memory: Any, config: planner.PlannerConfig,
              new_events: Sequence[Event] = ()) -> PlanView:
    """Plan the next step of ``state`` (synchronous; call it off the event loop)."""
    view = dataclasses.replace(_view(planner.plan_step(state, memory, config, new_events=tuple(new_events))),
                               planner=config.variant)
    flagged = contradiction_lines(new_events)
    return dataclasses.replace(view, explanation=flagged + view.explanation) if flagged else view
