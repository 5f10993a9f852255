"""How things stand: the event log's pages, the metrics, the vehicles, the service's health, who is asking,
and the error body."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from api.schemas.fields import CellPair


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
