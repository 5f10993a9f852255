"""The guidance shown to the person: the route, what changed and why, and alerts (paper takeaways T3 and T4)."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from mission.events import Detonation, Event, PersonActed, Reading

Cell = tuple[int, int]
FloatArray = npt.NDArray[np.floating]


@dataclass(frozen=True, slots=True)
class CellChange:
    """A cell's probability moved from ``before`` to ``after`` because of ``cause`` (e.g. "drone 1 read present")."""

    cell: Cell
    before: float
    after: float
    cause: str


@dataclass(frozen=True, slots=True)
class Alert:
    """``kind`` "likely_target" (a cell rose to a likely target) or "confidence_dropped" (a confident cell fell)."""

    kind: str
    cell: Cell
    probability: float
    cause: str


@dataclass(frozen=True, slots=True)
class Guidance:
    """The person's recommendation.

    ``path`` starts at the person's cell; ``actions`` (``"N" "S" "E" "W" "act"``) lead along it, up to and
    including the first act; ``act_cell`` is where that act is (None when the route does not act).
    ``changed``: the route differs from the previous one's remainder; ``switchbacks``: how many changes so far
    turned the person back onto the cell they just left.
    """

    path: tuple[Cell, ...]
    actions: tuple[str, ...]
    act_cell: Cell | None
    explanation: tuple[str, ...] = ()
    changes: tuple[CellChange, ...] = ()
    alerts: tuple[Alert, ...] = ()
    changed: bool = False
    switchbacks: int = 0


@dataclass(frozen=True, eq=False)
class GuidanceMemory:
    """What :func:`planner.plan_step` carries from one turn to the next (pass ``plan.memory`` back in).

    ``pmf`` ``(rows, cols)`` is the PMF the last plan saw; ``solutions`` are warm starts by name;
    ``sweeps`` the lawnmower baseline's remaining cells per drone.
    """

    route: object | None = None  # planner.human.Route
    pmf: FloatArray | None = None
    person: Cell | None = None
    last_move: str | None = None
    switchbacks: int = 0
    turn: int = 0
    solutions: dict[str, object] = field(default_factory=dict)
    sweeps: dict[int, tuple[Cell, ...]] = field(default_factory=dict)


def _fmt(cell: Cell) -> str:
    return f"({cell[0]}, {cell[1]})"


def causes_by_cell(events: Sequence[Event]) -> dict[Cell, str]:
    """A short text per cell naming the readings and outcomes in ``events`` that concern it."""
    present: dict[Cell, dict[int, int]] = defaultdict(lambda: defaultdict(int))
    absent: dict[Cell, dict[int, int]] = defaultdict(lambda: defaultdict(int))
    outcome: dict[Cell, str] = {}
    for e in events:
        if isinstance(e, Reading):
            cell = (e.row, e.col)
            (present if e.present else absent)[cell][e.system_id] += 1
        elif isinstance(e, PersonActed):
            outcome[(e.row, e.col)] = "you acted: target found" if e.outcome == "target" else "you acted: empty"
        elif isinstance(e, Detonation):
            outcome[(e.row, e.col)] = "a target detonated"
    out: dict[Cell, str] = {}
    for cell in set(present) | set(absent) | set(outcome):
        parts: list[str] = []
        if cell in outcome:
            parts.append(outcome[cell])
        for kind, table in (("present", present), ("absent", absent)):
            for sid, k in sorted(table.get(cell, {}).items()):
                who = f"drone {sid}" if sid else "a detector"
                parts.append(f"{who} read {kind}" + (f" x{k}" if k > 1 else ""))
        out[cell] = ", ".join(parts)
    return out


def cell_changes(before: FloatArray | None, after: FloatArray, events: Sequence[Event], *,
                 threshold: float, limit: int) -> tuple[CellChange, ...]:
    """The cells whose probability moved by at least ``threshold``, largest first (at most ``limit``)."""
    if before is None or before.shape != after.shape:
        return ()
    delta = np.abs(after - before)
    idx = np.flatnonzero(delta.ravel() >= threshold)
    if idx.size == 0:
        return ()
    idx = idx[np.argsort(-delta.ravel()[idx], kind="stable")][:limit]
    causes = causes_by_cell(events)
    cols = after.shape[1]
    out = []
    for i in idx:
        cell = (int(i) // cols, int(i) % cols)
        out.append(CellChange(cell=cell, before=float(before[cell]), after=float(after[cell]),
                              cause=causes.get(cell, "belief update")))
    return tuple(out)


def find_alerts(before: FloatArray | None, after: FloatArray, events: Sequence[Event], *, likely_p: float,
                confident_p: float, drop_to_p: float) -> tuple[Alert, ...]:
    """Alerts for cells that crossed up to ``likely_p`` and for confident cells (``>= confident_p``) that fell
    below ``drop_to_p``; a cell a person acted on (or that detonated) is not an alert."""
    if before is None or before.shape != after.shape:
        return ()
    causes = causes_by_cell(events)
    resolved_now = {(e.row, e.col) for e in events if isinstance(e, (PersonActed, Detonation))}
    cols = after.shape[1]
    out: list[Alert] = []
    for i in np.flatnonzero(((before < likely_p) & (after >= likely_p)).ravel()):
        cell = (int(i) // cols, int(i) % cols)
        out.append(Alert("likely_target", cell, float(after[cell]),
                         f"{causes.get(cell, 'belief update')}: {before[cell]:.2f} -> {after[cell]:.2f}"))
    for i in np.flatnonzero(((before >= confident_p) & (after < drop_to_p)).ravel()):
        cell = (int(i) // cols, int(i) % cols)
        if cell in resolved_now:
            continue
        out.append(Alert("confidence_dropped", cell, float(after[cell]),
                         f"{causes.get(cell, 'belief update')}: {before[cell]:.2f} -> {after[cell]:.2f}"))
    return tuple(out)


def explain(*, route_actions: Sequence[str], path: Sequence[Cell], act_cell: Cell | None, pmf: FloatArray,
            changed: bool, kept: bool, old_act_cell: Cell | None, changes: Sequence[CellChange],
            headline: str | None = None, kept_line: str | None = None) -> tuple[str, ...]:
    """Human-readable lines: where to go and why, and (on a change) which readings moved which cells.

    ``headline`` replaces the first line (where to go and why), ``kept_line`` the note on a kept route."""
    lines: list[str] = []
    steps = sum(1 for a in route_actions if a != "act")
    if headline is not None:
        lines.append(headline)
    elif act_cell is not None:
        if steps == 0:
            lines.append(f"Act here, at {_fmt(act_cell)}: p = {pmf[act_cell]:.2f}.")
        else:
            walk = "1 step" if steps == 1 else f"{steps} steps"
            lines.append(f"Go to {_fmt(act_cell)} ({walk}) and act there: p = {pmf[act_cell]:.2f}.")
    elif route_actions:
        lines.append(f"Move {' '.join(route_actions[:6])}: no cell is worth acting on yet.")
    else:
        lines.append("Nothing left to do.")
    if changed and old_act_cell is not None and old_act_cell != act_cell:
        lines.append(f"Changed from {_fmt(old_act_cell)} (now p = {pmf[old_act_cell]:.2f}).")
    elif changed and old_act_cell is not None:
        lines.append("Same goal, a better way there.")
    if kept:
        lines.append(kept_line or "Route kept: the alternative was not better by the margin.")
    for ch in changes:
        lines.append(f"{_fmt(ch.cell)} {ch.before:.2f} -> {ch.after:.2f}: {ch.cause}.")
    if path and len(path) > 1:
        risky = [c for c in path[1:] if pmf[c] > 0.05]
        if risky:
            lines.append("Unscanned or uncertain on the way: " + ", ".join(_fmt(c) for c in risky[:4]) + ".")
    return tuple(lines)
