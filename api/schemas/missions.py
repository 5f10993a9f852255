"""A mission: how it is created (``POST /missions``), how it is shown, and the commands and end it takes."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from api.schemas.fields import GRID_EXAMPLE, CellPair, Condition


class GridIn(BaseModel):
    """A geo-referenced grid: ``rows x cols`` square cells; the origin is the outer corner of cell (0, 0)."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [GRID_EXAMPLE]})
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
                {"name": "field search", "grid": GRID_EXAMPLE, "expected_targets": 2, "fp_rate": 0.05,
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
        "hindsight", description="the person's planner: hindsight (belief sampling, the default), mars (tuned "
                                 "MDP), mars-paper (the paper's)")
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
        "planner": "mars", "grid": GRID_EXAMPLE, "fp_rate": 0.1, "fn_rate": 0.01, "expected_targets": 4.0,
        "targets_known": True, "targets_left": 3, "cells_per_leg": 3, "turn": 3, "person": {"row": 1, "col": 1, "lat_deg": 47.39771, "lon_deg": 8.54565},
        "actions": 3, "moves": 2, "acts": 1, "targets_found": 1, "false_acts": 0, "detonations": 0, "readings": 12,
        "found": [[1, 1]], "detonations_at": [], "last_event_seq": 31, "t_start_s": 1765612800.0,
        "t_s": 1765612830.5, "written_by": None}]})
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
    #: ``None`` when this server writes the mission; else the id of the server that does (a shared PostgreSQL
    #: store): this server serves it read-only until it takes it over (``POST .../takeover``)
    written_by: str | None = None


class MissionList(BaseModel):
    items: list[MissionOut]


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
