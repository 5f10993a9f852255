"""The service's view of a plan, and the call into the planner.

:func:`make_plan` calls ``planner.plan_step(state, memory, config, new_events=...)`` and turns its ``Plan`` into a
:class:`PlanView` (plain tuples, JSON-ready). It is synchronous and pure: the service runs it off the event loop.

Until ``planner.plan_step`` exists, a deliberately simple stand-in is used (:func:`_standin_plan`: drones head
for the most uncertain cells, the person walks to the most likely cell and acts there). It is reported by
``PlanView.planner == "stand-in"`` so nobody mistakes it for MARS.
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mission import Event, MissionState
from mission.scenario import Cell

_STEPS = {"N": (-1, 0), "S": (1, 0), "E": (0, 1), "W": (0, -1)}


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


def planner_available() -> bool:
    try:
        module = importlib.import_module("planner")
    except ImportError:
        return False
    return hasattr(module, "plan_step") and hasattr(module, "PlannerConfig")


def default_config(state: MissionState) -> Any:
    """The planner configuration of a mission (``None`` for the stand-in)."""
    if not planner_available():
        return None
    import planner

    cfg = state.config
    variant = "mars-paper" if cfg.guidance == "mars-paper" else "mars"
    return planner.PlannerConfig(variant=variant, drone_planner=cfg.drone_planner, cells_per_leg=cfg.cells_per_leg)


def make_plan(state: MissionState, memory: Any, config: Any, new_events: Sequence[Event] = ()) -> PlanView:
    """Plan the next step of ``state`` (synchronous; call it off the event loop)."""
    if config is None:
        return _standin_plan(state, memory, new_events)
    import planner

    return _view(planner.plan_step(state, memory, config, new_events=tuple(new_events)))


# -- the stand-in used while planner.plan_step is not there ------------------------------------------------------
def _walk(start: Cell, goal: Cell) -> tuple[list[Cell], list[str]]:
    path, actions = [], []
    r, c = start
    while (r, c) != goal:
        if r != goal[0]:
            d = "S" if goal[0] > r else "N"
        else:
            d = "E" if goal[1] > c else "W"
        dr, dc = _STEPS[d]
        r, c = r + dr, c + dc
        path.append((r, c))
        actions.append(d)
    return path, actions


def _standin_plan(state: MissionState, memory: Any, new_events: Sequence[Event]) -> PlanView:
    pmf = np.asarray(state.pmf(), dtype=np.float64)
    rows, cols = pmf.shape
    n = state.config.cells_per_leg
    uncertainty = 0.5 - np.abs(0.5 - pmf)
    legs: dict[int, tuple[Cell, ...]] = {}
    taken: set[Cell] = set()
    for sid, (r, c) in sorted(state.drones.items()):
        leg: list[Cell] = []
        for _ in range(n):
            best: tuple[float, Cell] | None = None
            for d in ("N", "E", "S", "W"):
                dr, dc = _STEPS[d]
                cell = (r + dr, c + dc)
                if 0 <= cell[0] < rows and 0 <= cell[1] < cols:
                    score = float(uncertainty[cell]) - (0.2 if cell in taken or cell in leg else 0.0)
                    if best is None or score > best[0]:
                        best = (score, cell)
            assert best is not None
            r, c = best[1]
            leg.append((r, c))
        taken.update(leg)
        legs[sid] = tuple(leg)
    if state.person is None or state.ended:
        return PlanView(robot_legs=legs, planner="stand-in", memory=memory)
    masked = np.where(state.belief.resolved, -1.0, pmf)
    dist = np.abs(np.arange(rows)[:, None] - state.person[0]) + np.abs(np.arange(cols)[None, :] - state.person[1])
    score = masked - 0.01 * dist
    goal = tuple(int(x) for x in np.unravel_index(int(np.argmax(score)), pmf.shape))
    path, actions = _walk(state.person, (goal[0], goal[1]))
    previous = memory.get("act_cell") if isinstance(memory, dict) else None
    act_cell = (goal[0], goal[1])
    changed = previous is not None and tuple(previous) != act_cell
    changes = ({"cell": list(act_cell), "before": 0.0, "after": float(pmf[act_cell]), "cause": "highest now"},) if changed else ()
    alerts = tuple(
        AlertView("likely-target", (int(r), int(c)), float(pmf[r, c]), "a drone reading raised it above 0.8")
        for r, c in zip(*np.nonzero((pmf > 0.8) & ~state.belief.resolved))
    )
    return PlanView(
        robot_legs=legs, path=tuple(path), actions=(*actions, "act"), act_cell=act_cell,
        explanation=(f"act at {act_cell}: the most likely target (p={pmf[act_cell]:.2f}) near you",),
        changes=changes, alerts=alerts, changed=changed, planner="stand-in", memory={"act_cell": act_cell},
    )
