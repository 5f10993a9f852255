"""What the field sends in: target-sensor readings (one, at a position, or a batch) and the person's action."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag

from api.schemas.fields import StrictIndex
from api.schemas.missions import MissionOut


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
