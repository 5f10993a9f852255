"""The PMF (descriptive guidance) as JSON, a log-scaled heatmap PNG with its legend, or GeoJSON cells."""

from __future__ import annotations

from typing import Any, Literal

import anyio
from fastapi import APIRouter, Query
from fastapi.responses import JSONResponse, Response

from api.deps import ServiceDep, ViewerDep
from api.heatmap import heatmap_png, pmf_geojson
from api.kmz import pmf_kmz
from api.routes._common import READ_ERRORS
from api.schemas.guidance import PmfOut

KMZ = "application/vnd.google-earth.kmz"
router = APIRouter(prefix="/missions/{mission_id}", tags=["guidance"])


@router.get(
    "/pmf",
    response_model=PmfOut,
    responses={**READ_ERRORS, 200: {"content": {"image/png": {}, "application/geo+json": {}, KMZ: {}},
                                    "description": "JSON (default), a PNG heatmap, GeoJSON, or a KMZ overlay"}},
    summary="The PMF: ?format=json (default), png (log colour scale, dark purple to bright yellow, legend), geojson "
            "or kmz (the PNG as a ground overlay for ATAK, Google Earth, CalTopo)",
)
async def get_pmf(
    mission_id: str,
    service: ServiceDep,
    _: ViewerDep,
    format: Literal["json", "png", "geojson", "kmz"] = Query("json", description="json, png, geojson or kmz"),
    cell_px: int | None = Query(None, ge=1, le=128, description="PNG: pixels per cell"),
    legend: bool = Query(True, description="PNG: draw the colour bar"),
) -> Any:
    runtime = service.get(mission_id)
    walls = runtime.state.config.walls if runtime.state.config.area is not None else None
    if format == "png":
        pmf = runtime.state.pmf()
        png = await anyio.to_thread.run_sync(lambda: heatmap_png(pmf, cell_px=cell_px, legend=legend, walls=walls))
        return Response(png, media_type="image/png", headers={"Cache-Control": "no-store"})
    if format == "kmz":
        pmf = runtime.state.pmf()
        name = f"MARS PMF {runtime.config.name or mission_id}"
        kmz = await anyio.to_thread.run_sync(lambda: pmf_kmz(runtime.grid, pmf, name=name))
        return Response(kmz, media_type=KMZ, headers={"Cache-Control": "no-store",
                                                      "Content-Disposition": f'attachment; filename="{mission_id}.kmz"'})
    if format == "geojson":
        pmf = runtime.state.pmf()
        doc = await anyio.to_thread.run_sync(pmf_geojson, runtime.grid, pmf, walls)
        return JSONResponse(doc, media_type="application/geo+json")
    return runtime.pmf_view()
