"""The mission's event log, paged by store seq."""

from __future__ import annotations

from typing import Any

import anyio
from fastapi import APIRouter, Query

from api.deps import ServiceDep, ViewerDep
from api.routes._common import READ_ERRORS
from api.schemas.status import EventsPage
from mission import event_to_dict

router = APIRouter(prefix="/missions/{mission_id}", tags=["log"])


@router.get("/events", response_model=EventsPage, responses=READ_ERRORS, summary="Events after ?since=, at most ?limit=")
async def get_events(
    mission_id: str,
    service: ServiceDep,
    _: ViewerDep,
    since: int = Query(0, ge=0, le=2**63 - 1, description="return events with seq > since"),
    limit: int = Query(100, ge=1, le=1000),
) -> dict[str, Any]:
    runtime = service.get(mission_id)
    pairs = await anyio.to_thread.run_sync(lambda: runtime.service.store.events(mission_id, since=since, limit=limit))
    items = [{"seq": seq, "event": event_to_dict(e)} for seq, e in pairs]
    return {"items": items, "next_since": pairs[-1][0] if pairs else since, "last_seq": runtime.last_event_seq}
