"""Liveness and the shared colour scale (no token needed)."""

from __future__ import annotations

from importlib import metadata
from typing import Any

import anyio
from fastapi import APIRouter

from api.deps import ServiceDep, VehiclesDep, ViewerDep
from api.heatmap import colormap_spec
from api.schemas.status import ErrorOut, HealthOut, WhoAmI

router = APIRouter(tags=["health"])


def _version() -> str:
    try:
        return metadata.version("mars-planner")
    except metadata.PackageNotFoundError:
        return "unknown"


@router.get("/health", response_model=HealthOut, summary="Is the service up, and can it store what it is sent",
            response_model_exclude_none=True)
async def health(service: ServiceDep, vehicles: VehiclesDep) -> dict[str, Any]:
    missions = service.missions()
    problem = await anyio.to_thread.run_sync(service.store.health)  # may probe the disk with a tiny write
    return {
        "status": "ok" if problem is None else "degraded",
        "reason": problem,
        "version": _version(),
        "missions": len(missions),
        "stream_clients": sum(m.hub.clients for m in missions),
        "planner": "mars",
        "unstorable_detections": dict(vehicles.unstorable) if vehicles is not None else {},
        "adapters": {name: status() for name, status in service.adapter_status.items()},
    }


@router.get("/colormap", summary="The heatmap's log colour scale (the same one the PNG uses)")
async def colormap() -> dict[str, Any]:
    return colormap_spec()


@router.get("/whoami", response_model=WhoAmI, responses={401: {"model": ErrorOut, "description": "missing or unknown token"}},
            summary="The role the presented token grants (the viewer hides the controls of a viewer token)")
async def whoami(role: ViewerDep) -> dict[str, Any]:
    return {"role": role.value, "may_write": role.value == "operator"}
