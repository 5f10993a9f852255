"""The rules of one person action, as one pure function: the events it makes, or a typed refusal.

A move steps one cell N/S/E/W and may not leave the grid nor enter a wall (outside the search area or in a no-go
zone); leaving an unresolved cell that holds a target sets it
off (a ``Detonation`` after the ``PersonMoved``). An act is on the person's own cell, which must be unresolved;
in a simulated mission the environment decides its outcome, in the field the person reports it.
"""

from __future__ import annotations

from typing import Literal, cast

import numpy as np
import numpy.typing as npt

from mission.environment import Environment
from mission.errors import ActionError
from mission.events import DIRECTIONS, Detonation, Direction, Event, Outcome, PersonActed, PersonMoved
from mission.state import MissionState

ACTIONS: tuple[str, ...] = (*DIRECTIONS, "act")
Action = Literal["N", "S", "E", "W", "act"]


def person_action(state: MissionState, action: str, *, t_s: float, recommended: str | None = None,
                  outcome: str | None = None, environment: Environment | None = None) -> list[Event]:
    """The events of ``action`` ("N", "S", "E", "W" or "act") in ``state``.

    ``recommended`` is the action the guidance showed (recorded with the action); ``outcome`` ("target" or
    "empty") is what a field mission's person reports after an act; ``environment`` is a simulated mission's
    truth. Raises :class:`ActionError` (``field`` "action" or "outcome") for an action the rules refuse.
    """
    if state.ended:
        raise ActionError("action", f"the mission has ended ({state.end_reason})")
    if state.paused:
        raise ActionError("action", "the mission is paused; resume it first")
    if state.person is None:
        raise ActionError("action", "this mission has no person on the grid")
    here = state.person
    if action in DIRECTIONS:
        if outcome is not None:
            raise ActionError("outcome", "only an 'act' has an outcome")
        dr, dc = DIRECTIONS[action]
        to = (here[0] + dr, here[1] + dc)
        rows, cols = state.grid.shape
        if not (0 <= to[0] < rows and 0 <= to[1] < cols):
            raise ActionError("action", f"moving {action} from {here} would leave the {rows}x{cols} grid")
        if state.config.walls[to]:
            where = "a no-go zone" if state.config.blocked[to] else "outside the search area"
            raise ActionError("action", f"moving {action} from {here} would enter {where} at {to}")
        events: list[Event] = [PersonMoved(t_s, cast(Direction, action), to[0], to[1], recommended=recommended)]
        if environment is not None and environment.detonates(*here) and not state.belief.resolved[here]:
            events.append(Detonation(t_s, here[0], here[1]))
        return events
    if action == "act":
        if state.belief.resolved[here]:
            raise ActionError("action", f"cell {here} is already resolved; acting on it again does nothing")
        if environment is not None:
            if outcome is not None:
                raise ActionError("outcome", "this mission is simulated: its scenario decides the outcome")
            outcome = environment.outcome(*here)
        elif outcome not in ("target", "empty"):
            raise ActionError("outcome", "an 'act' in a field mission needs the outcome: 'target' or 'empty'")
        return [PersonActed(t_s, here[0], here[1], cast(Outcome, outcome), recommended=recommended)]
    raise ActionError("action", f"must be N, S, E, W or act, got {action!r}")


def valid_actions(state: MissionState) -> list[str]:
    """The actions the rules accept from the person's cell, moves first (N, S, E, W), then "act"."""
    if state.person is None or state.ended or state.paused:
        return []
    return legal_actions(state.belief.resolved, state.person, walls=state.config.walls)


def legal_actions(resolved: npt.ArrayLike, here: tuple[int, int], *, walls: npt.ArrayLike | None = None) -> list[str]:
    """:func:`valid_actions` on plain arrays: ``resolved`` and ``walls`` ``(rows, cols)`` bool (``walls``: cells
    nobody may enter; none when omitted), the person at ``here``."""
    res = np.asarray(resolved, dtype=bool)
    rows, cols = res.shape
    blocked = np.zeros_like(res) if walls is None else np.asarray(walls, dtype=bool)
    out = [d for d, (dr, dc) in DIRECTIONS.items()
           if 0 <= here[0] + dr < rows and 0 <= here[1] + dc < cols and not blocked[here[0] + dr, here[1] + dc]]
    if not res[here]:
        out.append("act")
    return out
