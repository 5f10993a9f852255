"""A mission's search area for the map: the grid's corners, the area and no-go zones as GeoJSON, the masks."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from api.deps import ServiceDep, ViewerDep
from api.routes._common import READ_ERRORS

router = APIRouter(prefix="/missions/{mission_id}", tags=["guidance"])


@router.get("/area", responses=READ_ERRORS,
            summary="The grid's corners (NW, NE, SE, SW at heading 0), the area and no-go zones, and the cell masks")
async def get_area(mission_id: str, service: ServiceDep, _: ViewerDep) -> dict[str, Any]:
    runtime = service.get(mission_id)
    cfg = runtime.state.config
    corners = [{"lat_deg": lat, "lon_deg": lon} for lat, lon in runtime.grid.outline()]
    out: dict[str, Any] = {
        "rows": cfg.grid.rows, "cols": cfg.grid.cols, "cell_size_m": cfg.grid.cell_size_m,
        "heading_deg": cfg.grid.heading_deg, "corners": corners,
        "inside": cfg.inside.tolist(), "blocked": cfg.blocked.tolist(), "area": None, "no_go": [], "area_m2": None,
    }
    if cfg.area is not None:
        spec = cfg.area.spec
        out["area"] = spec.geojson
        out["no_go"] = [z.to_dict() if not z.is_circle else {"type": "Polygon", "coordinates": z.rings()[0],
                                                             "name": z.name, "radius_m": z.radius_m}
                        for z in spec.no_go]
        out["area_m2"] = spec.area_m2
    return out
