"""The current prescriptive guidance: path cells with lat/lon, the act-here pin, explanation and alerts."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from api.deps import ServiceDep, ViewerDep
from api.routes._common import READ_ERRORS
from api.schemas.guidance import GuidanceOut

router = APIRouter(prefix="/missions/{mission_id}", tags=["guidance"])


@router.get("/guidance", response_model=GuidanceOut, responses=READ_ERRORS,
            summary="The person's recommended path up to and including the next act, and why it changed")
async def get_guidance(mission_id: str, service: ServiceDep, _: ViewerDep) -> dict[str, Any]:
    return service.get(mission_id).guidance_view()
