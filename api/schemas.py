"""Pydantic models of the HTTP API (the only place pydantic is used), each with an example for the OpenAPI."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Discriminator, Field, Tag


def _not_bool(value: Any) -> Any:
    if isinstance(value, bool):
        raise ValueError("must be an integer, not a boolean")  # noqa: TRY004 - pydantic reports ValueErrors only
    return value


def _whole_number(value: Any) -> Any:
    """For strict models: a JSON integer, or a float that is one (5.0); never a string or a boolean."""
    if isinstance(value, float) and value.is_integer():
        return int(value)
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"must be an integer, got {type(value).__name__}")  # noqa: TRY004 - see _not_bool
    return value


#: An integer (5 and 5.0 are fine, true is not).
Index = Annotated[int, BeforeValidator(_not_bool)]
#: The same in a strict model: "5" is refused too.
StrictIndex = Annotated[int, BeforeValidator(_whole_number)]
CellPair = tuple[Index, Index]
Condition = Literal["arrow", "heatmap", "combined"]

_GRID_EXAMPLE: dict[str, Any] = {"rows": 5, "cols": 9, "cell_size_m": 4.0, "origin_lat_deg": 47.397742, "origin_lon_deg": 8.545594,
                 "origin_alt_m": 488.0, "heading_deg": 0.0}


class GridIn(BaseModel):
    """A geo-referenced grid: ``rows x cols`` square cells; the origin is the outer corner of cell (0, 0)."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [_GRID_EXAMPLE]})
    rows: int = Field(ge=1, le=4096, description="cells north-south; row 0 is the north edge")
    cols: int = Field(ge=1, le=4096, description="cells west-east")
    cell_size_m: float = Field(gt=0, le=10_000, description="side of a cell in metres")
    origin_lat_deg: float = Field(ge=-90, le=90)
    origin_lon_deg: float = Field(ge=-180, le=180)
    origin_alt_m: float = Field(0.0, ge=-1000, le=10_000, description="metres above mean sea level")
    heading_deg: float = Field(0.0, description="clockwise rotation of the grid about its origin")


class SimulationIn(BaseModel):
    """Ground truth of a simulated mission: a scenario file's JSON, explicit target cells, or a seed."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"seed": 7}, {"targets": [[1, 2], [3, 6]]}]})
    seed: int | None = Field(None, ge=0, description="place targets uniformly at random with this seed")
    n_targets: int | None = Field(None, ge=1, description="targets to place (default: expected_targets)")
    targets: list[CellPair] | None = Field(None, description="explicit target cells [row, col]")
    scenario: dict[str, Any] | None = Field(None, description="a whole scenario as saved by `mars` (grid, targets, rates, starts)")


class MissionCreate(BaseModel):
    """A new mission. Omit ``grid`` for the study's 9 x 5 grid of 4 m cells."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {"name": "study round 1", "condition": "combined", "pacing": "turns", "expected_targets": 4,
                 "simulation": {"seed": 7}},
                {"name": "field search", "grid": _GRID_EXAMPLE, "expected_targets": 2, "fp_rate": 0.05,
                 "fn_rate": 0.02, "pacing": "live", "condition": "arrow", "drones": 2},
            ]
        },
    )
    mission_id: str | None = Field(None, pattern=r"^[A-Za-z0-9_-]{1,64}$", description="default: generated")
    name: str = Field("", max_length=200)
    grid: GridIn | None = None
    expected_targets: float = Field(4.0, gt=0, description="seeds the uniform prior; with targets_known the "
                                                            "mission ends when this many are resolved")
    targets_known: bool = True
    fp_rate: float = Field(0.10, ge=0, lt=0.5, description="P(reads present | no target)")
    fn_rate: float = Field(0.01, ge=0, lt=0.5, description="P(reads absent | target)")
    pacing: Literal["turns", "live"] = "turns"
    condition: Condition = "combined"
    guidance: Literal["mars", "mars-paper", "hindsight"] = Field(
        "mars", description="the person's planner: mars (tuned MDP), mars-paper (the paper's), hindsight (belief "
                            "sampling)")
    drone_planner: Literal["mars", "mars-paper", "lookahead", "lawnmower", "greedy", "random", "none"] | None = Field(
        None, description="the drones' planner; default: the guidance's own (mars, mars-paper, lookahead)")
    drones: int = Field(1, ge=1, le=64, description="number of drones (MAVLink system ids 1..N)")
    drone_starts: list[CellPair] | None = Field(None, description="default: the corners opposite the person")
    person_start: CellPair | None = Field(None, description="default: (0, 0), the north-west corner")
    cells_per_leg: int = Field(3, ge=1, le=1000, description="cells each drone flies per turn")
    survey_alt_m: float = Field(10.0, ge=1, le=500)
    simulation: SimulationIn | None = Field(None, description="present for a simulated mission")
    area: dict[str, Any] | str | None = Field(
        None, description="the search area: a GeoJSON Polygon/MultiPolygon (holes honoured), Feature or "
                          "FeatureCollection, a QGC .plan object (its Survey polygon), or KML text. Without `grid`, "
                          "a grid of `cell_size_m` cells is laid over it; cells whose centre is outside are outside")
    no_go: list[dict[str, Any]] | None = Field(
        None, max_length=256, description="zones neither drone nor person may enter: GeoJSON polygons or "
                                          "{\"circle\": {\"lat_deg\", \"lon_deg\", \"radius_m\"}}")
    cell_size_m: float | None = Field(None, gt=0, le=10_000, description="with `area` and no `grid`: cell side "
                                                                          "(default 10 m)")
    heading_deg: float | None = Field(None, description="with `area` and no `grid`: grid heading (default: the "
                                                        "area's minimum-area bounding rectangle's)")
    prior: dict[str, Any] | None = Field(
        None, description="prior layer: {\"kind\": \"uniform\"}, {\"kind\": \"regions\", \"features\": "
                          "FeatureCollection with a `weight` property each, \"background\": w}, or {\"kind\": \"lkp\", "
                          "\"lat_deg\", \"lon_deg\", \"rings_m\": [r1..rk], \"percentiles\": [25, 50, 75, 95]}; "
                          "normalised to expected_targets over the open cells")
    tak_publish: bool = Field(True, description="publish this mission on the service's TAK links (docs/tak.md)")
    tak_person_uid: str = Field("", max_length=128, pattern=r"^[^\x00-\x1f]*$",
                                description="the TAK user (CoT uid) who is the person: their position moves them")
    tak_person_callsign: str = Field("", max_length=128, pattern=r"^[^\x00-\x1f]*$",
                                     description="or the person's TAK callsign")


class CellOut(BaseModel):
    row: int
    col: int
    lat_deg: float
    lon_deg: float


class MissionOut(BaseModel):
    """A mission and its progress (``turn`` counts the person's actions)."""

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "mission_id": "m-3f2a9c1e", "name": "study round 1", "status": "running", "ended_reason": None,
        "pacing": "turns", "condition": "combined", "simulated": True, "drone_source": "simulated",
        "planner": "mars", "grid": _GRID_EXAMPLE, "fp_rate": 0.1, "fn_rate": 0.01, "expected_targets": 4.0,
        "targets_known": True, "targets_left": 3, "cells_per_leg": 3, "turn": 3, "person": {"row": 1, "col": 1, "lat_deg": 47.39771, "lon_deg": 8.54565},
        "actions": 3, "moves": 2, "acts": 1, "targets_found": 1, "false_acts": 0, "detonations": 0, "readings": 12,
        "found": [[1, 1]], "detonations_at": [], "last_event_seq": 31, "t_start_s": 1765612800.0,
        "t_s": 1765612830.5}]})
    mission_id: str
    name: str
    status: Literal["running", "paused", "ended"]
    ended_reason: str | None
    pacing: str
    condition: Condition
    simulated: bool
    drone_source: str
    planner: str
    grid: dict[str, int | float]
    fp_rate: float
    fn_rate: float
    expected_targets: float
    #: the number of targets is known (the study): ``targets_left`` counts those not yet found or detonated
    targets_known: bool = True
    targets_left: int | None = None
    cells_per_leg: int
    turn: int
    person: CellOut | None
    actions: int
    moves: int
    acts: int
    targets_found: int
    false_acts: int
    detonations: int
    readings: int
    found: list[CellPair]
    detonations_at: list[CellPair]
    last_event_seq: int
    t_start_s: float
    t_s: float


class MissionList(BaseModel):
    items: list[MissionOut]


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


class _Reading(BaseModel):
    """Strict types: a reading from a sensor is never guessed from a string ("row": "1", "present": "yes")."""

    model_config = ConfigDict(extra="forbid", strict=True)
    present: bool = Field(description="the sensor read a target")
    system_id: StrictIndex = Field(0, ge=0, le=255, description="reporting drone, 0 for another detector")
    confidence: float = Field(1.0, ge=0, le=1)


class CellDetection(_Reading):
    """One target-sensor reading of a cell."""

    model_config = ConfigDict(extra="forbid", strict=True, json_schema_extra={"examples": [
        {"row": 2, "col": 5, "present": True, "system_id": 1}]})
    row: StrictIndex = Field(ge=0)
    col: StrictIndex = Field(ge=0)


class PositionDetection(_Reading):
    """One target-sensor reading at a WGS84 position (the service finds the cell)."""

    model_config = ConfigDict(extra="forbid", strict=True, json_schema_extra={"examples": [
        {"lat_deg": 47.39770, "lon_deg": 8.54580, "present": False}]})
    lat_deg: float = Field(ge=-90, le=90)
    lon_deg: float = Field(ge=-180, le=180)


def _detection_kind(value: Any) -> str:
    """Which model a detection body is meant as, so a 422 names that model's problem and not every model's."""
    if isinstance(value, dict):
        if "detections" in value:
            return "batch"
        if "lat_deg" in value or "lon_deg" in value:
            return "position"
    return "cell"


OneDetection = Annotated[Annotated[CellDetection, Tag("cell")] | Annotated[PositionDetection, Tag("position")],
                         Discriminator(_detection_kind)]


class DetectionBatch(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, json_schema_extra={"examples": [
        {"detections": [{"row": 0, "col": 1, "present": False}, {"row": 0, "col": 2, "present": True}]}]})
    detections: list[OneDetection] = Field(min_length=1, max_length=10_000)


DetectionIn = Annotated[Annotated[CellDetection, Tag("cell")] | Annotated[PositionDetection, Tag("position")]
                        | Annotated[DetectionBatch, Tag("batch")], Discriminator(_detection_kind)]


class Accepted(BaseModel):
    """Stored events: they are durable when this is returned."""

    model_config = ConfigDict(json_schema_extra={"examples": [{"accepted": 2, "first_seq": 40, "last_seq": 41,
                                                               "mission": None}]})
    accepted: int
    first_seq: int | None
    last_seq: int | None
    mission: MissionOut | None = None


class ActionIn(BaseModel):
    """The person's action: a one-cell move or "act" on the cell they stand on."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"action": "E"}, {"action": "act"}, {"action": "act", "outcome": "target"}]})
    action: Literal["N", "S", "E", "W", "act"]
    outcome: Literal["target", "empty"] | None = Field(
        None, description="what the person found when acting; required in a field mission, omitted in a "
                          "simulated one (its scenario decides)")


class ActionOut(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{
        "action": "act", "outcome": "target", "detonation": False, "first_seq": 52, "last_seq": 60,
        "mission": MissionOut.model_config["json_schema_extra"]["examples"][0]}]})  # type: ignore[index]
    action: str
    outcome: str | None
    detonation: bool
    first_seq: int
    last_seq: int
    mission: MissionOut


class PauseResume(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"command": "pause"}]})
    command: Literal["pause", "resume"]


class SetCondition(BaseModel):
    """Switch the guidance condition; every stream client following the mission is resynced."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"command": "set_condition", "value": "heatmap"}]})
    command: Literal["set_condition"]
    value: Condition


CommandIn = PauseResume | SetCondition


class EndIn(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"reason": "operator"}]})
    reason: str = Field("operator", max_length=200)


class EventOut(BaseModel):
    seq: int
    event: dict[str, Any]


class EventsPage(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{
        "items": [{"seq": 2, "event": {"type": "LegAssigned", "t_s": 1765612800.1, "system_id": 1,
                                       "cells": [[4, 7], [4, 6], [3, 6]]}}],
        "next_since": 2, "last_seq": 31}]})
    items: list[EventOut]
    next_since: int = Field(description="pass as ?since= for the next page")
    last_seq: int


class MetricsOut(BaseModel):
    """Paper section 5.6 measures, from the event log."""

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "total_moves": 21, "steps": 16, "acts": 5, "total_time_s": 84.2, "time_per_move_s": 4.0,
        "compliance_rate": 0.81, "defuse_independent_compliance_rate": 0.86, "targets_found": 4,
        "detonations": 0, "false_acts": 1, "readings": 63}]})
    total_moves: int
    steps: int
    acts: int
    total_time_s: float
    time_per_move_s: float | None
    compliance_rate: float | None
    defuse_independent_compliance_rate: float | None
    targets_found: int
    detonations: int
    false_acts: int
    readings: int


class VehicleOut(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{
        "system_id": 1, "row": 4, "col": 6, "lat_deg": 47.39757, "lon_deg": 8.54589, "source": "simulated",
        "leg": [[3, 6], [3, 5], [2, 5]], "link_state": "connecting", "battery_pct": None,
        "last_item_reached": None}]})
    system_id: int
    row: int
    col: int
    lat_deg: float
    lon_deg: float
    source: str
    leg: list[CellPair]
    link_state: str | None
    battery_pct: float | None
    last_item_reached: int | None


class VehicleList(BaseModel):
    items: list[VehicleOut]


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


class HealthOut(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{"status": "ok", "version": "0.1.0", "missions": 2,
                                                               "stream_clients": 3, "planner": "mars"}]})
    status: Literal["ok", "degraded"]
    #: why the service is degraded (e.g. the event store cannot make writes durable); absent when ok
    reason: str | None = None
    version: str
    missions: int
    stream_clients: int
    planner: str
    unstorable_detections: dict[str, int] = Field(
        default_factory=dict, description="vehicle detections that can never be stored (acknowledged so the "
        "vehicle stops resending them), by reason: off_grid, no_mission, refused")
    adapters: dict[str, dict[str, Any]] = Field(default_factory=dict,
                                                description="attached adapters' state, e.g. tak: its links (docs/tak.md)")


class WhoAmI(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{"role": "viewer", "may_write": False}]})
    role: Literal["viewer", "operator"]
    may_write: bool


class ErrorOut(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{"detail": "missing access token: send "
                                                               "'Authorization: Bearer <token>' or add '?token=<token>'"}]})
    detail: Any
