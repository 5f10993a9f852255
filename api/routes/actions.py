"""The person's actions: move N/S/E/W or act; then the drones' turn (docs/architecture.md, the turn)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from api.deps import OperatorDep, ServiceDep
from api.routes._common import WRITE_ERRORS
from api.schemas.inputs import ActionIn, ActionOut

router = APIRouter(prefix="/missions/{mission_id}", tags=["inputs"])


@router.post("/actions", response_model=ActionOut, responses=WRITE_ERRORS,
             summary="The person moves one cell or acts on their cell; 409 after the mission ended")
async def post_action(mission_id: str, body: ActionIn, service: ServiceDep, _: OperatorDep) -> dict[str, Any]:
    runtime = service.get(mission_id)
    before_det = runtime.state.detonations
    before_found = runtime.state.targets_found
    seqs = await runtime.person_action(body.action, outcome=body.outcome)
    outcome = None
    if body.action == "act":
        outcome = "target" if runtime.state.targets_found > before_found else "empty"
    return {
        "action": body.action,
        "outcome": outcome,
        "detonation": runtime.state.detonations > before_det,
        "first_seq": seqs[0],
        "last_seq": runtime.last_event_seq,
        "mission": runtime.mission_view(),
    }
