"""Study measures (paper 5.6) computed from the mission's event log."""

from __future__ import annotations

from typing import Any

import anyio
from fastapi import APIRouter

from api.deps import ServiceDep, ViewerDep
from api.routes._common import READ_ERRORS
from api.schemas.status import MetricsOut
from mission import compute_metrics

router = APIRouter(prefix="/missions/{mission_id}", tags=["log"])


@router.get("/metrics", response_model=MetricsOut, responses=READ_ERRORS,
            summary="Total moves, time, time per move, compliance rate, found, detonations, false acts")
async def get_metrics(mission_id: str, service: ServiceDep, _: ViewerDep) -> dict[str, Any]:
    runtime = service.get(mission_id)
    events = await anyio.to_thread.run_sync(runtime.service.store.load, mission_id)
    return compute_metrics(events).to_dict()
