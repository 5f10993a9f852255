"""Whose turn it is: the person's (act now) or the drones' (they fly this turn's legs), for every mission."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from api.deps import ServiceDep, VehiclesDep, ViewerDep
from api.routes._common import READ_ERRORS
from api.schemas.guidance import TurnOut

router = APIRouter(prefix="/missions/{mission_id}", tags=["vehicles"])


@router.get("/turn", response_model=TurnOut, responses=READ_ERRORS,
            summary="Turn phase: 'person' (act now) or 'drones' (they fly this turn's legs)")
async def get_turn(mission_id: str, service: ServiceDep, vehicles: VehiclesDep, _: ViewerDep) -> dict[str, Any]:
    runtime = service.get(mission_id)
    if vehicles is not None and vehicles.flies(mission_id):
        return vehicles.turn_view(mission_id)
    return runtime.turn_view()
