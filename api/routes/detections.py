"""Detections: target-sensor readings by cell or by lat/lon, one or a batch; durable before the reply."""

from __future__ import annotations

import time
from typing import Annotated, Any

from fastapi import APIRouter, Body

from api.deps import OperatorDep, ServiceDep
from api.errors import InvalidRequest
from api.routes._common import WRITE_ERRORS
from api.schemas.inputs import Accepted, CellDetection, DetectionBatch, DetectionIn
from mission import Reading

router = APIRouter(prefix="/missions/{mission_id}", tags=["inputs"])
_EXAMPLES = {
    "by cell": {"value": {"row": 2, "col": 5, "present": True, "system_id": 1}},
    "by position": {"value": {"lat_deg": 47.39770, "lon_deg": 8.54580, "present": False}},
    "batch": {"value": {"detections": [{"row": 0, "col": 1, "present": False}, {"row": 0, "col": 2, "present": True}]}},
}


@router.post("/detections", response_model=Accepted, responses=WRITE_ERRORS,
             summary="Post one detection or a batch {\"detections\": [...]}; the mission is re-planned")
async def post_detections(
    mission_id: str,
    service: ServiceDep,
    _: OperatorDep,
    body: Annotated[DetectionIn, Body(openapi_examples=_EXAMPLES)],
) -> dict[str, Any]:
    runtime = service.get(mission_id)
    items = body.detections if isinstance(body, DetectionBatch) else [body]
    t_s = time.time()
    events = []
    for i, d in enumerate(items):
        where = f"detections[{i}]" if isinstance(body, DetectionBatch) else ""
        if isinstance(d, CellDetection):
            if not runtime.grid.contains(d.row, d.col):
                raise InvalidRequest(f"{where}.row" if where else "row",
                                     f"cell ({d.row}, {d.col}) is outside the {runtime.grid.rows}x{runtime.grid.cols} grid")
            row, col = d.row, d.col
        else:
            cell = runtime.grid.cell_of(d.lat_deg, d.lon_deg)
            if cell is None:
                raise InvalidRequest(f"{where}.lat_deg" if where else "lat_deg",
                                     f"position ({d.lat_deg}, {d.lon_deg}) is outside the mission's grid")
            row, col = cell
        events.append(Reading(t_s, row, col, d.present, source="http", system_id=d.system_id, confidence=d.confidence))
    seqs = await runtime.submit(events)
    return {"accepted": len(events), "first_seq": seqs[0], "last_seq": seqs[-1], "mission": runtime.mission_view()}
