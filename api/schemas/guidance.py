"""What the person is shown (the prescriptive path, the PMF) and whose turn it is."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from api.schemas.fields import CellPair
from api.schemas.missions import CellOut


class AlertOut(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [
        {"kind": "likely_target", "cell": [2, 5], "probability": 0.91, "cause": "drone 1 read (2, 5) present twice"}]})
    kind: str = Field(description="e.g. likely_target, confidence_dropped")
    cell: CellPair
    probability: float
    cause: str


class ChangeOut(BaseModel):
    """A cell whose probability moved since the previous plan, and why."""

    cell: CellPair
    before: float
    after: float
    cause: str


class GuidanceOut(BaseModel):
    """Prescriptive guidance: the path up to and including the next act, the pin, and why it changed."""

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "turn": 3, "planner": "mars",
        "path": [{"row": 1, "col": 2, "lat_deg": 47.39771, "lon_deg": 8.54571}],
        "actions": ["E", "act"], "next_action": "E",
        "act_cell": {"row": 1, "col": 2, "lat_deg": 47.39771, "lon_deg": 8.54571},
        "explanation": ["act at (1, 2): p=0.62, the most likely cell within 3 steps"],
        "changes": [{"cell": [1, 2], "before": 0.09, "after": 0.62, "cause": "drone 1 read present"}],
        "changed": True, "switchbacks": 0,
        "alerts": []}]})
    turn: int
    planner: str | None
    path: list[CellOut]
    actions: list[str]
    next_action: str | None
    act_cell: CellOut | None
    explanation: list[str] = Field(description="why this path, and what changed since the last one, as lines to show")
    changes: list[ChangeOut]
    changed: bool = Field(description="the path differs from the remainder of the previous one")
    switchbacks: int
    alerts: list[AlertOut]


class PmfOut(BaseModel):
    """Descriptive guidance: P(target) per cell, ``p[row][col]``, row 0 at the north edge; ``resolved[row][col]``
    is true where the cell was acted on or a target went off (nothing is left to do there)."""

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "rows": 2, "cols": 3, "p": [[0.09, 0.09, 0.52], [0.0, 0.09, 0.01]],
        "resolved": [[False, False, False], [True, False, False]], "max_p": 0.52,
        "expected_targets": 0.8, "entropy_bits": 3.1, "scale": "log10"}]})
    rows: int
    cols: int
    p: list[list[float]]
    resolved: list[list[bool]]
    max_p: float
    expected_targets: float
    entropy_bits: float
    scale: str


class TurnOut(BaseModel):
    """Whose turn it is. ``phase`` "person" (act now) or "drones" (they fly this turn's legs; simulated drones
    fly within the person's request, so their missions are always at "person"); ``turn`` counts the person's
    actions, ``turns_flown`` the drone turns (the round's first one flies before the person's first action);
    ``legs`` and ``vehicles`` by drone id for a mission flown by vehicles."""

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "mission_id": "m-3f2a9c1e", "pacing": "turns", "status": "running", "phase": "drones", "turn": 3,
        "turns_flown": 4, "person_actions": 3,
        "legs": {"1": {"cells": [[3, 8], [2, 8], [1, 8]], "reached": 0, "done": False, "timed_out": False,
                       "uploads": 1}},
        "vehicles": {"1": {"system_id": 1, "link": "connected", "reboots": 0, "losses": 0, "unavailable": None}}}]})
    mission_id: str
    pacing: str
    status: Literal["running", "ended"]
    phase: Literal["person", "drones"]
    turn: int
    turns_flown: int
    person_actions: int
    legs: dict[str, dict[str, Any]]
    vehicles: dict[str, dict[str, Any]]
