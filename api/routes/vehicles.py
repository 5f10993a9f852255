"""The mission's drones: cell and position, current leg, link state, battery."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from api.deps import ServiceDep, ViewerDep
from api.routes._common import READ_ERRORS
from api.schemas.status import VehicleList

router = APIRouter(prefix="/missions/{mission_id}", tags=["vehicles"])


@router.get("/vehicles", response_model=VehicleList, responses=READ_ERRORS, summary="Drones of the mission")
async def get_vehicles(mission_id: str, service: ServiceDep, _: ViewerDep) -> dict[str, Any]:
    return {"items": service.get(mission_id).vehicles_view()}
