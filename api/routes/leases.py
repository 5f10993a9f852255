"""Who owns a mission on a shared PostgreSQL store, and taking one over (:mod:`api.followers`, docs/scale.md).

``GET /missions/{id}/lease`` (viewer) and ``POST /missions/{id}/takeover[?force=true]`` (operator): the takeover
succeeds once the owner's lease expired (its server was killed or cut off and stopped renewing it), or at once
with ``force`` (the old owner's next write is then refused); 409 while the lease runs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import anyio
from fastapi import APIRouter, HTTPException, Request
from pydantic import BaseModel

from api.deps import OperatorDep, ViewerDep
from api.routes._common import READ_ERRORS, WRITE_ERRORS
from api.schemas.status import ErrorOut

if TYPE_CHECKING:  # psycopg is imported only by servers on PostgreSQL
    from api.followers import Followers

router = APIRouter(prefix="/missions/{mission_id}", tags=["missions"])
_NOT_SHARED: dict[int | str, dict[str, Any]] = {404: {"model": ErrorOut, "description": "no such mission, or a store this server alone writes"}}


class LeaseOut(BaseModel):
    mission_id: str
    owner: str | None  # None: nobody (a free mission)
    here: bool  # this server owns it
    expires_in_s: float | None  # negative once expired
    expired: bool | None
    server_id: str  # this server
    read_only: bool  # served read-only here (another server owns it)
    last_event_seq: int
    previous_owner: str | None = None  # a takeover: whom it was taken from


def _followers(request: Request) -> Followers:
    followers: Followers | None = getattr(request.app.state, "followers", None)
    if followers is None:
        raise HTTPException(404, "missions have leases only on a shared PostgreSQL store (mars serve --db "
                                 "postgresql://...); this server alone writes its store and owns every mission")
    return followers


@router.get("/lease", response_model=LeaseOut, responses={**READ_ERRORS, **_NOT_SHARED},
            summary="Which server owns the mission (a shared PostgreSQL store), and until when")
async def get_lease(mission_id: str, request: Request, _: ViewerDep) -> dict[str, Any]:
    followers = _followers(request)
    followers.service.get(mission_id)  # 404 for an unknown mission
    return await anyio.to_thread.run_sync(followers.lease_view, mission_id)


@router.post("/takeover", response_model=LeaseOut, responses={**WRITE_ERRORS, **_NOT_SHARED},
             summary="Own a mission another server owned, once its lease expired (force: at once); 409 before")
async def take_over(mission_id: str, request: Request, _: OperatorDep, force: bool = False) -> dict[str, Any]:
    return await _followers(request).take_over(mission_id, force=force)
